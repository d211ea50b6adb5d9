# The repository's pytest set-up: DDArm's topic-level fixtures (ros_domain), and the
# property-based tests' profiles: "ci" (the default: a fixed seed, a bounded number of
# examples, so `make test` is reproducible and bounded) and "fuzz" (`make fuzz`: many
# more examples, a fresh seed each run; HYPOTHESIS_PROFILE chooses).
import os

from hypothesis import HealthCheck, settings

pytest_plugins = ["ddarm_sim.testing"]

settings.register_profile(
    "ci", derandomize=True, max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("fuzz", max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

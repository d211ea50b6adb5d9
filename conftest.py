# The repository's pytest set-up: DDArm's topic-level fixtures (ros_domain).
pytest_plugins = ["ddarm_sim.testing"]

pytest_plugins = ["ddarm_sim.testing"]

"""How a run is made: the scenario, the in-process loop, the lockstep barrier, the
launcher, replay and the graph's processes."""

name: hold
description: >-
  The arm holds the experiments' configuration (theta_2 = 45 deg) for 60 s with full
  computed-torque feedforward: a graph to send your own trajectories to
  (/ddarm/joint_trajectory, see ddarm_sim/README.md) or to run your own nodes beside.
duration_s: 60.0
initial_position_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
feedforward:
  components: full

name: fig9_joint_1_overdamped
description: >-
  Fig. 9 (a) / section 5.2: a 10 deg step on joint 1 with the damping the paper states
  for this panel, "overdamped". ASSUMPTION: damping factor 1.1, the first step of 0.1
  above critical (the paper prints no value; on the linear model it gives a delay of
  about 359 ms against the paper's 365 ms, 1.0 gives 309 ms, 1.2 gives 415 ms).
duration_s: 2.0
initial_position_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
reference:
  - {type: step, joint: joint_1, amplitude_deg: 10.0, start_s: 0.05}
controller:
  joints:
    joint_1: {damping_factor: 1.1}
feedforward:
  components: gravity

name: step_joint_1
description: >-
  Fig. 9 / section 5.2: a 10 deg step on joint 1, gains designed for damping factor
  0.95 at the initial configuration, gravity feedforward holding the other joints.
duration_s: 2.0
initial_position_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
reference:
  - {type: step, joint: joint_1, amplitude_deg: 10.0, start_s: 0.05}
controller:
  damping_factor: 0.95
feedforward:
  components: gravity

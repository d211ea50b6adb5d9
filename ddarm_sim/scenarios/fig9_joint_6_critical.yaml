name: fig9_joint_6_critical
description: >-
  Fig. 9 (c) / section 5.2: a 10 deg step on joint 6 with the damping the paper states
  for this panel, "critically damped": damping factor 1.0.
duration_s: 0.6
initial_position_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
reference:
  - {type: step, joint: joint_6, amplitude_deg: 10.0, start_s: 0.05}
controller:
  joints:
    joint_6: {damping_factor: 1.0}
feedforward:
  components: gravity

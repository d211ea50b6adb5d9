name: default
description: >-
  The main job's run: joints 4 and 6 make minimum-jerk moves and joint 1 a step,
  with full computed-torque feedforward (eq. 18) and the servos of section 5.
duration_s: 2.0
initial_position_deg: [0.0, 45.0, 0.0, -45.0, 0.0, 0.0]
reference:
  - {type: step, joint: joint_1, amplitude_deg: 5.0, start_s: 0.1}
  - {type: point_to_point, joint: joint_4, amplitude_deg: 60.0, start_s: 0.2}
  - {type: point_to_point, joint: joint_6, amplitude_deg: -90.0, start_s: 0.4}
feedforward:
  components: full

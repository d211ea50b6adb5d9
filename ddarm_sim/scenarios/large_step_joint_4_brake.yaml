name: large_step_joint_4_brake
description: >-
  Fig. 10 / section 5.3: a 120 deg step on joint 4 with the speed-limit brake.
duration_s: 2.0
initial_position_deg: [0.0, 45.0, 0.0, -60.0, 0.0, -60.0]
reference:
  - {type: step, joint: joint_4, amplitude_deg: 120.0, start_s: 0.05}
controller:
  damping_factor: 0.95
  joints:
    joint_4: {brake: true}
feedforward:
  components: gravity

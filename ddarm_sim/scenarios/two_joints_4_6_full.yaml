name: two_joints_4_6_full
description: >-
  Fig. 13 / section 6.2: joints 4 and 6 track sinusoids together, feedforward "full":
  without it joint 6 disturbs joint 4.
duration_s: 3.0
initial_position_deg: [0.0, 45.0, 0.0, -45.0, 0.0, 0.0]
reference:
  - {type: sinusoid, joint: joint_4, amplitude_deg: 25.0, frequency_hz: 1.0}
  - {type: sinusoid, joint: joint_6, amplitude_deg: 20.0, frequency_hz: 2.0}
feedforward:
  components: full

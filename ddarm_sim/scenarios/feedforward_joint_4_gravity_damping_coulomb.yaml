name: feedforward_joint_4_gravity_damping_coulomb
description: >-
  Fig. 12 / section 6.2: joint 4 tracks a 25 deg, 1 Hz sinusoid about -45 deg with
  feedforward components "gravity+damping+coulomb".
duration_s: 3.0
initial_position_deg: [0.0, 45.0, 0.0, -45.0, 0.0, 0.0]
reference:
  - {type: sinusoid, joint: joint_4, amplitude_deg: 25.0, frequency_hz: 1.0}
feedforward:
  components: gravity+damping+coulomb

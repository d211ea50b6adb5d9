name: indirect_drive_step_joint_1
description: >-
  Section 4 (eqs. 13-17): step_joint_1 on the geared comparison arm (same motors behind
  gears of the data file's ratio, J_T by eq. 17, transmission friction f_T), under the
  same control design (Table 4's targets, damping factor 0.95).
arm: indirect_drive
duration_s: 1.0
initial_position_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
reference:
  - {type: step, joint: joint_1, amplitude_deg: 10.0, start_s: 0.05}
controller:
  damping_factor: 0.95
feedforward:
  components: gravity

name: inertia_error_feedforward_joint_4
description: >-
  Fig. 12 (d)'s joint 4 sinusoid with full feedforward when the links joint 4 moves (links
  4-6) are 10 % lighter or heavier than the data file says, while the feedforward's model
  (eq. 18) and the servo's gains keep the file's values: the tracking error an
  identification error of Table 4's joint 4 inertia leaves.
scenario: feedforward_joint_4_full
axes:
  - quantity: inertia_scale  # links 4-6 x factor, in the plant only (sweeps/quantities.py)
    joint: joint_4
    values: [0.9, 0.95, 1.0, 1.05, 1.1]
metrics: [rms_error_deg, max_error_deg]
joints: [joint_4]

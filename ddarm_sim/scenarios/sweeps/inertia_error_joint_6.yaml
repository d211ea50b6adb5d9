name: inertia_error_joint_6
description: >-
  Fig. 9 (c)'s joint 6 step when the arm's link 6 is 10 % lighter or heavier than the data
  file says (mass and inertia scaled together, so joint 6's identified inertia of Table 4
  is that much off) while the servo's gains and the feedforward keep the file's values:
  the delay and overshoot the paper's damping factor design gives under an identification
  error.
scenario: fig9_joint_6_critical
axes:
  - quantity: inertia_scale  # links 6-6 x factor, in the plant only (sweeps/quantities.py)
    joint: joint_6
    values: [0.9, 0.95, 1.0, 1.05, 1.1]
metrics: [delay_time_ms, rise_time_ms, overshoot_pct, settling_time_ms]
joints: [joint_6]

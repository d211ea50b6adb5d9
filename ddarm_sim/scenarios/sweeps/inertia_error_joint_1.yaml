name: inertia_error_joint_1
description: >-
  Fig. 9 (a)'s joint 1 step when the links joint 1 moves (links 1-6) are 10 %
  lighter or heavier than the data file says (mass and inertia scaled together, so joint
  1's identified inertia of Table 4 is that much off) while the servo's gains and the
  feedforward keep the file's values: the delay the paper's damping factor design gives
  under an identification error.
scenario: fig9_joint_1_overdamped
axes:
  - quantity: inertia_scale  # links 1-6 x factor, in the plant only (sweeps/quantities.py)
    joint: joint_1
    values: [0.9, 0.95, 1.0, 1.05, 1.1]
metrics: [delay_time_ms, rise_time_ms, overshoot_pct, settling_time_ms]
joints: [joint_1]

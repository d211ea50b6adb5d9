name: inertia_error_joint_4
description: >-
  Fig. 9 (b)'s joint 4 step when the links joint 4 moves (links 4-6) are 10 %
  lighter or heavier than the data file says (mass and inertia scaled together, so joint
  4's identified inertia of Table 4 is that much off) while the servo's gains and the
  feedforward keep the file's values: the delay the paper's damping factor design gives
  under an identification error.
scenario: fig9_joint_4_underdamped
axes:
  - quantity: inertia_scale  # links 4-6 x factor, in the plant only (sweeps/quantities.py)
    joint: joint_4
    values: [0.9, 0.95, 1.0, 1.05, 1.1]
metrics: [delay_time_ms, rise_time_ms, overshoot_pct, settling_time_ms]
joints: [joint_4]

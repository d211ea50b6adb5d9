name: fig9_joint_4_underdamped
description: >-
  Fig. 9 (b) / section 5.2: a 10 deg step on joint 4 with the damping the paper states
  for this panel, "underdamped". ASSUMPTION: damping factor 0.9, the lower end of the
  0.9-1 range section 5.2 designs for (the paper prints no value for the panel).
duration_s: 0.6
initial_position_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
reference:
  - {type: step, joint: joint_4, amplitude_deg: 10.0, start_s: 0.05}
controller:
  joints:
    joint_4: {damping_factor: 0.9}
feedforward:
  components: gravity

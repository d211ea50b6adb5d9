# The CMU Direct-Drive Arm: every figure DDArm uses, in SI units (m, kg, s, rad
# unless a key says deg; N m, V, A, ohm).
#
# Source: H. Asada, T. Kanade, I. Takeyama, "Control of a Direct-Drive Arm", 1983
# (shared/reference/, cleaned tables in PARAMETERS.md). Each value cites its table or
# section. Every ASSUMPTION (a figure the paper does not give) is marked as such, with
# its reason. The loader (ddarm_description/params.py) is strict: an unknown or missing
# key is an error naming it, and the identities K* = Ka*Kt/R and C = Kt^2/R (eq. 9) are
# checked against the printed K* and C to the printed precision.
#
# This file is the ONLY place these numbers are typed. The URDF is generated from it
# (ddarm_description/urdf_generator.py), and the plant and the controllers read it.

gravity_m_s2: 9.80665          # standard gravity; the paper's g (eq. 2), along -z0

joints:
  - name: joint_1
    # Table 1 (standard DH: s along z_{i-1}, a along x_i, alpha about x_i).
    dh: {s_m: 0.765, a_m: 0.0, alpha_deg: 90.0}
    # Section 2: movable range 330 deg. ASSUMPTION: centred on the DH zero of Table 1.
    range_deg: 330.0
    # Table 2: link 1 mass, centre of mass in link frame 1, inertia about the centre of
    # mass in the axes of link frame 1 (section 3.2), rows of the 3x3 tensor.
    link:
      mass_kg: 95.99
      com_m: [0.000, -0.675, -0.015]
      inertia_kg_m2: [[33.724, 0.000, 0.000], [0.000, 2.879, 0.609], [0.000, 0.609, 33.056]]
    # Table 3 (corrected: Kt printed 0.26, read 6.25; PARAMETERS.md).
    actuator:
      motors:
        - {kt_nm_per_a: 6.25, ka: 5.46, r_ohm: 2.15}
      printed_c_nms_per_rad: 18.17
      printed_kstar_nm_per_v: 15.88
      peak_torque_nm: 204.0        # section 2: "56 cm in diameter with 204 Nm peak torque"
    encoder_bits: 16               # section 2: 16 bit/rev for joints 1-4
    velocity_full_scale_deg_s: 256.0   # 5.1: 1/128 step = 2 deg/s minimum speed -> 256 deg/s
    speed_limit_deg_s: 180.0       # 5.3: joints 1-4
  - name: joint_2
    dh: {s_m: 0.0, a_m: 0.0, alpha_deg: -90.0}
    range_deg: 180.0               # section 2; ASSUMPTION: centred on the DH zero
    link:
      mass_kg: 82.61
      com_m: [0.000, 0.010, -0.203]
      inertia_kg_m2: [[3.990, 0.000, 0.001], [0.000, 3.786, -0.154], [0.001, -0.154, 1.475]]
    actuator:
      # Table 3, two motors with one input (3.3); motor 1 Ka printed 6.40, read 5.40.
      motors:
        - {kt_nm_per_a: 4.19, ka: 5.40, r_ohm: 2.80}
        - {kt_nm_per_a: 4.19, ka: 5.40, r_ohm: 2.92}
      printed_c_nms_per_rad: 12.28
      printed_kstar_nm_per_v: 15.83
      peak_torque_nm: 136.0        # section 2: "a total of 136 Nm peak torque"
    encoder_bits: 16
    velocity_full_scale_deg_s: 256.0
    speed_limit_deg_s: 180.0
  - name: joint_3
    dh: {s_m: 0.510, a_m: -0.035, alpha_deg: 90.0}
    range_deg: 180.0
    link:
      mass_kg: 52.90
      com_m: [0.029, -0.524, -0.007]
      inertia_kg_m2: [[8.295, 0.178, -0.012], [0.178, 0.425, 0.195], [-0.012, 0.195, 8.237]]
    actuator:
      motors:
        - {kt_nm_per_a: 2.42, ka: 5.45, r_ohm: 2.29}
      printed_c_nms_per_rad: 2.56
      printed_kstar_nm_per_v: 5.76
      # ASSUMPTION: section 2 does not describe joint 3's motor. 50 N m is its K* (5.76)
      # times the 8.6 V amplifier input at which joint 2 reaches its peak (136 / 15.83).
      peak_torque_nm: 50.0
    encoder_bits: 16
    velocity_full_scale_deg_s: 256.0
    speed_limit_deg_s: 180.0
  - name: joint_4
    dh: {s_m: 0.0, a_m: 0.0, alpha_deg: -90.0}
    range_deg: 180.0
    link:
      mass_kg: 13.34
      com_m: [-0.001, 0.024, 0.002]
      inertia_kg_m2: [[0.150, 0.000, -0.001], [0.000, 0.062, 0.001], [-0.001, 0.001, 0.150]]
    actuator:
      # Table 3, two motors; motor 1 Kt printed 1.07, read 1.67 (PARAMETERS.md).
      motors:
        - {kt_nm_per_a: 1.67, ka: 4.86, r_ohm: 2.15}
        - {kt_nm_per_a: 1.53, ka: 5.08, r_ohm: 2.30}
      printed_c_nms_per_rad: 2.31
      printed_kstar_nm_per_v: 7.15
      peak_torque_nm: 54.0         # section 2: "the two ... motors ... 54 Nm", read as the pair
    encoder_bits: 16
    velocity_full_scale_deg_s: 256.0
    speed_limit_deg_s: 180.0
  - name: joint_5
    dh: {s_m: 0.315, a_m: 0.0, alpha_deg: 90.0}
    range_deg: 330.0
    link:
      mass_kg: 4.84
      com_m: [0.002, -0.176, 0.000]
      inertia_kg_m2: [[0.110, -0.002, 0.000], [-0.002, 0.005, 0.000], [0.000, 0.000, 0.110]]
    actuator:
      # Table 3 prints this row as "6"; it is joint 5 (PARAMETERS.md).
      motors:
        - {kt_nm_per_a: 1.14, ka: 11.65, r_ohm: 9.78}
      printed_c_nms_per_rad: 0.133
      printed_kstar_nm_per_v: 1.36
      peak_torque_nm: 6.8          # section 2: "the last two joints ... 6.8 Nm"
    encoder_bits: 15               # section 2: 15 bit/rev for joints 5-6
    velocity_full_scale_deg_s: 512.0   # 5.1: 4 deg/s minimum speed -> 512 deg/s
    speed_limit_deg_s: 360.0       # 5.3: joints 5 and 6
  - name: joint_6
    dh: {s_m: 0.0, a_m: 0.0, alpha_deg: -90.0}
    range_deg: 180.0
    link:
      mass_kg: 2.81
      com_m: [0.000, 0.008, 0.032]
      inertia_kg_m2: [[0.016, 0.000, 0.000], [0.000, 0.011, 0.002], [0.000, 0.002, 0.006]]
    actuator:
      motors:
        - {kt_nm_per_a: 1.16, ka: 16.86, r_ohm: 9.10}
      printed_c_nms_per_rad: 0.148
      printed_kstar_nm_per_v: 2.15
      peak_torque_nm: 6.8
    encoder_bits: 15
    velocity_full_scale_deg_s: 512.0
    speed_limit_deg_s: 360.0

velocity_measurement:
  levels_per_full_scale: 128     # 5.1 / Fig. 7: quantization 1/128 of full scale
  # Fig. 7: a dead band near zero speed; the first non-zero reading is one quantum.
  # ASSUMPTION: readings truncate toward zero (|v| < one quantum reads 0) and saturate
  # at +-full scale (the velocity circuit's upper limit, 5.3).

amplifier:
  # ASSUMPTION: the paper gives no input range for the servo amplifiers. The input is
  # clipped to +-peak_torque / K* (the stall input that gives the peak torque), and the
  # motor torque to +-peak_torque (section 2).
  input_limit_rule: peak_torque_over_kstar

servo:
  # The servo circuit's own ranges and corner points (Fig. 3, Fig. 7, 7.1), which the
  # paper does not give.
  # ASSUMPTION: the position-error signal K_p e is clipped to this many amplifier input ranges
  # (5.3's "acceleration signal" is bounded; its range is not printed)
  position_signal_range_in_input_ranges: 4.0
  # ASSUMPTION, Fig. 7's brake: the velocity gain is raised from this fraction of the speed limit on.
  # The "normal operating range" (5.3) ends at the limit itself: 6.2 reports excellent tracking
  # "provided none of the driving torque, angular velocity and acceleration exceeds their
  # limits", so a reference within the limit must never be braked
  brake_knee_fraction_of_speed_limit: 1.0
  # ASSUMPTION, Fig. 7's brake: at this fraction of the speed limit (as read) the braking signal
  # cancels the largest position signal and leaves a full input to decelerate (5.3). The
  # speed may pass the limit by at most 2 %; the reading truncates toward zero by up to a
  # quantum (1/128 of full scale: 1.1 % of the limit), so the reading's margin is 1 %
  brake_full_fraction_of_speed_limit: 1.01
  # ASSUMPTION, the sampled brake (speed_limit.py): it compares with the knee the reading plus this
  # many periods of its last change beyond one quantum. The paper's analog circuit acts at
  # once; sampled at 1 kHz, a full input adds 7.5 deg/s (joint 4) to 28 deg/s (joint 6) a
  # period. 3 is the smallest that keeps a 120 deg step of joints 4 and 6 within 2 % of the
  # limit (measured with the large_step scenarios: 2 periods let joint 4 reach 2.5 % over)
  brake_lookahead_periods: 3.0
  # ASSUMPTION, 7.1's lag compensator: its zero w_z at this fraction of the crossover of the joint's
  # position loop (the paper gives only the 10x low-frequency gain): a decade below, the
  # classic placement, which leaves the crossover's phase (~5 deg less) and keeps the
  # loop stable inside the velocity dead band for joints 1, 4 and 6; the pole is w_z / 10
  lag_zero_fraction_of_crossover: 0.1

friction:
  # Eq. (18)'s f_c: Coulomb and viscous friction at brushes and bearings, "small" (3.2).
  # ASSUMPTION: the paper gives no values. Coulomb friction is 1 % of each joint's peak
  # torque; extra viscous friction is 1 % of the back-EMF damping C. Static friction
  # equals Coulomb friction (no Stribeck peak).
  coulomb_fraction_of_peak_torque: 0.01
  viscous_fraction_of_c: 0.01

end_stops:
  # ASSUMPTION: the mechanical stops at the ends of the ranges are modelled as stiff,
  # damped springs (penalty contact), per joint sized on the Table 4 inertia scale.
  stiffness_nm_per_rad: [20000.0, 20000.0, 5000.0, 2000.0, 200.0, 200.0]
  damping_nms_per_rad: [400.0, 400.0, 100.0, 40.0, 4.0, 4.0]

payload:
  max_kg: 6.0                    # section 2: "maximum payload is 6kg including a gripper"
  # ASSUMPTION: a payload is a point mass on the z6 axis, this far from the DH frame 6
  # origin (the tip of the arm; Table 1 gives no tool offset).
  tip_offset_m: 0.0

repeatability:
  # Fig. 14 / 7.1: the spread of the final error needs physical causes. Besides the
  # encoder quantization and the stick-slip friction above, ASSUMPTION: a white torque
  # ripple (amplifier and brush noise) of this fraction of each joint's peak torque
  # (standard deviation, new every 1 ms tick), seeded per run. Not tuned to the paper.
  torque_noise_fraction_of_peak: 0.002
  # ASSUMPTION: the paper's "high resolution encoder" reads 20 bit/rev.
  external_encoder_bits: 20
  # ASSUMPTION: the trials hold the other joints with gravity feedforward (7.1 describes
  # the servo with the lag compensator, not the feedforward used in the trials); without
  # it the other joints sag and move the measured joint's load during the trial
  feedforward_components: gravity

stiffness:
  # 7.2 / Table 5 measure the servo stiffness with a force at the tip; the paper prints
  # no load. ASSUMPTION: the disturbing torque f_d is this fraction of the joint's peak
  # torque: in the linear range, far from saturation (the servo's stiffness, not its limit)
  load_fraction_of_peak_torque: 0.3
  # ASSUMPTION: friction off for the measurement: stiction would hold part of the load and
  # hide the servo's stiffness (eq. 21 has no friction term)
  friction: false

indirect_drive:
  # Section 4 (eqs. 13-17) compares the direct drive with a conventional geared joint;
  # DDArm builds that comparison plant from this arm (ddarm_description/indirect_drive.py):
  # the same links and motors behind gears of ratio r, J_T chosen by eq. (17),
  # J_T = J_L(theta_typical) / r^2, and a transmission friction f_T. The paper gives
  # no numbers for it, so all three are ASSUMPTIONs:
  gear_ratio: 10.0                 # a one-stage reducer (harmonic drives go to 50-160)
  # eq. (17)'s "typical arm configuration": Table 4's (theta_2 = 45 deg)
  typical_configuration_deg: [0.0, 45.0, 0.0, 0.0, 0.0, 0.0]
  # f_T (Coulomb, at the joint) as a fraction of the joint's geared peak torque r*tau_max:
  # 5 %, a typical spur/harmonic gear loss at low speed
  transmission_friction_fraction_of_peak: 0.05

identification:                  # Table 4, joints 1, 4, 6
  joints: [joint_1, joint_4, joint_6]
  open_loop_time_constant_s: [0.885, 0.289, 0.111]
  # Printed units "rad/SV"; not those of eq. 20 (PARAMETERS.md). Kept for the report.
  max_velocity_gain_printed: [4.89, 2.45, 0.98]
  feedback_time_constant_s: [0.092, 0.019, 0.017]
  # Fig. 4: joint 1 identified at theta_2 = 0, 45, 90 deg.
  joint_1_theta_2_deg: [0.0, 45.0, 90.0]
  # ASSUMPTION: Table 4's joint 1 row is the theta_2 = 45 deg case: Table 2 gives
  # M_11 = 5.0, 16.4, 26.5 kg m^2 at 0, 45, 90 deg and Table 4's J_11 = T*C = 16.08.
  # Joints 4 and 6 are identified at q = 0 (all other joints at zero).
  table_4_theta_2_deg: 45.0

results:                         # the paper's numbers DDArm reproduces
  damping_factor_range: [0.9, 1.0]             # 5.2
  step_delay_time_s:                           # 5.2 (conclusion: j6 "under 60 ms", j1 "about 350 ms")
    joints: [joint_1, joint_4, joint_6]
    values: [0.365, 0.057, 0.082]
  repeatability_deg:                           # 7.1, Fig. 14
    joint_1_offset_uncompensated: 2.208
    joint_1_offset_compensated: -0.287
    joint_1_sd_compensated: 0.019
    joint_4_sd: 0.005
    joint_6_sd: 0.003
  lag_compensator_low_frequency_gain: 10.0     # 7.1
  servo_stiffness:                             # 7.2, Table 5
    joints: [joint_1, joint_4, joint_6]
    link_length_m: [0.510, 0.315, 0.110]
    ks_uncompensated_n_per_mm: [0.32, 1.06, 2.88]
    ks_compensated_n_per_mm: [3.2, 10.6, 28.8]

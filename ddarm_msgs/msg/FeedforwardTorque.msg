# Feedforward torques for a SampledTrajectory (feedforward -> servos), eq. (18).
# Row-major: sample n, joint j at [n * 6 + j]; same ticks as the reference it answers.
std_msgs/Header header
uint32 reference_id      # the SampledTrajectory these torques were computed for
string[] joint_names
string components        # none | gravity | gravity+damping+coulomb | full
bool add_velocity_term   # servo adds Kv* thetadot_r (eq. 19-20's damping feedforward)
uint64 start_tick
uint32 num_samples
float64[] torque         # tau_r (N m)

# Feedforward torques for a SampledTrajectory (feedforward -> servos), eq. (18).
# Row-major: sample n, joint j at [n * 6 + j]; the same ticks (start_tick, num_samples,
# end_tick) as the reference window it answers.
std_msgs/Header header
uint32 reference_id      # the SampledTrajectory these torques were computed for
string[] joint_names
string components        # none | gravity | gravity+damping+coulomb | full
bool add_velocity_term   # servo adds Kv* thetadot_r (eq. 19-20's damping feedforward)
uint64 start_tick
uint64 end_tick          # the tick of the reference's last sample
uint32 num_samples
float64[] torque         # tau_r (N m)

# A reference sampled at the plant's ticks, sent once ahead of time (trajectory ->
# servos, feedforward). Row-major arrays: sample n, joint j at [n * 6 + j].
# Sample n applies to tick start_tick + n; after the last sample the last one holds.
std_msgs/Header header
uint32 reference_id      # increases with each new reference
string[] joint_names
uint64 start_tick
float64 period           # s between samples (the control period)
uint32 num_samples
float64[] position       # theta_r (rad)
float64[] velocity       # thetadot_r (rad/s)
float64[] acceleration   # thetaddot_r (rad/s^2)

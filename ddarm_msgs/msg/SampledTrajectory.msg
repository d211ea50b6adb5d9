# A reference sampled at the plant's ticks, sent ahead of time in windows (trajectory ->
# servos, feedforward). Row-major arrays: sample n, joint j at [n * 6 + j].
# Sample n applies to tick start_tick + n. The reference's last sample is at end_tick:
# a message whose samples end before it is one window, and the next window (the same
# reference_id, a later start_tick) comes before its ticks are needed; after end_tick the
# last sample holds.
std_msgs/Header header
uint32 reference_id      # increases with each new reference
string[] joint_names
uint64 start_tick
uint64 end_tick          # the tick of the reference's last sample
float64 period           # s between samples (the control period)
uint32 num_samples
float64[] position       # theta_r (rad)
float64[] velocity       # thetadot_r (rad/s)
float64[] acceleration   # thetaddot_r (rad/s^2)

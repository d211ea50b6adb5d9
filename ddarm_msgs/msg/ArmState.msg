# Ground truth of the simulated arm (plant -> analysis): not what the encoders report.
std_msgs/Header header
uint64 tick
string[] name
float64[] position       # rad
float64[] velocity       # rad/s
float64[] acceleration   # rad/s^2, over the last period
float64[] effort         # motor torque (N m)

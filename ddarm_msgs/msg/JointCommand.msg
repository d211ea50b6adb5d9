# One servo's amplifier input for one lockstep tick (servo -> plant).
# Topic: /ddarm/joint_<i>/command. Fig. 3: u is the servo amplifier's input voltage.
std_msgs/Header header   # stamp = simulated time t_k of the tick this command answers
string joint_name        # joint_1 .. joint_6; must match the topic's joint
uint64 tick              # k: the plant applies it over [t_k, t_k+1) (zero-order hold)
float64 voltage          # u (V), before the amplifier's input limit
# the servo's signals for this tick (for analysis; ServoState has them all, optionally)
float64 feedforward      # u_ff (V), part of voltage
float64 error            # theta_r - theta_m (rad)
bool brake_active        # speed-limit brake gain in use (5.3)
uint32 reference_id      # the SampledTrajectory (its reference_id) this command follows; 0: none

# One servo's internal signals for a tick (servo -> analysis), Fig. 3 and eq. (19).
std_msgs/Header header
string joint_name
uint64 tick
float64 reference        # theta_r (rad)
float64 measured_position   # theta_m from the encoder (rad)
float64 measured_velocity   # from the velocity circuit (rad/s)
float64 error            # theta_r - theta_m (rad)
float64 feedforward      # u_ff (V)
float64 voltage          # u commanded (V)
bool brake_active        # speed-limit brake gain in use (5.3)
float64 lag_state        # phase-lag compensator state (7.1)

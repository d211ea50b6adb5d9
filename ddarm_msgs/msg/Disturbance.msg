# External disturbance held until replaced (user -> plant), for servo stiffness (7.2).
std_msgs/Header header
string frame             # a model frame, e.g. dh_frame_1 (DH frame 1); empty: none
float64[3] point         # application point in that frame (m)
float64[3] force         # force in the base frame (N)
float64[] joint_torque   # extra torque per joint (N m); empty or 6 values

# The drives' state after a tick (plant -> analysis), eqs. (4)-(9). Arrays are per joint.
std_msgs/Header header
string[] name
float64[] voltage        # u applied (V), after the input limit
float64[] torque         # motor torque K* u - C qdot, after the peak limit (N m)
float64[] current        # armature current, summed over a joint's motors (A)
float64[] back_emf       # Kt qdot, first motor (V)
float64[] friction       # bearing and brush friction torque (N m)
bool[] saturated         # input or torque limit active
bool[] at_limit          # end stop engaged
bool[] faulted           # no valid command: safe input u = 0 applied

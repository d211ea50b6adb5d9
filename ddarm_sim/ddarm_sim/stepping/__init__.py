"""How the plant's ticks are driven, ROS-free: lockstep (every command of a tick, then
the step) or realtime (the wall clock's period); the plant node is their adapter."""

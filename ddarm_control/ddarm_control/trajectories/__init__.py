"""References and the trajectories they come from (ROS-free): the reference segments of a
scenario and their sampling at the plant's ticks, in windows (``reference``); a user's
waypoints as a reference, and the take-over of the reference being followed
(``waypoints``); the limits every reference is checked against (``validation``)."""

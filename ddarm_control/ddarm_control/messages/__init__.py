"""The graph's per-tick messages as CDR bytes, ROS-free: written from numbers into
templates of their fixed shape (``cdr``; and read back at the templates' offsets, one
message or a bag's many at once) and read field by field (``cdr_reader``). The nodes
publish and take these bytes (graph/); the bag's readers (ddarm_sim/analysis) read them
without ROS."""

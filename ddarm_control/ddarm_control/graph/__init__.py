"""What every node of DDArm's graph shares, in both packages: the topics (names and QoS),
the messages' conversions to and from the ROS-free types, declared parameters, the status
topic, how a node process runs, and the container's in-process hand-over. The nodes
(ddarm_control/nodes, ddarm_sim/nodes) are thin adapters over it and over the laws."""

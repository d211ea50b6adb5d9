<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of DDArm (set by ros2_ws/env.sh with RMW_FASTRTPS_USE_QOS_FROM_XML=1;
     the ROS QoS of every topic still applies: rmw_fastrtps takes only what ROS does not
     set from here). Dynamic history memory: a reader frees a sample once it is taken, so
     a whole reference (150 MB per simulated hour) is not kept by every subscriber
     (measured: a 1 h run's six servos held 4 GB with the default preallocated pools).
     Data sharing off, as rmw_fastrtps sets it when it does not take the QoS from XML (a
     reader killed while it holds its notification mutex would block the writer). A
     localhost-only `ddarm launch` uses ddarm_sim/config/fastdds_localhost.xml instead. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ddarm_writer" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_writer>
  <data_reader profile_name="ddarm_reader" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_reader>
</profiles>

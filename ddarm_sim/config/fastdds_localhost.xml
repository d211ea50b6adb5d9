<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of a localhost-only DDArm graph (ddarm launch; the launcher sets it
     with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so rmw_fastrtps applies it as is).

     UDP on the loopback interface only, no shared memory. Fast DDS 2.14's shared-memory
     transport guards each receiving port with a process-shared mutex that is not robust:
     a subscriber killed (SIGKILL, a crash, the OOM killer) while its listener holds it
     leaves every publisher that writes to it blocked in that mutex for ever (a writer's
     stack: SharedMemManager::Port::try_push -> interprocess_mutex::lock; seen here in 1
     of 4 kills of a 2 kHz /joint_states subscriber). rmw_fastrtps's LOCALHOST range always
     adds shared memory, so this profile does what LOCALHOST does (discovery by unicast to
     127.0.0.1, up to 32 participants) without it: a graph node or a user's node that dies
     cannot stop the plant. A node on LOCALHOST or SUBNET (ros2 topic echo, your
     controller) still discovers the graph and talks to it over the loopback.

     Data sharing off (what rmw_fastrtps sets when it does not take the QoS from XML):
     Fast DDS shares a writer's pool of a plain type (rosgraph_msgs/Clock) with the readers
     on the host, and notifies each through a process-shared mutex of its own, the same
     hazard. Dynamic history memory: a reader frees a sample once it is taken, so a whole
     reference is not kept by every subscriber (measured: a 1 h run's six servos held 4 GB
     with the default preallocated pools). The ROS QoS of every topic still applies. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>ddarm_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <!-- the OS default (net.core.rmem_default, 208 KiB here) dropped datagrams in the
           suite's bursts (discovery as a graph starts; a reference window of ~1 MB in
           64 KiB fragments, whose reliable topic recovers a lost fragment only at the
           writer's next heartbeat). 4 MiB: what net.core.rmem_max allows here; where it
           allows less, the kernel gives what it allows. -->
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="ddarm_localhost" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>ddarm_loopback_udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <!-- a participant's announcement to the others every 0.5 s (Fast DDS: 3 s). Each
             one sends five at 100 ms when it is created, then one a period: a node created
             after another's first five learns of it only at that one's next announcement
             (a launched graph's nodes start over a few seconds), so the plant held tick 0 for
             up to 3 s waiting for the graph to match (measured: 0.01-2.7 s between the last
             node ready and tick 0 with the default, 0.01-0.11 s with this). ASSUMPTION: the
             cost, a ~300 B datagram to 32 ports each 0.5 s per participant on the
             loopback, is negligible against a graph's 10^4 messages a second. -->
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="ddarm_writer" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_writer>
  <data_reader profile_name="ddarm_reader" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    <qos><data_sharing><kind>OFF</kind></data_sharing></qos>
  </data_reader>
</profiles>

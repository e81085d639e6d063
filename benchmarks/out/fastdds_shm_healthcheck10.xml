<?xml version="1.0" encoding="UTF-8" ?>
<!--
  heli-ftc's default Fast DDS profile (HELI_DDS_TRANSPORT=udp): UDP on the loopback interface
  only, no shared memory, no multicast, and Fast DDS's housekeeping threads pinned to normal
  scheduling. Loaded by heli_common.system.ddsconfig before rclpy starts, for a localhost graph.

  Why not rmw's own ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: in Jazzy it imposes shared memory
  plus UDP on every participant (an XML profile or FASTDDS_BUILTIN_TRANSPORTS cannot change it),
  and with shared memory a reader killed with kill -9 costs every writer of the graph for the
  20 s of its lease (the loop's late answers went from 1 % to 16 % after five killed readers,
  benchmarks/results.md section 8). The nodes therefore run rmw's SUBNET range with this
  profile, which keeps discovery and data on 127.0.0.1 just the same.

  The same file works for `ros2 run` on a full ROS 2 install:
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
    export FASTRTPS_DEFAULT_PROFILES_FILE=<this file>
-->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>heli_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <!-- participants tried at each initial peer: a graph with its viewers has ~10 -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>heli_shm</transport_id>
        <type>SHM</type>
        <healthy_check_timeout_ms>10</healthy_check_timeout_ms>
      </transport_descriptor>
    </transport_descriptors>
    <domainparticipant_factory profile_name="heli_factory" is_default_profile="true">
      <qos>
        <shm_watchdog_thread><scheduling_policy>0</scheduling_policy><priority>0</priority></shm_watchdog_thread>
        <file_watch_threads><scheduling_policy>0</scheduling_policy><priority>0</priority></file_watch_threads>
      </qos>
    </domainparticipant_factory>
    <participant profile_name="heli_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports><transport_id>heli_shm</transport_id><transport_id>heli_udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <!-- scheduling_policy 0 = SCHED_OTHER: these threads may poll or spin -->
        <builtin_controllers_sender_thread><scheduling_policy>0</scheduling_policy><priority>0</priority></builtin_controllers_sender_thread>
        <timed_events_thread><scheduling_policy>0</scheduling_policy><priority>0</priority></timed_events_thread>
        <discovery_server_thread><scheduling_policy>0</scheduling_policy><priority>0</priority></discovery_server_thread>
        <security_log_thread><scheduling_policy>0</scheduling_policy><priority>0</priority></security_log_thread>
      </rtps>
    </participant>
  </profiles>
  <log>
    <thread_settings><scheduling_policy>0</scheduling_policy><priority>0</priority></thread_settings>
  </log>
</dds>

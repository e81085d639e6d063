<?xml version="1.0" encoding="UTF-8" ?>
<!--
  heli-ftc's Fast DDS profile when the transports are Fast DDS's (and rmw's) own
  (HELI_DDS_TRANSPORT=fastdds, or a discovery range other than LOCALHOST): only Fast DDS's
  housekeeping threads pinned to normal scheduling. See fastdds_udp_loopback.xml.
-->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <domainparticipant_factory profile_name="heli_factory" is_default_profile="true">
      <qos>
        <shm_watchdog_thread><scheduling_policy>0</scheduling_policy><priority>0</priority></shm_watchdog_thread>
        <file_watch_threads><scheduling_policy>0</scheduling_policy><priority>0</priority></file_watch_threads>
      </qos>
    </domainparticipant_factory>
    <participant profile_name="heli_participant" is_default_profile="true">
      <rtps>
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

<?xml version="1.0" encoding="UTF-8" ?>
<!--
  mep_ros: Fast DDS (2.14, ROS 2 Jazzy) profile for links that lose packets (Wi-Fi, a congested LAN).
  Use:  export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/config/dds/lossy_links.xml   (every node)
  Why:  a reliable sample lost on the wire is resent only after the writer's next heartbeat
        tells the reader it is missing. Fast DDS's default heartbeat period is 3 s, so at 5 % loss
        a few % of service calls and transitions took ~3 s. A 100 ms period bounds that wait to
        ~0.1 s for the cost of one small heartbeat per reliable writer every 100 ms
        (measured: docs/fleet.md, scripts/bench_network.py).
  The ROS QoS of each topic (reliability, durability, history, depth) still comes from the code:
  rmw_fastrtps applies it on top of these default profiles; only the timings below change.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="mep_lossy_links_writer" is_default_profile="true">
    <!-- rmw_fastrtps sends a service reply only once the server has matched the client's reply
         reader, waiting at most the reply writer's max_blocking_time (100 ms by default); under
         loss that match (endpoint discovery) can come later, and the reply was dropped ("client
         will not receive response"): the first call of a new client then waited for its whole
         timeout. 3 s lets discovery catch up (measured at 20 % loss, first call of a fresh client:
         4 of 12 answered calls lost without, 1 of 14 with). The kind is overridden by each topic's
         ROS QoS. -->
    <qos>
      <reliability>
        <kind>RELIABLE</kind>
        <max_blocking_time><sec>3</sec><nanosec>0</nanosec></max_blocking_time>
      </reliability>
    </qos>
    <times>
      <initialHeartbeatDelay><sec>0</sec><nanosec>12000000</nanosec></initialHeartbeatDelay>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      <nackResponseDelay><sec>0</sec><nanosec>5000000</nanosec></nackResponseDelay>
      <nackSupressionDuration><sec>0</sec><nanosec>0</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
  <data_reader profile_name="mep_lossy_links_reader" is_default_profile="true">
    <times>
      <initialAcknackDelay><sec>0</sec><nanosec>70000000</nanosec></initialAcknackDelay>
      <heartbeatResponseDelay><sec>0</sec><nanosec>5000000</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>

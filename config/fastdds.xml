<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The project's Fast DDS profile (rmw_fastrtps_cpp, ROS 2 Jazzy's default middleware), set by
  scripts/env.sh as FASTRTPS_DEFAULT_PROFILES_FILE unless the user has a profile of their own.

  One setting: a reliable writer's periodic HEARTBEAT every 0.5 s instead of Fast DDS's 3 s. A
  reader acknowledges what it got only when a heartbeat asks, so with 3 s a node that waits for
  its last messages to be acknowledged before it exits (cpf_core.ros.spin.run_node, delivered())
  waited up to 3 s at the end of every run, and the sim's step 0, republished only once the last
  copy was acknowledged (cpf_sim.protocol, REPUBLISH), went out every 3 s to a node that missed
  it. The ROS QoS of every topic (cpf_core/ros/qos.py) is unchanged: rmw applies it over this
  profile. On a slow link heartbeats cost: at 250 kbit/s a lockstep step took 0.4 s with the
  default, 0.6 s with 0.5 s and 0.8 s with 0.2 s here (tests/test_hosts.py, docs/multi_host.md).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="cpf_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>500000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>

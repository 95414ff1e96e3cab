<?xml version="1.0" encoding="UTF-8" ?>
<!-- The bag player's Fast DDS writers: a heartbeat every 50 ms (Fast DDS's default is 3 s).
     A burst of a bag waits for every subscriber's acknowledgement past half the history, and
     a reliable reader acknowledges when a heartbeat asks: at 3 s a burst cost up to 3 s.
     grf_modal's bag_player loads this file unless a profiles file is set already. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="grf_modal_bag_player" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>

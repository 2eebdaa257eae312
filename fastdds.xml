<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of every process of this workspace (env.sh sets
     FASTRTPS_DEFAULT_PROFILES_FILE to this file): shared-memory segments of 8 MiB. With the
     default 512 KiB segment a message above ~512 KiB (one batch of views at 1,000 robots in 2
     processes is 566 KiB) goes over UDP, where fragments are lost under load and resent only
     seconds later: lockstep ticks then time out (step_timeout) and count as lost answers. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_big</transport_id>
      <type>SHM</type>
      <segment_size>8388608</segment_size>
      <maxMessageSize>4194304</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="big_shm" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_big</transport_id>
        <transport_id>udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>

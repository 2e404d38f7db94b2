<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>stewart_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
        <port_queue_capacity>16384</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>stewart_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="stewart_run" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <!-- a process killed with SIGKILL never says goodbye: its readers stay matched
                 (and cost every writer that still serves them) until this lease ends; the
                 default is 20 s. Not shorter than 5 s: a participant that is late with its
                 announcements for a lease (a loaded 2-core machine in a 60 s lockstep run
                 with the recorder) is dropped with its matches, and samples are lost -->
            <leaseDuration><sec>5</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>stewart_shm</transport_id>
          <transport_id>stewart_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>

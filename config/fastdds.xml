<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for the picker (loaded through FASTRTPS_DEFAULT_PROFILES_FILE by scripts/env.sh).
     Why: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST Fast DDS uses 512 KB shared-memory segments, smaller
     than one 640x480 rgb8 frame, and best-effort image topics then lose most frames. This profile gives the
     participant a 32 MB SHM segment plus a UDPv4 transport bound to loopback (for discovery and for peers
     that cannot use SHM). Nothing goes out on the network interface. To open a run to the LAN see README. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>picker_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
        <port_queue_capacity>512</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>picker_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="picker_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>picker_shm</transport_id>
          <transport_id>picker_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>

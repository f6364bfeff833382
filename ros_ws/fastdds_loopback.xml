<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default profile of the project: participants talk over shared memory between local
     processes (it never leaves the host) and UDPv4 on 127.0.0.1 only; no other interface,
     discovery peers on loopback. No defaultUnicastLocatorList: a participant then announces the
     shared-memory locators with its UDP ones and local peers send data over shared memory (an
     explicit UDP list announced UDP alone: every message went out as UDP datagrams, once per
     UDP transport, the profile's and the one rmw_fastrtps adds in LOCALHOST mode). Receive
     sockets stay on 127.0.0.1 (interfaceWhiteList; tests/foundation/test_loopback_sockets.py).
     Measured: publish() of a JointState to one subscriber in another process 50 us against 90
     us median under load 5; 1.9x against 1.5x real time for the lockstep loop with the
     recorder (medians of 4 interleaved runs, noisy). Replace this file (through
     FASTDDS_DEFAULT_PROFILES_FILE and FASTRTPS_DEFAULT_PROFILES_FILE, the name Fast DDS 2.14
     reads) on purpose to distribute nodes over several machines. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>local_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>loopback_udpv4</transport_id>
        <type>UDPv4</type>
        <!-- 4 MiB socket buffers: with the 208 KiB default a loaded 2-core machine lost a few
             200 Hz messages before they reached the recorder (the kernel caps these at
             net.core.rmem_max / wmem_max) -->
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="loopback_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>local_shm</transport_id>
          <transport_id>loopback_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <!-- 30 announcements 100 ms apart (Fast DDS: 5): nodes started at once create their
               participants up to 2 s apart (imports, models); with 5, a participant's announcements
               could all go out before the others listened, and it was found at its next lease
               announcement, 3 s later (run_scenario waited 2-2.5 s for the graph) -->
          <discovery_config>
            <initialAnnouncements>
              <count>30</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>

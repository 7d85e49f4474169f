<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Deployment Fast DDS profile of one host of the hcs graph on a vessel (docs/multihost.md).
  Never the default here: scripts/env.sh and hcs_sim_tools.graph use fastdds_localhost.xml.

  One copy per host, with this host's address where it says THIS HOST and every hcs host's
  address in the initial peers (this host's own too: the processes of one host find each
  other through it). The example addresses are the crane LAN of docs/multihost.md:
    192.168.50.11  crane control computer (controller, drivers)
    192.168.50.12  hardware gateway (CAN-Ethernet; the plant simulator in the rig)
    192.168.50.13  engineering workstation (tuner, recorder)
  Environment on every host: FASTRTPS_DEFAULT_PROFILES_FILE=<this file>,
  ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (rmw_fastrtps then applies this profile unchanged),
  the same ROS_DOMAIN_ID on all hosts.

  What it does: UDPv4 only, on the one whitelisted interface (no shared memory, no other
  NIC: the ship's office network never sees a packet); discovery by unicast to the initial
  peers only (no multicast locators: a metatraffic unicast list is given, so Fast DDS adds
  no default multicast one); maxInitialPeersRange 8: up to 8 participants per host are
  reached on the well-known ports of participant IDs 0-7.

  The test rig (hcs_sim_tools.netns_rig, test/test_multihost.py) generates each namespace's
  profile from this file, replacing the THIS HOST and peer addresses with the rig's.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hcs_udp_vessel</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>8</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>192.168.50.11</address>            <!-- THIS HOST -->
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hcs_vessel" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>192.168.50.11</address></udpv4></locator>  <!-- THIS HOST -->
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>192.168.50.11</address></udpv4></locator>
            <locator><udpv4><address>192.168.50.12</address></udpv4></locator>
            <locator><udpv4><address>192.168.50.13</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>192.168.50.11</address></udpv4></locator>    <!-- THIS HOST -->
        </defaultUnicastLocatorList>
        <userTransports>
          <transport_id>hcs_udp_vessel</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>

<?xml version="1.0" encoding="utf-8"?>
<!-- Cyclone DDS on one machine: only the loopback interface, no multicast, the peer is ourselves.
     The loopback option of fb-bridge and fbctl uses this (compiled in); for other programs:
     CYCLONEDDS_URI=file://$PWD/daemon/bridge/loopback.xml. Participants are found by unicast
     probing of the participant indices 0..MaxAutoParticipantIndex on 127.0.0.1. A 2 s lease
     makes a killed peer visible within ~2 s (the default is 10 s). -->
<CycloneDDS>
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>

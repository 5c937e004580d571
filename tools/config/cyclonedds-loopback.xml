<?xml version="1.0" encoding="UTF-8"?>
<!--
  trocar's Cyclone DDS configuration for tests and the demo: loopback only.
  Every participant of the test suites and of the default demo uses this file (passed explicitly
  to the participant, and as CYCLONEDDS_URI=file://...). No DDS traffic leaves 127.0.0.1:
  bound to the loopback interface, multicast off, the only discovery peer is 127.0.0.1.
  The cart network's production configuration lives in systemd/.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Unicast discovery needs well-known ports: each process takes the next free
           participant index, and the peer list is probed over that many indices. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>

<?xml version="1.0" encoding="UTF-8"?>
<!-- Example, no keys here: what "trocar-pki bundle DIR arm0-daemon OUT" writes as OUT/cyclonedds.xml with the options prefix /etc/trocar/security/arm0, interface enp2s0 and peers 10.17.0.1, 10.17.0.2 (docs/SECURITY.md). -->
<!-- Cyclone DDS configuration of 'arm0-daemon' with DDS Security (written by trocar-pki).
     Authentication: PKI-DH with the identity CA; access control: the signed governance and this
     identity's signed permissions; cryptography: AES-GCM. docs/SECURITY.md explains each file. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="enp2s0"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="10.17.0.1"/>
        <Peer address="10.17.0.2"/>
      </Peers>
    </Discovery>
    <Security>
      <Authentication>
        <Library path="/usr/lib/x86_64-linux-gnu/libddsc0debian/libdds_security_auth.so" initFunction="init_authentication" finalizeFunction="finalize_authentication"/>
        <IdentityCA>file:/etc/trocar/security/arm0/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:/etc/trocar/security/arm0/cert.pem</IdentityCertificate>
        <PrivateKey>file:/etc/trocar/security/arm0/key.pem</PrivateKey>
        <CRL>file:/etc/trocar/security/arm0/crl.pem</CRL>
      </Authentication>
      <AccessControl>
        <Library path="/usr/lib/x86_64-linux-gnu/libddsc0debian/libdds_security_ac.so" initFunction="init_access_control" finalizeFunction="finalize_access_control"/>
        <PermissionsCA>file:/etc/trocar/security/arm0/permissions_ca.pem</PermissionsCA>
        <Governance>file:/etc/trocar/security/arm0/governance.p7s</Governance>
        <Permissions>file:/etc/trocar/security/arm0/permissions.p7s</Permissions>
      </AccessControl>
      <Cryptographic>
        <Library path="/usr/lib/x86_64-linux-gnu/libddsc0debian/libdds_security_crypto.so" initFunction="init_crypto" finalizeFunction="finalize_crypto"/>
      </Cryptographic>
    </Security>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>

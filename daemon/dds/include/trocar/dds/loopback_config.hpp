#pragma once
/// @file
/// The project's loopback-only Cyclone DDS configuration (tools/config/cyclonedds-loopback.xml),
/// compiled in so the daemon and trocarctl never fall back to Cyclone's multicast defaults.

#include <string>

namespace trocar::dds {

/// The content of tools/config/cyclonedds-loopback.xml as inline XML (starts with '<', so
/// ParticipantOptions::config takes it as is): bound to lo, multicast off, peer 127.0.0.1.
[[nodiscard]] const std::string& loopback_config_xml();

/// True when a Cyclone config text (inline XML or a file's content) keeps DDS traffic on loopback:
/// it names the interface "lo", disables multicast and lists 127.0.0.1 as a peer. Used by the test
/// harnesses to assert their config before starting anything.
[[nodiscard]] bool is_loopback_only(const std::string& config_xml);

}  // namespace trocar::dds

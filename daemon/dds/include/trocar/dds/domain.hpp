#pragma once
/// @file
/// The DDS domain ids trocar can join, one bound for the config loader (and so --check-config),
/// the bridge and trocarctl. Header-only and free of Cyclone's headers, so the config loader can
/// use it without linking DDS.

namespace trocar::dds {

/// Largest DDS domain id. Cyclone DDS 0.10 derives the RTPS ports from it: for domain d and
/// participant index i, 7400 + 250·d + {0, 1} (discovery, user multicast) and
/// 7400 + 250·d + {10, 11} + 2·i (unicast), which must fit in 16 bits. Domain 232 needs at most
/// port 65475 with the participant indices the shipped configs allow (MaxAutoParticipantIndex 32;
/// up to index 62 fits); domain 233 already needs 65650 for discovery, and dds_create_domain
/// refuses it ("resulting port numbers … are out of range").
inline constexpr int kMaxDomainId = 232;

}  // namespace trocar::dds

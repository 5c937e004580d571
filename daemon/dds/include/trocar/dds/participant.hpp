#pragma once
/// @file
/// A domain participant created from an explicit Cyclone configuration (the project ships
/// tools/config/cyclonedds-loopback.xml: bound to lo, no multicast, peer 127.0.0.1).

#include <dds/dds.h>

#include <memory>
#include <string>

#include "trocar/dds/domain.hpp"
#include "trocar/dds/entity.hpp"

namespace trocar::dds {

/// How to join a domain.
struct ParticipantOptions {
  dds_domainid_t domain_id = 0;  ///< 0 … kMaxDomainId.
  /// Cyclone configuration: a file path, a URI ("file:///…") or inline XML ("<CycloneDDS>…").
  /// Empty: Cyclone's own lookup (the CYCLONEDDS_URI environment variable, else its defaults).
  std::string config;
};

/// Turns a config option into what Cyclone accepts: a bare path becomes "file://<path>".
[[nodiscard]] std::string config_uri(const std::string& config);

/// What to say when Cyclone refuses a participant whose config `config_xml` (the XML text)
/// enables DDS Security: which security files the config names (identity certificate, identity
/// CA, private key, CRL, governance, permissions, permissions CA; unreadable ones called out) and
/// the likely causes. Cyclone itself reports only "Error". Empty when the config has no
/// <Security> section.
[[nodiscard]] std::string security_refusal(const std::string& config_xml);

/// A DDS domain participant. Participants of one process on one domain id share Cyclone's domain
/// instance (and its sockets); they must all be created with the same config, else construction
/// throws. The domain instance is deleted with the last participant that uses it.
class Participant {
 public:
  /// @throws Error if Cyclone refuses the config or the domain id, or the domain id is already in
  /// use in this process with another config. A refusal by DDS Security names the security files
  /// and the likely causes (security_refusal()).
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&&) noexcept = default;
  Participant& operator=(Participant&&) noexcept = default;

  [[nodiscard]] dds_entity_t get() const noexcept { return participant_.get(); }
  [[nodiscard]] dds_domainid_t domain_id() const noexcept { return domain_id_; }

 private:
  dds_domainid_t domain_id_ = 0;
  std::shared_ptr<Entity> domain_;  // declared first: outlives participant_
  Entity participant_;
};

}  // namespace trocar::dds

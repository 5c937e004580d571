#include "trocar/dds/participant.hpp"

#include <map>
#include <mutex>
#include <string>

namespace trocar::dds {
namespace {

// Cyclone has one domain instance per domain id per process; remember which config made it so
// participants can share it and a conflicting config is refused with a clear message.
struct DomainRecord {
  std::string config;
  std::weak_ptr<Entity> domain;
};
std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}
std::map<dds_domainid_t, DomainRecord>& registry() {
  static std::map<dds_domainid_t, DomainRecord> r;
  return r;
}

}  // namespace

std::string config_uri(const std::string& config) {
  if (config.empty() || config.front() == '<' || config.find("://") != std::string::npos) {
    return config;
  }
  return "file://" + config;
}

Participant::Participant(const ParticipantOptions& options) : domain_id_(options.domain_id) {
  const std::string subject = "domain " + std::to_string(options.domain_id);
  if (!options.config.empty()) {
    const std::string uri = config_uri(options.config);
    const std::lock_guard lock(registry_mutex());
    DomainRecord& record = registry()[options.domain_id];
    domain_ = record.domain.lock();
    if (domain_ && record.config != uri) {
      throw Error("dds_create_domain: " + subject +
                      " is already in use in this process with config " + record.config + ", not " +
                      uri,
                  DDS_RETCODE_PRECONDITION_NOT_MET);
    }
    if (!domain_) {
      domain_ = std::make_shared<Entity>(dds_create_domain(options.domain_id, uri.c_str()),
                                         "dds_create_domain", subject + " (" + uri + ")");
      record = DomainRecord{uri, domain_};
    }
  }
  participant_ = Entity(dds_create_participant(options.domain_id, nullptr, nullptr),
                        "dds_create_participant", subject);
}

Participant::~Participant() = default;

}  // namespace trocar::dds

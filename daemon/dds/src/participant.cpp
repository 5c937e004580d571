#include "trocar/dds/participant.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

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

// The text of a Cyclone config given as inline XML, a file:// URI or a path; empty if unreadable.
std::string config_text(const std::string& config) {
  if (config.empty()) return {};
  if (config.front() == '<') return config;
  std::string path = config;
  if (path.starts_with("file://")) path.erase(0, 7);
  if (path.find("://") != std::string::npos) return {};
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The text of every <tag>…</tag> in `xml` (Cyclone's security settings have no attributes).
std::vector<std::string> element_values(const std::string& xml, const std::string& tag) {
  std::vector<std::string> out;
  const std::string open = "<" + tag + ">", close = "</" + tag + ">";
  for (auto at = xml.find(open); at != std::string::npos; at = xml.find(open, at + 1)) {
    const auto begin = at + open.size();
    const auto end = xml.find(close, begin);
    if (end == std::string::npos) break;
    std::string v = xml.substr(begin, end - begin);
    const auto first = v.find_first_not_of(" \t\r\n");
    const auto last = v.find_last_not_of(" \t\r\n");
    out.push_back(first == std::string::npos ? std::string() : v.substr(first, last - first + 1));
  }
  return out;
}

}  // namespace

std::string security_refusal(const std::string& config_xml) {
  if (config_xml.find("<Security") == std::string::npos) return {};
  static const struct {
    const char* tag;
    const char* what;
  } kFiles[] = {{"IdentityCertificate", "identity certificate"},
                {"IdentityCA", "identity CA"},
                {"PrivateKey", "private key"},
                {"CRL", "CRL"},
                {"Governance", "governance"},
                {"Permissions", "permissions"},
                {"PermissionsCA", "permissions CA"}};
  std::string files, unreadable;
  for (const auto& f : kFiles) {
    for (const std::string& v : element_values(config_xml, f.tag)) {
      // Cyclone also accepts "data:," (the document inline) for every one of them.
      // The message stays raw like every dds::Error; whoever prints it escapes it.
      const std::string shown = v.starts_with("data:") ? "(inline data)" : "'" + v + "'";
      files += std::string(files.empty() ? "" : ", ") + f.what + " " + shown;
      if (v.starts_with("file:")) {
        std::string path = v.substr(5);
        if (path.starts_with("//")) path.erase(0, 2);
        std::ifstream in(path, std::ios::binary);
        if (!in) {
          unreadable += std::string("; the ") + f.what + " '" + path + "'" + " cannot be read (" +
                        std::strerror(errno) + ")";
        }
      }
    }
  }
  if (files.empty()) files = "none named in the config";
  return "DDS Security refused the participant (Cyclone's own line above says which check "
         "failed); its security files: " +
         files + unreadable +
         ". Likely causes: a signed document (governance, permissions) edited after signing, so "
         "its signature does not verify against the permissions CA; a certificate or document "
         "signed by another CA than the one configured; an expired certificate or permissions "
         "validity; a certificate in the CRL; a subject_name in the permissions that does not "
         "match the identity certificate (trocar-pki verify checks all of these)";
}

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
  const dds_entity_t handle = dds_create_participant(options.domain_id, nullptr, nullptr);
  if (handle < 0) {
    // Cyclone says only "Error" when a security plugin refuses; name the files and the causes.
    std::string config = options.config;
    if (config.empty()) {
      const char* env = std::getenv("CYCLONEDDS_URI");
      config = env != nullptr ? env : "";
    }
    const std::string refusal = security_refusal(config_text(config));
    if (!refusal.empty()) {
      throw Error(
          "dds_create_participant: " + subject + ": " + retcode_text(handle) + ": " + refusal,
          handle);
    }
  }
  participant_ = Entity(handle, "dds_create_participant", subject);
}

Participant::~Participant() = default;

}  // namespace trocar::dds

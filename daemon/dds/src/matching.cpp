#include "trocar/dds/matching.hpp"

#include <algorithm>
#include <memory>

namespace trocar::dds {
namespace {

struct EndpointFree {
  void operator()(dds_builtintopic_endpoint_t* e) const noexcept {
    dds_builtintopic_free_endpoint(e);
  }
};
using EndpointPtr = std::unique_ptr<dds_builtintopic_endpoint_t, EndpointFree>;

}  // namespace

std::optional<ParticipantKey> publication_participant(dds_entity_t reader,
                                                      dds_instance_handle_t publication) {
  const EndpointPtr e(dds_get_matched_publication_data(reader, publication));
  if (!e) return std::nullopt;
  return ParticipantKey{e->participant_key};
}

std::vector<ParticipantKey> matched_participants(dds_entity_t writer) {
  std::vector<dds_instance_handle_t> handles(16);
  for (;;) {
    const dds_return_t n = dds_get_matched_subscriptions(writer, handles.data(), handles.size());
    if (n < 0) return {};
    if (static_cast<std::size_t>(n) <= handles.size()) {
      handles.resize(static_cast<std::size_t>(n));
      break;
    }
    handles.resize(static_cast<std::size_t>(n));  // more readers than room: ask again
  }
  std::vector<ParticipantKey> out;
  out.reserve(handles.size());
  for (const dds_instance_handle_t h : handles) {
    const EndpointPtr e(dds_get_matched_subscription_data(writer, h));
    if (e) out.push_back(ParticipantKey{e->participant_key});
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<ParticipantKey> matched_writer_participants(dds_entity_t reader) {
  std::vector<dds_instance_handle_t> handles(16);
  for (;;) {
    const dds_return_t n = dds_get_matched_publications(reader, handles.data(), handles.size());
    if (n < 0) return {};
    if (static_cast<std::size_t>(n) <= handles.size()) {
      handles.resize(static_cast<std::size_t>(n));
      break;
    }
    handles.resize(static_cast<std::size_t>(n));  // more writers than room: ask again
  }
  std::vector<ParticipantKey> out;
  out.reserve(handles.size());
  for (const dds_instance_handle_t h : handles) {
    if (auto p = publication_participant(reader, h)) out.push_back(*p);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

bool request_peer_matched(dds_entity_t writer, dds_entity_t reader) {
  const std::vector<ParticipantKey> takers = matched_participants(writer);
  if (takers.empty()) return false;
  const std::vector<ParticipantKey> answerers = matched_writer_participants(reader);
  return std::any_of(answerers.begin(), answerers.end(), [&](const ParticipantKey& p) {
    return std::binary_search(takers.begin(), takers.end(), p);
  });
}

void MatchedParticipants::refresh() {
  dds_publication_matched_status_t s{};
  if (dds_get_publication_matched_status(writer_, &s) < 0) return;
  if (read_ && s.total_count == total_count_ && s.current_count == current_count_) return;
  read_ = true;
  total_count_ = s.total_count;
  current_count_ = s.current_count;
  participants_ = matched_participants(writer_);
}

bool MatchedParticipants::contains(const ParticipantKey& participant) const {
  return std::binary_search(participants_.begin(), participants_.end(), participant);
}

std::optional<ParticipantKey> WriterParticipants::of(dds_instance_handle_t publication) {
  if (const auto it = cache_.find(publication); it != cache_.end()) return it->second;
  const auto key = publication_participant(reader_, publication);
  if (key) {
    if (cache_.size() >= kMaxCached) cache_.clear();  // handles of departed writers
    cache_.emplace(publication, *key);
  }
  return key;
}

}  // namespace trocar::dds

#pragma once
/// @file
/// Who is on the other end of an endpoint: the participant of a matched writer, and the
/// participants a writer has matched. With these a reply waits until it can reach its requester
/// (discovery is asymmetric: the daemon's reader may hear a client's request before the daemon's
/// reply writer has discovered that client's reply reader, and a volatile reply written then would
/// reach nobody).
///
/// Every call here is non-RT (Cyclone allocates and locks).

#include <dds/dds.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <optional>
#include <vector>

namespace trocar::dds {

/// A participant's GUID, ordered so it can key a map.
struct ParticipantKey {
  dds_guid_t guid{};
  friend bool operator==(const ParticipantKey& a, const ParticipantKey& b) noexcept {
    return std::memcmp(a.guid.v, b.guid.v, sizeof a.guid.v) == 0;
  }
  friend bool operator<(const ParticipantKey& a, const ParticipantKey& b) noexcept {
    return std::memcmp(a.guid.v, b.guid.v, sizeof a.guid.v) < 0;
  }
};

/// The participant of the writer `publication` matched by `reader`, or nullopt when that writer
/// is no longer matched (it left).
[[nodiscard]] std::optional<ParticipantKey> publication_participant(
    dds_entity_t reader, dds_instance_handle_t publication);

/// The participants of every reader `writer` has matched now.
[[nodiscard]] std::vector<ParticipantKey> matched_participants(dds_entity_t writer);

/// The participants of every writer `reader` has matched now.
[[nodiscard]] std::vector<ParticipantKey> matched_writer_participants(dds_entity_t reader);

/// Whether one participant has both a reader matched by `writer` and a writer matched by
/// `reader`: a peer that takes what `writer` sends and answers on `reader` (a daemon), as opposed
/// to one that only listens (a recorder) or only answers. A request written before that is true
/// may reach only the listeners and never be answered.
[[nodiscard]] bool request_peer_matched(dds_entity_t writer, dds_entity_t reader);

/// The participants one writer has matched, re-read only when its publication-matched status
/// changed. Owns the reading of that status (do not read it elsewhere).
class MatchedParticipants {
 public:
  explicit MatchedParticipants(dds_entity_t writer) noexcept : writer_(writer) {}
  /// Re-reads the matched readers if any came or went since the last call.
  void refresh();
  /// Whether a reader of `participant` is matched (as of the last refresh()).
  [[nodiscard]] bool contains(const ParticipantKey& participant) const;

 private:
  dds_entity_t writer_;
  std::uint32_t total_count_ = 0;
  std::uint32_t current_count_ = 0;
  bool read_ = false;
  std::vector<ParticipantKey> participants_;
};

/// Maps a reader's matched writers to their participants, caching each lookup (bounded).
class WriterParticipants {
 public:
  explicit WriterParticipants(dds_entity_t reader) noexcept : reader_(reader) {}
  /// The participant of `publication`, or nullopt when that writer has already left.
  [[nodiscard]] std::optional<ParticipantKey> of(dds_instance_handle_t publication);

 private:
  static constexpr std::size_t kMaxCached = 1024;
  dds_entity_t reader_;
  std::map<dds_instance_handle_t, ParticipantKey> cache_;
};

}  // namespace trocar::dds

#pragma once
/// @file
/// Samples Cyclone DDS drops while deserializing them, made visible.
///
/// Cyclone 0.10 checks every incoming sample against the type's bounds and enum ranges before a
/// reader sees it: a Command with kind 7, a ControlMode 99 or a JointTrajectory with start 5 is
/// dropped in the receive path, with one warning in Cyclone's log ("deserialization
/// <topic>/<type> failed") and no status on any reader. The daemon never sees the request id, so
/// it cannot reply; what it can do is count each such drop and log which writer sent it. The
/// monitor does that by installing a Cyclone log sink that recognises the warning; every other
/// message of Cyclone's log goes to the daemon's log at its level (escaped).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace trocar::dds {

/// What Cyclone's warning says about one sample it could not deserialize.
struct DeserializationFailure {
  std::string_view writer_guid;  ///< "prefix:prefix:prefix:entity", hexadecimal as Cyclone prints
  std::uint64_t sequence = 0;    ///< the writer's sequence number of the sample
  std::string_view topic;        ///< the writer's topic name (outside text: escape before logging)
  std::string_view type;         ///< the local type name, e.g. "trocar::v1::Command"
  std::string_view reason;       ///< Cyclone's reason, e.g. "for reasons unknown"
};

/// Recognises Cyclone 0.10's warning about a sample dropped while deserializing (q_receive.c):
/// `data(application, vendor <v>.<v>): <guid> #<seq>: deserialization <topic>/<type> failed
/// (<reason>)`, as the log sink gets it (no header, no newline). The topic name may contain '/'
/// and anything else; the type name (an IDL scoped name) cannot, so the split is at the last '/'.
/// Non-allocating.
/// @return the fields (views into `message`), or nullopt for any other message.
[[nodiscard]] std::optional<DeserializationFailure> parse_deserialization_failure(
    std::string_view message) noexcept;

/// The daemon's log line for one dropped sample; `count_on_topic` is the drops on its topic so
/// far, this one included.
[[nodiscard]] std::string malformed_sample_line(const DeserializationFailure& failure,
                                                std::uint64_t count_on_topic);

/// How many dropped samples of one topic are logged one by one; after that only every
/// power-of-two count is, so a writer sending garbage at a high rate cannot flood the log (the
/// counter still counts every one).
inline constexpr std::uint64_t kMalformedLoggedInFull = 16;

/// Counts samples Cyclone dropped while deserializing, per topic, for the whole process (Cyclone
/// has one log for all its domains, and the warning names no partition, so the count cannot be
/// split per participant or arm). Creating the first monitor installs the log sink, destroying
/// the last restores Cyclone's default sink; create it before the participant so nothing is
/// missed. The sink runs on Cyclone's threads and only touches atomic counters and the daemon's
/// (thread-safe) log. Lifecycle and counters: non-RT (the counters are lock-free reads).
class MalformedSampleMonitor {
 public:
  MalformedSampleMonitor();
  ~MalformedSampleMonitor();
  MalformedSampleMonitor(const MalformedSampleMonitor&) = delete;
  MalformedSampleMonitor& operator=(const MalformedSampleMonitor&) = delete;

  /// Samples dropped on every topic since this monitor was created.
  [[nodiscard]] std::uint64_t count() const noexcept;
  /// Samples dropped on `topic` since this monitor was created (a topic that is not one of
  /// trocar's counts under every other name together).
  [[nodiscard]] std::uint64_t count(std::string_view topic) const noexcept;

  /// Slots of the process-wide table: trocar's seven topics and one for any other name.
  static constexpr std::size_t kSlots = 8;

 private:
  std::uint64_t base_[kSlots] = {};
};

}  // namespace trocar::dds

#pragma once
/// @file
/// Every liveliness change of a reader's matched writers, one record per change.
///
/// Reading the liveliness-changed status coalesces every change since the last read and names
/// only the last writer that changed: a client that crashed and another that appeared in the same
/// service cycle read as "one writer lost, and it is the new one". A listener is told of each
/// change with the writer it concerns, so the loss is pinned on the writer that lost its lease.

#include <dds/dds.h>

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

namespace trocar::dds {

/// One change of one writer's liveliness, as seen by the reader.
struct LivelinessEvent {
  dds_instance_handle_t writer = 0;
  /// The writer went from alive to not alive (its lease ran out: crashed, stopped or unplugged).
  /// False for every other change (appeared, recovered, or left cleanly).
  bool lost = false;
};

/// Records a reader's liveliness changes from Cyclone's listener thread for the owner's thread.
/// The two threads share only a mutex-guarded vector (non-RT on both sides).
class LivelinessEvents {
 public:
  /// Installs the listener on `reader` (lifecycle). @throws trocar::dds::Error
  explicit LivelinessEvents(dds_entity_t reader);
  /// Removes the listener (no callback runs after this returns).
  ~LivelinessEvents();
  LivelinessEvents(const LivelinessEvents&) = delete;
  LivelinessEvents& operator=(const LivelinessEvents&) = delete;

  /// Appends the changes recorded since the last call to `out`, oldest first.
  void drain(std::vector<LivelinessEvent>& out);
  /// Changes not recorded because kMaxPending were waiting (the owner did not drain).
  [[nodiscard]] std::uint64_t overflowed();

  static constexpr std::size_t kMaxPending = 4096;

 private:
  static void on_changed(dds_entity_t reader, const dds_liveliness_changed_status_t status,
                         void* self);

  dds_entity_t reader_;
  std::mutex mutex_;
  std::vector<LivelinessEvent> pending_;
  std::uint64_t overflowed_ = 0;
};

}  // namespace trocar::dds

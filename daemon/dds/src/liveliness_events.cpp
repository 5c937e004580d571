#include "trocar/dds/liveliness_events.hpp"

#include <memory>

#include "trocar/dds/entity.hpp"

namespace trocar::dds {
namespace {

struct ListenerFree {
  void operator()(dds_listener_t* l) const noexcept { dds_delete_listener(l); }
};

}  // namespace

LivelinessEvents::LivelinessEvents(dds_entity_t reader) : reader_(reader) {
  pending_.reserve(64);
  const std::unique_ptr<dds_listener_t, ListenerFree> listener(dds_create_listener(this));
  if (!listener) throw Error("dds_create_listener", DDS_RETCODE_OUT_OF_RESOURCES);
  // reset_on_invoke: each call reports exactly one change, with the writer it concerns.
  check(dds_lset_liveliness_changed_arg(listener.get(), &LivelinessEvents::on_changed, this, true),
        "dds_lset_liveliness_changed_arg");
  check(dds_set_listener(reader_, listener.get()), "dds_set_listener");
}

LivelinessEvents::~LivelinessEvents() {
  // Cyclone waits for a running callback before dds_set_listener returns.
  (void)dds_set_listener(reader_, nullptr);
}

void LivelinessEvents::on_changed(dds_entity_t /*reader*/,
                                  const dds_liveliness_changed_status_t status, void* self) {
  auto& me = *static_cast<LivelinessEvents*>(self);
  const std::lock_guard<std::mutex> lock(me.mutex_);
  if (me.pending_.size() >= kMaxPending) {
    ++me.overflowed_;
    return;
  }
  // alive → not alive is the one change that raises not_alive_count (a writer that was already
  // not alive and is then deleted lowers it; one deleted while alive lowers alive_count only).
  me.pending_.push_back(
      LivelinessEvent{status.last_publication_handle, status.not_alive_count_change > 0});
}

void LivelinessEvents::drain(std::vector<LivelinessEvent>& out) {
  const std::lock_guard<std::mutex> lock(mutex_);
  out.insert(out.end(), pending_.begin(), pending_.end());
  pending_.clear();
}

std::uint64_t LivelinessEvents::overflowed() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return overflowed_;
}

}  // namespace trocar::dds

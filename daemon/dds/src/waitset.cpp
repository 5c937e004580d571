#include "trocar/dds/endpoint.hpp"

namespace trocar::dds {

WaitSet::WaitSet(const Participant& participant)
    : waitset_(dds_create_waitset(participant.get()), "dds_create_waitset"),
      guard_(dds_create_guardcondition(participant.get()), "dds_create_guardcondition") {
  attach(guard_.get(), kWakeToken);
}

void WaitSet::attach(dds_entity_t entity, dds_attach_t token) {
  check(dds_waitset_attach(waitset_.get(), entity, token), "dds_waitset_attach");
  ++attached_;
  triggered_.resize(attached_);
}

void WaitSet::detach(dds_entity_t entity) {
  check(dds_waitset_detach(waitset_.get(), entity), "dds_waitset_detach");
  --attached_;
}

void WaitSet::attach_data(dds_entity_t reader, dds_attach_t token) {
  Entity condition(dds_create_readcondition(reader, DDS_ANY_STATE), "dds_create_readcondition");
  attach(condition.get(), token);
  conditions_.push_back(std::move(condition));
}

void WaitSet::wake() noexcept { (void)dds_set_guardcondition(guard_.get(), true); }
void WaitSet::clear_wake() noexcept { (void)dds_set_guardcondition(guard_.get(), false); }

std::span<const dds_attach_t> WaitSet::wait(std::chrono::nanoseconds timeout) {
  triggered_.resize(attached_);
  const dds_return_t n = check(
      dds_waitset_wait(waitset_.get(), triggered_.data(), triggered_.size(), to_duration(timeout)),
      "dds_waitset_wait");
  const auto count = static_cast<std::size_t>(n);
  return {triggered_.data(), count < triggered_.size() ? count : triggered_.size()};
}

}  // namespace trocar::dds

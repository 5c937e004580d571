#include "trocar/dds/qos.hpp"

#include <new>
#include <string>
#include <utility>

namespace trocar::dds {

Qos::Qos() : qos_(dds_create_qos()) {
  if (qos_ == nullptr) throw std::bad_alloc();
}
Qos::~Qos() {
  if (qos_ != nullptr) dds_delete_qos(qos_);
}
Qos::Qos(Qos&& other) noexcept : qos_(std::exchange(other.qos_, nullptr)) {}
Qos& Qos::operator=(Qos&& other) noexcept {
  if (this != &other) {
    if (qos_ != nullptr) dds_delete_qos(qos_);
    qos_ = std::exchange(other.qos_, nullptr);
  }
  return *this;
}

Qos Qos::copy() const {
  Qos q;
  (void)dds_copy_qos(q.qos_, qos_);
  return q;
}

Qos& Qos::reliable(std::chrono::nanoseconds max_blocking) {
  dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, to_duration(max_blocking));
  return *this;
}
Qos& Qos::best_effort() {
  dds_qset_reliability(qos_, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}
Qos& Qos::keep_last(std::int32_t depth) {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}
Qos& Qos::keep_all() {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  return *this;
}
Qos& Qos::resource_limits(std::int32_t max_samples) {
  dds_qset_resource_limits(qos_, max_samples, DDS_LENGTH_UNLIMITED, max_samples);
  return *this;
}
Qos& Qos::volatile_durability() {
  dds_qset_durability(qos_, DDS_DURABILITY_VOLATILE);
  return *this;
}
Qos& Qos::transient_local(std::int32_t kept) {
  dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_durability_service(qos_, 0, DDS_HISTORY_KEEP_LAST, kept, DDS_LENGTH_UNLIMITED,
                              DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  return *this;
}
Qos& Qos::deadline(std::chrono::nanoseconds period) {
  dds_qset_deadline(qos_, to_duration(period));
  return *this;
}
Qos& Qos::liveliness_automatic(std::chrono::nanoseconds lease) {
  dds_qset_liveliness(qos_, DDS_LIVELINESS_AUTOMATIC, to_duration(lease));
  return *this;
}
Qos& Qos::partition(std::string_view name) {
  if (!name.empty()) dds_qset_partition1(qos_, std::string(name).c_str());
  return *this;
}

Qos& Qos::xcdr1() {
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos_, 1, &xcdr1);
  return *this;
}

Qos trajectory_qos(std::string_view arm_id, std::chrono::nanoseconds lease) {
  Qos q;
  q.reliable(kRequestMaxBlocking)
      .keep_all()
      .resource_limits(kTrajectoryLimit)
      .volatile_durability()
      .liveliness_automatic(lease)
      .partition(arm_id);
  return q;
}

Qos command_qos(std::string_view arm_id, std::chrono::nanoseconds lease) {
  Qos q;
  q.reliable(kRequestMaxBlocking)
      .keep_all()
      .resource_limits(kCommandLimit)
      .volatile_durability()
      .liveliness_automatic(lease)
      .partition(arm_id);
  return q;
}

Qos reply_qos(std::string_view arm_id) {
  Qos q;
  q.reliable().keep_all().resource_limits(kReplyLimit).volatile_durability().partition(arm_id);
  return q;
}

Qos reply_writer_qos(std::string_view arm_id) {
  Qos q;
  q.reliable(kReplyMaxBlocking)
      .keep_last(kReplyWriterDepth)
      .volatile_durability()
      .partition(arm_id);
  return q;
}

Qos arm_status_qos(std::string_view arm_id) {
  Qos q;
  q.reliable().keep_last(1).transient_local().partition(arm_id);
  return q;
}

Qos stream_qos(std::string_view arm_id, std::chrono::nanoseconds deadline) {
  Qos q;
  q.best_effort().keep_last(1).volatile_durability().deadline(deadline).partition(arm_id);
  return q;
}

Qos servo_qos(std::string_view arm_id, std::chrono::nanoseconds lease) {
  Qos q;
  q.reliable(kReplyMaxBlocking)
      .keep_last(kServoDepth)
      .volatile_durability()
      .liveliness_automatic(lease)
      .partition(arm_id);
  return q;
}

Qos stream_status_qos(std::string_view arm_id) {
  Qos q;
  q.reliable(kReplyMaxBlocking)
      .keep_last(kStreamStatusDepth)
      .volatile_durability()
      .partition(arm_id);
  return q;
}

}  // namespace trocar::dds

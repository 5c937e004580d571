// A client (or daemon) built against JointTelemetry as v1 first shipped it, without the fields
// appended since (tests/dds/v1_before_link): plain Cyclone C API, so that it never meets the
// current descriptors. On the loopback config, in the test's domain and partition (= arm id):
//   old_layout_peer write <domain> <config> <arm>: once a reader matched, writes one sample
//     (tick 7, joints j10/j11 at positions 1.5/2.5), prints "ready" and waits to be killed;
//   old_layout_peer read <domain> <config> <arm>: prints "tick T position P0 P1" for the first
//     sample that arrives within 10 s and exits 0 (1 if none).

#include <dds/dds.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "telemetry_before_link.h"

namespace {

// Reliable, keep-last 16, in the arm's partition: matches the test's own endpoint.
dds_qos_t* peer_qos(const char* arm) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 16);
  const char* partitions[] = {arm};
  dds_qset_partition(q, 1, partitions);
  return q;
}

int write_one(dds_entity_t participant, dds_entity_t topic, const char* arm) {
  dds_qos_t* q = peer_qos(arm);
  const dds_entity_t writer = dds_create_writer(participant, topic, q, nullptr);
  dds_delete_qos(q);
  if (writer < 0) return 1;
  dds_publication_matched_status_t m{};
  for (int i = 0; i < 1000 && m.current_count == 0; ++i) {
    dds_get_publication_matched_status(writer, &m);
    if (m.current_count == 0) usleep(10'000);
  }
  if (m.current_count == 0) return 1;
  static trocar_v1_JointName names[2] = {"j10", "j11"};
  static double position[] = {1.5, 2.5};
  static trocar_v1_DriveState states[] = {trocar_v1_DRIVE_ENABLED, trocar_v1_DRIVE_ENABLED};
  trocar_v1_JointTelemetry s{};
  std::snprintf(s.arm_id, sizeof s.arm_id, "%s", arm);
  s.tick = 7;
  s.name = {2, 2, names, false};
  s.position = {2, 2, position, false};
  s.drive_state = {2, 2, states, false};
  if (dds_write(writer, &s) != DDS_RETCODE_OK) return 1;
  std::printf("ready\n");
  std::fflush(stdout);
  for (;;) pause();
}

int read_one(dds_entity_t participant, dds_entity_t topic, const char* arm) {
  dds_qos_t* q = peer_qos(arm);
  const dds_entity_t reader = dds_create_reader(participant, topic, q, nullptr);
  dds_delete_qos(q);
  if (reader < 0) return 1;
  for (int i = 0; i < 1000; ++i) {
    void* samples[1] = {nullptr};
    dds_sample_info_t info[1];
    const dds_return_t n = dds_take(reader, samples, info, 1, 1);
    if (n > 0 && info[0].valid_data) {
      const auto* s = static_cast<const trocar_v1_JointTelemetry*>(samples[0]);
      std::printf("tick %llu position", static_cast<unsigned long long>(s->tick));
      for (std::uint32_t j = 0; j < s->position._length; ++j) {
        std::printf(" %.17g", s->position._buffer[j]);
      }
      std::printf("\n");
      std::fflush(stdout);
      dds_return_loan(reader, samples, n);
      return 0;
    }
    if (n > 0) dds_return_loan(reader, samples, n);
    usleep(10'000);
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5 || (std::strcmp(argv[1], "write") != 0 && std::strcmp(argv[1], "read") != 0)) {
    std::fprintf(stderr, "usage: old_layout_peer write|read <domain id> <config> <arm id>\n");
    return 2;
  }
  const auto domain = static_cast<dds_domainid_t>(std::atoi(argv[2]));
  const std::string uri = std::string("file://") + argv[3];
  const dds_entity_t d = dds_create_domain(domain, uri.c_str());
  if (d < 0) return 1;
  const dds_entity_t participant = dds_create_participant(domain, nullptr, nullptr);
  if (participant < 0) return 1;
  const dds_entity_t topic = dds_create_topic(participant, &trocar_v1_JointTelemetry_desc,
                                              "trocar/v1/joint_telemetry", nullptr, nullptr);
  if (topic < 0) return 1;
  const int rc = std::strcmp(argv[1], "write") == 0 ? write_one(participant, topic, argv[4])
                                                    : read_one(participant, topic, argv[4]);
  dds_delete(d);
  return rc;
}

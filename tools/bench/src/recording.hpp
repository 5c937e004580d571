#pragma once
/// @file
/// A trocar-record MCAP file read for `trocar-bench replay`: validated whole (MCAP magic, every
/// record complete, chunk CRCs, footer and summary CRC), its metadata, the commanding messages in
/// their raw CDR bytes, and the daemon's telemetry and outcomes decoded with Cyclone.

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/dds/topics.hpp"
#include "trocar/mcap/records.hpp"

namespace trocar::bench {

/// The input cannot be replayed (not MCAP, cut, corrupt, undecodable, no config): exit 2.
class BadRecording : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One telemetry tick, the part the comparison needs.
struct TickRow {
  std::uint64_t tick = 0;
  std::int64_t stamp_ns = 0;  ///< CLOCK_REALTIME of the tick
  std::vector<std::string> names;
  std::vector<double> position;
  std::vector<double> position_error;
  std::vector<double> nn_torque;
};

/// The last answer the daemon gave to one request (a trajectory, a move or a command).
struct OutcomeRow {
  std::string kind;  ///< "trajectory" (joint_trajectory and move_jp) or "command"
  std::string id;
  int outcome = -1;  ///< trocar_v1_Outcome; -1: no answer
  unsigned reason_code = 0;
  std::string reason_text;
  std::int64_t stamp_ns = 0;  ///< when the daemon answered (CLOCK_REALTIME)
};

/// The servo stream's last status.
struct StreamRow {
  std::uint64_t samples_received = 0;
  std::uint64_t samples_accepted = 0;
  std::uint64_t samples_refused = 0;
  std::uint64_t streams_started = 0;
};

/// A commanding message as recorded: its topic, the writer's source timestamp and the wire bytes
/// (encapsulation header and body).
struct CommandMessage {
  std::string topic;
  std::int64_t publish_time_ns = 0;
  std::vector<std::uint8_t> cdr;
};

/// The daemon's config as the recording states it (trocar.daemon, else trocar.config and
/// trocar.plant).
struct RecordedConfig {
  std::string source;       ///< which metadata record it came from
  std::string config_path;  ///< the file the daemon read ("" when unknown)
  std::string config_yaml;
  std::string overrides;   ///< "key.path: value" per line (trocar.daemon only)
  std::string plant_yaml;  ///< empty: the built-in arm (or not recorded)
  std::string arm_id;
  std::string weights_status;  ///< trocar.daemon's, or "" when unknown
};

/// Everything replay needs from one file.
struct Recording {
  std::string path;
  std::map<std::string, mcap::StringMap> metadata;
  std::optional<RecordedConfig> config;
  std::vector<CommandMessage> commands;  ///< in publish_time order
  std::vector<TickRow> telemetry;        ///< in tick order
  std::vector<OutcomeRow> answers;       ///< every answer, in file order
  std::optional<StreamRow> stream;
};

/// The commanding topics replay sends again.
[[nodiscard]] bool is_command_topic(const std::string& topic);

/// Reads and validates `path` (opened read-only, never modified).
/// @throws BadRecording naming the file, the offset and why; a cut file's message suggests
///   `trocar-record --recover`.
Recording read_recording(const std::string& path);

/// Decodes one sample's wire bytes (4-byte encapsulation header, XCDR1 or XCDR2 little-endian
/// body) into `sample` (zeroed, of the descriptor's type; free it with dds_sample_free).
/// @return false when the bytes do not decode as that type.
bool decode_cdr(std::span<const std::uint8_t> cdr, const dds_topic_descriptor_t* desc,
                void* sample);

/// @name The comparison's view of the daemon's samples (recorded or replayed).
/// @{
TickRow to_row(const dds::JointTelemetrySample& t);
OutcomeRow to_row(const dds::TrajectoryStatusSample& s);
OutcomeRow to_row(const dds::CommandReplySample& r);
StreamRow to_row(const dds::StreamStatusSample& s);
/// @}

}  // namespace trocar::bench

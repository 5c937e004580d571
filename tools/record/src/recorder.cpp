#include "trocar/record/recorder.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>

#include "ros2.h"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/dds/topics.hpp"
#include "trocar/record/schemas.hpp"
#include "trocar/ros2/ros2_config.hpp"
#include "trocar/ros2/ros2_topics.hpp"
#include "trocar_version.hpp"

namespace trocar::record {
namespace {

using std::chrono::milliseconds;

std::uint64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

std::uint32_t u32_le(std::span<const std::uint8_t> b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::size_t>(i)];
  return v;
}

/// sec.nanosec, nanosec in 9 digits: "1765970000.123456789".
std::string stamp_text(std::int32_t sec, std::uint32_t nanosec) {
  char out[32];
  std::snprintf(out, sizeof out, "%d.%09u", sec, nanosec);
  return out;
}

std::string hex16(std::uint64_t v) {
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(v));
  return out;
}

// Bounded IDL strings are char arrays in Cyclone's C types, unbounded ones char pointers.
std::string text(const char* s) { return s == nullptr ? std::string() : std::string(s); }

/// rosbag2's `offered_qos_profiles` of a channel (the ros2 profile of MCAP asks for it; `ros2 bag
/// play` offers these QoS again): reliability 1 reliable, durability 1 transient-local / 2
/// volatile, history 1 keep-last.
std::string offered_qos_yaml(bool transient_local, int depth) {
  return "- history: 1\n  depth: " + std::to_string(depth) +
         "\n  reliability: 1\n  durability: " + (transient_local ? "1" : "2") +
         "\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: "
         "2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n"
         "    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n";
}

/// ROS stamps the recorder holds at most per per-tick topic while it waits for the reliable
/// telemetry to pass them (≈ 16 s at 1 kHz); older ones are not checked for gaps.
constexpr std::size_t kMaxPendingRosStamps = 16384;
/// Telemetry stamps kept for the ROS gap check (≈ 65 s at 1 kHz).
constexpr std::size_t kMaxTelemetryStamps = 65536;

/// A reader lease long enough to match any writer's (a writer's offered lease must not exceed
/// the reader's requested one).
constexpr std::chrono::nanoseconds kAnyLease = std::chrono::hours(24);

/// Samples one dds_takecdr call takes.
constexpr std::uint32_t kTakeBatch = 256;

/// How long the take thread sleeps between takes. Each wake-up costs the recorder CPU whatever it
/// takes (measured: at 5 ms, about a third of the recorder's CPU with 11 joints at 1 kHz), so it
/// takes in batches; 20 ms of the per-tick topics is 20 samples of readers 8192 deep.
constexpr auto kTakePeriod = std::chrono::milliseconds(20);

/// Readers a waitset reports at most per wait (more than the recorder has).
constexpr std::size_t kMaxSubscriptions = 64;

}  // namespace

namespace {

/// Where the tick of a JointTelemetry / JointSetpoint is in `cdr`, and whether it is XCDR2.
std::optional<std::pair<std::size_t, bool>> tick_offset(std::span<const std::uint8_t> cdr) {
  // Encapsulation (big-endian kind, 2 options bytes), then the body, aligned from its start.
  if (cdr.size() < 4) return std::nullopt;
  const unsigned kind = (static_cast<unsigned>(cdr[0]) << 8) | cdr[1];
  const bool xcdr2 = kind == 0x0009;  // D_CDR2_LE: DHEADER, 8-byte values aligned to 4
  if (!xcdr2 && kind != 0x0001) return std::nullopt;  // CDR_LE: no DHEADER, aligned to 8
  std::size_t pos = 4;
  if (xcdr2) pos += 4;
  if (cdr.size() < pos + 4) return std::nullopt;
  const std::uint32_t len = u32_le(cdr, pos);
  pos += 4;
  if (len > cdr.size() - pos) return std::nullopt;
  pos += len;
  const std::size_t align = xcdr2 ? 4 : 8;
  pos = 4 + (pos - 4 + align - 1) / align * align;
  if (cdr.size() < pos + 8) return std::nullopt;
  return std::pair{pos, xcdr2};
}

}  // namespace

std::optional<std::uint64_t> telemetry_tick(std::span<const std::uint8_t> cdr) {
  const auto at = tick_offset(cdr);
  if (!at) return std::nullopt;
  return static_cast<std::uint64_t>(u32_le(cdr, at->first)) |
         (static_cast<std::uint64_t>(u32_le(cdr, at->first + 4)) << 32);
}

std::optional<std::uint64_t> telemetry_stamp(std::span<const std::uint8_t> cdr) {
  // The tick, then `Time stamp` (@appendable: in XCDR2 behind a DHEADER): sec, nanosec.
  const auto at = tick_offset(cdr);
  if (!at) return std::nullopt;
  const std::size_t pos = at->first + 8 + (at->second ? 4 : 0);
  if (cdr.size() < pos + 8) return std::nullopt;
  const auto sec = static_cast<std::int32_t>(u32_le(cdr, pos));
  const std::uint32_t nanosec = u32_le(cdr, pos + 4);
  if (sec < 0 || nanosec >= 1'000'000'000U) return std::nullopt;
  return static_cast<std::uint64_t>(static_cast<std::uint32_t>(sec)) *
             std::uint64_t{1'000'000'000} +
         nanosec;
}

std::optional<std::uint64_t> ros_header_stamp(std::span<const std::uint8_t> cdr) {
  // CDR_LE (00 01), then header.stamp.sec (int32), header.stamp.nanosec (uint32).
  if (cdr.size() < 12 || cdr[0] != 0x00 || cdr[1] != 0x01) return std::nullopt;
  const auto sec = static_cast<std::int32_t>(u32_le(cdr, 4));
  const std::uint32_t nanosec = u32_le(cdr, 8);
  if (sec < 0 || nanosec >= 1'000'000'000U) return std::nullopt;
  return static_cast<std::uint64_t>(static_cast<std::uint32_t>(sec)) *
             std::uint64_t{1'000'000'000} +
         nanosec;
}

struct Recorder::Dds {
  explicit Dds(const RecorderOptions& o)
      : participant(dds::ParticipantOptions{
            static_cast<dds_domainid_t>(o.domain),
            o.dds_config.empty() ? dds::loopback_config_xml() : o.dds_config}) {}
  dds::Participant participant;
  dds::Entity waitset;
};

/// What the take thread does with a topic's samples besides queueing them.
enum class Kind : std::uint8_t {
  kPlain,
  kTelemetry,         // ticks (gaps count as lost) and stamps (for the ROS gap check)
  kSetpoint,          // ticks (gaps reported only: best-effort); superseded by the next
  kSetpointReliable,  // ticks (gaps count as lost)
  kRosTick,           // header.stamp checked against the reliable telemetry's stamps
  kDaemonInfo,        // decoded into the "trocar.daemon" metadata
  kWeightsDigest,     // decoded into "trocar.weights.start" / ".end"
};

struct Recorder::Subscription {
  std::string topic;  // the channel's topic (for a ROS topic its ROS name)
  Kind kind = Kind::kPlain;
  std::uint16_t channel = 0;
  dds::Entity topic_entity;
  dds::Entity reader;
  std::atomic<std::uint64_t> taken{0};
  std::atomic<std::uint64_t> written{0};
  std::atomic<std::uint64_t> lost_queue{0};
  std::atomic<std::uint64_t> lost_write{0};
  std::atomic<std::uint64_t> ticks_missing{0};
  std::atomic<std::uint64_t> superseded{0};
  std::uint64_t tick_writer = 0;  // take thread only
  std::uint64_t last_tick = 0;    // take thread only
  std::uint64_t tick_step = 0;    // take thread only
  // kRosTick (take thread only): the last stamp checked, and the stamps taken but not yet
  // passed by the reliable telemetry.
  std::uint64_t last_stamp = 0;
  std::deque<std::uint64_t> pending_stamps;
  std::uint32_t sequence = 0;  // writer thread only
  std::uint64_t in_chunk = 0;  // written to the open chunk (writer thread only)
  // kSetpoint: its reader's QoS and waitset slot, to create it again (see take_loop()); the
  // reliable streams' too, to read them volatile (see follow_durability()).
  dds::Qos reader_qos;
  dds_attach_t attach = 0;
  bool read_volatile = false;  // take thread only
};

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {
  if (options_.arm.empty() || options_.arm.size() > dds::kMaxArmIdLength) {
    throw std::runtime_error("arm '" + options_.arm + "': must have 1.." +
                             std::to_string(dds::kMaxArmIdLength) + " characters");
  }
  if (options_.domain < 0 || options_.domain > dds::kMaxDomainId) {
    throw std::runtime_error("domain " + std::to_string(options_.domain) + ": must be in [0, " +
                             std::to_string(dds::kMaxDomainId) + "]");
  }
  const std::string ros_ns = options_.ros2_namespace.empty() ? ros2::default_namespace(options_.arm)
                                                             : options_.ros2_namespace;
  if (options_.ros2) {
    if (const std::string why = ros2::namespace_problem(ros_ns); !why.empty())
      throw std::runtime_error("ROS 2 namespace '" + ros_ns + "': it " + why);
  }

  mcap::WriterOptions wo;
  wo.chunk_size = options_.chunk_bytes;
  wo.library = std::string("trocar-record ") + TROCAR_VERSION;
  writer_ = std::make_unique<mcap::Writer>(options_.output, wo);

  mcap::StringMap rec{
      {"recorder_version", TROCAR_VERSION},
      {"arm_id", options_.arm},
      {"domain_id", std::to_string(options_.domain)},
      {"started_realtime_ns", std::to_string(realtime_ns())},
      {"queue_capacity", std::to_string(options_.queue_capacity)},
      {"ros2_namespace", options_.ros2 ? ros_ns : std::string()},
      {"ros2_telemetry", options_.ros2 && options_.ros2_telemetry ? "true" : "false"}};
  writer_->add_metadata("trocar.recorder", rec);

  dds_ = std::make_unique<Dds>(options_);
  const auto& p = dds_->participant;
  const std::string& arm = options_.arm;
  struct Spec {
    const dds_topic_descriptor_t* desc;
    std::string dds_topic;
    std::string topic;  // the channel's
    std::string type;   // the schema's name
    dds::Qos qos;
    Kind kind = Kind::kPlain;
    bool ros = false;
    bool latched = false;  // ROS: transient-local
  };
  std::vector<Spec> specs;
  // Native: the schema is named by the IDL's fully qualified name, as Foxglove's omgidl decoder
  // wants it; the channel's topic is the DDS topic.
  const auto native = [&](const dds_topic_descriptor_t* desc, const std::string& topic,
                          const char* type, dds::Qos qos, Kind kind = Kind::kPlain) {
    specs.push_back({desc, topic, topic, type, std::move(qos), kind});
  };
  const auto stream = [&] {
    return std::move(dds::stream_qos(arm, std::chrono::seconds(3600)).keep_last(8192));
  };
  // As the daemon's writers: reliable, transient-local, keep-last 1.
  const auto latched = [&] {
    dds::Qos q;
    q.reliable().transient_local().keep_last(256).partition(arm);
    return q;
  };
  // The reliable streams: transient-local, so the ticks trocard wrote before discovery matched
  // this reader (its writers keep the last kReliableTelemetryDepth) are in the file too.
  const auto reliable_stream = [&] { return std::move(stream().reliable().transient_local()); };
  native(&trocar_v1_JointTelemetry_desc, "trocar/v1/joint_telemetry_reliable",
         "trocar::v1::JointTelemetry", reliable_stream(), Kind::kTelemetry);
  native(&trocar_v1_JointSetpoint_desc, "trocar/v1/joint_setpoint", "trocar::v1::JointSetpoint",
         stream(), Kind::kSetpoint);
  native(&trocar_v1_JointSetpoint_desc, "trocar/v1/joint_setpoint_reliable",
         "trocar::v1::JointSetpoint", reliable_stream(), Kind::kSetpointReliable);
  native(&trocar_v1_ArmStatus_desc, "trocar/v1/arm_status", "trocar::v1::ArmStatus",
         std::move(dds::arm_status_qos(arm).keep_last(256)));
  native(&trocar_v1_CommandReply_desc, "trocar/v1/command_reply", "trocar::v1::CommandReply",
         dds::reply_qos(arm));
  native(&trocar_v1_TrajectoryStatus_desc, "trocar/v1/trajectory_status",
         "trocar::v1::TrajectoryStatus", dds::reply_qos(arm));
  native(&trocar_v1_StreamStatus_desc, "trocar/v1/stream_status", "trocar::v1::StreamStatus",
         std::move(dds::stream_status_qos(arm).keep_all()));
  native(&trocar_v1_DaemonInfo_desc, "trocar/v1/daemon_info", "trocar::v1::DaemonInfo", latched(),
         Kind::kDaemonInfo);
  native(&trocar_v1_WeightsDigest_desc, "trocar/v1/weights_digest", "trocar::v1::WeightsDigest",
         latched(), Kind::kWeightsDigest);
  native(&trocar_v1_Command_desc, "trocar/v1/command", "trocar::v1::Command",
         dds::command_qos(arm, kAnyLease));
  native(&trocar_v1_JointTrajectory_desc, "trocar/v1/joint_trajectory",
         "trocar::v1::JointTrajectory", dds::trajectory_qos(arm, kAnyLease));
  native(&trocar_v1_JointMove_desc, "trocar/v1/move_jp", "trocar::v1::JointMove",
         dds::trajectory_qos(arm, kAnyLease));
  native(&trocar_v1_JointServo_desc, "trocar/v1/servo_jp", "trocar::v1::JointServo",
         std::move(dds::servo_qos(arm, kAnyLease).keep_all()));
  native(&trocar_v1_JointServo_desc, dds::kInterpolateTopic, "trocar::v1::JointServo",
         std::move(dds::servo_qos(arm, kAnyLease).keep_all()));
  if (options_.ros2) {
    // The ROS 2 / CRTK profile: the channel's topic is the ROS name (what rosbag2 writes), the
    // schema the ROS type's name. The readers' QoS is what the daemon's writers offer (ROS's
    // default, reliable volatile; operating_state latched), default partition, XCDR1; deep
    // enough to keep up at 1 kHz between two takes.
    const auto ros = [&](const dds_topic_descriptor_t* desc, const char* name, const char* type,
                         Kind kind = Kind::kPlain, bool latched_topic = false) {
      dds::Qos q;
      q.reliable().keep_last(8192).xcdr1();
      if (latched_topic) {
        q.transient_local();
      } else {
        q.volatile_durability();
      }
      specs.push_back({desc, ros2::dds_topic_name(ros_ns, name), ros_ns + "/" + name, type,
                       std::move(q), kind, true, latched_topic});
    };
    if (options_.ros2_telemetry) {
      ros(&sensor_msgs_msg_dds__JointState__desc, ros2::kMeasuredJs, "sensor_msgs/msg/JointState",
          Kind::kRosTick);
      ros(&sensor_msgs_msg_dds__JointState__desc, ros2::kSetpointJs, "sensor_msgs/msg/JointState",
          Kind::kRosTick);
      ros(&geometry_msgs_msg_dds__PoseStamped__desc, ros2::kMeasuredCp,
          "geometry_msgs/msg/PoseStamped");
    }
    ros(&crtk_msgs_msg_dds__OperatingState__desc, ros2::kOperatingState,
        "crtk_msgs/msg/OperatingState", Kind::kPlain, true);
    ros(&crtk_msgs_msg_dds__StringStamped__desc, ros2::kStateCommand,
        "crtk_msgs/msg/StringStamped");
    ros(&sensor_msgs_msg_dds__JointState__desc, ros2::kServoJp, "sensor_msgs/msg/JointState");
    ros(&sensor_msgs_msg_dds__JointState__desc, ros2::kInterpolateJp, "sensor_msgs/msg/JointState");
    ros(&sensor_msgs_msg_dds__JointState__desc, ros2::kMoveJp, "sensor_msgs/msg/JointState");
  }

  if (specs.size() > kMaxSubscriptions) {
    throw std::logic_error("trocar-record: " + std::to_string(specs.size()) +
                           " topics, more than one waitset wait reports (" +
                           std::to_string(kMaxSubscriptions) + ")");
  }
  const mcap::Bytes idl(trocar_idl_text().begin(), trocar_idl_text().end());
  std::map<std::string, std::uint16_t> schema_ids;
  dds_->waitset = dds::Entity(dds_create_waitset(p.get()), "dds_create_waitset");
  for (auto& s : specs) {
    auto& id = schema_ids[s.type];
    if (id == 0) {
      if (s.ros) {
        const std::string schema = ros2msg_schema(s.type);
        id = writer_->add_schema(s.type, "ros2msg", mcap::Bytes(schema.begin(), schema.end()));
      } else {
        id = writer_->add_schema(s.type, "omgidl", idl);
      }
    }
    auto sub = std::make_unique<Subscription>();
    sub->topic = s.topic;
    sub->kind = s.kind;
    mcap::StringMap channel_metadata;
    if (s.ros) {
      channel_metadata = {{"offered_qos_profiles",
                           offered_qos_yaml(s.latched, s.latched ? 1 : ros2::kTickWriterDepth)},
                          {"dds_topic", s.dds_topic}};
    } else {
      channel_metadata = {{"partition", arm}};
    }
    sub->channel = writer_->add_channel(id, s.topic, "cdr", std::move(channel_metadata));
    sub->topic_entity =
        dds::Entity(dds_create_topic(p.get(), s.desc, s.dds_topic.c_str(), nullptr, nullptr),
                    "dds_create_topic", s.dds_topic);
    sub->reader =
        dds::Entity(dds_create_reader(p.get(), sub->topic_entity.get(), s.qos.get(), nullptr),
                    "dds_create_reader", s.dds_topic);
    (void)dds_set_status_mask(sub->reader.get(), DDS_DATA_AVAILABLE_STATUS);
    sub->attach = static_cast<dds_attach_t>(subs_.size());
    (void)dds_waitset_attach(dds_->waitset.get(), sub->reader.get(), sub->attach);
    sub->reader_qos = s.qos.copy();
    if (s.kind == Kind::kTelemetry) telemetry_ = sub.get();
    if (s.kind == Kind::kSetpoint) setpoint_ = sub.get();
    if (s.kind == Kind::kSetpointReliable) setpoint_reliable_ = sub.get();
    subs_.push_back(std::move(sub));
  }
  writer_->flush_chunk();
  bytes_ = writer_->bytes_written();
}

Recorder::~Recorder() {
  try {
    stop();
  } catch (const std::exception& e) {
    spdlog::error("trocar-record: {}", e.what());
  }
}

void Recorder::start() {
  taking_ = true;
  write_thread_ = std::thread([this] { write_loop(); });
  take_thread_ = std::thread([this] { take_loop(); });
}

void Recorder::follow_setpoint_source(bool reliable_matched) {
  Subscription& sub = *setpoint_;
  const bool reading = sub.reader.get() != 0;
  if (reliable_matched && reading) {
    close_reader(sub);
    spdlog::info("trocar-record: the daemon offers reliable setpoints: recording those ({})",
                 setpoint_reliable_->topic);
  } else if (!reliable_matched && !reading) {
    if (!open_reader(sub)) return;
    spdlog::info("trocar-record: no reliable setpoint writer any more: recording {} again",
                 sub.topic);
  }
}

void Recorder::follow_durability(Subscription& sub) {
  if (sub.read_volatile) {
    if (sub.reader.get() == 0) (void)open_reader(sub);  // it could not be created last time
    return;
  }
  if (sub.reader.get() == 0) return;
  dds_requested_incompatible_qos_status_t status{};
  if (dds_get_requested_incompatible_qos_status(sub.reader.get(), &status) != DDS_RETCODE_OK ||
      status.total_count == 0 || status.last_policy_id != DDS_DURABILITY_QOS_POLICY_ID) {
    return;
  }
  // A trocard from before its reliable writers became transient-local offers them volatile,
  // which a transient-local reader does not match: read them volatile instead (that still
  // matches a transient-local writer), losing only the ticks written before the match.
  sub.read_volatile = true;
  close_reader(sub);
  sub.reader_qos.volatile_durability();
  spdlog::warn(
      "trocar-record: {}: the daemon's writer is volatile (a trocard older than this recorder), "
      "which this transient-local reader cannot match; reading it volatile: the ticks it wrote "
      "before the match are not in the file",
      sub.topic);
  (void)open_reader(sub);
}

void Recorder::close_reader(Subscription& sub) noexcept {
  (void)dds_waitset_detach(dds_->waitset.get(), sub.reader.get());
  sub.reader = dds::Entity();
}

bool Recorder::open_reader(Subscription& sub) {
  try {
    sub.reader = dds::Entity(dds_create_reader(dds_->participant.get(), sub.topic_entity.get(),
                                               sub.reader_qos.get(), nullptr),
                             "dds_create_reader", sub.topic);
  } catch (const std::exception& e) {
    // Tried again on the next take; what is lost meanwhile shows as ticks missing.
    spdlog::error("trocar-record: cannot read {} again: {}", sub.topic, e.what());
    return false;
  }
  (void)dds_set_status_mask(sub.reader.get(), DDS_DATA_AVAILABLE_STATUS);
  (void)dds_waitset_attach(dds_->waitset.get(), sub.reader.get(), sub.attach);
  return true;
}

void Recorder::take_loop() {
  ddsi_serdata* bufs[kTakeBatch];
  dds_sample_info_t infos[kTakeBatch];
  std::deque<Item> local;
  std::uint64_t warned_at = 0;
  std::array<dds_attach_t, kMaxSubscriptions> triggered{};
  bool last_round = false;
  while (!last_round) {
    // Once stop() is called, one more round without waiting: what DDS delivered before the stop
    // (up to a take period of it) is written too.
    last_round = !taking_.load();
    // Only the readers that have data are taken from: a take on an empty reader is not free, and
    // most topics are quiet most of the time.
    const dds_return_t n_triggered = dds_waitset_wait(
        dds_->waitset.get(), triggered.data(), triggered.size(), last_round ? 0 : DDS_MSECS(100));
    // The daemon offers the reliable setpoints (--dds-reliable-telemetry): they are the
    // recorded ones. The best-effort copies of the same samples are not read meanwhile (each
    // sample a reader receives costs the recorder CPU): the reader is deleted while the reliable
    // writer is matched, and created again if it goes (what is taken until then is dropped).
    dds_subscription_matched_status_t matched{};
    const bool reliable_setpoints =
        setpoint_reliable_ != nullptr &&
        dds_get_subscription_matched_status(setpoint_reliable_->reader.get(), &matched) ==
            DDS_RETCODE_OK &&
        matched.current_count > 0;
    if (setpoint_ != nullptr) follow_setpoint_source(reliable_setpoints);
    if (telemetry_ != nullptr) follow_durability(*telemetry_);
    if (setpoint_reliable_ != nullptr) follow_durability(*setpoint_reliable_);
    const std::size_t n_ready =
        n_triggered > 0 ? std::min(static_cast<std::size_t>(n_triggered), triggered.size()) : 0;
    for (std::size_t t = 0; t < n_ready; ++t) {
      const auto index = static_cast<std::size_t>(triggered[t]);
      if (index >= subs_.size()) continue;
      const std::unique_ptr<Subscription>& sub = subs_[index];
      if (sub->reader.get() == 0) continue;
      const bool drop = sub.get() == setpoint_ && reliable_setpoints;
      while (true) {
        const dds_return_t n = dds_takecdr(sub->reader.get(), bufs, kTakeBatch, infos, 0);
        if (n <= 0) break;
        const std::uint64_t now = realtime_ns();
        for (dds_return_t i = 0; i < n; ++i) {
          ddsi_serdata* d = bufs[i];
          if (infos[i].valid_data && drop) {
            ++sub->superseded;
          } else if (infos[i].valid_data) {
            Item item;
            item.channel = sub->channel;
            item.log_time = now;
            item.publish_time = infos[i].source_timestamp > 0
                                    ? static_cast<std::uint64_t>(infos[i].source_timestamp)
                                    : now;
            const std::uint32_t size = ddsi_serdata_size(d);
            item.data.resize(size);
            ddsi_serdata_to_ser(d, 0, size, item.data.data());
            const std::uint64_t writer = infos[i].publication_handle;
            switch (sub->kind) {
              case Kind::kTelemetry:
                note_tick(*sub, writer, item.data);
                note_telemetry_stamp(writer, item.data);
                break;
              case Kind::kSetpoint:
              case Kind::kSetpointReliable:
                note_tick(*sub, writer, item.data);
                break;
              case Kind::kRosTick:
                note_ros_stamp(*sub, writer, item.data);
                break;
              case Kind::kDaemonInfo:
                note_daemon_info(d, local);
                break;
              case Kind::kWeightsDigest:
                note_weights_digest(d, local);
                break;
              case Kind::kPlain:
                break;
            }
            local.push_back(std::move(item));
            ++sub->taken;
          }
          ddsi_serdata_unref(d);
        }
        if (static_cast<std::uint32_t>(n) < kTakeBatch) break;
      }
    }
    check_ros_gaps();
    if (local.empty()) {
      // Nothing to queue (a quiet wait, or superseded samples only): the period still holds.
      if (n_triggered > 0 && !last_round) std::this_thread::sleep_for(kTakePeriod);
      continue;
    }
    std::uint64_t dropped = 0;
    {
      std::lock_guard lock(mutex_);
      while (!local.empty()) {
        // Metadata (a few records per run) is never dropped.
        if (queue_.size() >= options_.queue_capacity && local.front().channel != kMetadataItem) {
          ++subs_[local.front().channel]->lost_queue;
          ++dropped;
        } else {
          queue_.push_back(std::move(local.front()));
        }
        local.pop_front();
      }
    }
    ready_.notify_one();
    if (dropped > 0) {
      std::uint64_t total = 0;
      for (const auto& s : subs_) total += s->lost_queue.load();
      if (total >= warned_at * 2 || warned_at == 0) {
        spdlog::warn("trocar-record: queue full ({} samples): {} samples lost so far",
                     options_.queue_capacity, total);
        warned_at = total;
      }
    }
    if (!last_round) std::this_thread::sleep_for(kTakePeriod);
  }
}

void Recorder::note_tick(Subscription& sub, std::uint64_t writer,
                         std::span<const std::uint8_t> cdr) {
  // JointTelemetry and JointSetpoint both start with arm_id and tick. Ticks are counted per
  // writer: a restarted daemon is a new writer whose ticks start again.
  const std::optional<std::uint64_t> tick = telemetry_tick(cdr);
  if (!tick) return;
  if (writer != sub.tick_writer) {
    sub.tick_writer = writer;
    sub.last_tick = 0;
    sub.tick_step = 0;
  }
  if (sub.last_tick != 0 && *tick > sub.last_tick) {
    const std::uint64_t d = *tick - sub.last_tick;
    if (sub.tick_step == 0) sub.tick_step = d;  // the daemon's telemetry_decimation
    if (d > sub.tick_step) {
      const std::uint64_t missing = d / sub.tick_step - 1;
      sub.ticks_missing += missing;
      spdlog::warn(
          "trocar-record: {} ticks {}..{} never arrived ({} samples; {} in all): DDS "
          "dropped them{}",
          sub.topic, sub.last_tick + sub.tick_step, *tick - sub.tick_step, missing,
          sub.ticks_missing.load(),
          sub.kind == Kind::kSetpoint ? " (trocard publishes these setpoints best-effort)"
                                      : " (the recorder was too slow to take them)");
    }
  }
  sub.last_tick = *tick;
}

void Recorder::note_telemetry_stamp(std::uint64_t writer, std::span<const std::uint8_t> cdr) {
  const std::optional<std::uint64_t> stamp = telemetry_stamp(cdr);
  if (!stamp) return;
  if (writer != telemetry_stamps_writer_ ||
      (!telemetry_stamps_.empty() && *stamp <= telemetry_stamps_.back())) {
    // Another daemon, or CLOCK_REALTIME stepped back: the ROS check starts again.
    telemetry_stamps_writer_ = writer;
    telemetry_stamps_.clear();
    for (auto& s : subs_) {
      if (s->kind == Kind::kRosTick) s->last_stamp = 0;
    }
  }
  telemetry_stamps_.push_back(*stamp);
  if (telemetry_stamps_.size() > kMaxTelemetryStamps) telemetry_stamps_.pop_front();
}

void Recorder::note_ros_stamp(Subscription& sub, std::uint64_t writer,
                              std::span<const std::uint8_t> cdr) {
  const std::optional<std::uint64_t> stamp = ros_header_stamp(cdr);
  if (!stamp) return;
  if (writer != sub.tick_writer) {
    sub.tick_writer = writer;
    sub.last_stamp = 0;
    sub.pending_stamps.clear();
  }
  sub.pending_stamps.push_back(*stamp);
  if (sub.pending_stamps.size() > kMaxPendingRosStamps) {
    // No reliable telemetry to check against (trocard without --dds-reliable-telemetry).
    sub.pending_stamps.pop_front();
    sub.last_stamp = 0;
  }
}

void Recorder::check_ros_gaps() {
  // measured_js and setpoint_js are published on the ticks the reliable telemetry is, with its
  // stamp as header.stamp: every telemetry stamp strictly between two consecutive ROS samples'
  // stamps is a ROS sample that never arrived. A ROS sample is checked once the telemetry has
  // passed its stamp (the two topics arrive in either order).
  if (telemetry_stamps_.empty()) return;
  std::uint64_t keep_from = telemetry_stamps_.back();
  for (auto& s : subs_) {
    if (s->kind != Kind::kRosTick) continue;
    while (!s->pending_stamps.empty() && s->pending_stamps.front() <= telemetry_stamps_.back()) {
      const std::uint64_t stamp = s->pending_stamps.front();
      s->pending_stamps.pop_front();
      if (s->last_stamp != 0 && stamp > s->last_stamp &&
          telemetry_stamps_.front() <= s->last_stamp) {
        const auto lo =
            std::upper_bound(telemetry_stamps_.begin(), telemetry_stamps_.end(), s->last_stamp);
        const auto hi = std::lower_bound(lo, telemetry_stamps_.end(), stamp);
        const auto missing = static_cast<std::uint64_t>(hi - lo);
        if (missing > 0) {
          s->ticks_missing += missing;
          spdlog::warn(
              "trocar-record: {}: {} samples between stamps {} and {} never arrived ({} in "
              "all; the recorder was too slow to take them)",
              s->topic, missing, s->last_stamp, stamp, s->ticks_missing.load());
        }
      }
      s->last_stamp = stamp;
    }
    if (s->last_stamp != 0) keep_from = std::min(keep_from, s->last_stamp);
  }
  while (!telemetry_stamps_.empty() && telemetry_stamps_.front() < keep_from)
    telemetry_stamps_.pop_front();
}

void Recorder::note_daemon_info(ddsi_serdata* d, std::deque<Item>& out) {
  // A trocar type: Cyclone deserializes the very bytes that are recorded. The bounded strings
  // (up to 64 KiB of config text each) make the C struct large: on the heap.
  auto info = std::make_unique<trocar_v1_DaemonInfo>();
  std::memset(info.get(), 0, sizeof(trocar_v1_DaemonInfo));
  if (!ddsi_serdata_to_sample(d, info.get(), nullptr, nullptr)) {
    spdlog::warn("trocar-record: trocar/v1/daemon_info: a sample that does not decode");
    return;
  }
  Item item;
  item.channel = kMetadataItem;
  item.metadata_name = "trocar.daemon";
  item.metadata = {{"version", text(info->version)},
                   {"interface_version", std::to_string(info->interface_version)},
                   {"arm_id", text(info->arm_id)},
                   {"started", stamp_text(info->stamp.sec, info->stamp.nanosec)},
                   {"config_source", text(info->config_source)},
                   {"config_yaml", text(info->config_yaml)},
                   {"overrides", text(info->overrides)},
                   {"plant_source", text(info->plant_source)},
                   {"plant_yaml", text(info->plant_yaml)},
                   {"weights_status", text(info->weights_status)},
                   {"weights_hash_start", hex16(info->weights_hash_start)},
                   {"weight_count", std::to_string(info->weight_count)}};
  dds_sample_free(info.get(), &trocar_v1_DaemonInfo_desc, DDS_FREE_CONTENTS);
  spdlog::info("trocar-record: daemon {} (interface {}), config {}", item.metadata["version"],
               item.metadata["interface_version"], item.metadata["config_source"]);
  ++daemon_infos_;
  out.push_back(std::move(item));
}

void Recorder::note_weights_digest(ddsi_serdata* d, std::deque<Item>& out) {
  trocar_v1_WeightsDigest w{};
  if (!ddsi_serdata_to_sample(d, &w, nullptr, nullptr)) {
    spdlog::warn("trocar-record: trocar/v1/weights_digest: a sample that does not decode");
    return;
  }
  mcap::StringMap m{{"hash", hex16(w.hash)},
                    {"weight_count", std::to_string(w.weight_count)},
                    {"tick", std::to_string(w.tick)},
                    {"stamp", stamp_text(w.stamp.sec, w.stamp.nanosec)},
                    {"final", w.final_digest ? "true" : "false"}};
  dds_sample_free(&w, &trocar_v1_WeightsDigest_desc, DDS_FREE_CONTENTS);
  if (weights_digests_++ == 0) {
    Item item;
    item.channel = kMetadataItem;
    item.metadata_name = "trocar.weights.start";
    item.metadata = m;
    out.push_back(std::move(item));
  }
  std::lock_guard lock(mutex_);
  last_digest_ = std::move(m);
}

void Recorder::write_batch(std::deque<Item>& batch) {
  if (options_.test_write_delay_ms > 0)
    std::this_thread::sleep_for(milliseconds(options_.test_write_delay_ms));
  for (auto& item : batch) {
    if (item.channel == kMetadataItem) {
      if (write_failed_.load()) continue;
      try {
        writer_->add_metadata(std::move(item.metadata_name), std::move(item.metadata));
      } catch (const mcap::McapError& e) {
        write_failed(e.what());
      }
      continue;
    }
    Subscription& sub = *subs_[item.channel];
    if (write_failed_.load()) {
      ++sub.lost_write;
      continue;
    }
    try {
      const std::uint64_t chunks = writer_->chunk_count();
      writer_->write(mcap::MessageHeader{item.channel, static_cast<std::uint32_t>(++sub.sequence),
                                         item.log_time, item.publish_time},
                     item.data);
      if (writer_->chunk_count() != chunks) chunk_written();
      ++sub.in_chunk;
    } catch (const mcap::McapError& e) {
      ++sub.lost_write;
      write_failed(e.what());
    }
  }
  batch.clear();
}

void Recorder::chunk_written() {
  for (auto& s : subs_) {
    s->written += s->in_chunk;
    s->in_chunk = 0;
  }
}

void Recorder::write_failed(const std::string& what) {
  // The messages of the chunk that could not be written are lost with it.
  for (auto& s : subs_) {
    s->lost_write += s->in_chunk;
    s->in_chunk = 0;
  }
  std::lock_guard lock(mutex_);
  write_error_ = what;
  write_failed_ = true;
  spdlog::error("trocar-record: {}; every later sample is counted as lost", what);
}

void Recorder::write_loop() {
  std::deque<Item> batch;
  auto last_chunk = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(options_.chunk_period_s);
  while (true) {
    bool done = false;
    {
      std::unique_lock lock(mutex_);
      ready_.wait_for(lock, milliseconds(50), [&] { return !queue_.empty() || stopping_; });
      batch.swap(queue_);
      done = stopping_ && batch.empty();
    }
    write_batch(batch);
    if (!write_failed_.load() &&
        (done || std::chrono::steady_clock::now() - last_chunk >= period)) {
      try {
        writer_->flush_chunk();
        chunk_written();
      } catch (const mcap::McapError& e) {
        write_failed(e.what());
      }
      last_chunk = std::chrono::steady_clock::now();
    }
    {
      std::lock_guard lock(mutex_);
      chunks_ = writer_->chunk_count();
      bytes_ = writer_->bytes_written();
    }
    if (done) break;
  }
}

void Recorder::stop() {
  if (closed_) return;
  closed_ = true;
  taking_ = false;
  if (take_thread_.joinable()) take_thread_.join();
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_one();
  if (write_thread_.joinable()) write_thread_.join();
  close_file();
}

void Recorder::close_file() {
  if (write_failed_.load()) {
    spdlog::error(
        "trocar-record: {} is incomplete (a write failed: {}); `trocar-record "
        "--recover` rebuilds its summary from the complete chunks",
        options_.output, write_error_);
    return;
  }
  const RecorderReport r = report();
  mcap::StringMap end{{"stopped_realtime_ns", std::to_string(realtime_ns())},
                      {"lost_total", std::to_string(r.lost)},
                      {"telemetry_ticks_missing", std::to_string(r.telemetry_ticks_missing)},
                      {"setpoint_ticks_missing", std::to_string(r.setpoint_ticks_missing)},
                      {"ros_ticks_missing", std::to_string(r.ros_ticks_missing)},
                      {"daemon_infos", std::to_string(r.daemon_infos)},
                      {"weights_digests", std::to_string(r.weights_digests)}};
  for (const auto& c : r.channels) {
    end[c.topic + ".taken"] = std::to_string(c.taken);
    end[c.topic + ".written"] = std::to_string(c.written);
    end[c.topic + ".lost_queue"] = std::to_string(c.lost_queue);
    end[c.topic + ".lost_write"] = std::to_string(c.lost_write);
    end[c.topic + ".ticks_missing"] = std::to_string(c.ticks_missing);
    if (c.superseded > 0) end[c.topic + ".superseded"] = std::to_string(c.superseded);
  }
  try {
    writer_->add_metadata("trocar.recorder.end", end);
    mcap::StringMap last_digest;
    {
      std::lock_guard lock(mutex_);
      last_digest = last_digest_;
    }
    if (!last_digest.empty()) writer_->add_metadata("trocar.weights.end", std::move(last_digest));
    writer_->close();
    chunk_written();
  } catch (const mcap::McapError& e) {
    write_error_ = e.what();
    write_failed_ = true;
    spdlog::error("trocar-record: closing {}: {}", options_.output, e.what());
  }
  bytes_ = writer_->bytes_written();
  chunks_ = writer_->chunk_count();
  if (r.lost > 0) {
    spdlog::warn("trocar-record: {} samples were lost recorder-side (see trocar.recorder.end)",
                 r.lost);
  }
  if (r.daemon_infos == 0) {
    spdlog::warn(
        "trocar-record: no DaemonInfo from arm '{}' came before the stop (the daemon did not "
        "run, or does not publish trocar/v1/daemon_info): {} has no trocar.daemon metadata",
        options_.arm, options_.output);
  }
}

RecorderReport Recorder::report() const {
  RecorderReport r;
  for (const auto& s : subs_) {
    ChannelReport c;
    c.topic = s->topic;
    c.taken = s->taken.load();
    c.written = s->written.load();
    c.lost_queue = s->lost_queue.load();
    c.lost_write = s->lost_write.load();
    c.ticks_missing = s->ticks_missing.load();
    c.superseded = s->superseded.load();
    if (s->kind == Kind::kSetpointReliable) r.setpoint_ticks_missing += c.ticks_missing;
    if (s->kind == Kind::kRosTick) r.ros_ticks_missing += c.ticks_missing;
    dds_sample_lost_status_t lost{};
    if (dds_get_sample_lost_status(s->reader.get(), &lost) == DDS_RETCODE_OK)
      c.dds_lost = lost.total_count;
    r.lost += c.lost_queue + c.lost_write;
    r.channels.push_back(std::move(c));
  }
  r.telemetry_ticks_missing = telemetry_ == nullptr ? 0 : telemetry_->ticks_missing.load();
  r.lost += r.telemetry_ticks_missing + r.setpoint_ticks_missing + r.ros_ticks_missing;
  r.daemon_infos = daemon_infos_.load();
  r.weights_digests = weights_digests_.load();
  std::lock_guard lock(mutex_);
  r.write_error = write_error_;
  r.chunks = chunks_;
  r.bytes = bytes_;
  return r;
}

std::uint64_t Recorder::telemetry_taken() const {
  return telemetry_ == nullptr ? 0 : telemetry_->taken.load();
}

}  // namespace trocar::record

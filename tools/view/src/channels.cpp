#include "trocar/view/channels.hpp"

#include <cstring>
#include <nlohmann/json.hpp>

#include "trocar/view/payloads.hpp"

namespace trocar::view {

namespace {

using nlohmann::json;

// JSON Schema fragments shared by the channels' schemas.
#define TROCAR_VIEW_NUMBERS R"({"type":"array","items":{"type":"number"}})"
#define TROCAR_VIEW_STRINGS R"({"type":"array","items":{"type":"string"}})"
#define TROCAR_VIEW_TIME \
  R"({"type":"object","properties":{"sec":{"type":"integer"},"nanosec":{"type":"integer"}}})"

constexpr const char* kTelemetrySchema =
    R"({"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{)"
    R"("seq":{"type":"integer"},"arm_id":{"type":"string"},"tick":{"type":"integer"},)"
    R"("stamp":)" TROCAR_VIEW_TIME R"(,"monotonic_ns":{"type":"integer"},)"
    R"("name":)" TROCAR_VIEW_STRINGS R"(,"position":)" TROCAR_VIEW_NUMBERS
    R"(,"desired_position":)" TROCAR_VIEW_NUMBERS R"(,"velocity":)" TROCAR_VIEW_NUMBERS
    R"(,"effort":)" TROCAR_VIEW_NUMBERS R"(,"position_error":)" TROCAR_VIEW_NUMBERS
    R"(,"velocity_error":)" TROCAR_VIEW_NUMBERS R"(,"pd_torque":)" TROCAR_VIEW_NUMBERS
    R"(,"nn_torque":)" TROCAR_VIEW_NUMBERS R"(,"learning_rate_input":)" TROCAR_VIEW_NUMBERS
    R"(,"learning_rate_feedback":)" TROCAR_VIEW_NUMBERS
    R"(,"learning_rate_output":)" TROCAR_VIEW_NUMBERS R"(,"drive_state":)" TROCAR_VIEW_STRINGS
    R"(,"link_position":)" TROCAR_VIEW_NUMBERS R"(,"max_abs_output_weight":)" TROCAR_VIEW_NUMBERS
    R"(,"stream_sequence_number":{"type":"integer"}}})";

#define TROCAR_VIEW_FAULTS                                                               \
  R"({"type":"array","items":{"type":"object","properties":{"code":{"type":"integer"},)" \
  R"("joint":{"type":"string"},"text":{"type":"string"}}}})"

constexpr const char* kArmStatusSchema =
    R"({"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{)"
    R"("seq":{"type":"integer"},"arm_id":{"type":"string"},"stamp":)" TROCAR_VIEW_TIME
    R"(,"state":{"type":"string"},"mode":{"type":"string"},)"
    R"("active_trajectory_id":{"type":"string"},"faults":)" TROCAR_VIEW_FAULTS
    R"(,"timing":{"type":"object"},"counters":{"type":"object"}}})";

constexpr const char* kFaultsSchema =
    R"({"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{)"
    R"("seq":{"type":"integer"},"arm_id":{"type":"string"},"stamp":)" TROCAR_VIEW_TIME
    R"(,"state":{"type":"string"},"faults":)" TROCAR_VIEW_FAULTS R"(}})";

constexpr const char* kStreamStatusSchema =
    R"({"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{)"
    R"("seq":{"type":"integer"},"arm_id":{"type":"string"},"stamp":)" TROCAR_VIEW_TIME
    R"(,"state":{"type":"string"},"owner":{"type":"string"},)"
    R"("applied_sequence_number":{"type":"integer"},"samples_received":{"type":"integer"},)"
    R"("samples_accepted":{"type":"integer"},"samples_refused":{"type":"integer"},)"
    R"("samples_skipped":{"type":"integer"},"deadline_holds":{"type":"integer"},)"
    R"("reason_code":{"type":"integer"},"reason_text":{"type":"string"}}})";

constexpr const char* kTrajectoryStatusSchema =
    R"({"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{)"
    R"("seq":{"type":"integer"},"arm_id":{"type":"string"},"trajectory_id":{"type":"string"},)"
    R"("outcome":{"type":"string"},"reason_code":{"type":"integer"},)"
    R"("reason_text":{"type":"string"},"progress":{"type":"number"},"stamp":)" TROCAR_VIEW_TIME
    R"(}})";

constexpr const char* kLinkSchema =
    R"({"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{)"
    R"("seq":{"type":"integer"},"decimation":{"type":"integer"},"offered":{"type":"integer"},)"
    R"("sent":{"type":"integer"},"decimated":{"type":"integer"},"dropped":{"type":"integer"},)"
    R"("stream_backlog":{"type":"integer"},"state_backlog":{"type":"integer"},)"
    R"("state_sent":{"type":"integer"}}})";

constexpr ChannelInfo kChannels[] = {
    {ChannelId::kTelemetry, "/trocar/joint_telemetry", "trocar.v1.JointTelemetry", kTelemetrySchema,
     true},
    {ChannelId::kArmStatus, "/trocar/arm_status", "trocar.v1.ArmStatus", kArmStatusSchema, false},
    {ChannelId::kFaults, "/trocar/faults", "trocar.view.Faults", kFaultsSchema, false},
    {ChannelId::kStreamStatus, "/trocar/stream_status", "trocar.v1.StreamStatus",
     kStreamStatusSchema, false},
    {ChannelId::kTrajectoryStatus, "/trocar/trajectory_status", "trocar.v1.TrajectoryStatus",
     kTrajectoryStatusSchema, false},
    {ChannelId::kLink, "/trocar/view/link", "trocar.view.Link", kLinkSchema, false},
    {ChannelId::kTelemetryDisplay, "/trocar/joint_telemetry_display", "trocar.v1.JointTelemetry",
     kTelemetrySchema, true},
};

// Enum names of the IDL without their prefix; "?" beyond the table (a newer daemon's value).
template <std::size_t N>
const char* name_of(const char* const (&table)[N], int value) {
  return value >= 0 && static_cast<std::size_t>(value) < N ? table[value] : "?";
}
constexpr const char* kStates[] = {"DISABLED", "ENABLED", "TRACKING", "HOLDING", "FAULT", "ESTOP"};
constexpr const char* kModes[] = {"PD", "ADAPTIVE", "COMPUTED_TORQUE"};
constexpr const char* kDriveStates[] = {"UNKNOWN", "DISABLED", "ENABLED", "QUICK_STOP", "FAULT"};
constexpr const char* kOutcomes[] = {"ACCEPTED", "REJECTED", "SUCCEEDED",
                                     "ABORTED",  "REPLACED", "CANCELLED"};
constexpr const char* kStreamStates[] = {"IDLE", "SERVO", "INTERPOLATE"};

json time_json(const trocar_v1_Time& t) { return {{"sec", t.sec}, {"nanosec", t.nanosec}}; }

template <class Seq>
json numbers(const Seq& s) {
  json a = json::array();
  for (std::uint32_t i = 0; i < s._length; ++i) a.push_back(s._buffer[i]);
  return a;
}

json latency_json(const trocar_v1_LatencyStats& l) {
  return {{"count", l.count},
          {"p50_ns", l.p50_ns},
          {"p99_ns", l.p99_ns},
          {"p999_ns", l.p999_ns},
          {"max_ns", l.max_ns}};
}

json faults_array(const dds::ArmStatusSample& s) {
  json a = json::array();
  for (std::uint32_t i = 0; i < s.faults._length; ++i) {
    const trocar_v1_Fault& f = s.faults._buffer[i];
    a.push_back({{"code", f.code}, {"joint", f.joint}, {"text", f.text}});
  }
  return a;
}

}  // namespace

const ChannelInfo* channel_table() { return kChannels; }
std::size_t channel_count() { return std::size(kChannels); }

const ChannelInfo* find_channel(std::uint32_t id) {
  for (const ChannelInfo& c : kChannels) {
    if (static_cast<std::uint32_t>(c.id) == id) return &c;
  }
  return nullptr;
}

std::uint64_t time_ns(const trocar_v1_Time& t) noexcept {
  if (t.sec < 0) return 0;
  return static_cast<std::uint64_t>(t.sec) * std::uint64_t{1'000'000'000} +
         std::uint64_t{t.nanosec};
}

std::string telemetry_json(const dds::JointTelemetrySample& s, std::uint64_t seq) {
  json names = json::array();
  for (std::uint32_t i = 0; i < s.name._length; ++i) names.push_back(s.name._buffer[i]);
  // θd = θ + e: the page plots desired and measured without a second (setpoint) stream.
  json desired = json::array();
  for (std::uint32_t i = 0; i < s.position._length && i < s.position_error._length; ++i) {
    desired.push_back(s.position._buffer[i] + s.position_error._buffer[i]);
  }
  json drive = json::array();
  for (std::uint32_t i = 0; i < s.drive_state._length; ++i) {
    drive.push_back(name_of(kDriveStates, static_cast<int>(s.drive_state._buffer[i])));
  }
  json j = {{"seq", seq},
            {"arm_id", s.arm_id},
            {"tick", s.tick},
            {"stamp", time_json(s.stamp)},
            {"monotonic_ns", s.monotonic_ns},
            {"name", std::move(names)},
            {"position", numbers(s.position)},
            {"desired_position", std::move(desired)},
            {"velocity", numbers(s.velocity)},
            {"effort", numbers(s.effort)},
            {"position_error", numbers(s.position_error)},
            {"velocity_error", numbers(s.velocity_error)},
            {"pd_torque", numbers(s.pd_torque)},
            {"nn_torque", numbers(s.nn_torque)},
            {"learning_rate_input", numbers(s.learning_rate_input)},
            {"learning_rate_feedback", numbers(s.learning_rate_feedback)},
            {"learning_rate_output", numbers(s.learning_rate_output)},
            {"drive_state", std::move(drive)},
            {"link_position", numbers(s.link_position)},
            {"max_abs_output_weight", numbers(s.max_abs_output_weight)},
            {"stream_sequence_number", s.stream_sequence_number}};
  return j.dump();
}

std::string arm_status_json(const dds::ArmStatusSample& s, std::uint64_t seq) {
  const trocar_v1_LoopTiming& t = s.timing;
  const trocar_v1_ArmCounters& c = s.counters;
  json j = {{"seq", seq},
            {"arm_id", s.arm_id},
            {"stamp", time_json(s.stamp)},
            {"state", name_of(kStates, static_cast<int>(s.state))},
            {"mode", name_of(kModes, static_cast<int>(s.mode))},
            {"active_trajectory_id", s.active_trajectory_id},
            {"faults", faults_array(s)},
            {"timing",
             {{"period_ns", t.period_ns},
              {"wakeup_latency", latency_json(t.wakeup_latency)},
              {"compute_time", latency_json(t.compute_time)},
              {"overruns", t.overruns}}},
            {"counters",
             {{"ticks", c.ticks},
              {"trajectories_received", c.trajectories_received},
              {"trajectories_rejected", c.trajectories_rejected},
              {"commands_received", c.commands_received},
              {"commands_rejected", c.commands_rejected},
              {"telemetry_dropped", c.telemetry_dropped}}}};
  return j.dump();
}

std::string faults_json(const dds::ArmStatusSample& s, std::uint64_t seq) {
  json j = {{"seq", seq},
            {"arm_id", s.arm_id},
            {"stamp", time_json(s.stamp)},
            {"state", name_of(kStates, static_cast<int>(s.state))},
            {"faults", faults_array(s)}};
  return j.dump();
}

std::string stream_status_json(const dds::StreamStatusSample& s, std::uint64_t seq) {
  json j = {{"seq", seq},
            {"arm_id", s.arm_id},
            {"stamp", time_json(s.stamp)},
            {"state", name_of(kStreamStates, static_cast<int>(s.state))},
            {"owner", s.owner},
            {"applied_sequence_number", s.applied_sequence_number},
            {"samples_received", s.samples_received},
            {"samples_accepted", s.samples_accepted},
            {"samples_refused", s.samples_refused},
            {"samples_skipped", s.samples_skipped},
            {"deadline_holds", s.deadline_holds},
            {"reason_code", s.reason_code},
            {"reason_text", s.reason_text}};
  return j.dump();
}

std::string trajectory_status_json(const dds::TrajectoryStatusSample& s, std::uint64_t seq) {
  json j = {{"seq", seq},
            {"arm_id", s.arm_id},
            {"trajectory_id", s.trajectory_id},
            {"outcome", name_of(kOutcomes, static_cast<int>(s.outcome))},
            {"reason_code", s.reason_code},
            {"reason_text", s.reason_text},
            {"progress", s.progress},
            {"stamp", time_json(s.stamp)}};
  return j.dump();
}

bool same_faults(const dds::ArmStatusSample& a, const dds::ArmStatusSample& b) {
  if (a.faults._length != b.faults._length) return false;
  for (std::uint32_t i = 0; i < a.faults._length; ++i) {
    const trocar_v1_Fault& x = a.faults._buffer[i];
    const trocar_v1_Fault& y = b.faults._buffer[i];
    if (x.code != y.code || std::strcmp(x.joint, y.joint) != 0 ||
        std::strcmp(x.text, y.text) != 0) {
      return false;
    }
  }
  return true;
}

}  // namespace trocar::view

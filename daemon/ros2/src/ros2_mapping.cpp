#include "trocar/ros2/ros2_mapping.hpp"

#include <array>
#include <cstdio>
#include <cstring>
#include <limits>

#include "trocar/base/enum_table.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::ros2 {
namespace {

constexpr std::array<base::EnumName<CrtkState>, 4> kStateNames{{
    {CrtkState::kDisabled, "DISABLED"},
    {CrtkState::kEnabled, "ENABLED"},
    {CrtkState::kPaused, "PAUSED"},
    {CrtkState::kFault, "FAULT"},
}};

constexpr std::array<base::EnumName<CrtkCommand>, 6> kCommandNames{{
    {CrtkCommand::kEnable, "enable"},
    {CrtkCommand::kDisable, "disable"},
    {CrtkCommand::kPause, "pause"},
    {CrtkCommand::kResume, "resume"},
    {CrtkCommand::kHome, "home"},
    {CrtkCommand::kUnhome, "unhome"},
}};

dds::Rejection refuse(dds::WireReason r, const std::string& field, const std::string& what) {
  return dds::Rejection{dds::reason_code(r),
                        std::string(dds::to_string(r)) + ": " + field + ": " + what};
}

// A ROS sequence of values into a native bounded one (sizes checked by the caller).
template <class Seq>
std::optional<dds::Rejection> copy_values(const dds_sequence_double& in, const char* field,
                                          Seq& out) {
  if (in._length > dds::kMaxJoints) {
    return refuse(dds::WireReason::kBadSequence, field,
                  std::to_string(in._length) + " values, more than the " +
                      std::to_string(dds::kMaxJoints) + " joints a sample can hold");
  }
  dds::resize_sequence(out, in._length);
  for (std::uint32_t i = 0; i < in._length; ++i) out._buffer[i] = in._buffer[i];
  return std::nullopt;
}

template <class Names>
std::optional<dds::Rejection> copy_names(const dds_sequence_string& in, Names& out) {
  if (in._length > dds::kMaxJoints) {
    return refuse(dds::WireReason::kBadSequence, "name",
                  std::to_string(in._length) + " names, more than the " +
                      std::to_string(dds::kMaxJoints) + " joints a sample can hold");
  }
  dds::resize_sequence(out, in._length);
  for (std::uint32_t i = 0; i < in._length; ++i) {
    const char* s = in._buffer[i] != nullptr ? in._buffer[i] : "";
    const std::size_t len = std::strlen(s);
    if (len > dds::kMaxNameLength) {
      return refuse(
          dds::WireReason::kBadString, "name[" + std::to_string(i) + "]",
          std::to_string(len) + " characters, more than " + std::to_string(dds::kMaxNameLength));
    }
    std::memcpy(out._buffer[i], s, len + 1);
  }
  return std::nullopt;
}

template <class Fixed>
void set_fixed(Fixed& dst, std::string_view text) {
  // Ids are ours (request_id(), console_id()) and the arm id was checked by the bridge: they fit.
  (void)dds::set_string(dst, text);
}

}  // namespace

const char* to_string(CrtkState state) noexcept {
  return base::enum_name(kStateNames, state, "FAULT");
}

const char* to_string(CrtkCommand command) noexcept {
  return base::enum_name(kCommandNames, command, "unknown");
}

OperatingState operating_state(const runtime::StatusSnapshot& s, bool paused) noexcept {
  OperatingState o;
  switch (s.state) {
    case safety::State::kDisabled:
      o.state = CrtkState::kDisabled;
      break;
    case safety::State::kEnabled:
      o.state = paused ? CrtkState::kPaused : CrtkState::kEnabled;
      break;
    case safety::State::kTracking:
      o.state = CrtkState::kEnabled;
      break;
    case safety::State::kFault:
    case safety::State::kEstop:
      o.state = CrtkState::kFault;
      break;
  }
  o.is_homed = true;
  o.is_busy = s.tracking || s.streaming || s.trajectory_id != 0;
  return o;
}

dds::Result<CrtkCommand> parse_command(const char* text) {
  const std::string s = text != nullptr ? text : "";
  CrtkCommand c{};
  if (base::enum_parse(kCommandNames, s, c)) return c;
  return dds::Rejection{static_cast<std::uint16_t>(Ros2Reason::kUnknownCommand),
                        "unknown_command: state_command.string: " + text::quoted(s) +
                            " is not one of enable, disable, pause, resume, home, unhome"};
}

CommandPlan plan(CrtkCommand command, safety::State state) {
  CommandPlan p;
  switch (command) {
    case CrtkCommand::kEnable:
      return CommandPlan{CommandAction::kNative, dds::CommandKind::kEnable, ""};
    case CrtkCommand::kDisable:
      return CommandPlan{CommandAction::kNative, dds::CommandKind::kDisable, ""};
    case CrtkCommand::kPause:
      return CommandPlan{CommandAction::kNative, dds::CommandKind::kHold, ""};
    case CrtkCommand::kResume:
      return CommandPlan{CommandAction::kResume, dds::CommandKind::kHold, ""};
    case CrtkCommand::kHome:
      if (state == safety::State::kDisabled) {
        return CommandPlan{CommandAction::kNative, dds::CommandKind::kEnable, ""};
      }
      if (state == safety::State::kEnabled || state == safety::State::kTracking) {
        return CommandPlan{CommandAction::kSucceed, dds::CommandKind::kEnable,
                           "home: done, the joint positions are absolute (is_homed is always "
                           "true) and the arm is enabled"};
      }
      // Faulted or e-stopped: the supervisor's refusal of an enable says why.
      return CommandPlan{CommandAction::kNative, dds::CommandKind::kEnable, ""};
    case CrtkCommand::kUnhome:
      return CommandPlan{CommandAction::kRefuse, dds::CommandKind::kHold,
                         "not_supported: unhome: trocard has no homing to undo (its joint "
                         "positions are absolute); nothing changed"};
  }
  return p;
}

std::string request_id(std::string_view topic, std::uint64_t n) {
  return "ros2/" + std::string(topic) + "/" + std::to_string(n);
}

std::string console_id(const std::optional<dds::ParticipantKey>& participant) {
  if (!participant) return "ros2/unknown";
  std::string id = "ros2/";
  char hex[3];
  for (const unsigned char b : participant->guid.v) {
    std::snprintf(hex, sizeof hex, "%02x", b);
    id += hex;
  }
  return id;
}

std::optional<dds::Rejection> to_servo_sample(const JointStateSample& in, std::string_view arm_id,
                                              std::string_view console, std::uint64_t sequence,
                                              std::int64_t written_realtime_ns,
                                              dds::JointServoSample& out) {
  set_fixed(out.arm_id, arm_id);
  set_fixed(out.console_id, console);
  out.sequence_number = sequence;
  if (in.header.stamp.sec == 0 && in.header.stamp.nanosec == 0) {
    out.stamp = dds::to_time(written_realtime_ns);
  } else {
    out.stamp.sec = in.header.stamp.sec;
    out.stamp.nanosec = in.header.stamp.nanosec;
  }
  if (auto r = copy_names(in.name, out.name)) return r;
  if (auto r = copy_values(in.position, "position", out.position)) return r;
  if (auto r = copy_values(in.velocity, "velocity", out.velocity)) return r;
  if (auto r = copy_values(in.effort, "effort", out.effort)) return r;
  return std::nullopt;
}

std::optional<dds::Rejection> to_move_sample(const JointStateSample& in, std::string_view arm_id,
                                             std::string_view move_id, dds::JointMoveSample& out) {
  set_fixed(out.arm_id, arm_id);
  set_fixed(out.move_id, move_id);
  if (auto r = copy_names(in.name, out.name)) return r;
  if (auto r = copy_values(in.position, "position", out.position)) return r;
  return std::nullopt;
}

void prepare_joint_state(JointStateSample& out, std::string_view frame,
                         const std::vector<std::string>& names) {
  dds_free(out.header.frame_id);
  out.header.frame_id = dds_string_dup(std::string(frame).c_str());
  const auto n = static_cast<std::uint32_t>(names.size());
  if (out.name._buffer != nullptr) {
    for (std::uint32_t i = 0; i < out.name._maximum; ++i) {
      dds_free(out.name._buffer[i]);
      out.name._buffer[i] = nullptr;
    }
  }
  dds::resize_sequence(out.name, n);
  for (std::uint32_t i = 0; i < n; ++i) out.name._buffer[i] = dds_string_dup(names[i].c_str());
  dds::resize_sequence(out.position, n);
  dds::resize_sequence(out.velocity, n);
  dds::resize_sequence(out.effort, n);
}

void fill_joint_state(const tick::TickRecord& record, std::int64_t realtime_minus_monotonic_ns,
                      JointStateKind kind, JointStateSample& out) noexcept {
  const trocar_v1_Time t = dds::to_time(record.time_ns + realtime_minus_monotonic_ns);
  out.header.stamp.sec = t.sec;
  out.header.stamp.nanosec = t.nanosec;
  const std::uint32_t n = std::min(record.joint_count, out.position._length);
  for (std::uint32_t j = 0; j < n; ++j) {
    const tick::JointTick& in = record.joints[j];
    if (kind == JointStateKind::kMeasured) {
      out.position._buffer[j] = in.position;
      out.velocity._buffer[j] = in.velocity;
      out.effort._buffer[j] = in.effort;
    } else {
      out.position._buffer[j] = in.desired_position;
      out.velocity._buffer[j] = in.desired_velocity;
      out.effort._buffer[j] = in.torque;
    }
  }
}

bool fill_passive_state(const tick::TickRecord& record, std::uint32_t max_age_cycles,
                        JointStateSample& out) noexcept {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const std::size_t count = std::min<std::size_t>(record.passive_count, tick::kMaxPassiveJoints);
  bool fresh = true;
  for (std::size_t k = 0; k < count; ++k) {
    const std::size_t i = record.joint_count + k;
    if (i >= out.position._length) return false;  // not prepared for them: nothing to judge by
    const tick::PassiveTick& p = record.passive[k];
    const bool ok = p.age_cycles <= max_age_cycles;
    fresh = fresh && ok;
    // JointState has no per-joint age: a reading too old to use is no reading.
    out.position._buffer[i] = ok ? p.position : kNaN;
    out.velocity._buffer[i] = kNaN;
    out.effort._buffer[i] = kNaN;
  }
  return fresh;
}

void tool_joint_positions(const tick::TickRecord& record, std::span<double> q) noexcept {
  const std::size_t n = std::min<std::size_t>(record.joint_count, q.size());
  for (std::size_t j = 0; j < n; ++j) {
    const tick::JointTick& in = record.joints[j];
    q[j] = in.link_source != tick::LinkSource::kNone ? in.link_position : in.position;
  }
}

}  // namespace trocar::ros2

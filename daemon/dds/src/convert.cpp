#include "trocar/dds/convert.hpp"

#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "trocar/base/clock.hpp"
#include "trocar/base/config_error.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::dds {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;

// Reads a C enum field as the int it is on the wire. An out-of-range value in a C++ enum would
// be undefined behaviour, so the range check happens on the int.
template <class E>
std::int32_t raw_enum(const E& e) noexcept {
  static_assert(sizeof(E) == sizeof(std::int32_t), "IDL enums are 32-bit");
  std::int32_t raw = 0;
  std::memcpy(&raw, &e, sizeof raw);
  return raw;
}

Rejection refuse(std::uint16_t code, const char* name, const std::string& field,
                 const std::string& what) {
  return Rejection{code, std::string(name) + ": " + field + ": " + what};
}
Rejection refuse(trajectory::Reason r, const std::string& field, const std::string& what) {
  return refuse(reason_code(r), trajectory::to_string(r), field, what);
}
Rejection refuse(WireReason r, const std::string& field, const std::string& what) {
  return refuse(reason_code(r), to_string(r), field, what);
}

// A bounded IDL string (char[N]): terminated, optionally non-empty, no control characters.
template <std::size_t N>
std::optional<Rejection> check_string(const char (&s)[N], const std::string& field, bool required) {
  const std::size_t len = strnlen(s, N);
  if (len == N) {
    return refuse(WireReason::kBadString, field,
                  "not terminated within " + std::to_string(N - 1) + " characters");
  }
  if (required && len == 0) return refuse(WireReason::kBadString, field, "empty");
  for (std::size_t i = 0; i < len; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      return refuse(WireReason::kBadString, field,
                    "control character " + std::to_string(c) + " at " + std::to_string(i));
    }
  }
  return std::nullopt;
}

template <class Seq>
std::optional<Rejection> check_sequence(const Seq& seq, const std::string& field,
                                        std::uint32_t bound) {
  if (seq._length > bound) {
    return refuse(WireReason::kBadSequence, field,
                  std::to_string(seq._length) + " elements, the bound is " + std::to_string(bound));
  }
  if (seq._length > 0 && seq._buffer == nullptr) {
    return refuse(WireReason::kBadSequence, field,
                  std::to_string(seq._length) + " elements but no buffer");
  }
  return std::nullopt;
}

template <std::size_t N>
std::string_view view(const char (&s)[N]) noexcept {
  return {s, strnlen(s, N)};
}

std::optional<Rejection> check_arm(const char (&arm)[kMaxArmIdLength + 1],
                                   const IncomingOptions& o) {
  if (auto r = check_string(arm, "arm_id", true)) return r;
  if (view(arm) != o.arm_id) {
    return refuse(WireReason::kWrongArm, "arm_id",
                  text::quoted(view(arm)) + " is not this daemon's arm " + text::quoted(o.arm_id));
  }
  return std::nullopt;
}

template <class T>
std::optional<Rejection> check_time(const T& t, const std::string& field) {
  if (t.nanosec >= static_cast<std::uint32_t>(kNsPerS)) {
    return refuse(WireReason::kBadTime, field,
                  "nanosec " + std::to_string(t.nanosec) + " is not below 1e9");
  }
  return std::nullopt;
}

using base::clock_ns;

// Copies text into a bounded string, cut at a UTF-8 character boundary if it is too long.
template <std::size_t N>
void copy_truncated(char (&dst)[N], std::string_view text) noexcept {
  std::size_t n = text.size() < N ? text.size() : N - 1;
  if (n < text.size()) {
    while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  }
  std::memcpy(dst, text.data(), n);
  dst[n] = '\0';
}

template <std::size_t N>
void set_or_throw(char (&dst)[N], std::string_view text, const std::string& field) {
  if (!set_string(dst, text)) {
    throw std::invalid_argument(field + ": " + trocar::text::quoted(text) + " does not fit in " +
                                std::to_string(N - 1) + " characters (or holds a NUL)");
  }
}

template <class Seq>
std::span<const double> values(const Seq& seq) noexcept {
  return {seq._buffer, seq._length};
}

}  // namespace

const char* to_string(WireReason reason) noexcept {
  switch (reason) {
    case WireReason::kWrongArm:
      return "wrong_arm";
    case WireReason::kBadString:
      return "bad_string";
    case WireReason::kUnknownEnum:
      return "unknown_enum";
    case WireReason::kBadTime:
      return "bad_time";
    case WireReason::kBadSequence:
      return "bad_sequence";
  }
  return "unknown";
}

const char* to_string(CommandKind kind) noexcept {
  switch (kind) {
    case CommandKind::kEnable:
      return "enable";
    case CommandKind::kDisable:
      return "disable";
    case CommandKind::kEstop:
      return "estop";
    case CommandKind::kReset:
      return "reset";
    case CommandKind::kHold:
      return "hold";
    case CommandKind::kCancel:
      return "cancel";
    case CommandKind::kSetMode:
      return "set_mode";
  }
  return "unknown";
}

const char* to_string(Outcome outcome) noexcept {
  switch (outcome) {
    case Outcome::kAccepted:
      return "accepted";
    case Outcome::kRejected:
      return "rejected";
    case Outcome::kSucceeded:
      return "succeeded";
    case Outcome::kAborted:
      return "aborted";
    case Outcome::kReplaced:
      return "replaced";
    case Outcome::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

const char* to_string(SupervisorState state) noexcept {
  switch (state) {
    case SupervisorState::kDisabled:
      return "disabled";
    case SupervisorState::kEnabled:
      return "enabled";
    case SupervisorState::kTracking:
      return "tracking";
    case SupervisorState::kHolding:
      return "holding";
    case SupervisorState::kFault:
      return "fault";
    case SupervisorState::kEstop:
      return "estop";
  }
  return "unknown";
}

// ----- times --------------------------------------------------------------------------------

trocar_v1_Time to_time(std::int64_t realtime_ns) noexcept {
  std::int64_t sec = realtime_ns / kNsPerS;
  std::int64_t nsec = realtime_ns % kNsPerS;
  if (nsec < 0) {
    nsec += kNsPerS;
    --sec;
  }
  trocar_v1_Time t{};
  t.sec = static_cast<std::int32_t>(sec);
  t.nanosec = static_cast<std::uint32_t>(nsec);
  return t;
}

std::int64_t to_ns(const trocar_v1_Time& t) noexcept {
  return static_cast<std::int64_t>(t.sec) * kNsPerS + static_cast<std::int64_t>(t.nanosec);
}

trocar_v1_Duration to_duration_sample(double seconds) noexcept {
  // The IDL's sec is an int32: saturate (NaN → 0) instead of an out-of-range cast, which is UB;
  // to_sample() refuses such times before they get here.
  trocar_v1_Duration d{};
  if (std::isnan(seconds)) return d;
  if (seconds >= 2147483648.0) {
    d.sec = 2147483647;
    d.nanosec = static_cast<std::uint32_t>(kNsPerS - 1);
    return d;
  }
  if (seconds < -2147483648.0) {
    d.sec = -2147483647 - 1;
    return d;
  }
  double whole = std::floor(seconds);
  auto nsec = static_cast<std::int64_t>(std::llround((seconds - whole) * 1e9));
  if (nsec >= kNsPerS) {
    nsec -= kNsPerS;
    whole += 1.0;
  }
  if (whole > 2147483647.0) {  // the rounding carried past the last representable second
    whole = 2147483647.0;
    nsec = kNsPerS - 1;
  }
  d.sec = static_cast<std::int32_t>(whole);
  d.nanosec = static_cast<std::uint32_t>(nsec);
  return d;
}

std::int64_t realtime_minus_monotonic_ns() noexcept {
  return clock_ns(CLOCK_REALTIME) - clock_ns(CLOCK_MONOTONIC);
}

// ----- enums --------------------------------------------------------------------------------

std::optional<control::ControlMode> to_control_mode(const trocar_v1_ControlMode& m) noexcept {
  switch (raw_enum(m)) {
    case trocar_v1_MODE_PD:
      return control::ControlMode::kPd;
    case trocar_v1_MODE_ADAPTIVE:
      return control::ControlMode::kAdaptive;
    case trocar_v1_MODE_COMPUTED_TORQUE:
      return control::ControlMode::kComputedTorque;
    default:
      return std::nullopt;
  }
}

trocar_v1_ControlMode to_idl(control::ControlMode m) noexcept {
  switch (m) {
    case control::ControlMode::kPd:
      return trocar_v1_MODE_PD;
    case control::ControlMode::kAdaptive:
      return trocar_v1_MODE_ADAPTIVE;
    case control::ControlMode::kComputedTorque:
      return trocar_v1_MODE_COMPUTED_TORQUE;
  }
  return trocar_v1_MODE_PD;
}

// ----- incoming -----------------------------------------------------------------------------

Result<TrajectoryRequest> from_sample(const JointTrajectorySample& s, const IncomingOptions& o) {
  using trajectory::Reason;
  if (auto r = check_arm(s.arm_id, o)) return *r;
  if (auto r = check_string(s.trajectory_id, "trajectory_id", true)) return *r;

  TrajectoryRequest out;
  out.trajectory_id = std::string(view(s.trajectory_id));
  trajectory::JointTrajectory& t = out.trajectory;

  const std::int32_t start = raw_enum(s.start);
  if (start == trocar_v1_START_AT) {
    if (auto r = check_time(s.start_time, "start_time")) return *r;
    if (s.start_time.sec < 0) {
      return refuse(WireReason::kBadTime, "start_time",
                    "negative (" + std::to_string(s.start_time.sec) + " s)");
    }
    const std::int64_t at = to_ns(s.start_time);
    const std::int64_t now = o.now_realtime_ns != 0 ? o.now_realtime_ns : clock_ns(CLOCK_REALTIME);
    const double lead_s = static_cast<double>(at - now) * 1e-9;
    if (lead_s > o.max_start_lead_s) {
      return refuse(WireReason::kBadTime, "start_time",
                    base::format_value(lead_s) + " s in the future, more than " +
                        base::format_value(o.max_start_lead_s) + " s (CLOCK_REALTIME expected)");
    }
    t.start_time_ns = at - o.realtime_minus_monotonic_ns;
  } else if (start != trocar_v1_START_NOW) {
    return refuse(WireReason::kUnknownEnum, "start", std::to_string(start) + " is not a StartKind");
  }

  if (auto r = check_sequence(s.joint_names, "joint_names", kMaxJoints)) return *r;
  if (s.joint_names._length == 0) return refuse(Reason::kNoJoints, "joint_names", "empty");
  const std::uint32_t n = s.joint_names._length;
  t.joint_names.reserve(n);
  for (std::uint32_t j = 0; j < n; ++j) {
    const std::string field = "joint_names[" + std::to_string(j) + "]";
    if (auto r = check_string(s.joint_names._buffer[j], field, true)) return *r;
    t.joint_names.emplace_back(view(s.joint_names._buffer[j]));
  }

  if (s.points._length > kMaxPoints) {
    return refuse(
        Reason::kTooManyPoints, "points",
        std::to_string(s.points._length) + " points, the bound is " + std::to_string(kMaxPoints));
  }
  if (auto r = check_sequence(s.points, "points", kMaxPoints)) return *r;
  if (s.points._length == 0) return refuse(Reason::kEmpty, "points", "empty");

  const auto& first = s.points._buffer[0];
  const bool with_velocities = first.velocities._length != 0;
  const bool with_accelerations = first.accelerations._length != 0;
  t.points.resize(s.points._length);
  for (std::uint32_t i = 0; i < s.points._length; ++i) {
    const auto& p = s.points._buffer[i];
    const std::string at = "points[" + std::to_string(i) + "].";
    struct Field {
      const char* name;
      const trocar_v1_JointValues& seq;
      std::vector<double>& dst;
    };
    trajectory::TrajectoryPoint& q = t.points[i];
    const Field fields[] = {{"positions", p.positions, q.positions},
                            {"velocities", p.velocities, q.velocities},
                            {"accelerations", p.accelerations, q.accelerations}};
    for (const Field& f : fields) {
      if (auto r = check_sequence(f.seq, at + f.name, kMaxJoints)) return *r;
      const bool optional = &f.seq != &p.positions;
      if (f.seq._length != n && !(optional && f.seq._length == 0)) {
        return refuse(Reason::kSizeMismatch, at + f.name,
                      std::to_string(f.seq._length) + " values for " + std::to_string(n) +
                          " joint names" + (optional ? " (give none or one per joint)" : ""));
      }
    }
    if (p.accelerations._length != 0 && p.velocities._length == 0) {
      return refuse(Reason::kSizeMismatch, at + "accelerations", "given without velocities");
    }
    if ((p.velocities._length != 0) != with_velocities ||
        (p.accelerations._length != 0) != with_accelerations) {
      return refuse(
          Reason::kSizeMismatch,
          at + (((p.velocities._length != 0) != with_velocities) ? "velocities" : "accelerations"),
          "fields mixed: every point must give the same fields as points[0]");
    }
    for (const Field& f : fields) {
      const std::span<const double> v = values(f.seq);
      for (std::size_t j = 0; j < v.size(); ++j) {
        if (!std::isfinite(v[j])) {
          return refuse(Reason::kNonFinite, at + f.name + "[" + std::to_string(j) + "]",
                        base::format_value(v[j]));
        }
      }
      f.dst.assign(v.begin(), v.end());
    }
    if (auto r = check_time(p.time_from_start, at + "time_from_start")) return *r;
    q.time_from_start = static_cast<double>(p.time_from_start.sec) +
                        static_cast<double>(p.time_from_start.nanosec) * 1e-9;
  }
  return out;
}

Result<CommandRequest> from_sample(const CommandSample& s, const IncomingOptions& o) {
  if (auto r = check_arm(s.arm_id, o)) return *r;
  if (auto r = check_string(s.request_id, "request_id", true)) return *r;
  CommandRequest out;
  out.request_id = std::string(view(s.request_id));
  const std::int32_t kind = raw_enum(s.kind);
  if (kind < trocar_v1_COMMAND_ENABLE || kind > trocar_v1_COMMAND_SET_MODE) {
    return refuse(WireReason::kUnknownEnum, "kind", std::to_string(kind) + " is not a CommandKind");
  }
  out.kind = static_cast<CommandKind>(kind);
  // Checked whatever the kind: a value no version of v1 defines means a broken client.
  const std::optional<control::ControlMode> mode = to_control_mode(s.mode);
  if (!mode) {
    return refuse(WireReason::kUnknownEnum, "mode",
                  std::to_string(raw_enum(s.mode)) + " is not a ControlMode");
  }
  out.mode = *mode;
  return out;
}

// ----- outgoing -----------------------------------------------------------------------------

Reply rejected(std::string id, const Rejection& rejection, std::int64_t stamp_ns) {
  Reply r;
  r.id = std::move(id);
  r.outcome = Outcome::kRejected;
  r.reason_code = rejection.code;
  r.reason_text = rejection.text;
  r.stamp_realtime_ns = stamp_ns != 0 ? stamp_ns : clock_ns(CLOCK_REALTIME);
  return r;
}

namespace {

template <class S>
void fill_reply(std::string_view arm_id, const Reply& reply, S& out, char (&id)[kMaxIdLength + 1]) {
  set_or_throw(out.arm_id, arm_id, "arm_id");
  copy_truncated(id, reply.id);
  out.outcome = static_cast<trocar_v1_Outcome>(reply.outcome);
  out.reason_code = reply.reason_code;
  copy_truncated(out.reason_text, reply.reason_text);
  out.progress = reply.progress;
  out.stamp = to_time(reply.stamp_realtime_ns);
}

template <class S>
Result<Reply> read_reply(const S& s, const char (&id)[kMaxIdLength + 1], const char* id_field) {
  if (auto r = check_string(s.arm_id, "arm_id", true)) return *r;
  if (auto r = check_string(id, id_field, true)) return *r;
  if (auto r = check_string(s.reason_text, "reason_text", false)) return *r;
  const std::int32_t outcome = raw_enum(s.outcome);
  if (outcome < trocar_v1_OUTCOME_ACCEPTED || outcome > trocar_v1_OUTCOME_CANCELLED) {
    return refuse(WireReason::kUnknownEnum, "outcome",
                  std::to_string(outcome) + " is not an Outcome");
  }
  if (!std::isfinite(s.progress)) {
    return refuse(trajectory::Reason::kNonFinite, "progress", base::format_value(s.progress));
  }
  if (auto r = check_time(s.stamp, "stamp")) return *r;
  Reply out;
  out.id = std::string(view(id));
  out.outcome = static_cast<Outcome>(outcome);
  out.reason_code = s.reason_code;
  out.reason_text = std::string(view(s.reason_text));
  out.progress = s.progress;
  out.stamp_realtime_ns = to_ns(s.stamp);
  return out;
}

trocar_v1_LatencyStats to_idl(const LatencyInfo& l) noexcept {
  trocar_v1_LatencyStats out{};
  out.count = l.count;
  out.p50_ns = l.p50_ns;
  out.p99_ns = l.p99_ns;
  out.p999_ns = l.p999_ns;
  out.max_ns = l.max_ns;
  return out;
}
LatencyInfo from_idl(const trocar_v1_LatencyStats& l) noexcept {
  return LatencyInfo{l.count, l.p50_ns, l.p99_ns, l.p999_ns, l.max_ns};
}

}  // namespace

void to_sample(std::string_view arm_id, const Reply& reply, CommandReplySample& out) {
  fill_reply(arm_id, reply, out, out.request_id);
}

void to_sample(std::string_view arm_id, const Reply& reply, TrajectoryStatusSample& out) {
  fill_reply(arm_id, reply, out, out.trajectory_id);
}

void to_sample(std::string_view arm_id, const ArmState& state, ArmStatusSample& out) {
  set_or_throw(out.arm_id, arm_id, "arm_id");
  out.stamp = to_time(state.stamp_realtime_ns);
  out.state = static_cast<trocar_v1_SupervisorState>(state.state);
  out.mode = to_idl(state.mode);
  copy_truncated(out.active_trajectory_id, state.active_trajectory_id);
  const std::size_t faults = state.faults.size() < kMaxFaults ? state.faults.size() : kMaxFaults;
  resize_sequence(out.faults, static_cast<std::uint32_t>(faults));
  for (std::size_t i = 0; i < faults; ++i) {
    trocar_v1_Fault& f = out.faults._buffer[i];
    f.code = state.faults[i].code;
    copy_truncated(f.joint, state.faults[i].joint);
    copy_truncated(f.text, state.faults[i].text);
  }
  out.timing.period_ns = state.period_ns;
  out.timing.wakeup_latency = to_idl(state.wakeup_latency);
  out.timing.compute_time = to_idl(state.compute_time);
  out.timing.overruns = state.overruns;
  out.timing.wakeup_latency_lifetime = to_idl(state.wakeup_latency_lifetime);
  out.timing.compute_time_lifetime = to_idl(state.compute_time_lifetime);
  out.timing.window_ns = state.window_ns;
  out.counters = state.counters;
}

void to_sample(std::string_view arm_id, const TrajectoryRequest& request,
               JointTrajectorySample& out, std::int64_t realtime_minus_monotonic) {
  const trajectory::JointTrajectory& t = request.trajectory;
  if (t.joint_names.size() > kMaxJoints) {
    throw std::invalid_argument("joint_names: " + std::to_string(t.joint_names.size()) +
                                " names, at most " + std::to_string(kMaxJoints));
  }
  if (t.points.size() > kMaxPoints) {
    throw std::invalid_argument("points: " + std::to_string(t.points.size()) + " points, at most " +
                                std::to_string(kMaxPoints));
  }
  // Points own nested sequences; start from an empty sample so nothing leaks.
  dds_sample_free(&out, TopicTraits<JointTrajectorySample>::descriptor(), DDS_FREE_CONTENTS);
  std::memset(&out, 0, sizeof out);
  set_or_throw(out.arm_id, arm_id, "arm_id");
  set_or_throw(out.trajectory_id, request.trajectory_id, "trajectory_id");
  if (t.start_time_ns) {
    out.start = trocar_v1_START_AT;
    out.start_time = to_time(*t.start_time_ns + realtime_minus_monotonic);
  } else {
    out.start = trocar_v1_START_NOW;
  }
  resize_sequence(out.joint_names, static_cast<std::uint32_t>(t.joint_names.size()));
  for (std::size_t j = 0; j < t.joint_names.size(); ++j) {
    set_or_throw(out.joint_names._buffer[j], t.joint_names[j],
                 "joint_names[" + std::to_string(j) + "]");
  }
  resize_sequence(out.points, static_cast<std::uint32_t>(t.points.size()));
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const trajectory::TrajectoryPoint& p = t.points[i];
    for (const auto* v : {&p.positions, &p.velocities, &p.accelerations}) {
      if (v->size() > kMaxJoints) {
        throw std::invalid_argument("points[" + std::to_string(i) +
                                    "]: " + std::to_string(v->size()) + " values, at most " +
                                    std::to_string(kMaxJoints));
      }
    }
    trocar_v1_JointTrajectoryPoint& q = out.points._buffer[i];
    assign_sequence(q.positions, p.positions);
    assign_sequence(q.velocities, p.velocities);
    assign_sequence(q.accelerations, p.accelerations);
    // The IDL's Duration has int32 seconds (the daemon refuses non-positive times itself).
    if (!(p.time_from_start >= -2147483648.0 && p.time_from_start < 2147483648.0)) {
      throw std::invalid_argument("points[" + std::to_string(i) +
                                  "].time_from_start: " + std::to_string(p.time_from_start) +
                                  " s is outside the IDL's range [-2^31, 2^31) s");
    }
    q.time_from_start = to_duration_sample(p.time_from_start);
  }
}

void to_sample(std::string_view arm_id, const CommandRequest& request, CommandSample& out) {
  set_or_throw(out.arm_id, arm_id, "arm_id");
  set_or_throw(out.request_id, request.request_id, "request_id");
  out.kind = static_cast<trocar_v1_CommandKind>(request.kind);
  out.mode = to_idl(request.mode);
}

Result<Reply> from_sample(const CommandReplySample& s) {
  return read_reply(s, s.request_id, "request_id");
}

Result<Reply> from_sample(const TrajectoryStatusSample& s) {
  return read_reply(s, s.trajectory_id, "trajectory_id");
}

Result<ArmState> from_sample(const ArmStatusSample& s) {
  if (auto r = check_string(s.arm_id, "arm_id", true)) return *r;
  if (auto r = check_string(s.active_trajectory_id, "active_trajectory_id", false)) return *r;
  if (auto r = check_time(s.stamp, "stamp")) return *r;
  ArmState out;
  const std::int32_t state = raw_enum(s.state);
  if (state < trocar_v1_STATE_DISABLED || state > trocar_v1_STATE_ESTOP) {
    return refuse(WireReason::kUnknownEnum, "state",
                  std::to_string(state) + " is not a SupervisorState");
  }
  out.state = static_cast<SupervisorState>(state);
  const std::optional<control::ControlMode> mode = to_control_mode(s.mode);
  if (!mode) {
    return refuse(WireReason::kUnknownEnum, "mode",
                  std::to_string(raw_enum(s.mode)) + " is not a ControlMode");
  }
  out.mode = *mode;
  out.stamp_realtime_ns = to_ns(s.stamp);
  out.active_trajectory_id = std::string(view(s.active_trajectory_id));
  if (auto r = check_sequence(s.faults, "faults", kMaxFaults)) return *r;
  for (std::uint32_t i = 0; i < s.faults._length; ++i) {
    const trocar_v1_Fault& f = s.faults._buffer[i];
    const std::string at = "faults[" + std::to_string(i) + "].";
    if (auto r = check_string(f.joint, at + "joint", false)) return *r;
    if (auto r = check_string(f.text, at + "text", false)) return *r;
    out.faults.push_back(FaultInfo{f.code, std::string(view(f.joint)), std::string(view(f.text))});
  }
  out.period_ns = s.timing.period_ns;
  out.wakeup_latency = from_idl(s.timing.wakeup_latency);
  out.compute_time = from_idl(s.timing.compute_time);
  out.overruns = s.timing.overruns;
  if (s.timing.window_ns < 0) {
    return refuse(WireReason::kBadTime, "timing.window_ns",
                  std::to_string(s.timing.window_ns) + " is negative (a window's length)");
  }
  out.wakeup_latency_lifetime = from_idl(s.timing.wakeup_latency_lifetime);
  out.compute_time_lifetime = from_idl(s.timing.compute_time_lifetime);
  out.window_ns = s.timing.window_ns;
  out.counters = s.counters;
  return out;
}

}  // namespace trocar::dds

// ---------------------------------------------------------------------------------------------
// Streaming

namespace trocar::dds {
namespace {

template <class Seq>
std::optional<Rejection> read_names(const Seq& seq, const char* field,
                                    std::vector<std::string>& out) {
  if (auto r = check_sequence(seq, field, kMaxJoints)) return r;
  out.clear();
  out.reserve(seq._length);
  for (std::uint32_t j = 0; j < seq._length; ++j) {
    const std::string at = std::string(field) + "[" + std::to_string(j) + "]";
    if (auto r = check_string(seq._buffer[j], at, true)) return r;
    out.emplace_back(view(seq._buffer[j]));
  }
  return std::nullopt;
}

template <class Seq>
std::optional<Rejection> read_values(const Seq& seq, const char* field, std::vector<double>& out) {
  if (auto r = check_sequence(seq, field, kMaxJoints)) return r;
  const std::span<const double> v = values(seq);
  out.assign(v.begin(), v.end());
  return std::nullopt;
}

}  // namespace

Result<stream::StreamInput> from_sample(const JointServoSample& s, stream::StreamKind kind,
                                        const IncomingOptions& o) {
  if (auto r = check_arm(s.arm_id, o)) return *r;
  if (auto r = check_string(s.console_id, "console_id", true)) return *r;
  if (auto r = check_time(s.stamp, "stamp")) return *r;
  if (s.stamp.sec < 0) {
    return refuse(WireReason::kBadTime, "stamp",
                  "negative (" + std::to_string(s.stamp.sec) + " s)");
  }
  stream::StreamInput in;
  in.console_id = std::string(view(s.console_id));
  in.kind = kind;
  in.sequence = s.sequence_number;
  in.stamp_ns = to_ns(s.stamp) - o.realtime_minus_monotonic_ns;
  in.received_ns = o.now_monotonic_ns != 0 ? o.now_monotonic_ns : clock_ns(CLOCK_MONOTONIC);
  if (auto r = read_names(s.name, "name", in.names)) return *r;
  if (auto r = read_values(s.position, "position", in.position)) return *r;
  if (auto r = read_values(s.velocity, "velocity", in.velocity)) return *r;
  if (auto r = read_values(s.effort, "effort", in.effort)) return *r;
  return in;
}

Result<MoveRequest> from_sample(const JointMoveSample& s, const IncomingOptions& o) {
  using trajectory::Reason;
  if (auto r = check_arm(s.arm_id, o)) return *r;
  if (auto r = check_string(s.move_id, "move_id", true)) return *r;
  MoveRequest out;
  out.move_id = std::string(view(s.move_id));
  if (auto r = read_names(s.name, "name", out.goal.joint_names)) return *r;
  if (out.goal.joint_names.empty()) return refuse(Reason::kNoJoints, "name", "empty");
  if (auto r = read_values(s.position, "position", out.goal.positions)) return *r;
  if (out.goal.positions.size() != out.goal.joint_names.size()) {
    return refuse(Reason::kSizeMismatch, "position",
                  std::to_string(out.goal.positions.size()) + " values for " +
                      std::to_string(out.goal.joint_names.size()) + " names");
  }
  for (std::size_t c = 0; c < out.goal.positions.size(); ++c) {
    if (!std::isfinite(out.goal.positions[c])) {
      return refuse(Reason::kNonFinite, "position[" + std::to_string(c) + "]",
                    base::format_value(out.goal.positions[c]));
    }
  }
  return out;
}

void to_sample(std::string_view arm_id, const StreamState& st, StreamStatusSample& out) {
  set_or_throw(out.arm_id, arm_id, "arm_id");
  out.stamp = to_time(st.stamp_realtime_ns);
  out.state = !st.active                              ? trocar_v1_STREAM_IDLE
              : st.kind == stream::StreamKind::kServo ? trocar_v1_STREAM_SERVO
                                                      : trocar_v1_STREAM_INTERPOLATE;
  copy_truncated(out.owner, st.owner);
  out.applied_sequence_number = st.applied_sequence;
  out.interpolate_delay_ns = st.interpolate_delay_ns;
  out.samples_received = st.received;
  out.samples_accepted = st.accepted;
  out.samples_refused = st.refused;
  out.samples_skipped = st.skipped;
  out.streams_started = st.started;
  out.streams_ended = st.ended;
  out.deadline_holds = st.deadline_holds;
  copy_truncated(out.last_console, st.last_console);
  out.last_sequence_number = st.last_sequence;
  out.reason_code = st.reason_code;
  copy_truncated(out.reason_text, st.reason_text);
}

Result<StreamState> from_sample(const StreamStatusSample& s) {
  if (auto r = check_string(s.arm_id, "arm_id", true)) return *r;
  if (auto r = check_string(s.owner, "owner", false)) return *r;
  if (auto r = check_string(s.last_console, "last_console", false)) return *r;
  if (auto r = check_string(s.reason_text, "reason_text", false)) return *r;
  if (auto r = check_time(s.stamp, "stamp")) return *r;
  const std::int32_t state = raw_enum(s.state);
  if (state < trocar_v1_STREAM_IDLE || state > trocar_v1_STREAM_INTERPOLATE) {
    return refuse(WireReason::kUnknownEnum, "state",
                  std::to_string(state) + " is not a StreamState");
  }
  StreamState st;
  st.stamp_realtime_ns = to_ns(s.stamp);
  st.active = state != trocar_v1_STREAM_IDLE;
  st.kind = state == trocar_v1_STREAM_INTERPOLATE ? stream::StreamKind::kInterpolate
                                                  : stream::StreamKind::kServo;
  st.owner = std::string(view(s.owner));
  st.applied_sequence = s.applied_sequence_number;
  st.interpolate_delay_ns = s.interpolate_delay_ns;
  st.received = s.samples_received;
  st.accepted = s.samples_accepted;
  st.refused = s.samples_refused;
  st.skipped = s.samples_skipped;
  st.started = s.streams_started;
  st.ended = s.streams_ended;
  st.deadline_holds = s.deadline_holds;
  st.last_console = std::string(view(s.last_console));
  st.last_sequence = s.last_sequence_number;
  st.reason_code = s.reason_code;
  st.reason_text = std::string(view(s.reason_text));
  return st;
}

void to_sample(std::string_view arm_id, const stream::StreamInput& in,
               std::int64_t stamp_realtime_ns, JointServoSample& out) {
  set_or_throw(out.arm_id, arm_id, "arm_id");
  set_or_throw(out.console_id, in.console_id, "console_id");
  out.sequence_number = in.sequence;
  out.stamp = to_time(stamp_realtime_ns);
  auto bounded = [](std::size_t n, const char* field) {
    if (n > kMaxJoints) {
      throw std::invalid_argument(std::string(field) + ": " + std::to_string(n) +
                                  " values, the bound is " + std::to_string(kMaxJoints));
    }
    return static_cast<std::uint32_t>(n);
  };
  resize_sequence(out.name, bounded(in.names.size(), "name"));
  for (std::size_t j = 0; j < in.names.size(); ++j) {
    set_or_throw(out.name._buffer[j], in.names[j], "name[" + std::to_string(j) + "]");
  }
  (void)bounded(in.position.size(), "position");
  (void)bounded(in.velocity.size(), "velocity");
  (void)bounded(in.effort.size(), "effort");
  assign_sequence(out.position, in.position);
  assign_sequence(out.velocity, in.velocity);
  assign_sequence(out.effort, in.effort);
}

void to_sample(std::string_view arm_id, const MoveRequest& request, JointMoveSample& out) {
  set_or_throw(out.arm_id, arm_id, "arm_id");
  set_or_throw(out.move_id, request.move_id, "move_id");
  const auto& names = request.goal.joint_names;
  if (names.size() > kMaxJoints || request.goal.positions.size() > kMaxJoints) {
    throw std::invalid_argument("name: more than " + std::to_string(kMaxJoints) + " joints");
  }
  resize_sequence(out.name, static_cast<std::uint32_t>(names.size()));
  for (std::size_t j = 0; j < names.size(); ++j) {
    set_or_throw(out.name._buffer[j], names[j], "name[" + std::to_string(j) + "]");
  }
  assign_sequence(out.position, request.goal.positions);
}

}  // namespace trocar::dds

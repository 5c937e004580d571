// Fuzz target: conversion of DDS samples (trocar::dds::from_sample) — the generated C structs of
// idl/trocar.idl, filled field by field from the input the way a broken or hostile peer could
// fill them: strings unterminated or with control bytes, sequence lengths beyond their bounds or
// buffers, enums outside their enumerators, nanoseconds ≥ 1e9, non-finite values.
//
// Buffers are always valid for the elements the converter may legitimately read: a sequence
// with _length ≤ its IDL bound has _length elements; a longer one has bound + 1 elements (the
// converter must refuse it before reading them, and ASan reports if it does not). A _buffer of
// nullptr with _length > 0 is also produced. (Cyclone's deserializer already enforces bounds; the
// converter must not depend on it.)
//
// Invariants (abort on violation):
// 1. Incoming samples (JointTrajectory, Command): a refusal has a reason code and a text that
//    starts with the reason's stable name; an accepted request is well formed (strings
//    non-empty and printable, sizes within the IDL bounds and consistent with the joint names,
//    one set of fields for every point, every value and time finite, START_AT ⇔ a start time).
// 2. Round trip: the client-side to_sample() of an accepted request does not throw, and
//    from_sample() of its result is accepted and equal (values bit-identical, times to 1 ns).
// 3. The accepted trajectory goes through trajectory validation without crashing.
// 4. Client-side samples (CommandReply, TrajectoryStatus, ArmStatus): refusal or well-formed
//    result, and a reply round-trips through to_sample()/from_sample().
// 5. to_duration_sample(t) (client side) gives nanosec < 1e9 and sec + nanosec·1e-9 ≈ t; open
//    finding F5: t outside the int32 seconds range (or NaN) is undefined behaviour.

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::fuzz {
namespace {

using dds::CommandSample;
using dds::JointTrajectorySample;

constexpr std::int64_t kNow = 1'765'000'000'000'000'000;  // fixed CLOCK_REALTIME "now" [ns]
constexpr std::int64_t kRealtimeMinusMonotonic = 1'764'000'000'000'000'000;

/// Owns every buffer a fuzzed sample points into.
struct Arena {
  std::vector<std::vector<double>> values;
  std::vector<std::vector<trocar_v1_JointName>> names;
  std::vector<std::vector<trocar_v1_JointTrajectoryPoint>> points;
  std::vector<std::vector<trocar_v1_Fault>> faults;
};

template <std::size_t N>
void fill_string(FuzzedDataProvider& in, char (&dst)[N], const char* typical) {
  std::memset(dst, 0, N);
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: {  // raw bytes over the whole array: maybe unterminated, maybe control characters
      const std::string raw = in.ConsumeBytesAsString(N);
      std::memcpy(dst, raw.data(), raw.size());
      break;
    }
    case 1: {  // printable text of any length up to the bound
      const std::string text = in.ConsumeRandomLengthString(N - 1);
      std::memcpy(dst, text.data(), text.size());
      break;
    }
    case 2:  // empty
      break;
    default:
      std::memcpy(dst, typical, std::strlen(typical));
      break;
  }
}

/// A length: mostly small, sometimes the bound, the bound + 1 or anything.
std::uint32_t fuzz_length(FuzzedDataProvider& in, std::uint32_t typical_max, std::uint32_t bound) {
  switch (in.ConsumeIntegralInRange<int>(0, 15)) {
    case 0:
      return bound;
    case 1:
      return bound + 1;
    case 2:
      return in.ConsumeIntegral<std::uint32_t>();
    default:
      return in.ConsumeIntegralInRange<std::uint32_t>(0, typical_max);
  }
}

template <class Seq, class T>
void fill_sequence(FuzzedDataProvider& in, Seq& seq, std::vector<std::vector<T>>& store,
                   std::uint32_t length, std::uint32_t bound) {
  seq._length = length;
  seq._maximum = in.ConsumeBool() ? length : in.ConsumeIntegral<std::uint32_t>();
  seq._release = false;
  if (length > 0 && in.ConsumeIntegralInRange<int>(0, 31) == 0) {
    seq._buffer = nullptr;
    return;
  }
  const std::size_t elements = length <= bound ? length : bound + 1;
  store.emplace_back(elements);
  seq._buffer = elements == 0 ? nullptr : store.back().data();
}

/// Stores any int32 into a C enum field of the sample as its bytes: a value outside the
/// enumerators is what the wire can carry, but loading it as the C++ enum type would be undefined
/// behaviour (UBSan: -fsanitize=enum), so it is never read as one here — nor, by contract, by
/// the converter.
template <class E>
void fuzz_enum(FuzzedDataProvider& in, E& field, std::int32_t enumerators) {
  const std::int32_t raw = in.ConsumeIntegralInRange<int>(0, 15) == 0
                               ? in.ConsumeIntegral<std::int32_t>()
                               : in.ConsumeIntegralInRange<std::int32_t>(0, enumerators);
  static_assert(sizeof field == sizeof raw);
  std::memcpy(&field, &raw, sizeof field);
}

template <class T>
void fill_time(FuzzedDataProvider& in, T& t, std::int32_t typical_sec) {
  if (in.ConsumeIntegralInRange<int>(0, 7) == 0) {
    t.sec = in.ConsumeIntegral<std::int32_t>();
    t.nanosec = in.ConsumeIntegral<std::uint32_t>();
  } else {
    t.sec = typical_sec + in.ConsumeIntegralInRange<std::int32_t>(-3, 3);
    t.nanosec = in.ConsumeIntegralInRange<std::uint32_t>(0, 999'999'999);
  }
}

void fill_values(FuzzedDataProvider& in, trocar_v1_JointValues& seq, Arena& a, std::uint32_t n) {
  fill_sequence(in, seq, a.values, n, dds::kMaxJoints);
  if (seq._buffer == nullptr) return;
  const std::size_t elements = std::min<std::size_t>(n, dds::kMaxJoints + 1);
  for (std::size_t i = 0; i < elements; ++i) seq._buffer[i] = fuzz_double(in);
}

JointTrajectorySample fuzz_trajectory_sample(FuzzedDataProvider& in, Arena& a) {
  JointTrajectorySample s;
  std::memset(&s, 0, sizeof s);
  fill_string(in, s.arm_id, "arm0");
  fill_string(in, s.trajectory_id, "t-1");
  fuzz_enum(in, s.start, 1);
  fill_time(in, s.start_time, static_cast<std::int32_t>(kNow / 1'000'000'000));
  const std::uint32_t n = fuzz_length(in, 4, dds::kMaxJoints);
  fill_sequence(in, s.joint_names, a.names, n, dds::kMaxJoints);
  if (s.joint_names._buffer != nullptr) {
    const std::size_t elements = std::min<std::size_t>(n, dds::kMaxJoints + 1);
    static const char* const kNames[] = {"j0", "j1", "j2", "joint_10", "joint_11"};
    for (std::size_t j = 0; j < elements; ++j) {
      fill_string(in, s.joint_names._buffer[j], kNames[j % 5]);
    }
  }
  const std::uint32_t points = fuzz_length(in, 6, dds::kMaxPoints);
  fill_sequence(in, s.points, a.points, points, dds::kMaxPoints);
  if (s.points._buffer != nullptr) {
    const std::size_t elements = std::min<std::size_t>(points, dds::kMaxPoints + 1);
    const bool with_v = in.ConsumeBool();
    const bool with_a = with_v && in.ConsumeBool();
    for (std::size_t i = 0; i < elements && in.remaining_bytes() > 0; ++i) {
      trocar_v1_JointTrajectoryPoint& p = s.points._buffer[i];
      const bool odd = in.ConsumeIntegralInRange<int>(0, 15) == 0;  // sizes of its own
      fill_values(in, p.positions, a, odd ? fuzz_length(in, 5, dds::kMaxJoints) : n);
      fill_values(in, p.velocities, a,
                  odd ? fuzz_length(in, 5, dds::kMaxJoints) : (with_v ? n : 0));
      fill_values(in, p.accelerations, a,
                  odd ? fuzz_length(in, 5, dds::kMaxJoints) : (with_a ? n : 0));
      fill_time(in, p.time_from_start, static_cast<std::int32_t>(i + 1));
    }
  }
  return s;
}

bool printable(const std::string& s, std::size_t bound) {
  if (s.empty() || s.size() > bound) return false;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) return false;
  }
  return true;
}

void check_refusal(const dds::Rejection& r) {
  TROCAR_FUZZ_CHECK(r.code != 0 && !r.text.empty(), "refusal without code or text");
  const std::string name = r.code >= 100
                               ? dds::to_string(static_cast<dds::WireReason>(r.code))
                               : trajectory::to_string(static_cast<trajectory::Reason>(r.code));
  TROCAR_FUZZ_CHECK(r.text.rfind(name + ": ", 0) == 0,
                    "refusal text '" + r.text + "' does not start with '" + name + "'");
}

void check_trajectory_request(const JointTrajectorySample& s, const dds::TrajectoryRequest& r) {
  const trajectory::JointTrajectory& t = r.trajectory;
  TROCAR_FUZZ_CHECK(printable(r.trajectory_id, dds::kMaxIdLength), "bad trajectory_id accepted");
  TROCAR_FUZZ_CHECK(!t.joint_names.empty() && t.joint_names.size() <= dds::kMaxJoints,
                    "joint count " + std::to_string(t.joint_names.size()) + " accepted");
  for (const auto& name : t.joint_names) {
    TROCAR_FUZZ_CHECK(printable(name, dds::kMaxNameLength), "bad joint name accepted");
  }
  const std::size_t n = t.joint_names.size();
  TROCAR_FUZZ_CHECK(!t.points.empty() && t.points.size() <= dds::kMaxPoints &&
                        t.points.size() == s.points._length,
                    "point count " + std::to_string(t.points.size()) + " accepted");
  const bool has_v = !t.points[0].velocities.empty();
  const bool has_a = !t.points[0].accelerations.empty();
  TROCAR_FUZZ_CHECK(!has_a || has_v, "accelerations without velocities accepted");
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const auto& p = t.points[i];
    TROCAR_FUZZ_CHECK(p.positions.size() == n && p.velocities.size() == (has_v ? n : 0) &&
                          p.accelerations.size() == (has_a ? n : 0),
                      "inconsistent sizes accepted at point " + std::to_string(i));
    for (const auto* v : {&p.positions, &p.velocities, &p.accelerations}) {
      for (double x : *v) TROCAR_FUZZ_CHECK(std::isfinite(x), "non-finite value accepted");
    }
    const auto& w = s.points._buffer[i].time_from_start;
    TROCAR_FUZZ_CHECK(
        w.nanosec < 1'000'000'000U && std::isfinite(p.time_from_start) &&
            p.time_from_start == static_cast<double>(w.sec) + static_cast<double>(w.nanosec) * 1e-9,
        "time_from_start " + num(p.time_from_start) + " accepted");
  }
  std::int32_t start = 0;
  std::memcpy(&start, &s.start, sizeof start);
  TROCAR_FUZZ_CHECK(t.start_time_ns.has_value() == (start == trocar_v1_START_AT),
                    "start kind and start time disagree");
}

/// The int32 seconds of the IDL's Duration hold t (F5, fixed: out of range it saturates).
bool duration_in_range(double t) {
  return std::isfinite(t) && std::floor(t) >= -2147483648.0 && std::floor(t) <= 2147483647.0 &&
         std::floor(t + 5e-10) <= 2147483647.0;
}

void check_duration(double t) {
  const trocar_v1_Duration d = dds::to_duration_sample(t);  // never UB (UBSan would stop here)
  TROCAR_FUZZ_CHECK(d.nanosec < 1'000'000'000U, "Duration nanosec " + std::to_string(d.nanosec));
  if (!duration_in_range(t)) {
    // F5 fix: NaN maps to 0, beyond the range to the nearest representable end.
    const bool ok = std::isnan(t) ? (d.sec == 0 && d.nanosec == 0)
                    : t > 0       ? d.sec == 2147483647
                                  : d.sec == -2147483647 - 1;
    TROCAR_FUZZ_CHECK(
        ok, "to_duration_sample(" + num(t) + ") did not saturate: sec " + std::to_string(d.sec));
    return;
  }
  const double back = static_cast<double>(d.sec) + static_cast<double>(d.nanosec) * 1e-9;
  TROCAR_FUZZ_CHECK(std::abs(back - t) <= 1e-9 + 4.0 * std::abs(t) * 2.2e-16,
                    "to_duration_sample(" + num(t) + ") = " + num(back));
}

void round_trip_trajectory(const dds::TrajectoryRequest& r, const dds::IncomingOptions& o) {
  for (const auto& p : r.trajectory.points) check_duration(p.time_from_start);
  JointTrajectorySample out;
  std::memset(&out, 0, sizeof out);
  try {
    dds::to_sample(o.arm_id, r, out, o.realtime_minus_monotonic_ns);
  } catch (const std::exception& e) {
    dds_sample_free(&out, dds::TopicTraits<JointTrajectorySample>::descriptor(), DDS_FREE_CONTENTS);
    TROCAR_FUZZ_CHECK(false, std::string("to_sample() of an accepted request threw: ") + e.what());
  }
  auto back = dds::from_sample(out, o);
  dds_sample_free(&out, dds::TopicTraits<JointTrajectorySample>::descriptor(), DDS_FREE_CONTENTS);
  TROCAR_FUZZ_CHECK(back.ok(), "round trip refused: " + (back.ok() ? "" : back.rejection().text));
  const auto& a = r.trajectory;
  const auto& b = back.value().trajectory;
  TROCAR_FUZZ_CHECK(back.value().trajectory_id == r.trajectory_id &&
                        a.joint_names == b.joint_names && a.points.size() == b.points.size() &&
                        a.start_time_ns == b.start_time_ns,
                    "round trip changed the trajectory");
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const auto& p = a.points[i];
    const auto& q = b.points[i];
    const auto same = [](const std::vector<double>& x, const std::vector<double>& y) {
      if (x.size() != y.size()) return false;
      for (std::size_t k = 0; k < x.size(); ++k) {
        if (!same_bits(x[k], y[k])) return false;
      }
      return true;
    };
    TROCAR_FUZZ_CHECK(same(p.positions, q.positions) && same(p.velocities, q.velocities) &&
                          same(p.accelerations, q.accelerations),
                      "round trip changed values at point " + std::to_string(i));
    const double tol = 1e-9 + 4.0 * std::abs(p.time_from_start) * 2.2e-16;
    TROCAR_FUZZ_CHECK(std::abs(p.time_from_start - q.time_from_start) <= tol,
                      "round trip changed time_from_start " + num(p.time_from_start) + " to " +
                          num(q.time_from_start));
  }
}

void fuzz_trajectory(FuzzedDataProvider& in) {
  Arena arena;
  const JointTrajectorySample s = fuzz_trajectory_sample(in, arena);
  dds::IncomingOptions o;
  o.arm_id = "arm0";
  o.realtime_minus_monotonic_ns = kRealtimeMinusMonotonic;
  o.now_realtime_ns = kNow;
  auto r = dds::from_sample(s, o);
  if (!r.ok()) {
    check_refusal(r.rejection());
    return;
  }
  check_trajectory_request(s, r.value());
  round_trip_trajectory(r.value(), o);
  // Invariant 3: what the daemon does next.
  trajectory::TrajectoryLimits limits;
  for (const char* name : {"j0", "j1", "j2"}) {
    trajectory::JointLimits j;
    j.name = name;
    limits.joints.push_back(j);
  }
  limits.max_points = dds::kMaxPoints;
  static_cast<void>(trajectory::validate(r.value().trajectory, limits));
}

void fuzz_command(FuzzedDataProvider& in) {
  CommandSample s;
  std::memset(&s, 0, sizeof s);
  fill_string(in, s.arm_id, "arm0");
  fill_string(in, s.request_id, "c-1");
  fuzz_enum(in, s.kind, 7);
  fuzz_enum(in, s.mode, 3);
  dds::IncomingOptions o;
  o.arm_id = "arm0";
  auto r = dds::from_sample(s, o);
  if (!r.ok()) {
    check_refusal(r.rejection());
    return;
  }
  TROCAR_FUZZ_CHECK(printable(r.value().request_id, dds::kMaxIdLength), "bad request_id accepted");
  TROCAR_FUZZ_CHECK(
      static_cast<int>(r.value().kind) <= static_cast<int>(dds::CommandKind::kSetMode),
      "bad command kind accepted");
  CommandSample out;
  std::memset(&out, 0, sizeof out);
  dds::to_sample(o.arm_id, r.value(), out);
  auto back = dds::from_sample(out, o);
  TROCAR_FUZZ_CHECK(back.ok() && back.value().request_id == r.value().request_id &&
                        back.value().kind == r.value().kind && back.value().mode == r.value().mode,
                    "command round trip");
}

template <class S>
void fuzz_reply(FuzzedDataProvider& in, char (S::*id)[dds::kMaxIdLength + 1]) {
  S s;
  std::memset(&s, 0, sizeof s);
  fill_string(in, s.arm_id, "arm0");
  fill_string(in, s.*id, "t-1");
  fuzz_enum(in, s.outcome, 6);
  s.reason_code = in.ConsumeIntegral<std::uint16_t>();
  fill_string(in, s.reason_text, "velocity_limit: points[1]");
  s.progress = fuzz_double(in);
  fill_time(in, s.stamp, static_cast<std::int32_t>(kNow / 1'000'000'000));
  auto r = dds::from_sample(s);
  if (!r.ok()) {
    check_refusal(r.rejection());
    return;
  }
  const dds::Reply& reply = r.value();
  TROCAR_FUZZ_CHECK(printable(reply.id, dds::kMaxIdLength) &&
                        reply.reason_text.size() <= dds::kMaxTextLength &&
                        std::isfinite(reply.progress),
                    "bad reply accepted");
  S out;
  std::memset(&out, 0, sizeof out);
  dds::to_sample("arm0", reply, out);
  auto back = dds::from_sample(out);
  TROCAR_FUZZ_CHECK(back.ok() && back.value().id == reply.id &&
                        back.value().outcome == reply.outcome &&
                        back.value().reason_code == reply.reason_code &&
                        back.value().reason_text == reply.reason_text &&
                        same_bits(back.value().progress, reply.progress) &&
                        back.value().stamp_realtime_ns == reply.stamp_realtime_ns,
                    "reply round trip");
}

void fuzz_arm_status(FuzzedDataProvider& in) {
  Arena arena;
  dds::ArmStatusSample s;
  std::memset(&s, 0, sizeof s);
  fill_string(in, s.arm_id, "arm0");
  fill_time(in, s.stamp, static_cast<std::int32_t>(kNow / 1'000'000'000));
  fuzz_enum(in, s.state, 6);
  fuzz_enum(in, s.mode, 3);
  fill_string(in, s.active_trajectory_id, "t-1");
  const std::uint32_t n = fuzz_length(in, 3, dds::kMaxFaults);
  fill_sequence(in, s.faults, arena.faults, n, dds::kMaxFaults);
  if (s.faults._buffer != nullptr) {
    const std::size_t elements = std::min<std::size_t>(n, dds::kMaxFaults + 1);
    for (std::size_t i = 0; i < elements; ++i) {
      s.faults._buffer[i].code = in.ConsumeIntegral<std::uint32_t>();
      fill_string(in, s.faults._buffer[i].joint, "joint_10");
      fill_string(in, s.faults._buffer[i].text, "following_error");
    }
  }
  s.timing.period_ns = in.ConsumeIntegral<std::int64_t>();
  s.timing.overruns = in.ConsumeIntegral<std::uint64_t>();
  auto r = dds::from_sample(s);
  if (!r.ok()) {
    check_refusal(r.rejection());
    return;
  }
  TROCAR_FUZZ_CHECK(
      r.value().faults.size() == s.faults._length && r.value().faults.size() <= dds::kMaxFaults,
      "fault count accepted");
  for (const auto& f : r.value().faults) {
    TROCAR_FUZZ_CHECK(f.joint.size() <= dds::kMaxNameLength && f.text.size() <= dds::kMaxTextLength,
                      "overlong fault strings accepted");
  }
}

void run(FuzzedDataProvider& in);

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using trocar::fuzz::KnownFinding;
  FuzzedDataProvider in(data, size);
  try {
    trocar::fuzz::run(in);
  } catch (const KnownFinding&) {
    // An allowed open finding.
  }
  return 0;
}

namespace trocar::fuzz {
namespace {
void run(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange<int>(0, 6)) {
    case 0:
    case 1:
      fuzz_trajectory(in);
      break;
    case 2:
      fuzz_command(in);
      break;
    case 3:
      fuzz_reply<trocar::dds::CommandReplySample>(in, &trocar::dds::CommandReplySample::request_id);
      break;
    case 4:
      fuzz_reply<trocar::dds::TrajectoryStatusSample>(
          in, &trocar::dds::TrajectoryStatusSample::trajectory_id);
      break;
    case 5:
      fuzz_arm_status(in);
      break;
    default:  // the client-side time conversion alone, over the whole double range
      check_duration(fuzz_double(in, 3e9));
      break;
  }
}
}  // namespace
}  // namespace trocar::fuzz

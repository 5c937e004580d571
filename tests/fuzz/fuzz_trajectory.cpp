// Fuzz target: trajectory validation and the non-RT → RT trajectory handoff.
//
// Input: a byte stream decoded into a sequence of operations on a TrajectoryManager — submit a
// decoded JointTrajectory (names, points, fields, times, tolerances, start), advance the RT side,
// cancel, reset, abort, poll — for one of a few joint-limit configurations.
//
// Invariants (abort on violation):
// 1. validate()/prepare() of every decoded trajectory either refuses it with a reason and a text,
//    or accepts it; an accepted plan is finite and within the soft position, velocity and
//    acceleration limits everywhere along its spline (sampled densely, 129 points per segment),
//    passes through the given positions at the given times, and so does the stitch from the start
//    state when one was given (positions may start outside and move back in).
// 2. validate() and TrajectoryManager::submit() agree on accept/refuse for an immediate start.
// 3. A refused submit changes nothing: a twin manager that never saw it produces bit-identical
//    desired states and the same outcome sequence from then on, no outcome is queued for it, and
//    the published desired snapshot is unchanged.
// 4. Every desired state the RT side writes is finite, with |v| and |a| within the limits.
// 5. Every accepted trajectory gets exactly one outcome (after a final cancel_all()).
//
// Open findings (tests/fuzz/README.md) are checked too, reported as F1/F2 (TROCAR_FUZZ_ALLOW):
// F1: the hold ramp after an accepted trajectory's last point stays inside the soft limits.
// F2: an accepted plan (and its stitch) has finite coefficients.

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/trajectory/manager.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::fuzz {
namespace {

using trajectory::JointLimits;
using trajectory::JointState;
using trajectory::JointTrajectory;
using trajectory::Outcome;
using trajectory::Plan;
using trajectory::Reason;
using trajectory::Segment;
using trajectory::TrajectoryLimits;
using trajectory::TrajectoryPoint;

TrajectoryLimits limits_variant(std::uint8_t which) {
  TrajectoryLimits l;
  switch (which % 3) {
    case 0:  // tests/trajectory/test_limits.hpp: ±1 rad, 2 rad/s, 20 rad/s²
      for (const char* name : {"j0", "j1", "j2"}) {
        JointLimits j;
        j.name = name;
        l.joints.push_back(j);
      }
      l.max_points = 16;
      break;
    case 1: {  // asymmetric, slow, no tolerance checks on j1
      JointLimits a;
      a.name = "shoulder";
      a.min_position = -0.5;
      a.max_position = 2.0;
      a.max_velocity = 1.5;
      a.max_acceleration = 5.0;
      JointLimits b;
      b.name = "insertion";
      b.min_position = 0.0;
      b.max_position = 0.25;
      b.max_velocity = 0.1;
      b.max_acceleration = 1.0;
      b.path_tolerance = 0.0;
      b.goal_tolerance = 0.0;
      l.joints = {a, b};
      l.max_points = 8;
      l.goal_time_tolerance = 0.0;
      l.submission_slots = 2;
      break;
    }
    default: {  // one joint, many points
      JointLimits j;
      j.name = "wrist";
      j.min_position = -3.0;
      j.max_position = 3.0;
      j.max_velocity = 6.0;
      j.max_acceleration = 60.0;
      l.joints = {j};
      l.max_points = 64;
      l.submission_slots = 3;
      break;
    }
  }
  return l;
}

std::string joint_name(FuzzedDataProvider& in, const TrajectoryLimits& l) {
  const auto k = in.ConsumeIntegralInRange<std::size_t>(0, l.joints.size() + 1);
  if (k < l.joints.size()) return l.joints[k].name;
  return k == l.joints.size() ? "unknown" : "";
}

JointTrajectory decode_trajectory(FuzzedDataProvider& in, const TrajectoryLimits& l,
                                  std::int64_t now_ns) {
  JointTrajectory t;
  const std::uint8_t shape = in.ConsumeIntegral<std::uint8_t>();
  const std::size_t m = in.ConsumeIntegralInRange<std::size_t>(0, l.joints.size() + 1);
  // Mostly distinct known names in a fuzz-chosen order; sometimes anything.
  if (shape & 0x80) {
    for (std::size_t c = 0; c < m; ++c) t.joint_names.push_back(joint_name(in, l));
  } else {
    std::vector<std::string> names;
    for (const auto& j : l.joints) names.push_back(j.name);
    for (std::size_t c = 0; c < m && !names.empty(); ++c) {
      const auto k = in.ConsumeIntegralInRange<std::size_t>(0, names.size() - 1);
      t.joint_names.push_back(names[k]);
      names.erase(names.begin() + static_cast<std::ptrdiff_t>(k));
    }
  }
  const std::size_t n = in.ConsumeIntegralInRange<std::size_t>(0, l.max_points + 1);
  const bool has_v = (shape & 0x01) != 0;
  const bool has_a = has_v && (shape & 0x02) != 0;
  const bool mixed = (shape & 0x04) != 0;     // per-point field presence and sizes
  const bool raw_time = (shape & 0x08) != 0;  // time steps from the whole double range
  const double pscale = [&] {
    double s = 0.0;
    for (const auto& j : l.joints)
      s = std::max({s, std::abs(j.min_position), std::abs(j.max_position)});
    return s;
  }();
  double t_now = 0.0;
  for (std::size_t k = 0; k < n && in.remaining_bytes() > 0; ++k) {
    TrajectoryPoint p;
    const std::size_t mk = mixed ? in.ConsumeIntegralInRange<std::size_t>(0, m + 1) : m;
    const bool vk = mixed ? in.ConsumeBool() : has_v;
    const bool ak = mixed ? in.ConsumeBool() : has_a;
    for (std::size_t c = 0; c < mk; ++c) p.positions.push_back(fuzz_double(in, pscale));
    if (vk) {
      for (std::size_t c = 0; c < mk; ++c) p.velocities.push_back(fuzz_double(in, 2.0));
    }
    if (ak) {
      for (std::size_t c = 0; c < mk; ++c) p.accelerations.push_back(fuzz_double(in, 20.0));
    }
    if (raw_time) {
      t_now = fuzz_double(in, 4.0) + (in.ConsumeBool() ? t_now : 0.0);
    } else {
      t_now += static_cast<double>(in.ConsumeIntegralInRange<int>(0, 255) + 1) / 32.0;
    }
    p.time_from_start = t_now;
    t.points.push_back(std::move(p));
  }
  const std::uint8_t extras = in.ConsumeIntegral<std::uint8_t>();
  if (extras & 0x01) {
    const std::size_t s = (extras & 0x02) ? m : m + 1;
    for (std::size_t c = 0; c < s; ++c) t.path_tolerance.push_back(fuzz_double(in, 0.2));
  }
  if (extras & 0x04) {
    for (std::size_t c = 0; c < m; ++c) t.goal_tolerance.push_back(fuzz_double(in, 0.05));
  }
  if (extras & 0x08) t.goal_time_tolerance = fuzz_double(in, 1.0);
  if (extras & 0x10) {
    // A start in the near future or past (ms steps), or anywhere.
    t.start_time_ns = (extras & 0x20) ? in.ConsumeIntegral<std::int64_t>()
                                      : now_ns + 1'000'000LL * in.ConsumeIntegral<std::int16_t>();
  }
  return t;
}

bool within(double v, double lo, double hi) {
  const double slack_lo = 1e-7 * (1.0 + std::abs(lo));
  const double slack_hi = 1e-7 * (1.0 + std::abs(hi));
  return v >= lo - slack_lo && v <= hi + slack_hi;
}

bool within_abs(double v, double limit) { return std::abs(v) <= limit * (1.0 + 1e-7) + 1e-9; }

/// Samples one segment densely and checks finiteness and limits. [lo, hi] is the position band.
void check_segment_samples(const Segment& s, const JointLimits& jl, double lo, double hi,
                           const std::string& where) {
  TROCAR_FUZZ_CHECK(std::isfinite(s.duration) && s.duration >= 0.0,
                    where + ": segment duration " + num(s.duration));
  for (double c : s.c) TROCAR_FUZZ_CHECK(std::isfinite(c), where + ": non-finite coefficient");
  constexpr int kSamples = 128;
  for (int i = 0; i <= kSamples; ++i) {
    const double u = s.duration * static_cast<double>(i) / kSamples;
    const JointState st = s.at(u);
    const std::string at = where + " at u = " + num(u) + "/" + num(s.duration);
    TROCAR_FUZZ_CHECK(
        std::isfinite(st.position) && std::isfinite(st.velocity) && std::isfinite(st.acceleration),
        at + ": non-finite state");
    TROCAR_FUZZ_CHECK(
        within(st.position, lo, hi),
        at + ": position " + num(st.position) + " outside [" + num(lo) + ", " + num(hi) + "]");
    TROCAR_FUZZ_CHECK(within_abs(st.velocity, jl.max_velocity),
                      at + ": velocity " + num(st.velocity) + " beyond " + num(jl.max_velocity));
    TROCAR_FUZZ_CHECK(
        within_abs(st.acceleration, jl.max_acceleration),
        at + ": acceleration " + num(st.acceleration) + " beyond " + num(jl.max_acceleration));
  }
}

/// F2: a segment whose coefficients are not all finite (accepted because NaN compares false).
void check_finite_coefficients(const Segment& s, const std::string& where) {
  bool finite = std::isfinite(s.duration);
  for (double c : s.c) finite = finite && std::isfinite(c);
  TROCAR_FUZZ_FINDING(
      finite, "F2",
      where + ": accepted with non-finite coefficients (T = " + num(s.duration) + ")");
}

/// Invariant 1 on an accepted plan.
void check_accepted_plan(const Plan& plan, const JointTrajectory& t, const TrajectoryLimits& l,
                         std::span<const JointState> start) {
  const std::size_t n = t.points.size();
  TROCAR_FUZZ_CHECK(plan.point_count() == n, "plan has " + std::to_string(plan.point_count()) +
                                                 " points, trajectory " + std::to_string(n));
  double previous = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    TROCAR_FUZZ_CHECK(std::isfinite(plan.time(k)) && plan.time(k) > previous,
                      "accepted time " + num(plan.time(k)) + " at point " + std::to_string(k));
    previous = plan.time(k);
  }
  for (std::size_t c = 0; c < t.joint_names.size(); ++c) {
    std::size_t j = 0;
    while (j < l.joints.size() && l.joints[j].name != t.joint_names[c]) ++j;
    TROCAR_FUZZ_CHECK(j < l.joints.size(), "accepted unknown joint '" + t.joint_names[c] + "'");
    TROCAR_FUZZ_CHECK(plan.follows(j), "accepted joint not followed");
    const JointLimits& jl = l.joints[j];
    for (std::size_t k = 0; k + 1 < n; ++k) {
      const Segment& s = plan.segment(k, j);
      const std::string where =
          "joint '" + jl.name + "' segment " + std::to_string(k) + "→" + std::to_string(k + 1);
      check_finite_coefficients(s, where);
      check_segment_samples(s, jl, jl.min_position, jl.max_position, where);
      // The spline passes through the given positions at the given times.
      const double p0 = t.points[k].positions[c];
      const double p1 = t.points[k + 1].positions[c];
      const double scale = 1e-6 * (1.0 + std::abs(p0) + std::abs(p1));
      TROCAR_FUZZ_CHECK(
          std::abs(s.at(0.0).position - p0) <= scale,
          where + ": starts at " + num(s.at(0.0).position) + ", point says " + num(p0));
      TROCAR_FUZZ_CHECK(std::abs(s.end().position - p1) <= scale,
                        where + ": ends at " + num(s.end().position) + ", point says " + num(p1));
      TROCAR_FUZZ_CHECK(std::abs(s.duration - (plan.time(k + 1) - plan.time(k))) <=
                            1e-9 * (1.0 + plan.time(k + 1)),
                        where + ": duration " + num(s.duration));
    }
    const JointState end = plan.end_state(j);
    TROCAR_FUZZ_CHECK(std::isfinite(end.position) && std::isfinite(end.velocity) &&
                          std::isfinite(end.acceleration) &&
                          within(end.position, jl.min_position, jl.max_position),
                      "joint '" + jl.name + "': end state " + num(end.position));
    // F1: the hold ramp after the last point (what the RT side runs next) stays inside.
    const Segment hold = trajectory::stop(end, jl.max_acceleration);
    const double rest = hold.end().position;
    TROCAR_FUZZ_FINDING(within(rest, jl.min_position, jl.max_position), "F1",
                        "joint '" + jl.name + "': accepted trajectory ends at " +
                            num(end.position) + " with velocity " + num(end.velocity) +
                            "; its hold comes to rest at " + num(rest) + ", outside [" +
                            num(jl.min_position) + ", " + num(jl.max_position) + "]");
  }
  if (start.size() == l.joints.size()) {
    std::vector<Segment> stitch(l.joints.size());
    const trajectory::Violation v = trajectory::stitch(plan, start, l, stitch);
    TROCAR_FUZZ_CHECK(
        v.ok(), std::string("accepted plan's stitch refused: ") + trajectory::to_string(v.reason));
    for (std::size_t j = 0; j < l.joints.size(); ++j) {
      if (!plan.follows(j)) continue;
      const JointLimits& jl = l.joints[j];
      check_finite_coefficients(stitch[j], "joint '" + jl.name + "' stitch from the start state");
      check_segment_samples(stitch[j], jl, std::min(jl.min_position, start[j].position),
                            std::max(jl.max_position, start[j].position),
                            "joint '" + jl.name + "' stitch from the start state");
    }
  }
}

bool verbose() {
  static const bool on = [] {
    const char* v = std::getenv("TROCAR_FUZZ_VERBOSE");
    return v != nullptr && v[0] == '1';
  }();
  return on;
}

/// The trajectory as text (TROCAR_FUZZ_VERBOSE=1: to turn a crash input into a unit test).
void print(const JointTrajectory& t, std::span<const JointState> start) {
  std::fprintf(stderr, "trajectory: joints [");
  for (const auto& n : t.joint_names) std::fprintf(stderr, " '%s'", n.c_str());
  std::fprintf(stderr, " ]%s\n", t.start_time_ns ? " (future start)" : "");
  for (const auto& p : t.points) {
    std::fprintf(stderr, "  t=%a p=[", p.time_from_start);
    for (double v : p.positions) std::fprintf(stderr, " %a", v);
    std::fprintf(stderr, " ] v=[");
    for (double v : p.velocities) std::fprintf(stderr, " %a", v);
    std::fprintf(stderr, " ] a=[");
    for (double v : p.accelerations) std::fprintf(stderr, " %a", v);
    std::fprintf(stderr, " ]\n");
  }
  std::fprintf(stderr, "  start:");
  for (const auto& s : start) {
    std::fprintf(stderr, " (%a, %a, %a)", s.position, s.velocity, s.acceleration);
  }
  std::fprintf(stderr, "\n");
}

/// Invariant 1 and 2 via validate() and a standalone prepare().
bool check_validation(const JointTrajectory& t, const TrajectoryLimits& l,
                      std::span<const JointState> start) {
  if (verbose()) print(t, start);
  const trajectory::ValidationResult r = trajectory::validate(t, l, start);
  if (!r.ok()) {
    TROCAR_FUZZ_CHECK(!r.text.empty(), "refusal without a text");
    return false;
  }
  Plan plan(l.max_points, l.joints.size());
  const trajectory::Violation v = trajectory::prepare(t, l, start, plan);
  TROCAR_FUZZ_CHECK(v.ok(), "validate() accepted, prepare() refused");
  check_accepted_plan(plan, t, l, start);
  return true;
}

bool same_state(const JointState& a, const JointState& b) {
  return same_bits(a.position, b.position) && same_bits(a.velocity, b.velocity) &&
         same_bits(a.acceleration, b.acceleration);
}

void check_desired(std::span<const JointState> d, const TrajectoryLimits& l) {
  for (std::size_t j = 0; j < d.size(); ++j) {
    const JointLimits& jl = l.joints[j];
    // Non-finite desired states come from F2 (a NaN stitch or segment accepted).
    TROCAR_FUZZ_FINDING(std::isfinite(d[j].position) && std::isfinite(d[j].velocity) &&
                            std::isfinite(d[j].acceleration),
                        "F2", "non-finite desired state of joint '" + jl.name + "'");
    TROCAR_FUZZ_CHECK(within_abs(d[j].velocity, jl.max_velocity),
                      "desired velocity " + num(d[j].velocity) + " of joint '" + jl.name + "'");
    TROCAR_FUZZ_CHECK(
        within_abs(d[j].acceleration, jl.max_acceleration),
        "desired acceleration " + num(d[j].acceleration) + " of joint '" + jl.name + "'");
  }
}

/// Manager A sees every operation; twin B skips the submits A refused. Both must stay identical.
class Harness {
 public:
  explicit Harness(const TrajectoryLimits& l)
      : l_(l),
        a_(l),
        b_(l),
        desired_a_(l.joints.size()),
        desired_b_(l.joints.size()),
        measured_(l.joints.size(), 0.0) {}

  void submit(const JointTrajectory& t) {
    poll_both();
    const auto snapshot_before = a_.desired_snapshot();  // copy
    std::span<const JointState> start;
    if (!t.start_time_ns.has_value()) start = trajectory::stitch_origin(snapshot_before);
    const bool valid = check_validation(t, l_, start);
    const trajectory::SubmitResult r = a_.submit(t);
    if (r.accepted) {
      TROCAR_FUZZ_CHECK(valid, "submit() accepted what validate() refused");
      const trajectory::SubmitResult rb = b_.submit(t);
      TROCAR_FUZZ_CHECK(rb.accepted, "twin refused what the manager accepted");
      accepted_.emplace(r.id, 0);
      return;
    }
    TROCAR_FUZZ_CHECK(!r.text.empty() && !r.violation.ok(), "refusal without reason or text");
    TROCAR_FUZZ_CHECK(r.violation.reason == Reason::kBusy || !valid,
                      std::string("submit() refused what validate() accepted: ") +
                          trajectory::to_string(r.violation.reason));
    // Invariant 3: nothing changed. No outcome appears for it; the snapshot is the same.
    Outcome o;
    TROCAR_FUZZ_CHECK(!a_.poll(o), "a refused submit queued an outcome");
    const auto& snapshot_after = a_.desired_snapshot();
    TROCAR_FUZZ_CHECK(
        snapshot_after.tick == snapshot_before.tick &&
            std::equal(snapshot_after.joints.begin(), snapshot_after.joints.end(),
                       snapshot_before.joints.begin(), snapshot_before.joints.end(), same_state),
        "a refused submit changed the desired snapshot");
  }

  void cancel() {
    const bool ra = a_.cancel();
    const bool rb = b_.cancel();
    TROCAR_FUZZ_CHECK(ra == rb, "cancel() differs between twins");
  }

  void update(std::int64_t dt_ns, FuzzedDataProvider& in) {
    now_ns_ += dt_ns;
    // Measured = last desired + a small error now and then (to trip path/goal tolerances).
    if (in.ConsumeBool()) {
      const auto j = in.ConsumeIntegralInRange<std::size_t>(0, measured_.size() - 1);
      measured_[j] += fuzz_in_range(in, -0.3, 0.3);
    }
    const auto sa = a_.update(now_ns_, measured_, desired_a_);
    const auto sb = b_.update(now_ns_, measured_, desired_b_);
    TROCAR_FUZZ_CHECK(sa == trajectory::UpdateStatus::kOk && sb == sa, "update() status");
    for (std::size_t j = 0; j < desired_a_.size(); ++j) {
      TROCAR_FUZZ_CHECK(same_state(desired_a_[j], desired_b_[j]),
                        "twins diverged at joint " + std::to_string(j) + ": " +
                            num(desired_a_[j].position) + " vs " + num(desired_b_[j].position) +
                            " (a refused submit changed the RT side)");
    }
    check_desired(desired_a_, l_);
    TROCAR_FUZZ_CHECK(a_.tracking() == b_.tracking() && a_.has_pending() == b_.has_pending() &&
                          a_.at_rest() == b_.at_rest(),
                      "twins differ in tracking/pending/at_rest");
    for (std::size_t j = 0; j < measured_.size(); ++j) {
      if (!in.ConsumeBool()) measured_[j] = desired_a_[j].position;
    }
  }

  void reset(FuzzedDataProvider& in) {
    std::vector<double> p(l_.joints.size());
    for (std::size_t j = 0; j < p.size(); ++j) {
      p[j] = fuzz_in_range(in, l_.joints[j].min_position, l_.joints[j].max_position);
    }
    a_.reset(p);
    b_.reset(p);
    measured_ = p;
  }

  void abort_all() {
    a_.abort_all(Reason::kHeld);
    b_.abort_all(Reason::kHeld);
  }
  void cancel_all() {
    a_.cancel_all();
    b_.cancel_all();
  }

  void poll_both() {
    Outcome oa;
    Outcome ob;
    while (a_.poll(oa)) {
      TROCAR_FUZZ_CHECK(b_.poll(ob), "twin B has fewer outcomes");
      TROCAR_FUZZ_CHECK(oa.kind == ob.kind && oa.violation.reason == ob.violation.reason,
                        std::string("twin outcomes differ: ") + trajectory::to_string(oa.kind) +
                            " vs " + trajectory::to_string(ob.kind));
      auto it = accepted_.find(oa.id);
      TROCAR_FUZZ_CHECK(it != accepted_.end(),
                        "outcome for trajectory " + std::to_string(oa.id) + " never accepted");
      TROCAR_FUZZ_CHECK(++it->second == 1,
                        "second outcome for trajectory " + std::to_string(oa.id));
      TROCAR_FUZZ_CHECK(!a_.describe(oa).empty(), "outcome without text");
    }
    TROCAR_FUZZ_CHECK(!b_.poll(ob), "twin B has more outcomes");
  }

  /// Invariant 5.
  void finish() {
    for (int round = 0; round < 3; ++round) {
      update_plain(1'000'000);
      cancel_all();
      update_plain(1'000'000);
      poll_both();
    }
    for (const auto& [id, count] : accepted_) {
      TROCAR_FUZZ_CHECK(count == 1, "trajectory " + std::to_string(id) + " got " +
                                        std::to_string(count) + " outcomes");
    }
  }

  [[nodiscard]] std::int64_t now_ns() const noexcept { return now_ns_; }

 private:
  void update_plain(std::int64_t dt_ns) {
    now_ns_ += dt_ns;
    a_.update(now_ns_, measured_, desired_a_);
    b_.update(now_ns_, measured_, desired_b_);
    check_desired(desired_a_, l_);
  }

  TrajectoryLimits l_;
  trajectory::TrajectoryManager a_;
  trajectory::TrajectoryManager b_;
  std::vector<JointState> desired_a_;
  std::vector<JointState> desired_b_;
  std::vector<double> measured_;
  std::int64_t now_ns_ = 1'000'000'000;
  std::map<std::uint64_t, int> accepted_;  // id → outcomes seen
};

void run(FuzzedDataProvider& in, const trajectory::TrajectoryLimits& limits);

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace trocar::fuzz;
  FuzzedDataProvider in(data, size);
  const trocar::trajectory::TrajectoryLimits limits =
      limits_variant(in.ConsumeIntegral<std::uint8_t>());
  try {
    run(in, limits);
  } catch (const KnownFinding&) {
    // An allowed open finding: not checked further.
  }
  return 0;
}

namespace trocar::fuzz {
namespace {
void run(FuzzedDataProvider& in, const trajectory::TrajectoryLimits& limits) {
  Harness h(limits);
  int ops = 0;
  while (in.remaining_bytes() > 0 && ops++ < 64) {
    switch (in.ConsumeIntegralInRange<int>(0, 9)) {
      case 0:
      case 1:
      case 2:
        h.submit(decode_trajectory(in, limits, h.now_ns()));
        break;
      case 3:
        h.update(1'000'000, in);
        break;
      case 4: {  // a burst of 1 ms ticks
        const int ticks = in.ConsumeIntegralInRange<int>(1, 200);
        for (int i = 0; i < ticks; ++i) h.update(1'000'000, in);
        break;
      }
      case 5:  // a jump in time (a late tick, or long idle)
        h.update(in.ConsumeIntegralInRange<std::int64_t>(0, 20'000'000'000LL), in);
        break;
      case 6:
        h.cancel();
        break;
      case 7:
        h.reset(in);
        break;
      case 8:
        if (in.ConsumeBool()) {
          h.abort_all();
        } else {
          h.cancel_all();
        }
        break;
      default:
        h.poll_both();
        break;
    }
  }
  h.finish();
}
}  // namespace
}  // namespace trocar::fuzz

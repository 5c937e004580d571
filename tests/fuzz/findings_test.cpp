// Minimal reproducers of what the fuzzers found (tests/fuzz/README.md, "Findings"), one test
// per finding, written against the public API only.
//
// A finding that is still open is DISABLED_ (so the suite stays green) and listed in
// tests/fuzz/findings/OPEN (so the fuzzers tolerate it); its test states the behaviour the fix
// must give. Run them with: fuzz_findings_test --gtest_also_run_disabled_tests
// When a finding is fixed: drop DISABLED_, remove its line from findings/OPEN, and move its
// crash input (if any) from findings/<target>/ to regressions/<target>/ so fuzz_replay_* keeps
// checking it.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/config/yaml_reader.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/safety/supervisor.hpp"
#include "trocar/trajectory/manager.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar {
namespace {

using trajectory::JointState;
using trajectory::JointTrajectory;
using trajectory::TrajectoryLimits;
using trajectory::TrajectoryPoint;

// Three joints, ±1 rad, 2 rad/s, 20 rad/s² (as tests/trajectory/test_limits.hpp).
TrajectoryLimits three_joints() {
  TrajectoryLimits l;
  for (const char* name : {"j0", "j1", "j2"}) {
    trajectory::JointLimits j;
    j.name = name;
    l.joints.push_back(j);
  }
  l.max_points = 16;
  return l;
}

TrajectoryPoint point(double t, std::vector<double> p, std::vector<double> v = {},
                      std::vector<double> a = {}) {
  TrajectoryPoint pt;
  pt.time_from_start = t;
  pt.positions = std::move(p);
  pt.velocities = std::move(v);
  pt.accelerations = std::move(a);
  return pt;
}

// Runs a manager for `seconds` after submitting `t` at rest at 0 and returns the extreme desired
// position of joint 0 and whether every desired state was finite.
struct ManagerRun {
  bool accepted = false;
  double max_position = -1e300;
  bool all_finite = true;
};
ManagerRun run_manager(const JointTrajectory& t, double seconds, bool repeat_tick) {
  const TrajectoryLimits l = three_joints();
  trajectory::TrajectoryManager m(l);
  std::vector<JointState> desired(l.joints.size());
  std::vector<double> measured(l.joints.size(), 0.0);
  std::int64_t now = 1'000'000'000;
  m.update(now, measured, desired);  // publishes the state the submit checks the stitch from
  ManagerRun r;
  r.accepted = m.submit(t).accepted;
  for (int k = 0; k < static_cast<int>(seconds * 1000); ++k) {
    now += 1'000'000;
    for (int rep = 0; rep < (repeat_tick ? 2 : 1); ++rep) {  // a repeated tick: same instant
      m.update(now, measured, desired);
      for (const JointState& s : desired) {
        r.all_finite = r.all_finite && std::isfinite(s.position) && std::isfinite(s.velocity) &&
                       std::isfinite(s.acceleration);
      }
      r.max_position = std::max(r.max_position, desired[0].position);
      for (std::size_t j = 0; j < measured.size(); ++j) measured[j] = desired[j].position;
    }
  }
  return r;
}

// F1 (daemon/trajectory/src/plan.cpp, prepare(): no check after the last point). A trajectory that
// reaches the soft limit with |v| ≤ max_velocity is accepted, then the hold ramp that brings the
// joint to rest (stop(), max_acceleration) carries it past the limit: here j0 ends at 1.0 rad with
// 2 rad/s and reaches 1.174 rad, outside [−1, 1], every time it runs.
TEST(FuzzFindingsTest, F1_HoldAfterTheLastPointStaysInsideTheSoftLimits) {
  JointTrajectory t;
  t.joint_names = {"j0"};
  t.points = {point(1.0, {0.5}, {0.0}), point(1.5, {1.0}, {2.0})};
  const TrajectoryLimits l = three_joints();
  const trajectory::ValidationResult v = trajectory::validate(t, l);
  if (!v.ok()) SUCCEED() << "refused: " << v.text;  // a fix may refuse it instead
  const ManagerRun r = run_manager(t, 2.5, false);
  if (r.accepted) {
    EXPECT_LE(r.max_position, l.joints[0].max_position + 1e-9)
        << "the accepted trajectory's hold ramp leaves the soft limit";
  }
}

// F2 (daemon/trajectory/src/plan.cpp, check_segment(): NaN compares false). A point whose
// time_from_start is tiny (here 7.06e-319 s, a subnormal) makes the stitch quintic's coefficients
// overflow to ±inf/NaN; every range check compares false against NaN, so prepare() accepts the
// plan and the RT side samples NaN desired states on a tick at the activation instant.
// Fuzz input: tests/fuzz/findings/trajectory/crash-f73b75221097b2f8573242703820de34933e3d9d.
TEST(FuzzFindingsTest, F2_AcceptedTrajectoryIsFiniteAlongItsStitch) {
  JointTrajectory t;
  t.joint_names = {"j0"};
  const double tiny = 0x0.0000000022e2fp-1022;  // 7.06e-319 s
  const double denorm = 0x0.0000000000001p-1022;
  t.points = {point(tiny, {denorm}, {denorm}, {0.0})};
  const TrajectoryLimits l = three_joints();
  const std::vector<JointState> rest(l.joints.size());
  const trajectory::ValidationResult v = trajectory::validate(t, l, rest);
  if (v.ok()) {
    trajectory::Plan plan(l.max_points, l.joints.size());
    ASSERT_TRUE(trajectory::prepare(t, l, rest, plan).ok());
    std::vector<trajectory::Segment> stitch(l.joints.size());
    ASSERT_TRUE(trajectory::stitch(plan, rest, l, stitch).ok());
    for (double c : stitch[0].c) EXPECT_TRUE(std::isfinite(c)) << "stitch coefficient " << c;
  }
  const ManagerRun r = run_manager(t, 0.01, true);
  EXPECT_TRUE(r.all_finite) << "the RT side wrote a non-finite desired state";
}

// F3 (daemon/safety/src/supervisor.cpp, command(kReset) from kEstop): a fault latched before an
// e-stop survives the e-stop's reset, so fault() (and what the daemon reports) names a fault
// while the state is disabled; the kFault branch of reset clears it, the kEstop branch does not.
TEST(FuzzFindingsTest, F3_ResetAfterEstopClearsAFaultLatchedBeforeIt) {
  safety::SupervisorConfig c;
  safety::JointSafetyConfig j;
  j.name = "a";
  c.joints = {j};
  c.quick_stop_cycles = 2;
  safety::Supervisor s(c);
  hal::JointFeedback fb;
  fb.state = hal::DriveState::kEnabled;
  std::vector<hal::JointFeedback> feedback = {fb};
  s.begin_cycle({feedback, hal::HalStatus::kOk, false});
  ASSERT_TRUE(s.command(safety::Command::kEnable).accepted);
  s.begin_cycle({{}, hal::HalStatus::kOk, false});  // wrong size: kSizeMismatch fault
  ASSERT_EQ(s.state(), safety::State::kFault);
  ASSERT_TRUE(s.command(safety::Command::kEstop).accepted);
  for (int k = 0; k < 3; ++k) s.begin_cycle({feedback, hal::HalStatus::kOk, false});
  ASSERT_TRUE(s.command(safety::Command::kReset).accepted);
  EXPECT_EQ(s.state(), safety::State::kDisabled);
  EXPECT_EQ(s.fault().code, safety::FaultCode::kNone)
      << "still reports " << safety::to_string(s.fault().code);
}

// F4 (daemon/runtime/src/daemon_config.cpp validate(), daemon/trajectory/src/limits.cpp): the
// loader accepts sizes whose preallocation cannot succeed — telemetry_ring has no upper bound
// (any power of two ≥ 16), and max_points (≤ 100000) × submission_slots (≤ 64) × joints plans are
// allowed together (≈ 1 GiB for 2 joints) — so trocard fails at start with bad_alloc, or is
// OOM-killed, instead of refusing the file with the key path.
TEST(FuzzFindingsTest, F4_ConfigLoaderRefusesSizesThatCannotBePreallocated) {
  const std::string shipped = app::default_config_yaml();
  std::string huge_ring = shipped;
  huge_ring.replace(huge_ring.find("telemetry_decimation: 1"), 23,
                    "telemetry_decimation: 1\ntelemetry_ring: 1099511627776");
  EXPECT_THROW(app::parse_daemon_config(huge_ring, "f4.yaml"), base::ConfigError)
      << "a telemetry ring of 2^40 records ("
      << (1099511627776.0 * sizeof(runtime::TelemetryRecord)) / 1e12 << " TB) is accepted";
  // Whatever the shipped max_points is: replace that line.
  std::string plans = shipped;
  const std::size_t at = plans.find("max_points: ");
  ASSERT_NE(at, std::string::npos);
  plans.replace(at, plans.find('\n', at) - at, "max_points: 100000\n  submission_slots: 64");
  EXPECT_THROW(app::parse_daemon_config(plans, "f4.yaml"), base::ConfigError)
      << "64 plans of 100000 points are accepted";
}

// F5 (daemon/dds/src/convert.cpp, to_duration_sample(): static_cast<std::int32_t>(floor(t))).
// A time_from_start of 2^31 s or more (or below −2^31 s, or NaN) is undefined behaviour
// (UBSan: "2.14748e+09 is outside the range of representable values of type 'int'"), reached by
// the client-side to_sample() of any JointTrajectory a user gives (trocarctl), and by the round
// trip of a wire sample with sec = 2147483647 and nanosec ≥ 999999881. to_sample() must refuse
// such a time with std::invalid_argument, as it does for the other IDL bounds.
TEST(FuzzFindingsTest, F5_ToSampleRefusesTimesOutsideTheIdlRange) {
  dds::TrajectoryRequest r;
  r.trajectory_id = "t";
  r.trajectory.joint_names = {"j0"};
  r.trajectory.points = {point(2147483648.0, {0.0})};
  dds::JointTrajectorySample out{};
  EXPECT_THROW(dds::to_sample("arm0", r, out, 0), std::invalid_argument);
  dds_sample_free(&out, dds::TopicTraits<dds::JointTrajectorySample>::descriptor(),
                  DDS_FREE_CONTENTS);
}

// F6 (fixed 2026-12-12, found by fuzz_trajectory_file): config::YamlReader's number check is
// `*end != '\0'` after strtod, so a double-quoted scalar with a \0 escape ("1\0x") reads as 1
// and the rest is silently dropped: in trocarctl's YAML trajectories and in trocard's config
// alike. The reader must refuse it like any other non-number ("... is not a number").
TEST(FuzzFindingsTest, F6_YamlNumberWithAnEmbeddedNulIsRefused) {
  const YAML::Node root = config::load_string("value: \"1\\0x\"\n", "f6.yaml");
  ASSERT_EQ(root["value"].Scalar().size(), 3u);  // '1', NUL, 'x'
  config::YamlReader r(root, "f6.yaml");
  double v = 0.0;
  EXPECT_THROW(r.read("value", v), base::ConfigError) << "read as " << v;
}

// F7 (fixed 2026-12-12, found by fuzz_trajectory_file): config::YamlReader refuses a number when
// strtod sets ERANGE, which it also does on underflow: the subnormal 4.9406564584124654e-324 is
// "not a number" while 0x1p-1074, the same double, is accepted. Both spellings must read alike (and
// a tiny decimal as the correctly rounded double, like trocarctl's CSV reader now does).
TEST(FuzzFindingsTest, F7_YamlSubnormalReadsAlikeInDecimalAndHex) {
  const YAML::Node root =
      config::load_string("dec: 4.9406564584124654e-324\nhex: 0x1p-1074\n", "f7.yaml");
  config::YamlReader r(root, "f7.yaml");
  double dec = 0.0, hex = 0.0;
  ASSERT_NO_THROW(r.read("hex", hex));
  EXPECT_EQ(hex, std::numeric_limits<double>::denorm_min());
  EXPECT_NO_THROW(r.read("dec", dec));
  EXPECT_EQ(dec, hex);
}

}  // namespace
}  // namespace trocar

// trocard + trocarctl as real processes over real Cyclone DDS on loopback: every end-to-end
// behaviour of the DDS interface. See harness.hpp for the network scope and the per-test domains.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <optional>
#include <regex>
#include <sstream>
#include <vector>

#include "harness.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/reference/reference.hpp"

namespace trocar::integration {
namespace {

TEST(HarnessTest, UsesOnlyTheLoopbackConfig) {
  assert_loopback_only();
  // The check itself refuses what it must.
  EXPECT_FALSE(dds::is_loopback_only(
      "<CycloneDDS><Domain><General><AllowMulticast>true</AllowMulticast></General></Domain>"
      "</CycloneDDS>"));
  EXPECT_FALSE(dds::is_loopback_only(std::regex_replace(
      dds::loopback_config_xml(), std::regex("127\\.0\\.0\\.1"), "192.168.1.10")));
  EXPECT_FALSE(dds::is_loopback_only(
      std::regex_replace(dds::loopback_config_xml(), std::regex("name=\"lo\""), "name=\"eth0\"")));
}

/// One row of a `trocarctl record` CSV: the tick, its CLOCK_REALTIME stamp, the CLOCK_MONOTONIC
/// time the daemon evaluated the trajectory at, each joint's desired.
struct RecordedRow {
  std::uint64_t tick = 0;
  std::int64_t stamp_ns = 0;
  std::int64_t monotonic_ns = 0;
  std::vector<double> desired;
};

/// Parses a record CSV (header tick,time_s,stamp_ns,monotonic_ns, then 7 columns per joint, the
/// first `<joint>.desired`).
// The rows of a `trocarctl record` CSV, with the set point of each of the first `joints` joints
// found by its header name ("<joint>.desired"), not by a column count that changes whenever the
// recorder gains a per-joint column. @throws std::runtime_error if a column or value is missing.
std::vector<RecordedRow> parse_recording(const std::string& text, std::size_t joints) {
  std::vector<RecordedRow> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::size_t> desired_col;
  {
    std::istringstream h(line);
    std::string c;
    for (std::size_t i = 0; std::getline(h, c, ','); ++i) {
      if (c.size() > 8 && c.compare(c.size() - 8, 8, ".desired") == 0) desired_col.push_back(i);
    }
  }
  if (desired_col.size() < joints) {
    throw std::runtime_error("recording header has " + std::to_string(desired_col.size()) +
                             " .desired columns, expected " + std::to_string(joints) + ": " + line);
  }
  while (std::getline(in, line)) {
    std::vector<std::string> cols;
    std::istringstream l(line);
    std::string c;
    while (std::getline(l, c, ',')) cols.push_back(c);
    RecordedRow r;
    r.tick = std::stoull(cols.at(0));
    r.stamp_ns = std::stoll(cols.at(2));
    r.monotonic_ns = std::stoll(cols.at(3));
    for (std::size_t j = 0; j < joints; ++j) {
      const double v = std::stod(cols.at(desired_col[j]));
      if (!std::isfinite(v)) throw std::runtime_error("non-finite set point in: " + line);
      r.desired.push_back(v);
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

TEST(EndToEndTest,
     EnableSendSucceedsRecordsEveryTickOfTheTrajectoryAndStatusGoesTrackingThenEnabled) {
  assert_loopback_only();
  Harness h(0);
  const std::string arm = arm_for();
  // The reliable telemetry stream: a recording that must be lossless does not depend on how
  // quickly a loaded machine lets the recorder take best-effort samples.
  auto d = h.start_daemon(arm, {"--dds-reliable-telemetry"});
  EXPECT_EQ(h.state(arm), "disabled");
  CtlRun r = h.ctl(arm, {"enable"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(h.state(arm), "enabled");

  // A watcher of the TrajectoryStatus stream, subscribed before the send: the accepted and the
  // succeeded status bound the trajectory in time (CLOCK_REALTIME stamps, as the rows have).
  ctl::ClientOptions co;
  co.arm = arm;
  co.domain = h.domain();
  co.config = kLoopbackConfig;
  co.timeout_s = 20.0;
  ctl::Client watcher(co);
  watcher.wait_matched_trajectories();

  const std::string csv = h.dir() + "/run.csv";
  // Long enough to cover the 3 s trajectory (1 s approach + 2 s of sine) however slowly a loaded
  // machine starts `send`; the row count is not what is judged.
  auto rec = h.ctl_background(arm, {"record", "--duration", "8", "--out", csv});
  // The move starts once the recorder has its first sample.
  ASSERT_TRUE(wait_output(*rec, "recording arm", 20000)) << rec->output();
  auto send =
      h.ctl_background(arm, {"send", "--reference", "sine", "--amplitude", "0.2", "--period", "1",
                             "--duration", "2", "--joints", "j10,j11", "--smoothed", "--wait"});
  EXPECT_TRUE(h.wait_state(arm, "tracking", 10000)) << send->output();
  const auto send_code = send->wait_exit(30000);
  ASSERT_TRUE(send_code.has_value());
  EXPECT_EQ(*send_code, 0) << send->output();
  EXPECT_NE(send->output().find("succeeded"), std::string::npos) << send->output();
  EXPECT_TRUE(h.wait_state(arm, "enabled", 3000));
  const std::string id = trajectory_id_of(send->output());
  ASSERT_FALSE(id.empty()) << send->output();
  std::optional<dds::Reply> accepted, succeeded;
  for (int i = 0; i < 1000 && !succeeded; ++i) {
    const auto s = watcher.next_status(id, 5.0);
    ASSERT_TRUE(s.has_value()) << "no final TrajectoryStatus of " << id;
    if (s->outcome == dds::Outcome::kAccepted && !accepted) accepted = s;
    if (s->outcome == dds::Outcome::kSucceeded) succeeded = s;
  }
  ASSERT_TRUE(accepted.has_value());
  ASSERT_TRUE(succeeded.has_value());

  const auto rec_code = rec->wait_exit(30000);
  ASSERT_TRUE(rec_code.has_value());
  ASSERT_EQ(*rec_code, 0) << rec->output();  // exit 0: no tick missing (else exit 1, listed)
  EXPECT_NE(rec->output().find("from the reliable stream"), std::string::npos) << rec->output();
  EXPECT_NE(rec->output().find(" 0 lost"), std::string::npos) << rec->output();
  const std::string text = read_file(csv);
  const std::string header = text.substr(0, text.find('\n'));
  EXPECT_EQ(
      header.rfind("tick,time_s,stamp_ns,monotonic_ns,joint_10.desired,joint_10.position,", 0), 0u)
      << header;
  const std::vector<RecordedRow> rows = parse_recording(text, 2);
  ASSERT_GT(rows.size(), 1u);

  // Every tick between the first and the last row, once, in order (telemetry_decimation 1).
  std::size_t gaps = 0;
  std::uint64_t missing = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    if (rows[k].tick != rows[k - 1].tick + 1) {
      ++gaps;
      missing += rows[k].tick > rows[k - 1].tick ? rows[k].tick - rows[k - 1].tick - 1 : 0;
    }
  }
  EXPECT_EQ(gaps, 0u) << missing << " ticks missing";
  EXPECT_EQ(rows.size(), rows.back().tick - rows.front().tick + 1);

  // The recording covers the trajectory: its first row before the accepted status, its last
  // after the succeeded one.
  EXPECT_LT(rows.front().stamp_ns, accepted->stamp_realtime_ns);
  EXPECT_GT(rows.back().stamp_ns, succeeded->stamp_realtime_ns);

  // The recorded set points are the trajectory trocarctl built: the same smoothed sine (phase
  // +0.25 period on the second joint), found at one start time in the recording, within 1 % of
  // its amplitude (a wrong joint, shape, amplitude or phase is off by far more). The daemon
  // evaluates the trajectory at each tick's time, which the recording carries (monotonic_ns), so
  // each row is compared with the sine at that row's own time: a period skipped on a loaded
  // machine skips its sample, and the rows after it are judged at their own times. The start
  // is searched at each row's time and up to one period before it, in 0.1 ms steps (a trajectory
  // may start between two ticks); 0.05 ms off the true start costs at most 0.063 mrad.
  // trocarctl samples the smoothed sine at the 1 ms period (its prefilter holds the input over a
  // sample, so the samples themselves are what was sent); between them the daemon's spline and
  // this linear interpolation differ by under 1e-6 rad.
  const double sample_dt = 1e-3;
  const double duration = 2.0;
  std::vector<std::vector<double>> expected(2);
  for (std::size_t j = 0; j < 2; ++j) {
    reference::ReferenceConfig rc;
    rc.shape = reference::Shape::kSine;
    rc.variant = reference::Variant::kSmoothed;
    rc.amplitude = 0.2;
    rc.period = 1.0;
    rc.duration = duration;
    rc.phase += 0.25 * static_cast<double>(j);
    reference::Reference ref(rc, sample_dt);
    for (int k = 0; k * sample_dt <= duration + 1e-12; ++k)
      expected[j].push_back(ref.next().position);
  }
  // The sine t seconds after its start (t in [0, duration]), linear between the 1 ms samples.
  auto sine_at = [&](std::size_t j, double t) {
    const double x = std::clamp(t, 0.0, duration) / sample_dt;
    const auto k = std::min(static_cast<std::size_t>(x), expected[j].size() - 2);
    const double f = x - static_cast<double>(k);
    return expected[j][k] + f * (expected[j][k + 1] - expected[j][k]);
  };
  const auto duration_ns = static_cast<std::int64_t>(duration * 1e9);
  double best = 1e9;
  std::size_t best_at = 0;
  std::int64_t best_start_ns = 0;
  for (std::size_t at = 0; at < rows.size(); ++at) {
    if (rows.back().monotonic_ns - rows[at].monotonic_ns < duration_ns) break;
    for (int sub = 0; sub <= 10; ++sub) {
      const std::int64_t start_ns = rows[at].monotonic_ns - sub * 100'000;
      double worst = 0.0;
      for (std::size_t k = at; k < rows.size() && worst < best; ++k) {
        const double t = static_cast<double>(rows[k].monotonic_ns - start_ns) * 1e-9;
        if (t > duration) break;  // after its end the daemon's hold brakes from its velocity
        for (std::size_t j = 0; j < 2; ++j) {
          worst = std::max(worst, std::abs(rows[k].desired[j] - sine_at(j, t)));
        }
      }
      if (worst < best) {
        best = worst;
        best_at = at;
        best_start_ns = start_ns;
      }
    }
  }
  const double tolerance = 0.01 * 0.2;
  EXPECT_LT(best, tolerance) << "the recorded set points are not the sent sine";
  std::printf(
      "EndToEnd: %zu rows, ticks %llu..%llu, %zu gaps; the sine starts %.1f us before row %zu "
      "(tick %llu), max |desired - sent| %.2e rad (tolerance %.2e)\n",
      rows.size(), static_cast<unsigned long long>(rows.front().tick),
      static_cast<unsigned long long>(rows.back().tick), gaps,
      static_cast<double>(rows[best_at].monotonic_ns - best_start_ns) * 1e-3, best_at,
      static_cast<unsigned long long>(rows[best_at].tick), best, tolerance);

  r = h.ctl(arm, {"plot", csv, "--out", h.dir() + "/run.png"});
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_GT(std::filesystem::file_size(h.dir() + "/run.png"), 1000u);
  stop_daemon(*d);
}

// Cells of one Markdown table row ("| a | b |" -> {"a", "b"}).
std::vector<std::string> table_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  std::string cell;
  std::getline(in, cell, '|');  // before the first bar
  while (std::getline(in, cell, '|')) {
    const auto b = cell.find_first_not_of(' ');
    const auto e = cell.find_last_not_of(' ');
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!cells.empty() && cells.back().empty()) cells.pop_back();
  return cells;
}

// Column index of `name` in a CSV header, or -1.
int csv_column(const std::string& header, const std::string& name) {
  std::istringstream in(header);
  std::string c;
  for (int k = 0; std::getline(in, c, ','); ++k) {
    if (c == name) return k;
  }
  return -1;
}

// The instrument side end to end: trocard on the sim arm with a link encoder, run-paper's table
// gives motor-side, link-side and tool-tip figures side by side, and its CSV and `record`'s carry
// the link position, its source and max |w3| per joint. Bounds are loose on purpose (tracking
// the motor side or, with deflection shaping, the link side both fit): a link error below 1e-2 rad
// and a tip within 20 mm, all finite.
TEST(InstrumentTest, RunPaperAndRecordReportMotorLinkAndToolTipSideBySide) {
  assert_loopback_only();
  Harness h(10);
  const std::string arm = arm_for();
  std::string yaml;
  {
    Process p({kTrocard, "--print-default-config"}, h.dir() + "/default.yaml");
    ASSERT_EQ(p.wait_exit(10000).value_or(-1), 0);
    yaml = p.output();
  }
  const std::string sim = "  sim:\n";
  ASSERT_NE(yaml.find(sim), std::string::npos) << yaml;
  yaml.replace(yaml.find(sim), sim.size(), sim + "    link_encoder_resolution: 1.5e-5\n");
  const std::string config = h.write("link-encoder.yaml", yaml);
  auto d = h.start_daemon(arm, {"--config", config, "--dds-reliable-telemetry"});

  const std::string out = h.dir() + "/paper";
  const CtlRun r = h.ctl(arm,
                         {"run-paper", "--out-dir", out, "--periods", "3", "--modes", "adaptive",
                          "--references", "square", "--no-plots", "--reliable"},
                         10.0, 90000);
  ASSERT_EQ(r.code, 0) << r.output << "\n--- trocard:\n" << d->output();
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(r.output);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("| reference |", 0) == 0) header = table_cells(line);
    if (line.rfind("| square | smoothed | adaptive |", 0) == 0) rows.push_back(table_cells(line));
  }
  ASSERT_EQ(rows.size(), 2u) << r.output;
  const std::vector<std::string> want{"joint",
                                      "motor RMSE [rad]",
                                      "motor RMSE last 2 periods [rad]",
                                      "link RMSE [rad]",
                                      "link RMSE last 2 periods [rad]",
                                      "tip RMS [mm]",
                                      "tip RMS last 2 periods [mm]",
                                      "tip max [mm]"};
  std::vector<std::size_t> at;
  for (const auto& w : want) {
    const auto it = std::find(header.begin(), header.end(), w);
    ASSERT_NE(it, header.end()) << "no column '" << w << "' in\n" << r.output;
    at.push_back(static_cast<std::size_t>(it - header.begin()));
  }
  for (const auto& row : rows) {
    ASSERT_EQ(row.size(), header.size()) << r.output;
    std::vector<double> v;
    for (std::size_t k = 1; k < at.size(); ++k) {
      double x = std::nan("");
      try {
        x = std::stod(row[at[k]]);
      } catch (const std::exception&) {
      }
      EXPECT_TRUE(std::isfinite(x))
          << want[k] << " of " << row[at[0]] << ": '" << row[at[k]] << "'\n"
          << r.output;
      v.push_back(x);
    }
    const double motor_steady = v[1], link = v[2], link_steady = v[3];
    const double tip = v[4], tip_steady = v[5], tip_max = v[6];
    EXPECT_LT(motor_steady, 1e-2) << row[at[0]];
    EXPECT_GT(link, 0.0) << row[at[0]];
    EXPECT_LT(link, 5e-2) << row[at[0]];
    EXPECT_LT(link_steady, 1e-2) << row[at[0]];
    EXPECT_GT(tip, 0.0);
    EXPECT_LE(tip_steady, tip_max);
    EXPECT_LT(tip_max, 20.0);
  }

  // The run's CSV and a `record` of the idle arm: per joint the link position (from the link
  // encoder: source 1, finite) and max |w3| (finite, the network learned: > 0).
  const std::string recorded = h.dir() + "/idle.csv";
  const CtlRun rec = h.ctl(arm, {"record", "--duration", "0.5", "--out", recorded}, 10.0, 30000);
  ASSERT_EQ(rec.code, 0) << rec.output;
  for (const std::string& csv : {out + "/adaptive-square.csv", recorded}) {
    const std::string text = read_file(csv);
    std::istringstream in(text);
    std::string head;
    std::getline(in, head);
    for (const std::string j : {"joint_10", "joint_11"}) {
      const int lp = csv_column(head, j + ".link_position");
      const int ls = csv_column(head, j + ".link_source");
      const int w3 = csv_column(head, j + ".w3_max");
      const int pos = csv_column(head, j + ".position");
      ASSERT_GE(lp, 0) << csv << ": " << head;
      ASSERT_GE(ls, 0) << csv << ": " << head;
      ASSERT_GE(w3, 0) << csv << ": " << head;
      std::istringstream body(text);
      std::string line;
      std::getline(body, line);
      int n = 0;
      double w3_max = 0.0;
      while (std::getline(body, line)) {
        std::vector<std::string> cols;
        std::istringstream c(line);
        for (std::string x; std::getline(c, x, ',');) cols.push_back(x);
        ASSERT_GT(cols.size(), static_cast<std::size_t>(std::max({lp, ls, w3})));
        const double link = std::stod(cols[static_cast<std::size_t>(lp)]);
        EXPECT_EQ(cols[static_cast<std::size_t>(ls)], "1") << csv << " line " << n;
        EXPECT_TRUE(std::isfinite(link)) << csv << " line " << n;
        // Link and motor side differ by the transmission's deflection: far below 0.05 rad.
        EXPECT_LT(std::abs(link - std::stod(cols[static_cast<std::size_t>(pos)])), 0.05);
        const double w = std::stod(cols[static_cast<std::size_t>(w3)]);
        EXPECT_TRUE(std::isfinite(w) && w >= 0.0) << csv << " line " << n << ": " << w;
        w3_max = std::max(w3_max, w);
        ++n;
      }
      EXPECT_GT(n, 100) << csv;
      EXPECT_GT(w3_max, 0.0) << csv << ": the network learned nothing";
    }
  }
  stop_daemon(*d);
}

TEST(RejectionTest, EveryBadTrajectoryAndCommandIsRejectedWithItsReasonAndTheRunningOneGoesOn) {
  assert_loopback_only();
  Harness h(1);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  // The running trajectory: 8 s of a slow sine.
  auto good = h.ctl_background(arm, {"send", "--reference", "sine", "--amplitude", "0.1",
                                     "--period", "2", "--duration", "7", "--smoothed", "--wait"});
  ASSERT_TRUE(wait_output(*good, ": accepted", 10000)) << good->output();
  const std::string good_id = trajectory_id_of(good->output());
  ASSERT_FALSE(good_id.empty()) << good->output();
  ASSERT_TRUE(h.wait_state(arm, "tracking", 5000));

  // Semantic refusals by the daemon (files are well-formed): exit 4, the reason's name printed.
  const std::vector<std::pair<std::string, std::string>> bad_files = {
      {"time_from_start,joint_99\n1.0,0.1\n", "unknown_joint"},
      {"time_from_start,joint_10\n1.0,0.1\n0.5,0.2\n", "non_increasing_time"},
      {"time_from_start,joint_10\n1.0,1.3\n", "position_limit"},
      {"time_from_start,joint_10\n0.05,1.0\n", "velocity_limit"},
      {"time_from_start,joint_10,joint_10.velocity,joint_10.acceleration\n1.0,0.1,0.0,900.0\n",
       "acceleration_limit"},
  };
  int i = 0;
  for (const auto& [csv, reason] : bad_files) {
    const std::string path = h.write("bad" + std::to_string(i++) + ".csv", csv);
    const CtlRun r = h.ctl(arm, {"send", "--file", path});
    EXPECT_EQ(r.code, 4) << reason << ": " << r.output;
    EXPECT_NE(r.output.find(reason), std::string::npos) << reason << ": " << r.output;
  }
  const std::string dup = h.write("dup.yaml",
                                  "joint_names: [joint_10, joint_10]\npoints:\n"
                                  "  - {time_from_start: 1.0, positions: [0.1, 0.1]}\n");
  CtlRun dr = h.ctl(arm, {"send", "--file", dup});
  EXPECT_EQ(dr.code, 4) << dr.output;
  EXPECT_NE(dr.output.find("duplicate_joint"), std::string::npos) << dr.output;
  const std::string yaml = h.write("bad.yaml",
                                   "joint_names: [joint_10]\npoints:\n"
                                   "  - {time_from_start: 1.0, positions: [0.1, 0.2]}\n");
  CtlRun r = h.ctl(arm, {"send", "--file", yaml});
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_NE(r.output.find("size_mismatch"), std::string::npos) << r.output;

  // Malformed on the wire (what trocarctl never sends): written raw by the harness.
  ctl::ClientOptions co;
  co.arm = arm;
  co.domain = h.domain();
  co.config = kLoopbackConfig;
  ctl::Client client(co);
  client.wait_matched_trajectories();
  dds::Participant& p = const_cast<dds::Participant&>(client.participant());
  dds::Topic<dds::JointTrajectorySample> topic(p);
  dds::Writer<dds::JointTrajectorySample> writer(
      p, topic, dds::trajectory_qos(arm, std::chrono::milliseconds(250)));
  ASSERT_TRUE([&] {
    const auto end = now_ms() + 5000;
    while (writer.publication_matched().current_count == 0 && now_ms() < end) {
      std::this_thread::sleep_for(5ms);
    }
    return writer.publication_matched().current_count > 0;
  }());
  trajectory::JointTrajectory base;
  base.joint_names = {"joint_10"};
  base.points.push_back({{0.05}, {}, {}, 1.0});
  struct WireCase {
    std::string id;
    std::string reason;
    std::function<void(dds::JointTrajectorySample&)> corrupt;
  };
  const std::vector<WireCase> wire = {
      {"w-arm", "wrong_arm", [](auto& s) { std::strcpy(s.arm_id, "some-other-arm"); }},
      {"w-nan", "non_finite", [](auto& s) { s.points._buffer[0].positions._buffer[0] = NAN; }},
      {"w-enum", "unknown_enum",
       [](auto& s) {
         const std::int32_t v = 7;
         std::memcpy(&s.start, &v, sizeof v);
       }},
      {"w-time", "bad_time",
       [](auto& s) { s.points._buffer[0].time_from_start.nanosec = 2'000'000'000u; }},
      {"w-empty", "empty", [](auto& s) { s.points._length = 0; }},
      {"w-nojoints", "no_joints",
       [](auto& s) {
         s.joint_names._length = 0;
         s.points._buffer[0].positions._length = 0;
       }},
      {good_id, "duplicate_id", [](auto&) {}},
  };
  for (const auto& c : wire) {
    dds::TrajectoryRequest req{c.id, base};
    dds::Sample<dds::JointTrajectorySample> s;
    dds::to_sample(arm, req, *s);
    c.corrupt(*s);
    const dds_return_t wrc = writer.write(*s);
    if (wrc == DDS_RETCODE_BAD_PARAMETER) {
      // Cyclone's own serializer refuses it at the writer (e.g. an enum value out of range): no
      // Cyclone client can put it on the wire, so the daemon can never receive it.
      std::printf("[ note ] %s: refused by the writer itself (%s)\n", c.reason.c_str(),
                  dds::retcode_text(wrc));
      continue;
    }
    ASSERT_EQ(wrc, DDS_RETCODE_OK) << c.reason;
    const auto st = client.next_status(c.id == good_id ? good_id : c.id, 5.0);
    ASSERT_TRUE(st.has_value()) << c.reason << ": no TrajectoryStatus";
    // The good trajectory's own progress reports carry its id too: skip them.
    auto reply = st;
    while (reply && c.id == good_id && reply->outcome == dds::Outcome::kAccepted) {
      reply = client.next_status(good_id, 5.0);
    }
    ASSERT_TRUE(reply.has_value()) << c.reason;
    EXPECT_EQ(reply->outcome, dds::Outcome::kRejected) << c.reason << ": " << reply->reason_text;
    EXPECT_EQ(reply->reason_text.rfind(c.reason, 0), 0u) << reply->reason_text;
    EXPECT_NE(reply->reason_code, 0) << c.reason;
  }

  // Commands the supervisor refuses in this state: exit 4 with the reason.
  r = h.ctl(arm, {"enable"});
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_NE(r.output.find("already_enabled"), std::string::npos) << r.output;
  r = h.ctl(arm, {"reset"});
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_NE(r.output.find("nothing_to_reset"), std::string::npos) << r.output;
  r = h.ctl(arm, {"mode", "adaptive"});  // the sim config starts adaptive
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_NE(r.output.find("already_in_mode"), std::string::npos) << r.output;

  // ...and the running trajectory was untouched: it still succeeds.
  EXPECT_EQ(h.state(arm), "tracking");
  const auto code = good->wait_exit(20000);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << good->output();
  EXPECT_NE(good->output().find("succeeded"), std::string::npos) << good->output();
  stop_daemon(*d);
}

TEST(ClientLostTest, KilledClientMidTrajectoryMakesTheDaemonHoldAndSayWhy) {
  assert_loopback_only();
  Harness h(2);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  // A second client follows the statuses from before the move.
  ctl::ClientOptions co;
  co.arm = arm;
  co.domain = h.domain();
  co.config = kLoopbackConfig;
  ctl::Client observer(co);
  observer.wait_matched_trajectories();
  auto send = h.ctl_background(arm, {"send", "--reference", "sine", "--amplitude", "0.2",
                                     "--period", "2", "--duration", "10", "--smoothed", "--wait"});
  ASSERT_TRUE(wait_output(*send, ": accepted", 10000)) << send->output();
  const std::string id = trajectory_id_of(send->output());
  ASSERT_TRUE(h.wait_state(arm, "tracking", 5000));
  send->kill(SIGKILL);
  ASSERT_TRUE(send->wait_exit(5000).has_value());
  // The trajectory's final status: aborted, reason publisher_lost (106), saying why.
  std::optional<dds::Reply> last;
  for (auto r = observer.next_status(id, 5.0); r; r = observer.next_status(id, 5.0)) {
    last = r;
    if (r->outcome != dds::Outcome::kAccepted) break;
  }
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(last->outcome, dds::Outcome::kAborted) << last->reason_text;
  EXPECT_EQ(last->reason_code, 106) << last->reason_text;
  EXPECT_EQ(last->reason_text.rfind("publisher_lost", 0), 0u) << last->reason_text;
  // Within the lease (0.25 s offered) plus a service cycle the daemon holds and says why.
  EXPECT_TRUE(h.wait_state(arm, "holding", 4000));
  std::string json;
  EXPECT_EQ(h.state(arm, &json), "holding");
  EXPECT_NE(json.find("publisher_lost"), std::string::npos) << json;
  EXPECT_NE(json.find("\"liveliness_lost\":1"), std::string::npos) << json;
  EXPECT_NE(d->output().find("lost liveliness"), std::string::npos) << d->output();
  // The operator takes over: a new command clears the hold's report.
  CtlRun r = h.ctl(arm, {"disable"});
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(h.state(arm), "disabled");
  stop_daemon(*d);
}

TEST(ClientLostTest, ContinuePolicyKeepsTrackingAndReportsTheLoss) {
  assert_loopback_only();
  Harness h(8);
  const std::string arm = arm_for();
  // The shipped sim config with dds.on_client_lost: continue.
  CtlRun def{};
  {
    const std::string log = h.dir() + "/default.yaml";
    Process p({kTrocard, "--print-default-config"}, log);
    ASSERT_EQ(p.wait_exit(10000).value_or(-1), 0);
    def.output = p.output();
  }
  const auto k = def.output.find("on_client_lost: hold");
  ASSERT_NE(k, std::string::npos) << def.output;
  def.output.replace(k, std::strlen("on_client_lost: hold"), "on_client_lost: continue");
  const std::string config = h.write("continue.yaml", def.output);
  auto d = h.start_daemon(arm, {"--config", config});
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  auto send = h.ctl_background(arm, {"send", "--reference", "sine", "--amplitude", "0.2",
                                     "--period", "2", "--duration", "3", "--smoothed", "--wait"});
  ASSERT_TRUE(wait_output(*send, ": accepted", 10000)) << send->output();
  ASSERT_TRUE(h.wait_state(arm, "tracking", 5000));
  send->kill(SIGKILL);
  ASSERT_TRUE(send->wait_exit(5000).has_value());
  std::this_thread::sleep_for(1500ms);
  std::string json;
  EXPECT_EQ(h.state(arm, &json), "tracking") << json;
  EXPECT_NE(json.find("\"liveliness_lost\":1"), std::string::npos) << json;
  EXPECT_TRUE(wait_output(*d, "continuing (dds.on_client_lost: continue)", 3000)) << d->output();
  EXPECT_TRUE(wait_output(*d, "succeeded", 10000)) << d->output();
  stop_daemon(*d);
}

TEST(LateJoinerTest, StatusSeesTheCurrentStateAtOnce) {
  assert_loopback_only();
  Harness h(3);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  std::this_thread::sleep_for(300ms);
  // A client that joins now gets the last ArmStatus from the writer's history at discovery
  // (transient-local), not after the next periodic publication.
  // Exit 0 with --timeout 1.5 is the proof that it came within the client's own timeout;
  // the process's wall time (start-up, discovery) is the machine's, not judged here.
  const CtlRun r = h.ctl(arm, {"status", "--json"}, 1.5);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("\"state\":\"enabled\""), std::string::npos) << r.output;
  stop_daemon(*d);
}

TEST(TwoArmsTest, EachDaemonObeysOnlyItsOwnArmsCommands) {
  assert_loopback_only();
  Harness h(4);
  const std::string a = arm_for("-a"), b = arm_for("-b");
  auto da = h.start_daemon(a);
  auto db = h.start_daemon(b);
  ASSERT_EQ(h.ctl(a, {"enable"}).code, 0);
  EXPECT_EQ(h.state(a), "enabled");
  EXPECT_EQ(h.state(b), "disabled");
  ASSERT_EQ(h.ctl(b, {"enable"}).code, 0);
  ASSERT_EQ(h.ctl(a, {"disable"}).code, 0);
  EXPECT_EQ(h.state(a), "disabled");
  EXPECT_EQ(h.state(b), "enabled");
  // A command for arm b written into arm a's partition: a refuses it (wrong_arm), b never sees it.
  ctl::ClientOptions co;
  co.arm = a;
  co.domain = h.domain();
  co.config = kLoopbackConfig;
  ctl::Client client(co);
  client.wait_matched_commands();
  dds::Participant& p = const_cast<dds::Participant&>(client.participant());
  dds::Topic<dds::CommandSample> topic(p);
  dds::Writer<dds::CommandSample> writer(p, topic,
                                         dds::command_qos(a, std::chrono::milliseconds(250)));
  dds::Topic<dds::CommandReplySample> reply_topic(p);
  dds::Reader<dds::CommandReplySample> replies(p, reply_topic, dds::reply_qos(a));
  const auto end = now_ms() + 5000;
  while ((writer.publication_matched().current_count == 0 ||
          replies.subscription_matched().current_count == 0) &&
         now_ms() < end) {
    std::this_thread::sleep_for(5ms);
  }
  dds::CommandRequest req{"cross-arm", dds::CommandKind::kDisable, control::ControlMode::kPd};
  dds::Sample<dds::CommandSample> s;
  dds::to_sample(b, req, *s);
  ASSERT_EQ(writer.write(*s), DDS_RETCODE_OK);
  std::optional<dds::Reply> got;
  while (!got && now_ms() < end + 5000) {
    (void)replies.take([&](const dds::CommandReplySample& x, const dds_sample_info_t&) {
      auto rr = dds::from_sample(x);
      if (rr && rr.value().id == "cross-arm") got = rr.value();
    });
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->outcome, dds::Outcome::kRejected);
  EXPECT_EQ(got->reason_text.rfind("wrong_arm", 0), 0u) << got->reason_text;
  EXPECT_EQ(h.state(b), "enabled");
  stop_daemon(*da);
  stop_daemon(*db);
}

TEST(DaemonKilledTest, StatusExitsThreeWithinItsTimeoutAndWatcherReportsDeadlineMissed) {
  assert_loopback_only();
  Harness h(5);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  auto watch = h.ctl_background(arm, {"watch"}, 3.0);
  ASSERT_TRUE(wait_output(*watch, "joint_10", 10000)) << watch->output();
  d->kill(SIGKILL);
  ASSERT_TRUE(d->wait_exit(5000).has_value());
  const auto code = watch->wait_exit(15000);
  ASSERT_TRUE(code.has_value()) << watch->output();
  EXPECT_EQ(*code, 3) << watch->output();
  EXPECT_NE(watch->output().find("telemetry deadline missed"), std::string::npos)
      << watch->output();
  const CtlRun r = h.ctl(arm, {"status"}, 2.0);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("no daemon answered within 2 s"), std::string::npos) << r.output;
  // It gives up at its timeout, not later: its wall time is the 2 s plus what this machine takes
  // to start trocarctl and its participant, measured in the same run by the same call with a
  // 10 ms timeout (twice that, and 0.5 s, of slack).
  const CtlRun fixed = h.ctl(arm, {"status"}, 0.01);
  EXPECT_EQ(fixed.code, 3) << fixed.output;
  std::printf("DaemonKilled: status --timeout 2 took %lld ms; --timeout 0.01 took %lld ms\n",
              static_cast<long long>(r.elapsed_ms), static_cast<long long>(fixed.elapsed_ms));
  EXPECT_GE(r.elapsed_ms, 2000);
  EXPECT_LT(r.elapsed_ms, 2000 + 2 * fixed.elapsed_ms + 500);
}

TEST(ShutdownTest, SigtermMidTrajectoryHoldsDisablesAndExitsZero) {
  assert_loopback_only();
  Harness h(6);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  auto send = h.ctl_background(arm, {"send", "--reference", "sine", "--amplitude", "0.2",
                                     "--period", "2", "--duration", "10", "--smoothed", "--wait"});
  ASSERT_TRUE(h.wait_state(arm, "tracking", 8000)) << send->output();
  stop_daemon(*d);
  const std::string log = d->output();
  EXPECT_NE(log.find("controlled stop (SIGTERM)"), std::string::npos) << log;
  // The trajectory ended held (aborted), reported to its client before the daemon went.
  const auto code = send->wait_exit(10000);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 5) << send->output();
  EXPECT_NE(send->output().find("aborted"), std::string::npos) << send->output();
  // The hold (tracking → enabled, the trajectory stopped by it), then the disable.
  EXPECT_NE(log.find("stopped by the hold command"), std::string::npos) << log;
  const auto hold = log.find("state tracking → enabled");
  const auto disabled = log.rfind("state enabled → disabled");
  EXPECT_NE(hold, std::string::npos) << log;
  EXPECT_NE(disabled, std::string::npos) << log;
  if (hold != std::string::npos && disabled != std::string::npos) {
    EXPECT_LT(hold, disabled);
  }
}

TEST(RestartTest, KilledDaemonRestartsDisabledWithTheWeightsOfItsLastCleanStop) {
  // Fault matrix row "daemon restarted": a restarted trocard comes up disabled and
  // reloads the learned weights of its last clean stop; a SIGKILLed run leaves them untouched
  // (weights are written only on a clean stop, never mid-fault or half-written).
  assert_loopback_only();
  Harness h(9);
  const std::string arm = arm_for();
  const std::string state = h.dir() + "/state";
  const std::string config = h.dir() + "/trocard-restart.yaml";
  {
    Process print({kTrocard, "--print-default-config"}, h.dir() + "/default-config.yaml");
    ASSERT_EQ(print.wait_exit(10000), std::optional<int>(0)) << print.output();
    std::string yaml = print.output();
    const std::string key = "state_directory: \"\"";
    ASSERT_NE(yaml.find(key), std::string::npos) << yaml;
    yaml.replace(yaml.find(key), key.size(), "state_directory: \"" + state + "\"");
    std::ofstream(config) << yaml;
  }
  const std::string weights = state + "/" + arm + ".weights";
  const auto learn = [&](const char* seconds) {
    ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
    const CtlRun r = h.ctl(arm,
                           {"send", "--reference", "sine", "--amplitude", "0.2", "--period", "1",
                            "--duration", seconds, "--smoothed", "--wait"},
                           5.0, 30000);
    ASSERT_EQ(r.code, 0) << r.output;
  };
  // Run 1: fresh, learns, stops cleanly: the weights are saved.
  auto d1 = h.start_daemon(arm, {"--config", config});
  EXPECT_NE(d1->output().find("starting fresh: no learned weights"), std::string::npos)
      << d1->output();
  learn("3");
  stop_daemon(*d1);
  EXPECT_NE(d1->output().find("learned weights saved to " + weights), std::string::npos)
      << d1->output();
  const std::string saved = read_file(weights);
  ASSERT_FALSE(saved.empty()) << weights;
  // Run 2: loads them, comes up disabled, learns more, is SIGKILLed: nothing is written.
  auto d2 = h.start_daemon(arm, {"--config", config});
  EXPECT_NE(d2->output().find("learned weights loaded from " + weights), std::string::npos)
      << d2->output();
  EXPECT_EQ(h.state(arm), "disabled");
  learn("2");
  d2->kill(SIGKILL);
  ASSERT_TRUE(d2->wait_exit(5000).has_value());
  EXPECT_EQ(read_file(weights), saved) << "a killed daemon changed the saved weights";
  // Run 3: after the kill, disabled again, with run 1's weights; refuses to move until enabled.
  auto d3 = h.start_daemon(arm, {"--config", config});
  EXPECT_NE(d3->output().find("learned weights loaded from " + weights), std::string::npos)
      << d3->output();
  EXPECT_EQ(h.state(arm), "disabled");
  const CtlRun refused = h.ctl(arm, {"send", "--reference", "sine", "--duration", "1", "--wait"});
  EXPECT_EQ(refused.code, 4) << refused.output;  // rejected: not enabled
  stop_daemon(*d3);
}

TEST(UsageTest, BadOptionsAndFilesExitTwoNamingWhatAndWhy) {
  assert_loopback_only();
  Harness h(7);
  const std::string arm = arm_for();
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"send", "--reference", "square", "--amplitude", "-1"}, "--amplitude"},
      {{"send", "--reference", "triangle"}, "--reference"},
      {{"send"}, "exactly one of --reference or --file"},
      {{"send", "--file", h.write("a.txt", "x")}, "unknown file type"},
      {{"send", "--file", h.write("b.csv", "t,joint_10\n1,0\n")}, "time_from_start"},
      {{"send", "--file", h.write("c.csv", "time_from_start,joint_10\n1,abc\n")}, "b.csv"},
      {{"send", "--file", h.write("d.csv", "time_from_start,joint_10\n1,0,3\n")}, "d.csv:2"},
      {{"send", "--file", h.write("e.yaml", "joint_names: [joint_10]\npoints: []\nspeed: 3\n")},
       "speed"},
      {{"mode", "fast"}, "mode"},
      {{"record", "--out", "x.csv"}, "--duration"},
      {{"frobnicate"}, "subcommand"},
      {{"--domain", "999", "status"}, "--domain"},
  };
  for (const auto& c : cases) {
    const CtlRun r = h.ctl(arm, c.args, 1.0);
    std::string joined;
    for (const auto& a : c.args) joined += a + " ";
    EXPECT_EQ(r.code, 2) << joined << "\n" << r.output;
    if (c.says != "b.csv") {
      EXPECT_NE(r.output.find(c.says), std::string::npos) << joined << "\n" << r.output;
    } else {
      EXPECT_NE(r.output.find("'abc' is not a number"), std::string::npos) << r.output;
    }
  }
}

}  // namespace
// `trocarctl identify` against the real trocard (sim backend, motor encoders only, reliable
// stream): joint 10's stiffness found from the motor's own data within 10 % of the plant's 30
// N·m/rad (identify_test holds the estimator to 5 % on a deterministic recording; here missed
// ticks cut the recording into stretches), and joint 11 refused, naming why: its link is too
// light beside the rotor to be weighed from the motor. The arm's law is given back after each.
TEST(IdentifyTest, FindsJoint10StiffnessOnTheDaemonAndRefusesJoint11FromMotorDataNamingWhy) {
  assert_loopback_only();
  Harness h(11);
  const std::string arm = arm_for();
  auto d = h.start_daemon(arm, {"--dds-reliable-telemetry"});

  const CtlRun r10 = h.ctl(arm, {"identify", "joint_10", "--reliable"}, 10.0, 90000);
  ASSERT_EQ(r10.code, 0) << r10.output << "\n--- trocard:\n" << d->output();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r10.output, m,
                                std::regex("transmission: \\{stiffness: ([0-9.eE+-]+), damping: "
                                           "([0-9.eE+-]+)\\}")))
      << r10.output;
  const double k = std::stod(m[1]);
  const double damping = std::stod(m[2]);
  std::printf("IdentifyTest: joint_10 K %.4g N·m/rad (plant 30), D %.3g\n%s", k, damping,
              r10.output.c_str());
  EXPECT_NEAR(k, 30.0, 3.0) << r10.output;
  EXPECT_GE(damping, 0.0);
  EXPECT_NE(r10.output.find("motor side only"), std::string::npos) << r10.output;

  const CtlRun r11 = h.ctl(arm, {"identify", "joint_11", "--reliable"}, 10.0, 90000);
  EXPECT_EQ(r11.code, 1) << r11.output;
  EXPECT_NE(r11.output.find("shows no transmission mode"), std::string::npos) << r11.output;
  EXPECT_NE(r11.output.find("use a link encoder"), std::string::npos) << r11.output;

  // The procedure ran under PD and gave the arm its law back.
  std::string json;
  EXPECT_EQ(h.state(arm, &json), "enabled");
  EXPECT_NE(json.find("\"mode\":\"adaptive\""), std::string::npos) << json;

  const CtlRun bad = h.ctl(arm, {"identify", "joint_7"}, 5.0);
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("joint 'joint_7' is not one of the arm's (joint_10, joint_11)"),
            std::string::npos)
      << bad.output;
  stop_daemon(*d);
}

}  // namespace trocar::integration

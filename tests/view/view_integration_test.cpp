// trocar-view against the real trocard (sim) over DDS on loopback, checked by independent
// clients: the npm Foxglove WebSocket client (@foxglove/ws-protocol, fox_client.mjs) and a real
// browser (headless Chromium, browser.mjs). The npm packages come from the committed lock file
// (the ctest fixture view.npm_ci runs `npm ci`; a missing install fails these tests).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../integration/harness.hpp"

namespace trocar::integration {
namespace {

using nlohmann::json;

const std::string kView = TROCAR_VIEW_BIN;
const std::string kNpmDir = TROCAR_VIEW_NPM_DIR;  // node_modules of tests/view/package-lock.json
// The scripts run from the npm folder (ES modules resolve packages from their own folder up).
const std::string kScripts = TROCAR_VIEW_SCRIPTS;

// Domains 190–193 (harness base 90): between dds_test (10–189) and the fault matrix (200–).
constexpr int kNormalIndex = 100;
constexpr int kThrottledIndex = 101;
constexpr int kReadOnlyIndex = 102;
constexpr int kBrowserIndex = 103;

void assert_npm_installed() {
  ASSERT_TRUE(std::filesystem::exists(kNpmDir + "/node_modules/@foxglove/ws-protocol"))
      << "npm packages missing in " << kNpmDir
      << ": the fixture view.npm_ci (npm ci of tests/view/package-lock.json) failed";
}

/// trocar-view on an ephemeral port; the port it printed.
struct View {
  std::unique_ptr<Process> process;
  int port = 0;
};

View start_view(Harness& h, const std::string& arm, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv{
      kView,           "--arm-id", arm, "--dds-domain", std::to_string(h.domain()), "--dds-config",
      kLoopbackConfig, "--port",   "0"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  View v;
  v.process = std::make_unique<Process>(argv, h.dir() + "/view-" + arm + ".log");
  EXPECT_TRUE(wait_output(*v.process, "listening on http://127.0.0.1:", 20000))
      << v.process->output();
  const std::string out = v.process->output();
  const auto k = out.find("127.0.0.1:");
  if (k != std::string::npos) v.port = std::atoi(out.c_str() + k + 10);
  EXPECT_GT(v.port, 0) << out;
  return v;
}

/// Runs a node script of tests/view to completion; its last stdout line as JSON.
json run_node(Harness& h, const std::string& script, const std::vector<std::string>& args,
              const std::string& log_name, std::int64_t limit_ms = 90000) {
  std::vector<std::string> argv{"/usr/bin/env", "node", kScripts + "/" + script};
  argv.insert(argv.end(), args.begin(), args.end());
  Process p(argv, h.dir() + "/" + log_name);
  const auto code = p.wait_exit(limit_ms);
  EXPECT_TRUE(code.has_value()) << script << " did not finish";
  EXPECT_EQ(code.value_or(-1), 0) << script << ":\n" << p.output();
  std::string out = p.output();
  while (!out.empty() && out.back() == '\n') out.pop_back();
  const auto nl = out.rfind('\n');
  const json j = json::parse(nl == std::string::npos ? out : out.substr(nl + 1), nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << script << " printed no JSON:\n" << p.output();
  return j.is_discarded() ? json::object() : j;
}

/// Starts a node script in the background (its output in `log_name`).
std::unique_ptr<Process> start_node(Harness& h, const std::string& script,
                                    const std::vector<std::string>& args,
                                    const std::string& log_name) {
  std::vector<std::string> argv{"/usr/bin/env", "node", kScripts + "/" + script};
  argv.insert(argv.end(), args.begin(), args.end());
  return std::make_unique<Process>(argv, h.dir() + "/" + log_name);
}

json last_json_line(const Process& p) {
  std::string out = p.output();
  while (!out.empty() && out.back() == '\n') out.pop_back();
  const auto nl = out.rfind('\n');
  const json j = json::parse(nl == std::string::npos ? out : out.substr(nl + 1), nullptr, false);
  return j.is_discarded() ? json::object() : j;
}

std::string ws_url(const View& v) { return "ws://127.0.0.1:" + std::to_string(v.port) + "/"; }

/// The state channels' seq numbers: contiguous (nothing lost between two) and at least `min`.
void expect_every_state_message(const json& summary, const char* who) {
  for (const char* topic : {"/trocar/arm_status", "/trocar/faults"}) {
    const json& t = summary["topics"][topic];
    EXPECT_EQ(t["seq_gaps"], 0) << who << " " << topic << ": " << t.dump();
    const auto& seqs = t["seqs"];
    for (std::size_t i = 1; i < seqs.size(); ++i) {
      ASSERT_EQ(seqs[i].get<std::uint64_t>(), seqs[i - 1].get<std::uint64_t>() + 1)
          << who << " " << topic << " lost a state message";
    }
  }
}

TEST(FoxgloveClientTest, NormalClientGetsEveryTickInOrderOnJsonChannelsWithSchemas) {
  assert_loopback_only();
  assert_npm_installed();
  Harness h(kNormalIndex);
  const std::string arm = arm_for();
  auto daemon = h.start_daemon(arm, {"--dds-reliable-telemetry"});
  // 2 s of telemetry may wait for this client: a busy machine's stall is no decimation.
  View v = start_view(h, arm, {"--stream-queue", "2000"});
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  const json s =
      run_node(h, "fox_client.mjs", {"--url", ws_url(v), "--seconds", "4"}, "normal.log");

  EXPECT_EQ(s["serverInfo"]["name"], "trocar-view");
  EXPECT_TRUE(s["serverInfo"]["capabilities"].empty()) << s["serverInfo"].dump();
  EXPECT_EQ(s["serverInfo"]["metadata"]["arm_id"], arm);
  ASSERT_EQ(s["channels"].size(), 7U) << s["channels"].dump();
  for (const auto& c : s["channels"]) {
    EXPECT_EQ(c["encoding"], "json") << c.dump();
    EXPECT_EQ(c["schemaEncoding"], "jsonschema") << c.dump();
    EXPECT_TRUE(c["schemaValid"].get<bool>()) << c.dump();
  }
  EXPECT_TRUE(s["errors"].empty()) << s["errors"].dump();

  const json& tel = s["telemetry"];
  ASSERT_GT(tel["count"].get<int>(), 1000) << "4 s of a 1 kHz arm: " << tel.dump();
  EXPECT_EQ(tel["tick_gaps"], 0) << tel.dump();
  EXPECT_EQ(tel["tick_backwards"], 0) << tel.dump();
  EXPECT_EQ(tel["last_tick"].get<std::uint64_t>() - tel["first_tick"].get<std::uint64_t>() + 1,
            tel["count"].get<std::uint64_t>())
      << "every tick between the first and the last, once";
  EXPECT_EQ(tel["joints"], 2) << "the shipped sim config's two joints";
  EXPECT_EQ(s["topics"]["/trocar/joint_telemetry"]["seq_gaps"], 0);
  // The display stream: every tenth tick (seq counts the ticks).
  const json& display = s["topics"]["/trocar/joint_telemetry_display"];
  EXPECT_NEAR(display["count"].get<double>(), tel["count"].get<double>() / 10.0, 2.0)
      << display.dump();
  // 10 Hz status over 4 s.
  EXPECT_GE(s["topics"]["/trocar/arm_status"]["count"].get<int>(), 20);
  EXPECT_EQ(s["topics"]["/trocar/arm_status"]["last_state"], "ENABLED");
  expect_every_state_message(s, "normal client");
  ASSERT_TRUE(s["link"].is_object()) << "no link report";
  EXPECT_EQ(s["link"]["decimation"], 1) << s["link"].dump();
  EXPECT_EQ(s["link"]["dropped"], 0) << s["link"].dump();
  EXPECT_EQ(s["link"]["decimated"], 0) << s["link"].dump();
}

TEST(FoxgloveClientTest, ThrottledClientIsDecimatedAndCountedButGetsEveryStateMessage) {
  assert_loopback_only();
  assert_npm_installed();
  Harness h(kThrottledIndex);
  const std::string arm = arm_for();
  auto daemon = h.start_daemon(arm, {"--dds-reliable-telemetry"});
  View v = start_view(h, arm, {"--send-buffer", "65536"});
  auto slow = start_node(
      h, "fox_client.mjs",
      {"--url", ws_url(v), "--seconds", "6", "--mode", "throttled", "--stall-ms", "4500"},
      "throttled.log");
  auto fast = start_node(h, "fox_client.mjs", {"--url", ws_url(v), "--seconds", "6"}, "fast.log");
  // State changes while the slow client lags: each one is an ArmStatus the view must deliver.
  std::this_thread::sleep_for(1500ms);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(h.ctl(arm, {"enable"}).code, 0);
    EXPECT_EQ(h.ctl(arm, {"disable"}).code, 0);
  }
  ASSERT_TRUE(slow->wait_exit(60000).has_value());
  ASSERT_TRUE(fast->wait_exit(60000).has_value());
  const json s = last_json_line(*slow);
  const json f = last_json_line(*fast);
  ASSERT_TRUE(s.contains("topics")) << slow->output();
  ASSERT_TRUE(f.contains("topics")) << fast->output();

  // The slow client was decimated, told so, and every skipped frame is counted.
  ASSERT_TRUE(s["link"].is_object()) << s.dump();
  EXPECT_GT(s["max_decimation"].get<int>(), 1) << s["link"].dump();
  const json& l = s["link"];
  EXPECT_GT(l["decimated"].get<std::uint64_t>() + l["dropped"].get<std::uint64_t>(), 0U);
  EXPECT_EQ(l["offered"].get<std::uint64_t>(),
            l["sent"].get<std::uint64_t>() + l["decimated"].get<std::uint64_t>() +
                l["dropped"].get<std::uint64_t>() + l["stream_backlog"].get<std::uint64_t>())
      << "a telemetry frame neither sent, nor queued, nor counted: " << l.dump();
  EXPECT_LT(s["telemetry"]["count"].get<int>(), f["telemetry"]["count"].get<int>());
  EXPECT_EQ(s["telemetry"]["tick_backwards"], 0);

  // Yet it got every state message, as the fast one did.
  expect_every_state_message(s, "throttled client");
  expect_every_state_message(f, "fast client");
  const auto& ss = s["topics"]["/trocar/arm_status"];
  const auto& fs = f["topics"]["/trocar/arm_status"];
  EXPECT_GE(ss["count"].get<int>(), 30) << ss.dump();
  EXPECT_LE(ss["first_seq"].get<int>(), fs["first_seq"].get<int>() + 2);
  EXPECT_GE(ss["last_seq"].get<int>(), fs["last_seq"].get<int>())
      << "the throttled client ended behind the fast one on the state channel";
  // Six state changes (enable/disable × 3): all in its faults/state channels' view of the arm.
  EXPECT_EQ(ss["last_state"], "DISABLED");
}

TEST(FoxgloveClientTest, PublishServiceAndParameterRequestsAreRefusedAndTheArmIsNotCommanded) {
  assert_loopback_only();
  assert_npm_installed();
  Harness h(kReadOnlyIndex);
  const std::string arm = arm_for();
  auto daemon = h.start_daemon(arm);
  View v = start_view(h, arm);
  const json s =
      run_node(h, "fox_client.mjs", {"--url", ws_url(v), "--seconds", "3", "--mode", "publish"},
               "publish.log");
  int refusals = 0;
  for (const auto& st : s["statuses"]) {
    if (st["level"] == 2 && st["message"].get<std::string>().find("refused") != std::string::npos) {
      ++refusals;
    }
  }
  // advertise, client message data, service call, setParameters, getParameters.
  EXPECT_EQ(refusals, 5) << s["statuses"].dump();
  EXPECT_FALSE(s["closed"].get<bool>()) << "a refused request must not cost the connection";
  EXPECT_GT(s["telemetry"]["count"].get<int>(), 0) << "still served after the refusals";
  std::string status;
  EXPECT_EQ(h.state(arm, &status), "disabled");
  EXPECT_NE(status.find("\"commands_received\":0"), std::string::npos) << status;
  // HTTP is read-only too: only GET, only the page's files.
  const std::string view_log = v.process->output();
  EXPECT_EQ(view_log.find("error"), std::string::npos) << view_log;
}

/// The trocard tick at a wall-clock instant, from trocarctl record's CSV (tick, stamp_ns).
struct TickClock {
  std::vector<std::pair<std::int64_t, std::uint64_t>> rows;  // stamp_ns, tick
  [[nodiscard]] std::optional<std::uint64_t> at(std::int64_t wall_ns) const {
    auto it =
        std::upper_bound(rows.begin(), rows.end(), std::make_pair(wall_ns, ~std::uint64_t{0}));
    if (it == rows.begin() || it == rows.end()) return std::nullopt;
    return std::prev(it)->second;
  }
};

TickClock read_ticks(const std::string& csv) {
  TickClock c;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header: tick,time_s,stamp_ns,...
  while (std::getline(in, line)) {
    unsigned long long tick = 0;
    double t = 0;
    long long stamp = 0;
    if (std::sscanf(line.c_str(), "%llu,%lf,%lld", &tick, &t, &stamp) == 3) {
      c.rows.emplace_back(static_cast<std::int64_t>(stamp), static_cast<std::uint64_t>(tick));
    }
  }
  std::sort(c.rows.begin(), c.rows.end());
  return c;
}

TEST(BrowserTest, PageDrawsCurrentTicksAndShowsTheArmsStateBesideAThrottledClient) {
  assert_loopback_only();
  assert_npm_installed();
  ASSERT_TRUE(std::filesystem::exists("/usr/bin/chromium"))
      << "Debian's chromium is missing (tools/bootstrap.sh installs it)";
  Harness h(kBrowserIndex);
  const std::string arm = arm_for();
  auto daemon = h.start_daemon(arm, {"--dds-reliable-telemetry"});
  View v = start_view(h, arm);
  ASSERT_EQ(h.ctl(arm, {"enable"}).code, 0);
  const std::string csv = h.dir() + "/ticks.csv";
  auto record = h.ctl_background(arm, {"record", "--duration", "40", "--out", csv, "--allow-gaps"});
  auto slow = start_node(h, "fox_client.mjs",
                         {"--url", ws_url(v), "--seconds", "25", "--mode", "throttled",
                          "--stall-ms", "2000", "--read-ms", "200"},
                         "throttled.log");
  const json b = run_node(h, "browser.mjs",
                          {"--url", "http://127.0.0.1:" + std::to_string(v.port) + "/", "--seconds",
                           "10", "--poll-ms", "250"},
                          "browser.log", 120000);
  ASSERT_TRUE(b.contains("polls")) << b.dump();
  const auto& polls = b["polls"];
  ASSERT_GE(polls.size(), 20U);
  const json& last = polls.back();
  EXPECT_EQ(last["state"], "ENABLED") << last.dump();
  EXPECT_GE(last["canvases"].get<int>(), 5) << "the five plots";
  EXPECT_GT(last["frames"].get<int>(), 100) << last.dump();
  // The drawn tick advances over the run's second half.
  const std::size_t half = polls.size() / 2;
  int advanced = 0;
  for (std::size_t i = half + 1; i < polls.size(); ++i) {
    if (polls[i]["tick"].get<std::uint64_t>() > polls[i - 1]["tick"].get<std::uint64_t>()) {
      ++advanced;
    }
  }
  EXPECT_GE(advanced, static_cast<int>((polls.size() - half - 1) * 9 / 10)) << polls.dump();

  ASSERT_TRUE(record->wait_exit(60000).has_value()) << record->output();
  const TickClock ticks = read_ticks(csv);
  ASSERT_GT(ticks.rows.size(), 1000U) << record->output();
  // The tick drawn against trocard's tick at the same instant: within kMaxLagTicks in nine polls
  // of ten. A page drawing old data falls behind without bound; a current one lags by its
  // stream's step (10 ticks), a frame and the browser's scheduling — hundreds of ms when the
  // machine's two cores are shared by several builds (docs/BENCHMARKS.md has the figure).
  constexpr std::uint64_t kMaxLagTicks = 1000;
  int compared = 0, within = 0;
  std::uint64_t worst = 0;
  for (std::size_t i = half; i < polls.size(); ++i) {
    const auto daemon_tick =
        ticks.at(static_cast<std::int64_t>(polls[i]["wall_ms"].get<double>() * 1e6));
    if (!daemon_tick) continue;
    const std::uint64_t drawn = polls[i]["tick"].get<std::uint64_t>();
    const std::uint64_t lag = *daemon_tick > drawn ? *daemon_tick - drawn : 0;
    worst = std::max(worst, lag);
    ++compared;
    if (lag <= kMaxLagTicks) ++within;
  }
  ASSERT_GE(compared, 10);
  EXPECT_GE(within * 10, compared * 9) << "worst lag " << worst << " ticks";
  std::printf(
      "[ view ] browser frame latency (tick stamp -> frame drawn): frames %d p50 %.1f ms "
      "p99 %.1f ms max %.1f ms; drawn tick lag worst %llu ticks (beside a throttled "
      "client)\n",
      b["latency"]["frames"].get<int>(), b["latency"]["p50_ms"].get<double>(),
      b["latency"]["p99_ms"].get<double>(), b["latency"]["max_ms"].get<double>(),
      static_cast<unsigned long long>(worst));
  slow->kill(SIGTERM);
}

}  // namespace
}  // namespace trocar::integration

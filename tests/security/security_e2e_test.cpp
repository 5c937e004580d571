// DDS Security end to end: the real trocard (sim backend) with the daemon identity of its
// arm, commanded by the real trocarctl with console and monitor identities, all from
// tools/trocar-pki; tampered security files; and outside text (ids) that must not forge log lines.
// Loopback only, domain ids 90–99, bounded waits. Built only when trocard and trocarctl are.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "security_test_support.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/dds/qos.hpp"

namespace {

using namespace trocar::security_testing;

struct E2ePki {
  fs::path root;
  int domain = 0;
  std::string arm_a, arm_b;
  fs::path dir() const { return root / "pki"; }
  fs::path config(const std::string& name) const { return root / (name + ".xml"); }
};

E2ePki* g_pki = nullptr;

class SecureDaemonTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Whether trocard runs at all (sim backend, no DDS): if not, nothing here can be judged.
    const RunResult plain = run(quote(TROCAR_TROCARD) + " --no-dds --duration 0.3");
    trocard_runs_ = plain.exit_code == 0;
    trocard_failure_ = plain.output;
    auto* p = new E2ePki;
    g_pki = p;
    p->domain = test_domain();
    p->root = fs::path(TROCAR_SEC_TMP) / ("e2e-" + std::to_string(getpid()));
    p->arm_a = "ea" + std::to_string(getpid());
    p->arm_b = "eb" + std::to_string(getpid());
    fs::remove_all(p->root);
    fs::create_directories(p->root);
    RunResult r = pki("init-ca " + quote(p->dir()) + " --domains " + std::to_string(p->domain));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const struct {
      const char *role, *name;
      std::string arm;
    } ids[] = {{"daemon", "daemon-a", p->arm_a},
               {"console", "console-a", p->arm_a},
               {"console", "console-b", p->arm_b},
               {"monitor", "monitor-a", p->arm_a}};
    for (const auto& id : ids) {
      r = pki("issue " + quote(p->dir()) + " --role " + id.role + " --name " + id.name + " --arm " +
              id.arm);
      ASSERT_EQ(r.exit_code, 0) << r.output;
      r = pki("config " + quote(p->dir()) + " " + id.name);
      ASSERT_EQ(r.exit_code, 0) << r.output;
      write_file(p->config(id.name), r.output);
    }
    // Another PKI (another identity CA), for a certificate the cart's CA never signed.
    r = pki("init-ca " + quote(p->root / "rogue") + " --domains " + std::to_string(p->domain));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = pki("issue " + quote(p->root / "rogue") + " --role daemon --name daemon-a --arm " +
            p->arm_a);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    if (g_pki != nullptr && std::getenv("TROCAR_SEC_KEEP") == nullptr) {
      std::error_code ec;
      fs::remove_all(g_pki->root, ec);
    }
    delete g_pki;
    g_pki = nullptr;
  }

  void SetUp() override {
    if (!trocard_runs_) {
      GTEST_SKIP() << "trocard does not run even without DDS (not a security failure):\n"
                   << trocard_failure_;
    }
  }

  static inline bool trocard_runs_ = false;
  static inline std::string trocard_failure_;

  const E2ePki& p() const { return *g_pki; }
  fs::path log(const std::string& what) const {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return p().root / (std::string(info->name()) + "-" + what + ".log");
  }

  /// trocard on the sim backend, arm A, with the given Cyclone config, for `seconds`.
  std::unique_ptr<Peer> start_trocard(const fs::path& config, double seconds = 20.0) const {
    return std::make_unique<Peer>(
        std::vector<std::string>{TROCAR_TROCARD, "--arm-id", p().arm_a, "--dds-domain",
                                 std::to_string(p().domain), "--dds-config", config.string(),
                                 "--duration", std::to_string(seconds), "--log-level", "info",
                                 "--dds-reliable-telemetry"},
        log("trocard-err"));
  }
  /// trocarctl with a Cyclone config, bounded by its --timeout (and the 60 s of run()).
  RunResult trocarctl(const fs::path& config, const std::string& arm,
                      const std::string& command) const {
    return run(quote(TROCAR_TROCARCTL) + " --arm " + arm + " --domain " +
               std::to_string(p().domain) + " --dds-config " + quote(config.string()) +
               " --timeout 4 " + command);
  }
  /// Both of trocard's outputs (spdlog may write to either).
  static std::string daemon_log(Peer& d) { return d.output() + d.error_output(); }
  /// Starts trocard with `config` and waits for its DDS interface.
  std::unique_ptr<Peer> start_ready_trocard(const fs::path& config) const {
    auto d = start_trocard(config);
    EXPECT_TRUE(wait_until(
        [&] {
          d->drain(50ms);
          return daemon_log(*d).find("DDS: arm '" + p().arm_a + "'") != std::string::npos;
        },
        15s))
        << d->dump();
    return d;
  }
  /// A copy of `config` with the security file `original` replaced by `replacement`.
  fs::path config_with(const fs::path& config, const fs::path& original,
                       const fs::path& replacement, const std::string& tag) const {
    const std::string uri = "file:" + original.string() + "<";
    std::string xml = read_file(config);
    EXPECT_NE(xml.find(uri), std::string::npos) << uri << " not in " << config;
    const fs::path out = p().root / (tag + ".xml");
    write_file(out, replace_all(xml, uri, "file:" + replacement.string() + "<"));
    return out;
  }
  /// A copy of `original` with `from` replaced by `to` (same length: one signed byte changed).
  fs::path tampered_copy(const fs::path& original, const std::string& from, const std::string& to,
                         const std::string& tag) const {
    std::string text = read_file(original);
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from << " not in " << original;
    EXPECT_EQ(from.size(), to.size());
    if (at != std::string::npos) text.replace(at, from.size(), to);
    const fs::path copy = p().root / (tag + "-" + original.filename().string());
    write_file(copy, text);
    return copy;
  }
  /// trocard must refuse to start with `config`: exit 1, and its output says DDS Security
  /// refused the participant, names `file` as the `kind` of file and gives the likely causes.
  void expect_trocard_names(const fs::path& config, const std::string& kind,
                            const fs::path& file) const {
    auto trocard = start_trocard(config, 5.0);
    const int code = trocard->wait_exit(30s);
    EXPECT_EQ(code, 1) << trocard->dump();
    const std::string out = daemon_log(*trocard);
    EXPECT_NE(out.find("dds_create_participant: domain " + std::to_string(p().domain)),
              std::string::npos)
        << out;
    EXPECT_NE(out.find("DDS Security refused the participant"), std::string::npos) << out;
    EXPECT_NE(out.find(kind + " 'file:" + file.string() + "'"), std::string::npos)
        << "the message does not name the " << kind << " " << file << ":\n"
        << out;
    EXPECT_NE(out.find("signature does not verify"), std::string::npos) << out;
    EXPECT_NE(out.find("expired"), std::string::npos) << out;
  }
};

TEST_F(SecureDaemonTest, AcceptsEnableFromAnAuthorisedConsoleAndIgnoresOthers) {
  auto trocard = start_trocard(p().config("daemon-a"));
  ASSERT_TRUE(wait_until(
      [&] {
        trocard->drain(50ms);
        return daemon_log(*trocard).find("DDS: arm '" + p().arm_a + "'") != std::string::npos;
      },
      15s))
      << trocard->dump();

  // Without an identity: no daemon is ever found (exit 3), the daemon logs no command.
  RunResult r = trocarctl(TROCAR_DDS_LOOPBACK_CONFIG, p().arm_a, "enable");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  // A console of arm B commanding arm A: its own participant refuses the writer.
  RunResult other = trocarctl(p().config("console-b"), p().arm_a, "enable");
  EXPECT_NE(other.exit_code, 0) << other.output;
  EXPECT_NE(other.output.find("Not Allowed By Security"), std::string::npos) << other.output;
  trocard->drain(300ms);
  EXPECT_EQ(daemon_log(*trocard).find("DDS: command '"), std::string::npos)
      << "an unauthorised command reached the daemon:\n"
      << trocard->dump();

  // The authorised console: accepted and executed.
  r = trocarctl(p().config("console-a"), p().arm_a, "enable");
  EXPECT_EQ(r.exit_code, 0) << r.output << trocard->dump();
  r = trocarctl(p().config("console-a"), p().arm_a, "status --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("enabled"), std::string::npos) << r.output;
  trocard->drain(300ms);
  EXPECT_EQ(count_of(daemon_log(*trocard), "DDS: command '"), 1U) << trocard->dump();
  r = trocarctl(p().config("console-a"), p().arm_a, "disable");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST_F(SecureDaemonTest, TamperedPermissionsStopStartupWithAClearError) {
  const fs::path perm = p().dir() / "identities/daemon-a/permissions.p7s";
  std::string text = read_file(perm);
  const auto at = text.find("<partition>" + p().arm_a);
  ASSERT_NE(at, std::string::npos);
  text[at + 12] = 'X';  // one byte of the arm id, after signing
  const fs::path tampered = p().root / "tampered-permissions.p7s";
  write_file(tampered, text);
  const fs::path config = p().root / "tampered-daemon-a.xml";
  write_file(config, replace_all(read_file(p().config("daemon-a")), "file:" + perm.string() + "<",
                                 "file:" + tampered.string() + "<"));
  auto trocard = start_trocard(config, 5.0);
  const int code = trocard->wait_exit(30s);
  EXPECT_NE(code, 0) << trocard->dump();
  EXPECT_NE(code, -1) << "trocard kept running with tampered permissions\n" << trocard->dump();
  const std::string out = daemon_log(*trocard);
  EXPECT_NE(out.find("Error occurred while validating local permissions"), std::string::npos)
      << out;
  EXPECT_NE(out.find("signature failure"), std::string::npos) << out;
  EXPECT_NE(out.find("dds_create_participant"), std::string::npos) << out;
}

// --- the monitor role: read-only commands create only what they read ---------------------------

TEST_F(SecureDaemonTest, MonitorRunsStatusWatchAndRecordButEnableNamesTheMissingPermission) {
  auto trocard = start_ready_trocard(p().config("daemon-a"));
  const fs::path monitor = p().config("monitor-a");

  RunResult r = trocarctl(monitor, p().arm_a, "status --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"state\":\"disabled\""), std::string::npos) << r.output;
  r = trocarctl(monitor, p().arm_a, "watch --duration 1");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("arm " + p().arm_a + ": disabled"), std::string::npos) << r.output;
  const fs::path csv = p().root / "monitor-record.csv";
  r = trocarctl(monitor, p().arm_a, "record --duration 0.5 --out " + quote(csv.string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  // 0.5 s at 1 kHz (the telemetry is not decimated by default): hundreds of rows.
  EXPECT_GT(count_of(read_file(csv), "\n"), 100U) << r.output;

  r = trocarctl(monitor, p().arm_a, "enable");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("DDS Security does not permit this identity to publish "
                          "trocar/v1/command"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("partition '" + p().arm_a + "'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Not Allowed By Security"), std::string::npos) << r.output;
  r = trocarctl(monitor, p().arm_a, "send --reference sine --duration 1");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("publish trocar/v1/joint_trajectory"), std::string::npos) << r.output;
  trocard->drain(300ms);
  EXPECT_EQ(daemon_log(*trocard).find("DDS: command '"), std::string::npos) << trocard->dump();

  // The operator (console) identity does everything as before.
  const fs::path console = p().config("console-a");
  r = trocarctl(console, p().arm_a, "enable");
  EXPECT_EQ(r.exit_code, 0) << r.output << trocard->dump();
  r = trocarctl(console, p().arm_a, "status");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("arm " + p().arm_a + ": enabled"), std::string::npos) << r.output;
  const fs::path csv2 = p().root / "console-record.csv";
  r = trocarctl(console, p().arm_a, "record --duration 0.5 --out " + quote(csv2.string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = trocarctl(console, p().arm_a, "watch --duration 1");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = trocarctl(console, p().arm_a, "disable");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

// --- a tampered or foreign security file: the error names the file and the likely cause ---------

TEST_F(SecureDaemonTest, TamperedGovernanceStopsStartupNamingTheGovernanceFile) {
  const fs::path gov = p().dir() / "governance.p7s";
  const fs::path bad = tampered_copy(gov, "<data_protection_kind>ENCRYPT",
                                     "<data_protection_kind>ENCRYPS", "tampered-gov");
  expect_trocard_names(config_with(p().config("daemon-a"), gov, bad, "tampered-gov"), "governance",
                       bad);
}

TEST_F(SecureDaemonTest, TamperedPermissionsStopStartupNamingThePermissionsFile) {
  const fs::path perm = p().dir() / "identities/daemon-a/permissions.p7s";
  const fs::path bad = tampered_copy(perm, "<partition>" + p().arm_a,
                                     "<partition>X" + p().arm_a.substr(1), "tampered-perm");
  expect_trocard_names(config_with(p().config("daemon-a"), perm, bad, "tampered-perm"),
                       "permissions", bad);
}

TEST_F(SecureDaemonTest, CertificateOfAnotherCaStopsStartupNamingTheCertificateAndTheCa) {
  const fs::path id = p().dir() / "identities/daemon-a";
  const fs::path rogue = p().root / "rogue/identities/daemon-a";
  fs::path config =
      config_with(p().config("daemon-a"), id / "cert.pem", rogue / "cert.pem", "rogue-cert-step");
  config = config_with(config, id / "key.pem", rogue / "key.pem", "rogue-cert");
  expect_trocard_names(config, "identity certificate", rogue / "cert.pem");
  auto trocard = start_trocard(config, 5.0);
  EXPECT_EQ(trocard->wait_exit(30s), 1);
  EXPECT_NE(daemon_log(*trocard).find("identity CA 'file:" + (p().dir() / "ca").string()),
            std::string::npos)
      << trocard->dump();
}

TEST_F(SecureDaemonTest, MissingPrivateKeyIsNamedAsUnreadable) {
  const fs::path key = p().dir() / "identities/daemon-a/key.pem";
  const fs::path gone = p().root / "no-such-key.pem";
  auto trocard = start_trocard(config_with(p().config("daemon-a"), key, gone, "missing-key"), 5.0);
  EXPECT_EQ(trocard->wait_exit(30s), 1) << trocard->dump();
  const std::string out = daemon_log(*trocard);
  EXPECT_NE(out.find("the private key '" + gone.string() +
                     "' cannot be read (No such file or directory)"),
            std::string::npos)
      << out;
}

TEST_F(SecureDaemonTest, TrocarctlWithATamperedPermissionsFileNamesItToo) {
  const fs::path perm = p().dir() / "identities/console-a/permissions.p7s";
  const fs::path bad = tampered_copy(perm, "<partition>" + p().arm_a,
                                     "<partition>X" + p().arm_a.substr(1), "ctl-tampered-perm");
  const RunResult r = trocarctl(config_with(p().config("console-a"), perm, bad, "ctl-tampered"),
                                p().arm_a, "status");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("DDS Security refused the participant"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("permissions 'file:" + bad.string() + "'"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("signature does not verify"), std::string::npos) << r.output;
}

// --- outside text in trocard's log ------------------------------------------------------------

constexpr const char* kForged = "2026-12-16T17:00:00.000 critical FORGED LINE";

/// The lines of `log` that start with the forged text, or hold an ESC or CR byte.
std::string leaking_lines(const std::string& log) {
  std::string leaks;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with(kForged) || line.find('\x1b') != std::string::npos ||
        line.find('\r') != std::string::npos) {
      leaks += "  " + line + "\n";
    }
  }
  return leaks;
}

TEST_F(SecureDaemonTest, IdsWithNewlinesAndEscapesForgeNoLogLineAndReachNoTerminal) {
  auto trocard = start_ready_trocard(TROCAR_DDS_LOOPBACK_CONFIG);
  trocar::ctl::ClientOptions o;
  o.arm = p().arm_a;
  o.domain = p().domain;
  o.config = TROCAR_DDS_LOOPBACK_CONFIG;
  o.timeout_s = 10;
  trocar::ctl::Client client(o);
  (void)client.wait_status(10);

  trocar::trajectory::JointTrajectory t;
  t.joint_names = {"joint_10"};
  t.points.resize(2);
  t.points[0].time_from_start = 0.5;
  t.points[0].positions = {0.0};
  t.points[1].time_from_start = 1.0;
  t.points[1].positions = {0.01};
  const std::string traj_id = std::string("inj\n") + kForged + "\x1b[2J";
  EXPECT_EQ(client.send(t, traj_id), traj_id);

  // A command whose request id forges a line with CR and clears the screen with ESC.
  namespace dds = trocar::dds;
  const dds::Topic<dds::CommandSample> topic(client.participant());
  dds::Writer<dds::CommandSample> writer(
      client.participant(), topic, dds::command_qos(p().arm_a, trocar::ctl::seconds(o.lease_s)));
  ASSERT_TRUE(wait_until([&] { return writer.publication_matched().current_count > 0; }, 10s));
  dds::CommandRequest req;
  req.request_id = std::string("cmd\r") + kForged + "\x1b[2J";
  req.kind = dds::CommandKind::kHold;
  dds::Sample<dds::CommandSample> sample;
  dds::to_sample(p().arm_a, req, *sample);
  ASSERT_GE(writer.write(*sample), 0);

  // Both refusals (control characters in the ids) logged: each mentions the forged text once.
  ASSERT_TRUE(wait_until(
      [&] {
        trocard->drain(50ms);
        return count_of(daemon_log(*trocard), "FORGED LINE") >= 2;
      },
      10s))
      << trocard->dump();
  trocard->drain(300ms);
  const std::string log = daemon_log(*trocard);
  // gtest prints the strings escaped, so the failure itself does not drive the terminal.
  EXPECT_EQ(leaking_lines(log), "") << "trocard's log lines that leak outside text (above)";
  EXPECT_EQ(log.find('\x1b'), std::string::npos);
}

TEST_F(SecureDaemonTest, ArmIdFromTheCommandLineForgesNoLogLine) {
  const std::string arm = std::string("a\n") + kForged + "\x1b[2J";
  Peer trocard(
      {TROCAR_TROCARD, "--arm-id", arm, "--no-dds", "--duration", "0.3", "--log-level", "info"},
      log("trocard-err"));
  EXPECT_EQ(trocard.wait_exit(30s), 0) << trocard.dump();
  const std::string out = daemon_log(trocard);
  EXPECT_NE(out.find("trocard a\\n2026-12-16T17:00:00.000 critical FORGED LINE\\x1b[2J: "),
            std::string::npos)
      << out;
  EXPECT_EQ(leaking_lines(out), "") << out;
}

// trocarctl plot writes a gnuplot script; joint names come from the recorded CSV, i.e. from the
// daemon's telemetry. A quote in one must not end the gnuplot string and run a shell command.
TEST_F(SecureDaemonTest, PlotOfARecordWithAHostileJointNameRunsNoShellCommand) {
  const fs::path marker = p().root / "plot-ran-a-shell-command";
  const fs::path png = p().root / "hostile.png";
  const std::string joint = "a'; system 'touch " + marker.string() + "'; print '";
  const fs::path csv = p().root / "hostile.csv";
  write_file(csv, "tick,time_s,stamp_ns,monotonic_ns," + joint + ".desired," + joint +
                      ".position," + joint + ".error\n1,0.0,0,0,0,0,0\n2,0.001,0,0,0.1,0.1,0\n");
  const RunResult r = run(quote(TROCAR_TROCARCTL) + " plot " + quote(csv.string()) + " --out " +
                          quote(png.string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(png)) << r.output;
  EXPECT_FALSE(fs::exists(marker)) << "gnuplot ran the joint name as a command\n" << r.output;
}

}  // namespace

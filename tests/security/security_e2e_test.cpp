// DDS Security end to end (issue 7): the real trocard (sim backend) with the daemon identity of its
// arm, commanded by the real trocarctl with console identities, all from tools/trocar-pki.
// Loopback only, domain ids 90–99, bounded waits. Built only when trocard and trocarctl are.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "security_test_support.hpp"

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
               {"console", "console-b", p->arm_b}};
    for (const auto& id : ids) {
      r = pki("issue " + quote(p->dir()) + " --role " + id.role + " --name " + id.name + " --arm " +
              id.arm);
      ASSERT_EQ(r.exit_code, 0) << r.output;
      r = pki("config " + quote(p->dir()) + " " + id.name);
      ASSERT_EQ(r.exit_code, 0) << r.output;
      write_file(p->config(id.name), r.output);
    }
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
                                 "--duration", std::to_string(seconds), "--log-level", "info"},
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

}  // namespace

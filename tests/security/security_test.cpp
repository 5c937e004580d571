// DDS Security: tools/trocar-pki's PKI and documents, and what Cyclone's built-in
// plugins make of them, with real participants on loopback.
//
// The PKI is made at test time in the build tree (TROCAR_SEC_TMP/<pid>), never committed. Every
// identity runs in its own process (sec_peer; Cyclone has one security configuration per domain
// per process, as on the cart). Domain ids 90–99 (from the pid; TROCAR_SEC_TEST_DOMAIN overrides),
// away from the plain DDS suites' 10–89; arm ids carry the pid. Every wait is bounded.
//
// Negative tests run an authorised console beside the intruder: the daemon matching and hearing
// the authorised one proves the set-up works, so "the intruder got nothing" is not a dead network.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <regex>
#include <string>
#include <vector>

#include "security_test_support.hpp"

namespace {

using namespace trocar::security_testing;

// --- the PKI of the suite ---------------------------------------------------------------------

/// The suite's PKIs, made once: `main` (the cart's), `rogue` (another CA), `signonly` (governance
/// with SIGN instead of ENCRYPT, the sniffing test's control).
struct Pki {
  fs::path root;
  int domain = 0;
  std::string arm_a, arm_b;

  fs::path dir(const std::string& pki) const { return root / pki; }
  fs::path config(const std::string& pki, const std::string& name) const {
    return root / (pki + "-" + name + ".xml");
  }
  /// Writes `trocar-pki config` of an identity to config(pki, name).
  void write_config(const std::string& pki_name, const std::string& name) const {
    const RunResult r = pki("config " + quote(dir(pki_name)) + " " + name);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    write_file(config(pki_name, name), r.output);
  }
  void issue(const std::string& pki_name, const std::string& role, const std::string& name,
             const std::string& arm) const {
    const RunResult r = pki("issue " + quote(dir(pki_name)) + " --role " + role + " --name " +
                            name + " --arm " + quote(arm));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    write_config(pki_name, name);
  }
};

Pki* g_pki = nullptr;
constexpr auto kExit = 20s;  // bound on a peer's own run time + teardown

class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto* p = new Pki;
    p->domain = test_domain();
    p->root = fs::path(TROCAR_SEC_TMP) / std::to_string(getpid());
    p->arm_a = "sa" + std::to_string(getpid());
    p->arm_b = "sb" + std::to_string(getpid());
    fs::remove_all(p->root);
    fs::create_directories(p->root);
    g_pki = p;
    const std::string domains = " --domains " + std::to_string(p->domain);
    for (const char* name : {"main", "rogue"}) {
      const RunResult r = pki("init-ca " + quote(p->dir(name)) + domains);
      ASSERT_EQ(r.exit_code, 0) << r.output;
    }
    const RunResult r =
        pki("init-ca " + quote(p->dir("signonly")) + domains + " --protection sign");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    p->issue("main", "daemon", "daemon-a", p->arm_a);
    p->issue("main", "daemon", "daemon-b", p->arm_b);
    p->issue("main", "console", "console-a", p->arm_a);
    p->issue("main", "console", "console-r", p->arm_a);  // revoked by RevokedConsoleNeverMatches
    p->issue("main", "monitor", "monitor-a", p->arm_a);
    p->issue("rogue", "console", "console-a", p->arm_b);  // same subject as main's console-a
    p->issue("signonly", "daemon", "daemon-a", p->arm_a);
    p->issue("signonly", "monitor", "monitor-a", p->arm_a);
  }
  static void TearDownTestSuite() {
    if (g_pki != nullptr && std::getenv("TROCAR_SEC_KEEP") == nullptr) {
      std::error_code ec;
      fs::remove_all(g_pki->root, ec);
    }
    delete g_pki;
    g_pki = nullptr;
  }

  const Pki& p() const { return *g_pki; }
  fs::path log(const std::string& what) const {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return p().root / (std::string(info->name()) + "-" + what + ".err");
  }
  std::unique_ptr<Peer> start(const std::string& role, const fs::path& config,
                              const std::string& arm, double seconds,
                              const std::string& marker = "m") const {
    return std::make_unique<Peer>(
        std::vector<std::string>{role, "--domain", std::to_string(p().domain), "--config",
                                 config.string(), "--arm", arm, "--seconds",
                                 std::to_string(seconds), "--marker", marker},
        log(role + "-" + marker));
  }
  /// Starts a daemon-side peer and waits until its readers exist.
  std::unique_ptr<Peer> start_daemon(const fs::path& config, const std::string& arm,
                                     double seconds = 5.5, const std::string& marker = "j0") const {
    auto d = start("daemon", config, arm, seconds, marker);
    EXPECT_TRUE(d->wait_for("READY", 10s)) << d->dump();
    return d;
  }
  /// Runs a daemon of `pki_name` publishing telemetry with joint name `marker`, capturing every
  /// packet it sends and receives (Cyclone's Tracing/PacketCaptureFile: the bytes on the wire,
  /// after the security encoding), and that PKI's monitor. @return the capture.
  std::string capture_telemetry(const std::string& pki_name, const std::string& marker,
                                int* received) const {
    const fs::path pcap = p().root / (pki_name + "-telemetry.pcap");
    std::string xml = read_file(p().config(pki_name, "daemon-a"));
    const std::string anchor = "<OutputFile>stderr</OutputFile>";
    const auto at = xml.find(anchor);
    EXPECT_NE(at, std::string::npos) << xml;
    if (at == std::string::npos) return {};
    xml.replace(at, anchor.size(),
                anchor + "\n      <PacketCaptureFile>" + pcap.string() + "</PacketCaptureFile>");
    const fs::path config = p().root / (pki_name + "-daemon-a-capture.xml");
    write_file(config, xml);
    auto daemon = start_daemon(config, p().arm_a, 4.0, marker);
    auto monitor = start("monitor", p().config(pki_name, "monitor-a"), p().arm_a, 3.0);
    EXPECT_TRUE(monitor->wait_for("TELEMETRY " + p().arm_a + " " + marker, 10s)) << monitor->dump();
    EXPECT_EQ(monitor->wait_exit(kExit), 0) << monitor->dump();
    EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
    *received = monitor->count("TELEMETRY");
    return read_file(pcap);
  }
};

// --- the tool ---------------------------------------------------------------------------------

TEST_F(SecurityTest, PkiToolRefusesInvalidArgumentsWithAClearMessage) {
  const std::string dir = quote(p().dir("main"));
  const struct {
    std::string args, message;
  } cases[] = {
      {"issue " + dir + " --role admin --name x --arm a",
       "--role 'admin': not daemon, console or monitor"},
      {"issue " + dir + " --role daemon --name d2 --arm a --arm b",
       "a daemon serves exactly one arm"},
      {"issue " + dir + " --role console --name c2 --arm '*'",
       "only a monitor may watch every arm"},
      {"issue " + dir + " --role console --name 'bad name' --arm a", "--name 'bad name'"},
      {"issue " + dir + " --role console --name c3 --arm 'a/b'", "--arm 'a/b': an arm id is"},
      {"issue " + dir + " --role console --name c4", "--arm is required"},
      {"issue " + dir + " --role console --name console-a --arm a", "use --force to re-key"},
      {"init-ca " + dir, "exists: refusing to overwrite a CA"},
      {"init-ca " + quote(p().root / "x") + " --domains 300", "domain ids are 0..232"},
      {"init-ca " + quote(p().root / "x") + " --domains 9-3", "range is empty"},
      {"config " + dir + " nobody", "no identity 'nobody'"},
      {"issue " + quote(p().root / "none") + " --role console --name c --arm a",
       "is not a trocar PKI"},
      {"frobnicate", "unknown command 'frobnicate'"},
  };
  for (const auto& c : cases) {
    const RunResult r = pki(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos)
        << c.args << "\nexpected: " << c.message << "\ngot: " << r.output;
  }
  EXPECT_FALSE(fs::exists(p().root / "x")) << "a refused init-ca left a directory";
}

TEST_F(SecurityTest, DocumentsAreSignedAndPermissionsNameTheCertificateSubjectInRfc2253) {
  const fs::path main = p().dir("main");
  for (const char* name : {"daemon-a", "daemon-b", "console-a", "monitor-a"}) {
    const RunResult v = pki("verify " + quote(main) + " " + name);
    EXPECT_EQ(v.exit_code, 0) << v.output;
    const RunResult s = run("openssl x509 -noout -subject -nameopt RFC2253 -in " +
                            quote(main / "identities" / name / "cert.pem"));
    ASSERT_EQ(s.exit_code, 0) << s.output;
    std::string subject = s.output.substr(s.output.find('=') + 1);
    subject.erase(subject.find_last_not_of("\n ") + 1);
    EXPECT_EQ(subject, std::string("CN=") + name +
                           ",OU=" + std::string(name).substr(0, std::string(name).find('-')) +
                           ",O=trocar cart");
    const std::string perm = read_file(main / "identities" / name / "permissions.p7s");
    EXPECT_NE(perm.find("<subject_name>" + subject + "</subject_name>"), std::string::npos) << perm;
    EXPECT_NE(
        perm.find("Content-Type: multipart/signed; protocol=\"application/x-pkcs7-signature\""),
        std::string::npos);
  }
  const std::string gov_xml = read_file(main / "governance.xml");
  EXPECT_TRUE(gov_xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n")) << gov_xml;
  const std::string gov = read_file(main / "governance.p7s");
  for (const char* expected :
       {"<allow_unauthenticated_participants>false</allow_unauthenticated_participants>",
        "<enable_join_access_control>true</enable_join_access_control>",
        "<rtps_protection_kind>SIGN</rtps_protection_kind>",
        "<discovery_protection_kind>ENCRYPT</discovery_protection_kind>",
        "<topic_expression>trocar/v1/*</topic_expression>",
        "<enable_read_access_control>true</enable_read_access_control>",
        "<enable_write_access_control>true</enable_write_access_control>",
        "<metadata_protection_kind>ENCRYPT</metadata_protection_kind>",
        "<data_protection_kind>ENCRYPT</data_protection_kind>"}) {
    EXPECT_NE(gov.find(expected), std::string::npos) << "governance lacks " << expected;
  }
  // Only trocar/v1/* and the ROS 2 profile's rt/* may be created.
  EXPECT_EQ(count_of(gov, "<topic_rule>"), 2U);
  EXPECT_NE(gov.find("<topic_expression>rt/*</topic_expression>"), std::string::npos);
  // A console publishes on its arm's partition only; a monitor publishes nothing.
  const std::string console = read_file(main / "identities/console-a/permissions.xml");
  const std::string pub = console.substr(console.find("<publish>"),
                                         console.find("</publish>") - console.find("<publish>"));
  EXPECT_NE(pub.find("<topic>trocar/v1/command</topic>"), std::string::npos);
  EXPECT_NE(pub.find("<topic>trocar/v1/joint_trajectory</topic>"), std::string::npos);
  EXPECT_EQ(count_of(pub, "<partition>"), 1U);
  EXPECT_NE(pub.find("<partition>" + p().arm_a + "</partition>"), std::string::npos);
  EXPECT_EQ(count_of(console, "<default>DENY</default>"), 1U);
  // The ROS 2 profile's topics: its arm's namespace only, in the default partition (a rule
  // without a partitions element), as ROS 2 publishes.
  const std::size_t ros_at = console.find("<publish>", console.find("</publish>"));
  ASSERT_NE(ros_at, std::string::npos) << console;
  const std::string ros_pub = console.substr(ros_at, console.find("</publish>", ros_at) - ros_at);
  EXPECT_NE(ros_pub.find("<topic>rt/" + p().arm_a + "/servo_jp</topic>"), std::string::npos)
      << ros_pub;
  EXPECT_NE(ros_pub.find("<topic>rt/" + p().arm_a + "/state_command</topic>"), std::string::npos);
  EXPECT_EQ(ros_pub.find("<partition"), std::string::npos) << ros_pub;
  EXPECT_EQ(ros_pub.find("measured_js"), std::string::npos) << "a console publishes no telemetry";
  const std::string monitor = read_file(main / "identities/monitor-a/permissions.xml");
  EXPECT_EQ(monitor.find("<publish>"), std::string::npos) << monitor;
}

// --- authentication and access control ---------------------------------------------------------

TEST_F(SecurityTest, AuthorisedConsoleCommandAndTrajectoryReachTheDaemon) {
  auto daemon = start_daemon(p().config("main", "daemon-a"), p().arm_a);
  auto console = start("console", p().config("main", "console-a"), p().arm_a, 4.0, "good");
  EXPECT_TRUE(daemon->wait_for("COMMAND " + p().arm_a + " good-", 10s)) << daemon->dump();
  EXPECT_TRUE(daemon->wait_for("TRAJECTORY " + p().arm_a + " good-", 10s)) << daemon->dump();
  EXPECT_EQ(console->wait_exit(kExit), 0) << console->dump();
  EXPECT_EQ(console->max_matched("command"), 1) << console->dump();
  EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
}

TEST_F(SecurityTest, ParticipantWithoutSecurityNeverMatches) {
  auto daemon = start_daemon(p().config("main", "daemon-a"), p().arm_a);
  auto intruder = start("console", TROCAR_DDS_LOOPBACK_CONFIG, p().arm_a, 4.0, "evil");
  auto console = start("console", p().config("main", "console-a"), p().arm_a, 4.0, "good");
  EXPECT_EQ(intruder->wait_exit(kExit), 0) << intruder->dump();
  EXPECT_EQ(console->wait_exit(kExit), 0) << console->dump();
  EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
  EXPECT_GT(daemon->count("COMMAND " + p().arm_a + " good-"), 0) << daemon->dump();
  EXPECT_FALSE(daemon->any_contains("evil")) << daemon->dump();
  EXPECT_EQ(daemon->max_matched("command"), 1) << daemon->dump();
  EXPECT_EQ(intruder->max_matched("command"), 0) << intruder->dump();
  EXPECT_GT(intruder->count("WROTE"), 0) << "the intruder did write (to nobody)";
}

TEST_F(SecurityTest, IdentityFromAnotherCaNeverMatches) {
  // The rogue console has the same subject as the cart's console-a and permissions for arm B,
  // all signed by its own CAs.
  auto daemon = start_daemon(p().config("main", "daemon-b"), p().arm_b);
  auto intruder = start("console", p().config("rogue", "console-a"), p().arm_b, 4.0, "evil");
  EXPECT_EQ(intruder->wait_exit(kExit), 0) << intruder->dump();
  EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
  EXPECT_FALSE(daemon->any_contains("evil")) << daemon->dump();
  EXPECT_EQ(daemon->max_matched("command"), 0) << daemon->dump();
  EXPECT_EQ(intruder->max_matched("command"), 0) << intruder->dump();
  EXPECT_NE(intruder->error_output().find("Certificate not valid"), std::string::npos)
      << intruder->dump();
}

TEST_F(SecurityTest, ConsoleForArmACannotCommandArmB) {
  auto daemon_b = start_daemon(p().config("main", "daemon-b"), p().arm_b);
  // console-a on arm B: its own participant refuses to create writers outside its permissions.
  auto console = start("console", p().config("main", "console-a"), p().arm_b, 3.0, "evil");
  ASSERT_TRUE(console->wait_for("READY", 10s)) << console->dump();
  EXPECT_TRUE(console->any_contains(
      "REFUSED command writer: dds_create_writer: trocar/v1/command: Not Allowed By Security"))
      << console->dump();
  EXPECT_TRUE(
      console->any_contains("REFUSED trajectory writer: dds_create_writer: "
                            "trocar/v1/joint_trajectory: Not Allowed By Security"))
      << console->dump();
  EXPECT_EQ(console->wait_exit(kExit), 0) << console->dump();
  EXPECT_EQ(daemon_b->wait_exit(kExit), 0) << daemon_b->dump();
  EXPECT_FALSE(daemon_b->any_contains("evil")) << daemon_b->dump();
  EXPECT_EQ(daemon_b->max_matched("command"), 0) << daemon_b->dump();
}

TEST_F(SecurityTest, ForgedPermissionsForArmBAreRejectedByTheDaemon) {
  // The cart's console-a identity (certificate and key) with permissions for arm B signed by a
  // permissions CA of its own: it passes its own local checks, the daemon of B refuses it.
  std::string xml = read_file(p().config("rogue", "console-a"));
  const std::string rogue = p().dir("rogue").string(), main = p().dir("main").string();
  for (const char* f : {"/ca/identity_ca.pem", "/identities/console-a/cert.pem",
                        "/identities/console-a/key.pem", "/ca/crl.pem"}) {
    xml = replace_all(xml, "file:" + rogue + f + "<", "file:" + main + f + "<");
  }
  const fs::path forged = p().root / "forged-console-a.xml";
  write_file(forged, xml);
  auto daemon_b = start_daemon(p().config("main", "daemon-b"), p().arm_b);
  auto intruder = start("console", forged, p().arm_b, 4.0, "evil");
  ASSERT_TRUE(intruder->wait_for("READY", 10s)) << intruder->dump();
  EXPECT_FALSE(intruder->any_contains("REFUSED")) << "its own (forged) permissions allow it";
  EXPECT_EQ(intruder->wait_exit(kExit), 0) << intruder->dump();
  EXPECT_EQ(daemon_b->wait_exit(kExit), 0) << daemon_b->dump();
  EXPECT_FALSE(daemon_b->any_contains("evil")) << daemon_b->dump();
  EXPECT_EQ(daemon_b->max_matched("command"), 0) << daemon_b->dump();
  EXPECT_NE(daemon_b->error_output().find("Could not get remote participant"), std::string::npos)
      << daemon_b->dump();
}

TEST_F(SecurityTest, MonitorReadsTelemetryButCannotCommand) {
  auto daemon = start_daemon(p().config("main", "daemon-a"), p().arm_a, 5.0, "j0");
  auto monitor = start("monitor", p().config("main", "monitor-a"), p().arm_a, 3.0);
  EXPECT_TRUE(monitor->wait_for("TELEMETRY " + p().arm_a + " j0", 10s)) << monitor->dump();
  EXPECT_TRUE(monitor->any_contains(
      "REFUSED command topic: dds_create_topic: trocar/v1/command: Not Allowed By Security"))
      << monitor->dump();
  EXPECT_EQ(monitor->wait_exit(kExit), 0) << monitor->dump();
  EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
}

TEST_F(SecurityTest, RevokedConsoleNeverMatches) {
  // The console's files as they were before revocation (a stolen or forgotten laptop).
  const fs::path stolen = p().root / "stolen-console-r";
  RunResult r = pki("bundle " + quote(p().dir("main")) + " console-r " + quote(stolen));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = pki("revoke " + quote(p().dir("main")) + " console-r");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = pki("list " + quote(p().dir("main")));
  EXPECT_TRUE(std::regex_search(r.output, std::regex(R"(console-r\s+console\s+\S+\s+revoked)")))
      << r.output;
  // The daemon starts with the new CRL (the main PKI's, updated in place).
  auto daemon = start_daemon(p().config("main", "daemon-a"), p().arm_a);
  auto intruder = start("console", stolen / "cyclonedds.xml", p().arm_a, 4.0, "evil");
  auto console = start("console", p().config("main", "console-a"), p().arm_a, 4.0, "good");
  EXPECT_EQ(intruder->wait_exit(kExit), 0) << intruder->dump();
  EXPECT_EQ(console->wait_exit(kExit), 0) << console->dump();
  EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
  EXPECT_GT(daemon->count("COMMAND " + p().arm_a + " good-"), 0) << daemon->dump();
  EXPECT_FALSE(daemon->any_contains("evil")) << daemon->dump();
  EXPECT_EQ(daemon->max_matched("command"), 1) << daemon->dump();
  EXPECT_NE(daemon->error_output().find("certificate revoked"), std::string::npos)
      << daemon->dump();
  // With the new CRL installed, the revoked console does not even start.
  fs::copy_file(p().dir("main") / "ca/crl.pem", stolen / "crl.pem",
                fs::copy_options::overwrite_existing);
  Peer again({"create", "--domain", std::to_string(p().domain), "--config",
              (stolen / "cyclonedds.xml").string()},
             log("create"));
  EXPECT_EQ(again.wait_exit(kExit), 1) << again.dump();
  EXPECT_NE(again.error_output().find("certificate revoked"), std::string::npos) << again.dump();
}

// --- fail closed --------------------------------------------------------------------------------

/// A copy of `config` whose file `original` is replaced by a copy with one byte changed.
fs::path tamper(const Pki& p, const fs::path& config, const fs::path& original,
                const std::string& from, const std::string& to, const std::string& tag) {
  std::string text = read_file(original);
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from << " not in " << original;
  EXPECT_EQ(from.size(), to.size());
  text.replace(pos, from.size(), to);
  const fs::path copy = p.root / (tag + "-" + original.filename().string());
  write_file(copy, text);
  std::string xml = read_file(config);
  const std::string uri = "file:" + original.string() + "<";
  const auto at = xml.find(uri);
  EXPECT_NE(at, std::string::npos) << uri << " not in " << config;
  xml.replace(at, uri.size(), "file:" + copy.string() + "<");
  const fs::path out = p.root / (tag + ".xml");
  write_file(out, xml);
  return out;
}

TEST_F(SecurityTest, TamperedPermissionsFailClosedWithAClearError) {
  const fs::path perm = p().dir("main") / "identities/console-a/permissions.p7s";
  // One byte: the console's partition arm A becomes arm B ("sa<pid>" -> "sb<pid>").
  const fs::path config = tamper(p(), p().config("main", "console-a"), perm,
                                 "<partition>" + p().arm_a, "<partition>" + p().arm_b, "tampered");
  Peer peer({"console", "--domain", std::to_string(p().domain), "--config", config.string(),
             "--arm", p().arm_b, "--seconds", "2"},
            log("tampered"));
  EXPECT_EQ(peer.wait_exit(kExit), 1) << peer.dump();
  EXPECT_FALSE(peer.any_contains("READY")) << peer.dump();
  const std::string err = peer.error_output();
  EXPECT_NE(err.find("Error occurred while validating local permissions"), std::string::npos)
      << err;
  EXPECT_NE(err.find("signature failure"), std::string::npos) << err;
  EXPECT_NE(err.find("ERROR participant: dds_create_participant"), std::string::npos) << err;
}

TEST_F(SecurityTest, TamperedGovernanceFailsClosedWithAClearError) {
  const fs::path gov = p().dir("main") / "governance.p7s";
  const fs::path config =
      tamper(p(), p().config("main", "daemon-a"), gov, "<data_protection_kind>ENCRYPT",
             "<data_protection_kind>ENCRYPS", "tampered-gov");
  Peer peer({"daemon", "--domain", std::to_string(p().domain), "--config", config.string(), "--arm",
             p().arm_a, "--seconds", "2"},
            log("tampered-gov"));
  EXPECT_EQ(peer.wait_exit(kExit), 1) << peer.dump();
  EXPECT_FALSE(peer.any_contains("READY")) << peer.dump();
  const std::string err = peer.error_output();
  EXPECT_NE(err.find("signature failure"), std::string::npos) << err;
}

// --- confidentiality ----------------------------------------------------------------------------

TEST_F(SecurityTest, TelemetryIsEncryptedOnTheWire) {
  const std::string marker = "SNIFF" + std::to_string(getpid()) + "MARK";
  // Control: SIGN only (authenticated, not encrypted): the capture shows the joint name.
  int received = 0;
  const std::string clear = capture_telemetry("signonly", marker, &received);
  ASSERT_GT(clear.size(), 0U) << "no packet capture";
  EXPECT_GT(received, 0);
  EXPECT_GT(count_of(clear, marker), 0U) << "the capture would show plaintext telemetry";
  EXPECT_GT(count_of(clear, p().arm_a + std::string(1, '\0')), 0U) << "and the key (arm id)";
  // ENCRYPT (the cart's governance): the authorised monitor reads it, the wire never shows it.
  const std::string secret = capture_telemetry("main", marker, &received);
  ASSERT_GT(secret.size(), 0U) << "no packet capture";
  EXPECT_GT(received, 0) << "the authorised monitor got telemetry";
  EXPECT_EQ(count_of(secret, marker), 0U) << "telemetry in clear on the wire";
  EXPECT_EQ(count_of(secret, p().arm_a + std::string(1, '\0')), 0U) << "the key in clear";
  // Topic names appear only inside the permissions documents of the authentication handshake
  // (which are signed, not secret); discovery (SEDP) itself is encrypted.
  EXPECT_EQ(count_of(secret, "trocar/v1/"), count_of(secret, "<topic>trocar/v1/"));
  // And a participant without an identity gets nothing.
  auto daemon = start_daemon(p().config("main", "daemon-a"), p().arm_a, 4.0, marker);
  auto intruder = start("monitor", TROCAR_DDS_LOOPBACK_CONFIG, p().arm_a, 3.0);
  EXPECT_EQ(intruder->wait_exit(kExit), 0) << intruder->dump();
  EXPECT_EQ(daemon->wait_exit(kExit), 0) << daemon->dump();
  EXPECT_EQ(intruder->count("TELEMETRY"), 0) << intruder->dump();
  EXPECT_EQ(intruder->max_matched("telemetry"), 0) << intruder->dump();
  EXPECT_TRUE(intruder->any_contains("DONE 0")) << intruder->dump();
}

}  // namespace

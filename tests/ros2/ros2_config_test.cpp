// The `ros2:` section: defaults, the strict loader, the namespace rules, the shipped configs.

#include "trocar/ros2/ros2_config.hpp"

#include <gtest/gtest.h>

#include <string>

#include "trocar/app/daemon_config.hpp"
#include "trocar/base/config_error.hpp"

namespace trocar::ros2 {
namespace {

std::string shipped_with(const std::string& ros2_section) {
  std::string yaml = app::default_config_yaml();
  const auto at = yaml.find("\nros2:\n");
  EXPECT_NE(at, std::string::npos) << "the shipped config has a ros2: section";
  return yaml.substr(0, at + 1) + ros2_section;
}

std::string error_of(const std::string& yaml) {
  try {
    (void)app::parse_daemon_config(yaml, "t.yaml");
  } catch (const base::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Ros2ConfigTest, DefaultsAreOffWithTheArmsNamespaceAndBaseFrame) {
  const Ros2Config c;
  EXPECT_FALSE(c.enabled);
  EXPECT_EQ(resolved_namespace(c, "arm0"), "/arm0");
  EXPECT_EQ(resolved_base_frame(c, "arm0"), "arm0_base");
  EXPECT_EQ(dds_topic_name("/arm0", "measured_js"), "rt/arm0/measured_js");
  // Any arm id gives a valid namespace.
  EXPECT_EQ(default_namespace("it123-Late.Joiner"), "/it123_Late_Joiner");
  EXPECT_EQ(default_namespace("0arm"), "/_0arm");
  EXPECT_EQ(namespace_problem(default_namespace("a b/c")), "");
}

TEST(Ros2ConfigTest, TheShippedDemoConfigsTurnItOnAndTheCartConfigOff) {
  const app::DaemonConfig sim = app::parse_daemon_config(app::default_config_yaml(), "sim");
  EXPECT_TRUE(sim.ros2.enabled);
  EXPECT_EQ(resolved_namespace(sim.ros2, sim.arm_id), "/arm0");
  const app::DaemonConfig arm = app::parse_daemon_config(app::sim_arm_config_yaml(), "sim-arm");
  EXPECT_TRUE(arm.ros2.enabled);
  EXPECT_EQ(app::bridge_config(arm).ros2.enabled, true);
  // A config without the section: off.
  const app::DaemonConfig none = app::parse_daemon_config(shipped_with(""), "none");
  EXPECT_FALSE(none.ros2.enabled);
}

TEST(Ros2ConfigTest, ReadsEveryKeyAndRefusesAnUnknownOneNamingIt) {
  const app::DaemonConfig c = app::parse_daemon_config(
      shipped_with("ros2:\n  enabled: true\n  namespace: /lab/psm1\n  base_frame: psm1_base\n"),
      "t.yaml");
  EXPECT_TRUE(c.ros2.enabled);
  EXPECT_EQ(c.ros2.ros_namespace, "/lab/psm1");
  EXPECT_EQ(resolved_namespace(c.ros2, c.arm_id), "/lab/psm1");
  EXPECT_EQ(resolved_base_frame(c.ros2, c.arm_id), "psm1_base");
  const std::string e = error_of(shipped_with("ros2:\n  enabled: true\n  namespce: /a\n"));
  EXPECT_NE(e.find("ros2.namespce"), std::string::npos) << e;
  const std::string t = error_of(shipped_with("ros2:\n  enabled: yes please\n"));
  EXPECT_NE(t.find("ros2.enabled"), std::string::npos) << t;
}

TEST(Ros2ConfigTest, RefusesANamespaceThatBreaksRos2sRulesSayingWhich) {
  struct Case {
    const char* ns;
    const char* why;
  };
  for (const Case& c : {Case{"arm0", "must start with '/'"}, Case{"/", "'/' alone is the root"},
                        Case{"/arm0/", "must not end with '/'"},
                        Case{"/lab//arm0", "must not hold '//'"}, Case{"/arm-0", "holds '-' at 4"},
                        Case{"/lab/0arm", "a token must not start with a digit"}}) {
    const std::string e =
        error_of(shipped_with(std::string("ros2:\n  namespace: \"") + c.ns + "\"\n"));
    EXPECT_NE(e.find(std::string("ros2.namespace: '") + c.ns + "' is not a ROS 2 namespace"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find(c.why), std::string::npos) << e;
  }
  for (const char* ok : {"/arm0", "/lab/psm_1", "/A_b/c9"})
    EXPECT_EQ(namespace_problem(ok), "") << ok;
}

}  // namespace
}  // namespace trocar::ros2

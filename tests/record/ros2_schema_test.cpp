// The ros2msg schemas of the ROS channels: the root .msg text, then each type it uses once, after
// a line of 80 '=' and "MSG: <package>/<Name>" (rosbag2's message_definition_encoding, what
// Foxglove parses).

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "trocar/record/schemas.hpp"

namespace trocar::record {
namespace {

const std::string kSep(80, '=');

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(Ros2MsgSchema, JointStateIsItsTextThenHeaderThenTime) {
  const std::string s = ros2msg_schema("sensor_msgs/msg/JointState");
  const std::size_t header = s.find("\n" + kSep + "\nMSG: std_msgs/Header\n");
  const std::size_t time = s.find("\n" + kSep + "\nMSG: builtin_interfaces/Time\n");
  ASSERT_NE(header, std::string::npos) << s;
  ASSERT_NE(time, std::string::npos) << s;
  EXPECT_LT(header, time);
  // The root's fields come first, before any delimiter.
  const std::string root = s.substr(0, header + 1);
  for (const char* field : {"std_msgs/Header header\n", "string[] name\n", "float64[] position\n",
                            "float64[] velocity\n", "float64[] effort\n"})
    EXPECT_NE(root.find(field), std::string::npos) << field;
  EXPECT_NE(s.find("int32 sec\nuint32 nanosec\n", time), std::string::npos);
  EXPECT_EQ(count(s, kSep), 2U);
  EXPECT_EQ(s, ros2msg_schema("sensor_msgs/JointState"));
}

TEST(Ros2MsgSchema, PoseStampedListsEveryTypeItUsesOnce) {
  const std::string s = ros2msg_schema("geometry_msgs/msg/PoseStamped");
  for (const char* dep : {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
                          "geometry_msgs/Point", "geometry_msgs/Quaternion"})
    EXPECT_EQ(count(s, kSep + "\nMSG: " + dep + "\n"), 1U) << dep;
  EXPECT_EQ(count(s, kSep), 5U);
  EXPECT_EQ(count(s, "MSG: "), 5U);
}

TEST(Ros2MsgSchema, CrtkTypesUseTheirHeaderOnce) {
  const std::string s = ros2msg_schema("crtk_msgs/msg/OperatingState");
  EXPECT_EQ(s.rfind("std_msgs/Header header\n", 0) != std::string::npos ||
                s.find("\nstd_msgs/Header header") != std::string::npos,
            true);
  EXPECT_EQ(count(s, kSep), 2U);
  EXPECT_EQ(count(ros2msg_schema("crtk_msgs/msg/StringStamped"), kSep), 2U);
}

TEST(Ros2MsgSchema, RefusesATypeItDoesNotKnow) {
  EXPECT_THROW((void)ros2msg_schema("sensor_msgs/msg/Imu"), std::invalid_argument);
  EXPECT_THROW((void)ros2msg_schema("JointState"), std::invalid_argument);
}

}  // namespace
}  // namespace trocar::record

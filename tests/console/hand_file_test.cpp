#include "trocar/ctl/hand_file.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "trocar/ctl/client.hpp"

namespace trocar::ctl {
namespace {

std::string csv_error(const std::string& text) {
  try {
    (void)parse_hand_csv(text, "hand.csv");
  } catch (const CtlError& e) {
    EXPECT_EQ(e.code(), kExitUsage);
    return e.what();
  }
  return "accepted";
}

std::string yaml_error(const std::string& text) {
  try {
    (void)parse_hand_yaml(text, "hand.yaml");
  } catch (const CtlError& e) {
    EXPECT_EQ(e.code(), kExitUsage);
    return e.what();
  }
  return "accepted";
}

TEST(HandFileTest, ReadsCsvWithAndWithoutVelocities) {
  const HandRecording r = parse_hand_csv(
      "# a comment\ntime,joint_10,joint_11\n0,0.1,0.2\n0.002, 0.1005 ,0.2\n0.004,0.101,0.199\n",
      "hand.csv");
  ASSERT_EQ(r.joint_names, (std::vector<std::string>{"joint_10", "joint_11"}));
  ASSERT_EQ(r.time.size(), 3u);
  EXPECT_DOUBLE_EQ(r.position[1][0], 0.1005);
  EXPECT_TRUE(r.velocity.empty());
  const HandRecording v =
      parse_hand_csv("time,joint_10,joint_10.velocity\n0,0,1\n0.5,0.5,1\n", "hand.csv");
  ASSERT_EQ(v.velocity.size(), 2u);
  EXPECT_DOUBLE_EQ(v.velocity[1][0], 1.0);
}

TEST(HandFileTest, BadCsvIsRefusedNamingLineColumnAndValue) {
  EXPECT_EQ(csv_error("t,joint_10\n0,0\n1,0\n"),
            "hand.csv:1: the first header column must be 'time', not 't'");
  EXPECT_EQ(csv_error("time,joint_10\n0,0\n0.002,abc\n"),
            "hand.csv:3: column 'joint_10': 'abc' is not a number");
  EXPECT_EQ(csv_error("time,joint_10\n0,0\n0.002,nan\n"),
            "hand.csv:3: column 'joint_10': 'nan' is not finite");
  EXPECT_EQ(csv_error("time,joint_10\n0,0\n0,0.1\n"),
            "hand.csv:3: column 'time': time 0 is not after the previous sample's 0");
  EXPECT_EQ(csv_error("time,joint_10\n-1,0\n0,0.1\n"),
            "hand.csv:2: column 'time': time -1 is negative");
  EXPECT_EQ(csv_error("time,joint_10\n0,0\n0.1,0.1,3\n"), "hand.csv:3: 3 cells, the header has 2");
  EXPECT_EQ(csv_error("time,joint_10,joint_10\n0,0,0\n"),
            "hand.csv:1: header column 'joint_10' given twice");
  EXPECT_EQ(csv_error("time,joint_10,joint_11,joint_10.velocity\n0,0,0,0\n"),
            "hand.csv:1: 1 velocity columns for 2 joints (give one per joint or none)");
  EXPECT_EQ(csv_error("time,joint_10,joint_10.effort\n"),
            "hand.csv:1: column 'joint_10.effort': unknown field 'effort' (use <joint> or "
            "<joint>.velocity)");
  EXPECT_EQ(csv_error("time,joint_10\n0,0\n"),
            "hand.csv: fewer than 2 samples (a motion needs a start and an end)");
  EXPECT_EQ(csv_error(""), "hand.csv: empty file (no header)");
  // A control byte in a cell is escaped in the message, which stays one line.
  const std::string e = csv_error("time,joint_10\n0,0\n1,\x1b[2J\n");
  EXPECT_EQ(e.find('\x1b'), std::string::npos) << e;
}

TEST(HandFileTest, ReadsYamlAndRefusesBadYamlNamingTheKeyAndValue) {
  const HandRecording r = parse_hand_yaml(
      "joint_names: [joint_10]\nsamples:\n  - {time: 0, position: [0.1]}\n"
      "  - {time: 0.01, position: [0.2]}\n",
      "hand.yaml");
  ASSERT_EQ(r.time.size(), 2u);
  EXPECT_DOUBLE_EQ(r.position[1][0], 0.2);
  EXPECT_NE(yaml_error("joint_names: [joint_10]\nsamples:\n  - {time: 0, position: [0.1]}\n"
                       "  - {time: 0.01, position: [0.2], velocity: [1]}\n")
                .find("velocity: given in some samples only"),
            std::string::npos);
  const std::string unknown =
      yaml_error("joint_names: [joint_10]\nsamples:\n  - {time: 0, position: [0.1], pos: 1}\n");
  EXPECT_NE(unknown.find("pos"), std::string::npos) << unknown;
  const std::string size =
      yaml_error("joint_names: [joint_10, joint_11]\nsamples:\n  - {time: 0, position: [0.1]}\n");
  EXPECT_NE(size.find("position: 1 values for 2 joint_names"), std::string::npos) << size;
  const std::string nan = yaml_error(
      "joint_names: [joint_10]\nsamples:\n  - {time: 0, position: [.nan]}\n  - {time: 1, "
      "position: [0]}\n");
  EXPECT_NE(nan.find("samples[0].position[0]: '.nan' is not a finite number"), std::string::npos)
      << nan;
  const std::string order = yaml_error(
      "joint_names: [joint_10]\nsamples:\n  - {time: 1, position: [0]}\n  - {time: 0.5, "
      "position: [0]}\n");
  EXPECT_NE(order.find("time: time 0.5 is not after the previous sample's 1"), std::string::npos)
      << order;
  EXPECT_NE(yaml_error("samples: []\n").find("joint_names"), std::string::npos);
}

TEST(RecordedHandTest, PlaysFromTheClutchThroughTheSamplesAndHoldsTheJointsItDoesNotName) {
  HandRecording r = parse_hand_csv("time,joint_11\n1.0,0.5\n1.1,0.6\n1.2,0.8\n1.3,0.8\n", "h.csv");
  RecordedHand h(r, {"joint_10", "joint_11"}, {0.01, -0.02}, "h.csv");
  EXPECT_NEAR(h.duration_s(), 0.3, 1e-12);
  std::vector<double> p(2), v(2);
  h.sample(0.0, p, v);
  EXPECT_DOUBLE_EQ(p[0], 0.01);
  EXPECT_DOUBLE_EQ(p[1], -0.02);  // the setpoint, not the file's 0.5
  h.sample(0.2, p, v);
  EXPECT_NEAR(p[1], -0.02 + 0.3, 1e-12);  // through the samples, offset to the clutch
  EXPECT_DOUBLE_EQ(p[0], 0.01);
  EXPECT_EQ(v[0], 0.0);
  // Continuous position and velocity, velocity the derivative of position.
  const double dt = 1e-7;
  for (double t = 0.001; t < 0.3; t += 0.003) {
    std::vector<double> a(2), b(2), va(2);
    h.sample(t - dt, a, va);
    h.sample(t + dt, b, va);
    h.sample(t, p, v);
    EXPECT_NEAR(v[1], (b[1] - a[1]) / (2 * dt), 1e-4) << t;
  }
  h.sample(5.0, p, v);  // after the end: the last sample, at rest
  EXPECT_NEAR(p[1], -0.02 + 0.3, 1e-12);
  EXPECT_EQ(v[1], 0.0);
}

TEST(RecordedHandTest, RefusesAJointTheArmDoesNotHave) {
  HandRecording r = parse_hand_csv("time,joint_3\n0,0\n1,0\n", "h.csv");
  try {
    RecordedHand h(r, {"joint_10", "joint_11"}, {0, 0}, "h.csv");
    FAIL() << "accepted";
  } catch (const CtlError& e) {
    EXPECT_STREQ(e.what(), "h.csv: joint 'joint_3' is not one of the arm's (joint_10, joint_11)");
  }
}

}  // namespace
}  // namespace trocar::ctl

#include "trocar/control/weights_io.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace trocar::control {
namespace {

ControllerConfig arm(int joints, int hidden) {
  ControllerConfig c;
  for (int i = 0; i < joints; ++i) {
    JointControllerConfig j;
    j.name = "joint_" + std::to_string(i + 10);
    j.drnn.hidden = hidden;
    j.drnn.delta3 = 1.0 / hidden;
    j.drnn.seed = static_cast<std::uint64_t>(i + 5);
    c.joints.push_back(j);
  }
  return c;
}

void drive(Controller& c, int steps, double phase) {
  std::vector<JointReference> r(static_cast<std::size_t>(c.joint_count()));
  std::vector<JointMeasurement> y(r.size());
  std::vector<JointControl> u(r.size());
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const double t = k * 1e-3 + phase + static_cast<double>(i);
      r[i] = {std::sin(t), std::cos(t), -std::sin(t)};
      y[i] = {0.8 * std::sin(t), 0.8 * std::cos(t)};
    }
    c.step(r, y, u);
  }
}

std::vector<double> outputs(Controller& c, int steps) {
  std::vector<JointReference> r(static_cast<std::size_t>(c.joint_count()));
  std::vector<JointMeasurement> y(r.size());
  std::vector<JointControl> u(r.size());
  std::vector<double> out;
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      r[i] = {0.3 * std::sin(k * 0.01), 0.1, 0.0};
      y[i] = {0.2, 0.05};
    }
    c.step(r, y, u);
    for (const auto& cmd : u) out.push_back(cmd.nn_torque);
  }
  return out;
}

TEST(WeightsIoTest, ArmRoundTripGivesBitIdenticalOutputs) {
  Controller a(arm(2, 10));
  drive(a, 3000, 0.0);
  std::stringstream file;
  save_arm(a, file);
  Controller b(arm(2, 10));
  load_arm(b, file);
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(a.network(i).state().w1 == b.network(i).state().w1);
    EXPECT_TRUE(a.network(i).state().beta == b.network(i).state().beta);
  }
  const auto oa = outputs(a, 500);
  const auto ob = outputs(b, 500);
  ASSERT_EQ(oa.size(), ob.size());
  for (std::size_t k = 0; k < oa.size(); ++k) ASSERT_EQ(oa[k], ob[k]) << "sample " << k;
}

TEST(WeightsIoTest, FileRoundTripThroughDisk) {
  Controller a(arm(3, 8));
  drive(a, 1000, 1.0);
  const auto path = (std::filesystem::temp_directory_path() / "trocar_weights_test.txt").string();
  save_arm_file(a, path);
  Controller b(arm(3, 8));
  load_arm_file(b, path);
  EXPECT_TRUE(a.network(2).state().w3 == b.network(2).state().w3);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  std::filesystem::remove(path);
}

TEST(WeightsIoTest, RefusesHiddenSizeMismatchAndChangesNothing) {
  Controller a(arm(2, 10));
  drive(a, 500, 0.0);
  std::stringstream file;
  save_arm(a, file);
  Controller b(arm(2, 8));
  const DrnnState before = b.network(0).state();
  try {
    load_arm(b, file, "weights.txt");
    FAIL() << "mismatched shape accepted";
  } catch (const WeightsFileError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("weights.txt:3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("hidden 10"), std::string::npos) << msg;
    EXPECT_NE(msg.find("hidden 8"), std::string::npos) << msg;
  }
  EXPECT_TRUE(b.network(0).state().w1 == before.w1);
}

TEST(WeightsIoTest, RefusesOtherVersion) {
  Controller a(arm(1, 10));
  std::stringstream file;
  save_arm(a, file);
  std::string text = file.str();
  text.replace(text.find(" 1\n"), 3, " 2\n");
  std::stringstream bad(text);
  try {
    load_arm(a, bad);
    FAIL();
  } catch (const WeightsFileError& e) {
    EXPECT_NE(std::string(e.what()).find("version 2 is not supported"), std::string::npos)
        << e.what();
  }
}

TEST(WeightsIoTest, RefusesJointCountNameAndTruncation) {
  Controller two(arm(2, 10));
  std::stringstream file;
  save_arm(two, file);
  const std::string text = file.str();

  Controller three(arm(3, 10));
  std::stringstream s1(text);
  EXPECT_THROW(load_arm(three, s1), WeightsFileError);

  ControllerConfig renamed = arm(2, 10);
  renamed.joints[1].name = "other";
  Controller r(renamed);
  std::stringstream s2(text);
  try {
    load_arm(r, s2);
    FAIL();
  } catch (const WeightsFileError& e) {
    EXPECT_NE(std::string(e.what()).find("'other' was expected"), std::string::npos) << e.what();
  }

  std::stringstream s3(text.substr(0, text.size() / 2));
  EXPECT_THROW(load_arm(two, s3), WeightsFileError);

  std::string nan_text = text;
  const auto pos = nan_text.find("w2 ");
  nan_text.insert(pos + 3, "nan ");
  std::stringstream s4(nan_text);
  EXPECT_THROW(load_arm(two, s4), WeightsFileError);
}

TEST(WeightsIoTest, SingleNetworkRoundTrip) {
  DrnnConfig c;
  c.init_output_weight = 0.3;
  Drnn a(c);
  const std::vector<double> x = {0.1, 0.2, 0.3, 1.0};
  for (int k = 0; k < 50; ++k) {
    a.forward(x.data());
    a.learn(0.2);
  }
  std::stringstream file;
  save_network(a, "wrist", file);
  Drnn b(c);
  load_network(b, "wrist", file);
  EXPECT_EQ(a.forward(x.data()), b.forward(x.data()));
}

// The network stores ω(1) and β row-major (one input over all units); the file keeps the format it
// always had, column-major (a unit's inputs together), so files written before still load.
TEST(WeightsIoTest, FileListsOmega1AndBetaColumnMajorWhateverTheNetworksStorage) {
  DrnnConfig c;
  c.hidden = 2;
  c.delta3 = 0.5;
  Drnn a(c);
  ASSERT_EQ(a.inputs(), 4);
  DrnnState s = a.state();
  for (Eigen::Index col = 0; col < 2; ++col) {
    for (Eigen::Index row = 0; row < 4; ++row) {
      s.w1(row, col) = static_cast<double>(col * 4 + row) * 0.25;  // column-major: 0, 0.25, …
      s.beta(row, col) = -s.w1(row, col);
    }
  }
  a.set_state(s);
  std::stringstream file;
  save_network(a, "wrist", file);
  const std::string text = file.str();
  EXPECT_NE(text.find("\nw1 0x0p+0 0x1p-2 0x1p-1 0x1.8p-1 0x1p+0 0x1.4p+0 0x1.8p+0 0x1.cp+0\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\nbeta -0x0p+0 -0x1p-2 -0x1p-1 -0x1.8p-1 -0x1p+0 -0x1.4p+0 -0x1.8p+0 "
                      "-0x1.cp+0\n"),
            std::string::npos)
      << text;
  Drnn b(c);
  std::stringstream again(text);
  load_network(b, "wrist", again);
  EXPECT_TRUE(b.state().w1 == s.w1);
  EXPECT_TRUE(b.state().beta == s.beta);
}

}  // namespace
}  // namespace trocar::control

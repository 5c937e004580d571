#include "trocar/control/weights_digest.hpp"

#include <gtest/gtest.h>

#include <sstream>
#include <vector>

#include "trocar/control/weights_io.hpp"

namespace trocar::control {
namespace {

// The expected values were computed outside trocar, byte by byte: FNV-1a 64 (offset basis
// 0xcbf29ce484222325, prime 0x100000001b3) over Python's struct.pack('<d', v) of each value.
constexpr std::uint64_t kDigestOfNothing = 0xcbf29ce484222325ULL;
constexpr std::uint64_t kDigestOfOne = 0xaab1693229ba1db8ULL;  // 00 00 00 00 00 00 f0 3f
constexpr std::uint64_t kDigestOfOneMinusTwoHalf = 0x2f20b4ea1c69d79cULL;  // 1.0, -2.5
// 0, 0.25, …, 1.75 (ω(1), 4 × 2 column-major), 0.5, −0.5 (ω(2)), 0.125, −0.125 (ω(3)).
constexpr std::uint64_t kDigestOfTheTwoUnitNetwork = 0x79de9550e56fde50ULL;

ControllerConfig one_joint(int hidden) {
  ControllerConfig c;
  JointControllerConfig j;
  j.name = "joint_10";
  j.drnn.hidden = hidden;
  j.drnn.delta3 = 1.0 / hidden;
  c.joints.push_back(j);
  return c;
}

// A 4-input, 2-hidden network whose ω(1)(r, c) is (c·4 + r)·0.25, so that its column-major
// order is 0, 0.25, 0.5, …
Controller two_unit_network() {
  Controller c(one_joint(2));
  DrnnState s = c.network(0).state();
  EXPECT_EQ(s.w1.rows(), 4);
  EXPECT_EQ(s.w1.cols(), 2);
  for (Eigen::Index col = 0; col < 2; ++col) {
    for (Eigen::Index row = 0; row < 4; ++row) {
      s.w1(row, col) = static_cast<double>(col * 4 + row) * 0.25;
    }
  }
  s.w2 << 0.5, -0.5;
  s.w3 << 0.125, -0.125;
  c.network(0).set_state(s);
  return c;
}

TEST(WeightsDigestTest, IsFnv1a64OverTheLittleEndianBytesOfEachValue) {
  EXPECT_EQ(weights_digest(std::span<const double>{}), kDigestOfNothing);
  const std::vector<double> one{1.0};
  EXPECT_EQ(weights_digest(one), kDigestOfOne);
  const std::vector<double> two{1.0, -2.5};
  EXPECT_EQ(weights_digest(two), kDigestOfOneMinusTwoHalf);
}

TEST(WeightsDigestTest, ControllerDigestCoversOmega1ColumnMajorThenOmega2ThenOmega3) {
  const Controller c = two_unit_network();
  EXPECT_EQ(weight_count(c), 12u);
  EXPECT_EQ(weights_digest(c), kDigestOfTheTwoUnitNetwork);
  std::vector<double> copy(12, -1.0);
  ASSERT_EQ(copy_weights(c, copy), 12u);
  const std::vector<double> expected{0.0, 0.25, 0.5, 0.75, 1.0,   1.25,
                                     1.5, 1.75, 0.5, -0.5, 0.125, -0.125};
  EXPECT_EQ(copy, expected);
  EXPECT_EQ(weights_digest(copy), kDigestOfTheTwoUnitNetwork);
}

TEST(WeightsDigestTest, CopyRefusesATooShortBufferAndWritesNothing) {
  const Controller c = two_unit_network();
  std::vector<double> short_copy(11, -1.0);
  EXPECT_EQ(copy_weights(c, short_copy), 0u);
  EXPECT_EQ(short_copy, std::vector<double>(11, -1.0));
}

TEST(WeightsDigestTest, OfAnArmIsTheDigestOfItsWeightsFileAfterLoading) {
  ControllerConfig cfg = one_joint(10);
  JointControllerConfig second = cfg.joints.front();
  second.name = "joint_11";
  second.drnn.seed = 9;
  cfg.joints.push_back(second);
  const Controller a(cfg);
  std::stringstream file;
  save_arm(a, file);
  Controller b(cfg);
  b.network(1).set_learning(false);
  DrnnState moved = b.network(1).state();
  moved.w3(0) += 1e-9;  // one weight of the last joint differs: so does the digest
  b.network(1).set_state(moved);
  EXPECT_NE(weights_digest(b), weights_digest(a));
  load_arm(b, file);
  EXPECT_EQ(weight_count(a), 2u * (4 * 10 + 10 + 10));
  EXPECT_EQ(weights_digest(b), weights_digest(a));
}

}  // namespace
}  // namespace trocar::control

// The whole arm in simulated time: the shipped trocard-sim-arm.yaml, loaded by the daemon's
// loader, runs the control loop on the sim backend (one plant step per tick, no wall clock) with
// every actuated joint under PD + DRNN — the paper's smoothed sawtooth on the end effector while
// the column, the SCARA joints and the wrist make their slow positioning motions — and the
// passive set-up joints move in the plant's coupled dynamics and are read by their encoders.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "trocar/app/daemon_config.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/scenario/arm_run.hpp"

namespace trocar::scenario {
namespace {

app::DaemonConfig shipped_arm() {
  app::DaemonConfig c = app::load_daemon_config(TROCAR_SIM_ARM_CONFIG_PATH);
  c.rt.heap_prefault_bytes = 1 << 20;  // keep tests light
  return c;
}

ArmRunSpec sawtooth(control::ControlMode mode, int periods) {
  ArmRunSpec s;
  s.reference.shape = reference::Shape::kSawtooth;
  s.reference.variant = reference::Variant::kSmoothed;
  s.periods = periods;
  s.positioning = default_positioning();
  s.mode = mode;
  return s;
}

TEST(WholeArmTest, ShippedFileIsTheEmbeddedSecondConfig) {
  const app::DaemonConfig file = shipped_arm();
  const app::DaemonConfig embedded =
      app::parse_daemon_config(app::sim_arm_config_yaml(), "embedded");
  EXPECT_EQ(file.joint_names(), embedded.joint_names());
  EXPECT_EQ(file.sim.plant.scenario.tracked, embedded.sim.plant.scenario.tracked);
}

TEST(WholeArmTest, EveryActuatedJointTracksAndThePassiveJointsMoveAndAreReported) {
  const app::DaemonConfig c = shipped_arm();
  const ArmRunResult a = run_arm(c, sawtooth(control::ControlMode::kAdaptive, 4));
  ASSERT_TRUE(a.succeeded) << a.outcome;
  ASSERT_EQ(a.joints.size(), 8u);
  // Steady RMS bounds (last two periods, after 2 s of learning), ≈ 3–10× what it measured: the
  // motor side of the rigid joints, the link side (the instrument) of the flexible ones.
  const double bound[8] = {2e-4, 2e-4, 2e-4, 3e-4, 3e-4, 3e-4, 2e-3, 2e-3};
  for (std::size_t j = 0; j < 8; ++j) {
    const ArmJointResult& r = a.joints[j];
    const double e = std::isnan(r.link_rmse_steady) ? r.rmse_steady : r.link_rmse_steady;
    RecordProperty(r.joint + "_rmse_steady", std::to_string(e));
    EXPECT_LT(e, bound[j]) << r.joint;
    EXPECT_GT(r.travel, 0.0) << r.joint << " was not asked to move";
  }
  EXPECT_TRUE(std::isnan(a.joints[0].link_rmse_steady));  // rigid: motor = link
  EXPECT_FALSE(std::isnan(a.joints[6].link_rmse_steady));
  // Joint 1 in metres: 10 mm amplitude, 20 mm of travel, tracked to tens of micrometres.
  EXPECT_NEAR(a.joints[0].travel, 0.02, 0.001);
  EXPECT_LT(a.joints[0].max_abs_error, 3e-3);
  // The passive set-up joints 4–6: free on their brakes, moved by the arm (tens to hundreds of
  // µrad), read by their 20-bit encoders to within half a count.
  ASSERT_EQ(a.passive.size(), 3u);
  const double count = plant::encoder_resolution(c.sim.plant, 4);
  for (std::size_t k = 0; k < 3; ++k) {
    const PassiveJointResult& p = a.passive[k];
    EXPECT_EQ(p.joint, "joint_" + std::to_string(4 + k));
    RecordProperty(p.joint + "_range", std::to_string(p.range));
    EXPECT_GT(p.range, 2e-5) << p.joint << " did not move with the arm";
    EXPECT_LT(p.max_deflection, 2e-3) << p.joint;
    EXPECT_GT(p.measured_range, 2.0 * count) << p.joint << " moved but its encoder did not say";
    EXPECT_LE(p.max_read_error, 0.5 * count + 1e-12) << p.joint;
  }
  // The tool tip: the actuated joints' link angles and the true tip (the brakes included).
  EXPECT_LT(a.tip_rmse_steady_mm, 0.5);
  EXPECT_LT(a.true_tip_rmse_steady_mm, 1.0);
  EXPECT_GT(a.true_tip_rmse_steady_mm, a.tip_rmse_steady_mm) << "the brakes' deflection is gone";
}

TEST(WholeArmTest, AdaptiveBeatsPdOnTheColumnItLearnsToCarry) {
  // PD alone holds the column's 139 N by its error (139 N / kp = 2 mm); the network learns the
  // weight on its bias input.
  const app::DaemonConfig c = shipped_arm();
  const ArmRunResult a = run_arm(c, sawtooth(control::ControlMode::kAdaptive, 3));
  const ArmRunResult p = run_arm(c, sawtooth(control::ControlMode::kPd, 3));
  ASSERT_TRUE(a.succeeded) << a.outcome;
  ASSERT_TRUE(p.succeeded) << p.outcome;
  EXPECT_NEAR(p.joints[0].rmse_steady, 139.0 / c.controller.joints[0].kp, 0.3e-3);
  EXPECT_GT(p.joints[0].rmse_steady / a.joints[0].rmse_steady, 10.0);
  for (std::size_t j = 0; j < 6; ++j) {
    EXPECT_LT(a.joints[j].rmse_steady, p.joints[j].rmse_steady) << a.joints[j].joint;
  }
}

}  // namespace
}  // namespace trocar::scenario

#include "trocar/control/controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "trocar/plant/single_joint.hpp"
#include "trocar/testing/allocation_counter.hpp"
#include "trocar/testing/control_access.hpp"

namespace trocar::control {
namespace {

ControllerConfig one_joint(ControlMode mode) {
  ControllerConfig c;
  c.mode = mode;
  JointControllerConfig j;
  j.name = "wrist";
  c.joints.push_back(j);
  return c;
}

// The analytic 1-DOF model of the test plant, as a DynamicsModel.
class SingleJointModel : public DynamicsModel {
 public:
  explicit SingleJointModel(const plant::SingleJointPlant& p) : plant_(p) {}
  int dof() const noexcept override { return 1; }
  void inverse_dynamics(std::span<const double> q, std::span<const double> qd,
                        std::span<const double> qdd, std::span<double> tau) noexcept override {
    tau[0] = plant_.inverse_dynamics(q[0], qd[0], qdd[0]);
  }

 private:
  const plant::SingleJointPlant& plant_;
};

struct TrackingResult {
  double rmse_steady = 0.0;
  double max_torque = 0.0;
};

// Tracks θd = A·(1 − cos ωt) (smooth, starts at rest) for `seconds`; RMSE over the last 2 periods.
TrackingResult track(Controller& ctl, plant::SingleJointPlant& joint, double seconds) {
  const double dt = ctl.config().period_s;
  const double a = 0.5, w = 2 * std::numbers::pi * 0.5;
  const long steps = std::lround(seconds / dt);
  const long steady_from = steps - std::lround(4.0 / dt);
  std::vector<JointReference> ref(1);
  std::vector<JointMeasurement> meas(1);
  std::vector<JointControl> cmd(1);
  double sum = 0.0;
  TrackingResult r;
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    ref[0] = {a * (1 - std::cos(w * t)), a * w * std::sin(w * t), a * w * w * std::cos(w * t)};
    meas[0] = {joint.position(), joint.velocity()};
    EXPECT_EQ(ctl.step(ref, meas, cmd), StepStatus::kOk);
    if (k >= steady_from) sum += cmd[0].error * cmd[0].error;
    r.max_torque = std::max(r.max_torque, std::abs(cmd[0].torque));
    joint.step(cmd[0].torque, dt);
  }
  r.rmse_steady = std::sqrt(sum / static_cast<double>(steps - steady_from));
  return r;
}

class ControllerTest : public ::testing::Test {};

TEST_F(ControllerTest, AdaptiveTracksSingleJointTenTimesBetterThanPdWithSameGains) {
  plant::SingleJointPlant pd_joint, ad_joint;
  Controller pd(one_joint(ControlMode::kPd));
  Controller ad(one_joint(ControlMode::kAdaptive));
  const auto r_pd = track(pd, pd_joint, 60.0);
  const auto r_ad = track(ad, ad_joint, 60.0);
  RecordProperty("pd_rmse", std::to_string(r_pd.rmse_steady));
  RecordProperty("adaptive_rmse", std::to_string(r_ad.rmse_steady));
  EXPECT_GT(r_pd.rmse_steady, 1e-3) << "the plant must be hard enough for PD to show an error";
  EXPECT_LT(r_ad.rmse_steady * 10.0, r_pd.rmse_steady)
      << "pd " << r_pd.rmse_steady << " adaptive " << r_ad.rmse_steady;
  EXPECT_LT(r_ad.max_torque, 5.0);
}

TEST_F(ControllerTest, ComputedTorqueWithExactModelTracksNearlyPerfectly) {
  plant::SingleJointPlant joint;
  SingleJointModel model(joint);
  Controller ct(one_joint(ControlMode::kComputedTorque));
  ct.set_model(&model);
  const auto r = track(ct, joint, 10.0);
  // The residual is the zero-order hold: U is held for 1 ms while the state moves (PD: ~3e-3).
  EXPECT_LT(r.rmse_steady, 2e-4);
  EXPECT_GT(r.rmse_steady, 1e-7) << "suspiciously perfect: is the model the plant itself?";
}

TEST_F(ControllerTest, ComputedTorqueWithoutModelFallsBackToPdAndFlags) {
  Controller ct(one_joint(ControlMode::kComputedTorque));
  std::vector<JointReference> ref{{0.1, 0.0, 0.0}};
  std::vector<JointMeasurement> meas{{0.0, 0.0}};
  std::vector<JointControl> cmd(1);
  EXPECT_EQ(ct.step(ref, meas, cmd), StepStatus::kDegraded);
  EXPECT_NE(cmd[0].flags & kFlagNoModel, 0u);
  EXPECT_DOUBLE_EQ(cmd[0].torque, 90.0 * 0.1);
}

TEST_F(ControllerTest, RejectsModelOfWrongDof) {
  class TwoDof : public DynamicsModel {
    int dof() const noexcept override { return 2; }
    void inverse_dynamics(std::span<const double>, std::span<const double>, std::span<const double>,
                          std::span<double>) noexcept override {}
  } model;
  Controller ct(one_joint(ControlMode::kComputedTorque));
  EXPECT_THROW(ct.set_model(&model), base::ConfigError);
}

TEST_F(ControllerTest, PdLawIsKpETimesPlusKdEdot) {
  Controller pd(one_joint(ControlMode::kPd));
  std::vector<JointReference> ref{{0.3, 0.2, 5.0}};
  std::vector<JointMeasurement> meas{{0.1, -0.1}};
  std::vector<JointControl> cmd(1);
  ASSERT_EQ(pd.step(ref, meas, cmd), StepStatus::kOk);
  EXPECT_DOUBLE_EQ(cmd[0].pd_torque, 90.0 * 0.2 + 10.0 * 0.3);
  EXPECT_DOUBLE_EQ(cmd[0].torque, cmd[0].pd_torque);
  EXPECT_EQ(cmd[0].nn_torque, 0.0);
}

// Runs the adaptive controller and a PD twin on identical inputs; returns the adaptive command.
class NanInjection : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int k = 0; k < 200; ++k) step_both({0.2, 0.1, 1.0}, {0.15, 0.05});
    ASSERT_NE(cmd_[0].nn_torque, 0.0) << "the network must have learned something";
  }
  void step_both(JointReference r, JointMeasurement y) {
    ref_[0] = r;
    meas_[0] = y;
    status_ = ad_.step(ref_, meas_, cmd_);
    pd_.step(ref_, meas_, pd_cmd_);
  }
  Controller ad_{one_joint(ControlMode::kAdaptive)};
  Controller pd_{one_joint(ControlMode::kPd)};
  std::vector<JointReference> ref_{1};
  std::vector<JointMeasurement> meas_{1};
  std::vector<JointControl> cmd_{1}, pd_cmd_{1};
  StepStatus status_ = StepStatus::kOk;
};

TEST_F(NanInjection, NanInNetworkInputFallsBackToUnchangedPd) {
  step_both({0.2, 0.1, std::numeric_limits<double>::quiet_NaN()}, {0.15, 0.05});
  EXPECT_EQ(status_, StepStatus::kDegraded);
  EXPECT_NE(cmd_[0].flags & kFlagNnFallback, 0u);
  EXPECT_TRUE(std::isfinite(cmd_[0].torque));
  EXPECT_DOUBLE_EQ(cmd_[0].torque, pd_cmd_[0].torque);
  EXPECT_DOUBLE_EQ(cmd_[0].pd_torque, pd_cmd_[0].pd_torque);
  // Stays on PD with a valid input until the fallback is cleared.
  step_both({0.2, 0.1, 1.0}, {0.15, 0.05});
  EXPECT_NE(cmd_[0].flags & kFlagNnFallback, 0u);
  EXPECT_DOUBLE_EQ(cmd_[0].torque, pd_cmd_[0].torque);
  ad_.clear_fallback(0);
  step_both({0.2, 0.1, 1.0}, {0.15, 0.05});
  EXPECT_EQ(cmd_[0].flags & kFlagNnFallback, 0u);
}

TEST_F(NanInjection, InfInWeightsFallsBackToUnchangedPd) {
  test_access::DrnnAccess::state(ad_.network(0)).w3[2] = std::numeric_limits<double>::infinity();
  step_both({0.2, 0.1, 1.0}, {0.15, 0.05});
  EXPECT_NE(cmd_[0].flags & kFlagNnFallback, 0u);
  EXPECT_DOUBLE_EQ(cmd_[0].torque, pd_cmd_[0].torque);
  EXPECT_TRUE(ad_.network(0).state().w3.allFinite());
}

TEST_F(NanInjection, NanTrainingSignalFallsBackToUnchangedPd) {
  // ε = kp·e + kd·ė is non-finite when the gains product overflows: feed a huge but finite
  // error rate so kd·ė = inf while e stays finite.
  step_both({0.2, 1e308, 1.0}, {0.15, -1e308});
  EXPECT_TRUE(ad_.network(0).tripped());
  EXPECT_NE(cmd_[0].flags & kFlagNnFallback, 0u);
  EXPECT_EQ(cmd_[0].nn_torque, 0.0);
  EXPECT_DOUBLE_EQ(cmd_[0].pd_torque, pd_cmd_[0].pd_torque);
}

TEST_F(NanInjection, NanMeasurementGivesZeroTorqueAndInvalidFlag) {
  step_both({0.2, 0.1, 1.0}, {std::numeric_limits<double>::quiet_NaN(), 0.05});
  EXPECT_EQ(status_, StepStatus::kInvalidInput);
  EXPECT_NE(cmd_[0].flags & kFlagInvalidMeasurement, 0u);
  EXPECT_EQ(cmd_[0].torque, 0.0);
  EXPECT_FALSE(ad_.network(0).tripped()) << "a bad sample must not destroy learned weights";
}

TEST_F(ControllerTest, RejectsSpansOfWrongSize) {
  Controller pd(one_joint(ControlMode::kPd));
  std::vector<JointReference> ref(2);
  std::vector<JointMeasurement> meas(1);
  std::vector<JointControl> cmd(1);
  EXPECT_EQ(pd.step(ref, meas, cmd), StepStatus::kSizeMismatch);
}

TEST_F(ControllerTest, StepOfElevenJointsAllocatesNothing) {
  ControllerConfig cfg;
  cfg.mode = ControlMode::kAdaptive;
  for (int i = 0; i < 11; ++i) {
    JointControllerConfig j;
    j.name = "j" + std::to_string(i + 1);
    j.drnn.seed = static_cast<std::uint64_t>(i + 1);
    j.drnn.inputs = (i % 2 == 0) ? NetworkInputs::kDesired : NetworkInputs::kMeasured;
    cfg.joints.push_back(j);
  }
  Controller ctl(cfg);
  std::vector<JointReference> ref(11);
  std::vector<JointMeasurement> meas(11);
  std::vector<JointControl> cmd(11);
  double checksum = 0.0;
  testing::ScopedAllocationCounter counter;
  for (int k = 0; k < 10000; ++k) {
    for (int i = 0; i < 11; ++i) {
      const double t = k * 1e-3 + i;
      ref[static_cast<std::size_t>(i)] = {std::sin(t), std::cos(t), -std::sin(t)};
      meas[static_cast<std::size_t>(i)] = {0.9 * std::sin(t), 0.9 * std::cos(t)};
    }
    ctl.step(ref, meas, cmd);
    checksum += cmd[5].torque;
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(std::isfinite(checksum));
  // The counter itself must work: a vector allocation is seen.
  testing::ScopedAllocationCounter probe;
  std::vector<double>* v = new std::vector<double>(100);
  delete v;
  EXPECT_GE(probe.count(), 2u);
}

// The link side of one flexible joint with a closed-form inverse dynamics and derivatives: a
// pendulum with viscous friction, τl = J·θ̈ + b·θ̇ + m·g·l·sin θ, on every joint of the model.
class PendulumLinkModel : public DynamicsModel {
 public:
  static constexpr double kJ = 3.4e-3, kB = 0.002, kMgl = 0.2;
  explicit PendulumLinkModel(int dof) : dof_(dof) {}
  int dof() const noexcept override { return dof_; }
  void inverse_dynamics(std::span<const double> q, std::span<const double> qd,
                        std::span<const double> qdd, std::span<double> tau) noexcept override {
    for (std::size_t i = 0; i < tau.size(); ++i) {
      tau[i] = kJ * qdd[i] + kB * qd[i] + kMgl * std::sin(q[i]);
    }
  }

 private:
  int dof_;
};

ControllerConfig flexible_joint(ControlMode mode, bool compensation) {
  ControllerConfig c = one_joint(mode);
  c.deflection_compensation = compensation;
  c.joints[0].transmission = {true, 30.0, 0.03};
  return c;
}

// θd = A·sin(ωt) with its exact derivatives up to the snap.
JointReference sine_reference(double t) {
  const double a = 0.5, w = 2.0 * std::numbers::pi;
  return {a * std::sin(w * t), a * w * std::cos(w * t), -a * w * w * std::sin(w * t),
          -a * w * w * w * std::cos(w * t), a * w * w * w * w * std::sin(w * t)};
}

TEST_F(ControllerTest, DeflectionShapingMatchesTheClosedFormOnOneFlexibleJoint) {
  PendulumLinkModel link(1);
  Controller ctl(flexible_joint(ControlMode::kPd, true));
  ctl.set_link_model(&link);
  const double k = 30.0, c = 0.03 / 30.0;
  std::vector<JointReference> ref(1);
  std::vector<JointMeasurement> meas(1);
  std::vector<JointControl> cmd(1);
  double worst[3] = {0, 0, 0}, peak[3] = {0, 0, 0};
  for (int n = 0; n < 200; ++n) {
    const double t = 0.005 * n;
    ref[0] = sine_reference(t);
    const JointReference& r = ref[0];
    meas[0] = {r.position + 0.01, r.velocity};
    ASSERT_EQ(ctl.step(ref, meas, cmd), StepStatus::kOk);
    // Closed form: τl and its derivatives along θd, then K·δ + D·δ̇ = τl to first order in D/K.
    using M = PendulumLinkModel;
    const double tau = M::kJ * r.acceleration + M::kB * r.velocity + M::kMgl * std::sin(r.position);
    const double tau1 =
        M::kJ * r.jerk + M::kB * r.acceleration + M::kMgl * std::cos(r.position) * r.velocity;
    const double tau2 = M::kJ * r.snap + M::kB * r.jerk +
                        M::kMgl * (std::cos(r.position) * r.acceleration -
                                   std::sin(r.position) * r.velocity * r.velocity);
    const double expected[3] = {(tau - c * tau1) / k, (tau1 - c * tau2) / k, tau2 / k};
    const double got[3] = {cmd[0].target_position - r.position, cmd[0].target_velocity - r.velocity,
                           cmd[0].target_acceleration - r.acceleration};
    for (int d = 0; d < 3; ++d) {
      worst[d] = std::max(worst[d], std::abs(got[d] - expected[d]));
      peak[d] = std::max(peak[d], std::abs(expected[d]));
    }
    EXPECT_NEAR(cmd[0].link_torque, tau, 1e-12);
    // The PD acts on the shaped (motor-side) target.
    EXPECT_NEAR(cmd[0].error, cmd[0].target_position - meas[0].position, 1e-15);
    EXPECT_NEAR(cmd[0].pd_torque, 90.0 * cmd[0].error + 10.0 * cmd[0].error_rate, 1e-12);
  }
  // A 1 Hz, 0.5 rad sine: δ ≈ 1 mrad, δ̇ ≈ 7 mrad/s, δ̈ ≈ 0.04 rad/s² at their peaks; the
  // central differences of the Taylor-expanded torque are exact to O(T²·ω²) (≈ 1e-5 relative).
  EXPECT_GT(peak[0], 5e-4);
  EXPECT_GT(peak[1], 4e-3);
  EXPECT_GT(peak[2], 0.02);
  EXPECT_LT(worst[0], 1e-5 * peak[0]);
  EXPECT_LT(worst[1], 1e-4 * peak[1]);
  EXPECT_LT(worst[2], 1e-4 * peak[2]);
}

TEST_F(ControllerTest, SampledDeflectionShapingMatchesTheTickMeansOfTheClosedForm) {
  // With a sampled reference (θ̇d the mean over the last tick, θ̈d the mean over the coming one)
  // the shaping evaluates τl at the tick itself and hands δ̇ over as the mean over the last tick.
  PendulumLinkModel link(1);
  ControllerConfig cfg = flexible_joint(ControlMode::kPd, true);
  cfg.sampled_reference = true;
  Controller ctl(cfg);
  ctl.set_link_model(&link);
  const double k = 30.0, c = 0.03 / 30.0, T = cfg.period_s;
  using M = PendulumLinkModel;
  auto delta = [&](double t) {  // closed-form δ at the instant t
    const JointReference r = sine_reference(t);
    const double tau = M::kJ * r.acceleration + M::kB * r.velocity + M::kMgl * std::sin(r.position);
    const double tau1 =
        M::kJ * r.jerk + M::kB * r.acceleration + M::kMgl * std::cos(r.position) * r.velocity;
    return (tau - c * tau1) / k;
  };
  std::vector<JointReference> ref(1);
  std::vector<JointMeasurement> meas(1);
  std::vector<JointControl> cmd(1);
  double worst_p = 0.0, worst_v = 0.0, peak_v = 0.0;
  for (int n = 1; n < 200; ++n) {
    const double t = 0.005 * n;
    JointReference r = sine_reference(t);
    r.velocity = (r.position - sine_reference(t - T).position) / T;
    r.acceleration = (sine_reference(t + T).velocity - sine_reference(t).velocity) / T;
    ref[0] = r;
    meas[0] = {r.position, r.velocity};
    ASSERT_EQ(ctl.step(ref, meas, cmd), StepStatus::kOk);
    const double mean_rate = (delta(t) - delta(t - T)) / T;
    worst_p = std::max(worst_p, std::abs(cmd[0].target_position - r.position - delta(t)));
    worst_v = std::max(worst_v, std::abs(cmd[0].target_velocity - r.velocity - mean_rate));
    peak_v = std::max(peak_v, std::abs(mean_rate));
  }
  EXPECT_LT(worst_p, 1e-8);  // δ ≈ 1 mrad: 1e-5 relative
  EXPECT_LT(worst_v, 1e-3 * peak_v);
  // Read as instantaneous, the same samples put δ̇ half a tick late: 1e-2 relative at 1 Hz.
  EXPECT_GT(peak_v, 4e-3);
}

TEST_F(ControllerTest, WithoutDeflectionCompensationTheMotorTracksTheReference) {
  PendulumLinkModel link(1);
  for (bool rigid : {false, true}) {
    ControllerConfig cfg = flexible_joint(ControlMode::kAdaptive, !rigid);
    if (rigid) cfg.joints[0].transmission = {};  // shaping on, but no flexible joint
    if (!rigid) cfg.deflection_compensation = false;
    Controller ctl(cfg);
    ctl.set_link_model(&link);
    std::vector<JointReference> ref{sine_reference(0.1)};
    std::vector<JointMeasurement> meas{{0.2, 0.0}};
    std::vector<JointControl> cmd(1);
    ctl.step(ref, meas, cmd);
    EXPECT_EQ(cmd[0].target_position, ref[0].position);
    EXPECT_EQ(cmd[0].target_velocity, ref[0].velocity);
    EXPECT_EQ(cmd[0].target_acceleration, ref[0].acceleration);
    EXPECT_EQ(cmd[0].link_torque, 0.0);
    EXPECT_EQ(cmd[0].error, ref[0].position - 0.2);
  }
}

TEST_F(ControllerTest, AntiWindupTrainsOnTheTorqueTheDriveCouldDeliver) {
  for (bool anti_windup : {false, true}) {
    ControllerConfig cfg = one_joint(ControlMode::kAdaptive);
    cfg.anti_windup = anti_windup;
    cfg.joints[0].torque_limit = 2.0;
    Controller ctl(cfg);
    std::vector<JointReference> ref{{0.1, 0.0, 0.0}};
    std::vector<JointMeasurement> meas{{0.0, 0.0}};
    std::vector<JointControl> cmd(1);
    ctl.step(ref, meas, cmd);  // PD torque 90·0.1 = 9 N·m > 2 N·m; N starts at 0
    EXPECT_DOUBLE_EQ(cmd[0].pd_torque, 9.0);
    if (anti_windup) {
      EXPECT_DOUBLE_EQ(cmd[0].training_signal, 2.0 - cmd[0].nn_torque);
      EXPECT_NE(cmd[0].flags & kFlagLearningHeld, 0u);
    } else {
      EXPECT_DOUBLE_EQ(cmd[0].training_signal, 9.0);  // the paper's law: ε as it is
      EXPECT_EQ(cmd[0].flags & kFlagLearningHeld, 0u);
    }
    // Within the limit nothing is cut.
    ref[0].position = 0.01;
    ctl.step(ref, meas, cmd);
    EXPECT_DOUBLE_EQ(cmd[0].training_signal, cmd[0].pd_torque);
    EXPECT_EQ(cmd[0].flags & kFlagLearningHeld, 0u);
  }
}

TEST_F(ControllerTest, LinkEncoderLearnsTheTrueStiffnessOfAWronglyConfiguredJoint) {
  // Configured K̂ = 21 (30 % low), true K = 30, a held pose (gravity loads the spring). The motor
  // is put exactly on its shaped target, so the link sits at θ*d − τl/K: the link error is
  // (1/K − 1/K̂)·τl, which the LMS drives to 0.
  PendulumLinkModel link(1);
  for (double rate : {0.0, 1e-2}) {
    ControllerConfig cfg = flexible_joint(ControlMode::kPd, true);
    cfg.joints[0].transmission = {true, 21.0, 0.0, rate};
    Controller ctl(cfg);
    ctl.set_link_model(&link);
    std::vector<JointReference> ref(1);
    std::vector<JointMeasurement> meas(1);
    std::vector<JointControl> cmd(1);
    ref[0] = {0.8, 0.0, 0.0, 0.0, 0.0};
    for (int n = 0; n < 4000; ++n) {
      ctl.step(ref, meas, cmd);
      meas[0] = {cmd[0].target_position, cmd[0].target_velocity, true,
                 cmd[0].target_position - cmd[0].link_torque / 30.0};
    }
    if (rate > 0.0) {
      EXPECT_NEAR(cmd[0].stiffness, 30.0, 0.3);  // within 1 %
      EXPECT_LT(std::abs(ref[0].position - meas[0].link_position), 1e-5);
    } else {
      EXPECT_EQ(cmd[0].stiffness, 21.0);  // no link learning: the configured K̂ stays
      EXPECT_GT(std::abs(ref[0].position - meas[0].link_position), 1e-4);
    }
  }
}

TEST_F(ControllerTest, LinkEncoderDoesNotLearnWhileTheMotorIsOffItsTarget) {
  // A motor further off its target than the deflection (a step it cannot follow): the link error
  // is not the deflection's, and K̂ must stay.
  PendulumLinkModel link(1);
  ControllerConfig cfg = flexible_joint(ControlMode::kPd, true);
  cfg.joints[0].transmission = {true, 21.0, 0.0, 1e-2};
  Controller ctl(cfg);
  ctl.set_link_model(&link);
  std::vector<JointReference> ref{{0.8, 0.0, 0.0, 0.0, 0.0}};
  std::vector<JointMeasurement> meas(1);
  std::vector<JointControl> cmd(1);
  for (int n = 0; n < 2000; ++n) {
    ctl.step(ref, meas, cmd);
    const double deflection = cmd[0].target_position - ref[0].position;
    meas[0] = {cmd[0].target_position - 2.0 * deflection, 0.0, true, 0.7};
  }
  EXPECT_EQ(cmd[0].stiffness, 21.0);
}

TEST_F(ControllerTest, RejectsLinkModelOfWrongDof) {
  PendulumLinkModel link(2);
  Controller ctl(flexible_joint(ControlMode::kPd, true));
  EXPECT_THROW(ctl.set_link_model(&link), base::ConfigError);
}

TEST_F(ControllerTest, ShapedStepWithLinkEncoderAndAntiWindupOfElevenJointsAllocatesNothing) {
  ControllerConfig cfg;
  cfg.mode = ControlMode::kAdaptive;
  cfg.deflection_compensation = true;
  for (int i = 0; i < 11; ++i) {
    JointControllerConfig j;
    j.name = "j" + std::to_string(i + 1);
    j.drnn.seed = static_cast<std::uint64_t>(i + 1);
    j.transmission = {true, 2.0 + i, 0.001, 1e-3};
    j.torque_limit = 5.0;
    j.drnn.output_weight_limit = 0.99;
    cfg.joints.push_back(j);
  }
  cfg.anti_windup = true;
  cfg.sampled_reference = true;
  Controller ctl(cfg);
  PendulumLinkModel link(11);
  ctl.set_link_model(&link);
  std::vector<JointReference> ref(11);
  std::vector<JointMeasurement> meas(11);
  std::vector<JointControl> cmd(11);
  double checksum = 0.0;
  testing::ScopedAllocationCounter counter;
  for (int k = 0; k < 5000; ++k) {
    for (std::size_t i = 0; i < 11; ++i) {
      ref[i] = sine_reference(k * 1e-3 + static_cast<double>(i));
      meas[i] = {0.9 * ref[i].position, 0.9 * ref[i].velocity, true, 0.95 * ref[i].position};
    }
    ctl.step(ref, meas, cmd);
    checksum += cmd[5].torque + cmd[5].target_position + cmd[5].stiffness;
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(std::isfinite(checksum));
}

}  // namespace
}  // namespace trocar::control

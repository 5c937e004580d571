// The simulated arm: energy conservation of the integrator, the flexible-joint mode, actuators,
// sensors, hold loops, disturbances, and the allocation-free step.

#include "trocar/plant/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "trocar/plant/config.hpp"
#include "trocar/plant/model_adapter.hpp"
#include "trocar/testing/allocation_counter.hpp"

namespace trocar::plant {
namespace {

/// The default arm with every dissipation removed (friction, transmission damping).
PlantConfig lossless(PlantConfig c) {
  for (JointConfig& j : c.joints) {
    j.friction = FrictionConfig{};
    j.motor.friction = FrictionConfig{};
    j.transmission.damping = 0.0;
  }
  return c;
}

double rest_energy(Plant& p) {
  p.reset();
  return p.energy();
}

TEST(PlantEnergyTest, EnergyDriftsLessThan1e6OverTenSecondsWithGravityAndFlexibleJoints) {
  Plant p(lossless(PlantConfig{}));
  const double e_rest = rest_energy(p);
  Eigen::VectorXd x = p.state();  // [q10, q11, q̇10, q̇11, θm10, θm11, θ̇m10, θ̇m11]
  x[0] += 0.4;
  x[1] -= 0.3;
  x[2] = 1.5;
  x[3] = -2.0;
  x[4] += 0.45;
  x[6] = -1.0;
  x[7] = 3.0;
  p.set_state(x);
  const double e0 = p.energy();
  ASSERT_GT(e0 - e_rest, 0.01);  // a real motion, not a rest state
  const std::vector<double> zero(2, 0.0);
  double worst = 0.0;
  const int steps = static_cast<int>(std::lround(10.0 / p.control_period()));
  for (int k = 0; k < steps; ++k) {
    ASSERT_EQ(p.step(zero), PlantStatus::kOk);
    if (k % 10 == 0) worst = std::max(worst, std::abs(p.energy() - e0));
  }
  worst = std::max(worst, std::abs(p.energy() - e0));
  EXPECT_LT(worst / (e0 - e_rest), 1e-6) << "drift " << worst << " J of " << e0 - e_rest << " J";
}

TEST(PlantEnergyTest, EnergyDriftsLessThan1e6OverTenSecondsForTheEightActiveJoints) {
  // pd hold mode with zero gains and no gravity: all eight active joints free and unforced.
  PlantConfig c = lossless(PlantConfig{});
  c.scenario.hold_mode = HoldMode::kPd;
  c.scenario.gravity.setZero();
  for (JointConfig& j : c.joints) j.hold.kp = j.hold.kd = 0.0;
  Plant p(c);
  ASSERT_EQ(p.model().dof(), 8);
  Eigen::VectorXd x = p.state();
  const int nf = p.model().dof();
  for (int i = 0; i < nf; ++i) x[nf + i] = 0.3 * ((i % 3) - 1.0) + 0.1;  // joint velocities
  x[nf] = 0.02;                                                          // the column: 2 cm/s
  p.set_state(x);
  const double e0 = p.energy();
  ASSERT_GT(e0, 1e-3);
  const std::vector<double> zero(2, 0.0);
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {
    ASSERT_EQ(p.step(zero), PlantStatus::kOk);
    if (k % 10 == 0) worst = std::max(worst, std::abs(p.energy() - e0));
  }
  EXPECT_LT(worst / e0, 1e-6) << "drift " << worst << " J of " << e0 << " J";
}

/// The whole arm: every active joint tracked, the passive joints 4–6 free on their brakes.
PlantConfig whole_arm(PlantConfig c = PlantConfig{}) {
  c.scenario.tracked = {1, 2, 3, 7, 8, 9, 10, 11};
  c.scenario.passive = PassiveMode::kBraked;
  return c;
}

TEST(PlantEnergyTest, EnergyDriftsLessThan1e6OverTenSecondsForAllElevenBodies) {
  // Every joint free: 8 tracked (unforced), 3 passive on lossless brakes, 2 rotors; no gravity.
  PlantConfig c = lossless(whole_arm());
  c.scenario.gravity.setZero();
  for (JointConfig& j : c.joints) j.brake.damping = 0.0;
  // The stiffest mode is a passive brake's, and what joint 5 carries about its axis shrinks as
  // the arm sweeps through poses here (3 rad of travel): up to ~1000 rad/s, so h = 50 µs keeps
  // ω·h ≤ 0.05 (the shipped h = 0.1 ms drifts 6e-6 of this lossless energy in 10 s; with the
  // brakes' damping that is far below what the dissipation takes).
  c.integration.substeps = 20;
  Plant p(c);
  ASSERT_EQ(p.model().dof(), 11);
  ASSERT_EQ(p.passive_count(), 3);
  Eigen::VectorXd x = p.state();
  const int nf = p.model().dof();
  for (int i = 0; i < nf; ++i) x[nf + i] = 0.3 * ((i % 3) - 1.0) + 0.1;
  x[nf] = 0.02;  // the column: 2 cm/s
  x[3] += 1e-3;  // joint 4 off its brake's rest by 1 mrad: the spring's energy counts
  p.set_state(x);
  const double e0 = p.energy();
  ASSERT_GT(e0, 1e-3);
  const std::vector<double> zero(8, 0.0);
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {
    ASSERT_EQ(p.step(zero), PlantStatus::kOk);
    if (k % 10 == 0) worst = std::max(worst, std::abs(p.energy() - e0));
  }
  EXPECT_LT(worst / e0, 1e-6) << "drift " << worst << " J of " << e0 << " J";
}

TEST(PlantPassiveJointTest, LockedPassiveJointsAreNotSimulatedOrReported) {
  Plant p(PlantConfig{});
  EXPECT_EQ(p.passive_count(), 0);
  EXPECT_TRUE(p.passive_joints().empty());
}

TEST(PlantPassiveJointTest, BrakedPassiveJointsStartWhereTheirBrakesCarryGravity) {
  const PlantConfig c = whole_arm();
  Plant p(c);
  ASSERT_EQ(p.passive_joints(), (std::vector<int>{4, 5, 6}));
  RigidBodyData d = p.model().make_data();
  const auto nf = static_cast<Eigen::Index>(p.free_joints().size());
  Eigen::VectorXd g(nf);
  p.model().gravity_forces(d, p.state().head(nf), g);
  for (int k = 0; k < 3; ++k) {
    const std::size_t i = static_cast<std::size_t>(k) + 3;  // free index: joints 1–3 come first
    ASSERT_EQ(p.free_joints()[i].number, 4 + k);
    const JointConfig& jc = c.joints[i];
    // K·(hold − q) = G(q): the brake's spring carries the gravity on the joint.
    const double residual = jc.brake.stiffness * (jc.hold.position - p.passive_position(k)) -
                            g[static_cast<Eigen::Index>(i)];
    EXPECT_LT(std::abs(residual), 1e-6) << "joint " << 4 + k;
    EXPECT_NEAR(p.passive_measured_position(k), p.passive_position(k),
                0.5 * encoder_resolution(c, 4 + k) + 1e-15);
  }
  // Joint 4 carries the set-up wrist, the wrist and the instrument: 4 N·m, 0.2 mrad of brake.
  EXPECT_NEAR(c.joints[3].hold.position - p.passive_position(0), 1.98e-4, 0.05e-4);
}

TEST(PlantPassiveJointTest, BrakedPassiveJointsMoveWithTheReactionOfTheActuatedJoints) {
  // The arm held at rest by its gravity torques, then joint 7 (the first wrist joint, whose
  // stator sits on body 6) accelerates: its reaction deflects the passive joints behind it.
  const PlantConfig c = whole_arm();
  Plant p(c);
  RigidModelAdapter model(c);
  std::vector<double> q(8), zero(8, 0.0), g(8);
  for (int i = 0; i < 8; ++i) q[static_cast<std::size_t>(i)] = p.link_position(i);
  model.inverse_dynamics(q, zero, zero, g);
  std::vector<double> start(3);
  for (int k = 0; k < 3; ++k) start[static_cast<std::size_t>(k)] = p.passive_position(k);
  for (int k = 0; k < 100; ++k) ASSERT_NE(p.step(g), PlantStatus::kNumericalFault);
  double still = 0.0;
  for (int k = 0; k < 3; ++k) {
    still = std::max(still, std::abs(p.passive_position(k) - start[static_cast<std::size_t>(k)]));
  }
  EXPECT_LT(still, 1e-7) << "the held arm moved its passive joints";
  std::vector<double> u = g;
  u[3] += 2.0;  // 2 N·m on joint 7
  double moved = 0.0, read = 0.0;
  for (int k = 0; k < 50; ++k) {
    ASSERT_NE(p.step(u), PlantStatus::kNumericalFault);
    for (int j = 0; j < 3; ++j) {
      const auto ju = static_cast<std::size_t>(j);
      moved = std::max(moved, std::abs(p.passive_position(j) - start[ju]));
      read = std::max(read, std::abs(p.passive_measured_position(j) - start[ju]));
    }
  }
  // 2 N·m on joint 7 over 50 ms: 1e-5–1e-4 rad on the brakes, over the encoders' 6e-6 rad count.
  EXPECT_GT(moved, 1e-5);
  EXPECT_LT(moved, 3e-4);
  EXPECT_GT(read, 6e-6) << "the passive encoders did not see it";
}

/// Locked-rotor natural frequency of tracked joint `joint` measured from zero crossings of the
/// deflection, with the rotor made immovable (huge inertia), no gravity, no losses.
void expect_locked_rotor_frequency(int joint) {
  PlantConfig c = lossless(PlantConfig{});
  c.scenario.tracked = {joint};
  c.scenario.gravity.setZero();
  c.joints[static_cast<std::size_t>(joint - 1)].motor.inertia = 1e9;
  Plant p(c);
  ASSERT_EQ(p.model().dof(), 1);
  RigidBodyData d = p.model().make_data();
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(1);
  p.model().mass_matrix(d, q0);
  const double j_link = d.mass_matrix(0, 0);
  const double k = c.joints[static_cast<std::size_t>(joint - 1)].transmission.stiffness;
  const double expected = std::sqrt(k / j_link);

  Eigen::VectorXd x = p.state();
  x[0] = 0.01;  // link deflected 10 mrad from the rotor
  p.set_state(x);
  const std::vector<double> zero(1, 0.0);
  std::vector<double> crossings;
  double prev = p.link_position(0) - p.motor_position(0);
  double t_prev = 0.0;
  const double duration = std::max(0.5, 40.0 * 2.0 * M_PI / expected);
  while (p.time() < duration) {
    ASSERT_EQ(p.step(zero), PlantStatus::kOk);
    const double now = p.link_position(0) - p.motor_position(0);
    if ((prev < 0.0) != (now < 0.0)) {
      crossings.push_back(t_prev + (p.time() - t_prev) * prev / (prev - now));
    }
    prev = now;
    t_prev = p.time();
  }
  ASSERT_GE(crossings.size(), 10u);
  const double half_period =
      (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  const double measured = M_PI / half_period;
  EXPECT_NEAR(measured / expected, 1.0, 0.01)
      << "measured " << measured << " rad/s, √(K/J_link) = " << expected;
}

TEST(PlantFlexibleJointTest, LockedRotorFrequencyOfJoint10IsSqrtKOverJLink) {
  expect_locked_rotor_frequency(10);
}

TEST(PlantFlexibleJointTest, LockedRotorFrequencyOfJoint11IsSqrtKOverJLink) {
  expect_locked_rotor_frequency(11);
}

TEST(PlantFlexibleJointTest, FeedbackIsTheMotorSideAngle) {
  Plant p(PlantConfig{});
  // Under gravity, a flexible joint's spring deflects: motor and link angles differ.
  EXPECT_GT(std::abs(p.motor_position(0) - p.link_position(0)), 1e-4);
  const double res = encoder_resolution(p.config(), 10);
  EXPECT_LE(std::abs(p.measured_position(0) - p.motor_position(0)), 0.5 * res + 1e-15);
}

TEST(PlantTest, StartsAtStaticEquilibriumHeldByTheGravityTorque) {
  PlantConfig c;
  Plant p(c);
  RigidModelAdapter model(c);
  const std::vector<double> q = {p.link_position(0), p.link_position(1)};
  const std::vector<double> zero = {0.0, 0.0};
  std::vector<double> g(2);
  model.inverse_dynamics(q, zero, zero, g);
  for (int k = 0; k < 1000; ++k) p.step(g);
  EXPECT_NEAR(p.link_position(0), q[0], 1e-9);
  EXPECT_NEAR(p.link_position(1), q[1], 1e-9);
}

TEST(PlantTest, SaturatesTheTorque) {
  Plant p(PlantConfig{});
  const std::vector<double> big = {100.0, -100.0};
  EXPECT_EQ(p.step(big), PlantStatus::kSaturated);
  EXPECT_DOUBLE_EQ(p.applied_torque(0), 5.0);
  EXPECT_DOUBLE_EQ(p.applied_torque(1), -5.0);
}

TEST(PlantTest, QuantisesTheEncoderToCounts) {
  Plant p(PlantConfig{});
  const std::vector<double> u = {0.4, 0.3};
  const double res = encoder_resolution(p.config(), 10);
  EXPECT_NEAR(res, 2.0 * M_PI / (4096.0 * 100.0), 1e-18);
  for (int k = 0; k < 200; ++k) {
    p.step(u);
    for (int i = 0; i < 2; ++i) {
      const double counts = p.measured_position(i) / res;
      EXPECT_NEAR(counts, std::round(counts), 1e-6);
      EXPECT_LE(std::abs(p.measured_position(i) - p.motor_position(i)), 0.5 * res + 1e-12);
    }
  }
}

TEST(PlantTest, NoiseIsReproducibleForAGivenSeed) {
  PlantConfig c;
  c.sensors.noise_counts = 3.0;
  Plant a(c), b(c);
  c.sensors.seed = 7;
  Plant other(c);
  const std::vector<double> u = {0.1, 0.05};
  bool differs = false;
  for (int k = 0; k < 100; ++k) {
    a.step(u);
    b.step(u);
    other.step(u);
    EXPECT_EQ(a.measured_position(0), b.measured_position(0));
    EXPECT_EQ(a.measured_velocity(1), b.measured_velocity(1));
    differs = differs || a.measured_position(0) != other.measured_position(0);
  }
  EXPECT_TRUE(differs);
  a.reset();
  b.reset();
  a.step(u);
  b.step(u);
  EXPECT_EQ(a.measured_position(0), b.measured_position(0));
}

TEST(PlantTest, PdHoldKeepsTheOtherJointsAtTheirPoseWhileTheEndEffectorMoves) {
  PlantConfig c;
  c.scenario.hold_mode = HoldMode::kPd;
  Plant p(c);
  ASSERT_EQ(p.model().dof(), 8);
  const Eigen::Isometry3d start = p.end_effector_pose();
  for (int k = 0; k < 2000; ++k) {
    const double t = p.time();
    const std::vector<double> u = {0.8 * std::sin(6.0 * t), 0.3 * std::cos(4.0 * t)};
    ASSERT_NE(p.step(u), PlantStatus::kNumericalFault);
  }
  for (const FreeJoint& f : p.free_joints()) {
    if (!f.held) continue;
    const int i = p.model().joint_index_of_link(f.number - 1);
    EXPECT_NEAR(p.state()[i], f.hold.position, 2e-3) << "joint " << f.number;
  }
  // The pivot (frame 10's origin) barely moves; the instrument tip does.
  EXPECT_GT((p.end_effector_pose().translation() - start.translation()).norm(), 1e-3);
}

TEST(PlantTest, PayloadStepAddsItsWeightThroughTheJacobian) {
  PlantConfig c;
  DisturbanceConfig d;
  d.type = DisturbanceConfig::Type::kPayload;
  d.mass = 0.05;
  d.start = 0.5;
  c.disturbances = {d};
  Plant loaded(c);
  c.disturbances.clear();
  Plant free(c);
  const std::vector<double> zero = {0.0, 0.0};
  // Hold both with the same stiff PD: the loaded one sags further after the grasp.
  for (int k = 0; k < 1500; ++k) {
    for (Plant* p : {&loaded, &free}) {
      const std::vector<double> u = {
          200.0 * (0.0 - p->measured_position(0)) - 10.0 * p->measured_velocity(0),
          200.0 * (0.0 - p->measured_position(1)) - 10.0 * p->measured_velocity(1)};
      p->step(u);
    }
    if (k == 400) {
      EXPECT_NEAR(loaded.link_position(0), free.link_position(0), 1e-12);
    }
  }
  EXPECT_GT(std::abs(loaded.applied_torque(0) - free.applied_torque(0)),
            0.5 * 0.05 * 9.81 * 0.27 * 0.2);
}

TEST(PlantTest, ContactSpringPushesTheTipOutOfTheTissue) {
  PlantConfig c;
  Plant probe(c);
  const Eigen::Vector3d tip = probe.end_effector_pose().translation();
  DisturbanceConfig d;
  d.type = DisturbanceConfig::Type::kContact;
  d.anchor = tip + Eigen::Vector3d(0, 0, 0.002);  // the tissue surface 2 mm above the tip
  d.normal = Eigen::Vector3d::UnitZ();
  d.stiffness = 500.0;
  d.damping = 1.0;
  c.disturbances = {d};
  Plant p(c);
  // Same small hold torque on both; only the touching one is pushed up.
  const std::vector<double> u = {0.0, 0.0};
  for (int k = 0; k < 300; ++k) {
    p.step(u);
    probe.step(u);
  }
  EXPECT_GT(p.end_effector_pose().translation().z(),
            probe.end_effector_pose().translation().z() + 1e-4);
}

TEST(PlantTest, RefusesANonFiniteCommandWithoutMoving) {
  Plant p(PlantConfig{});
  const Eigen::VectorXd before = p.state();
  const std::vector<double> bad = {std::nan(""), 0.0};
  EXPECT_EQ(p.step(bad), PlantStatus::kNumericalFault);
  EXPECT_EQ(p.state(), before);
  const std::vector<double> short_cmd = {0.0};
  EXPECT_EQ(p.step(short_cmd), PlantStatus::kSizeMismatch);
}

TEST(PlantTest, ResetPlacesTheTrackedLinksAtTheGivenAngles) {
  Plant p(PlantConfig{});
  const std::vector<double> q = {0.4, -0.2};
  p.reset(q);
  EXPECT_DOUBLE_EQ(p.link_position(0), 0.4);
  EXPECT_DOUBLE_EQ(p.link_position(1), -0.2);
  EXPECT_DOUBLE_EQ(p.time(), 0.0);
  EXPECT_DOUBLE_EQ(p.measured_velocity(0), 0.0);
}

TEST(PlantAllocationTest, StepDoesNotAllocate) {
  PlantConfig c;
  c.sensors.noise_counts = 1.0;
  DisturbanceConfig sine;
  sine.type = DisturbanceConfig::Type::kSinusoid;
  sine.joint = 10;
  sine.amplitude = 0.05;
  DisturbanceConfig payload;
  payload.type = DisturbanceConfig::Type::kPayload;
  payload.mass = 0.02;
  DisturbanceConfig contact;
  contact.type = DisturbanceConfig::Type::kContact;
  contact.stiffness = 100.0;
  contact.anchor = Eigen::Vector3d(0, 0, 10.0);
  c.disturbances = {sine, payload, contact};
  for (HoldMode mode : {HoldMode::kLocked, HoldMode::kPd}) {
    c.scenario.hold_mode = mode;
    c.scenario.passive = mode == HoldMode::kPd ? PassiveMode::kBraked : PassiveMode::kLocked;
    Plant p(c);
    RigidModelAdapter model(c);
    std::vector<double> u = {0.1, 0.2}, q(2), qd(2), qdd = {1.0, 2.0}, tau(2);
    p.step(u);  // warm up
    const testing::ScopedAllocationCounter counter;
    for (int k = 0; k < 200; ++k) {
      p.step(u);
      q[0] = p.measured_position(0);
      q[1] = p.measured_position(1);
      qd[0] = p.measured_velocity(0);
      qd[1] = p.measured_velocity(1);
      model.inverse_dynamics(q, qd, qdd, tau);
      u[0] = 0.1 + 1e-3 * tau[0];
      (void)p.energy();
      (void)p.end_effector_pose();
    }
    p.reset();
    EXPECT_EQ(counter.count(), 0u) << "hold mode " << static_cast<int>(mode);
  }
}

}  // namespace
}  // namespace trocar::plant

// The rigid model as the control core's DynamicsModel (computed-torque baseline).

#include "trocar/plant/model_adapter.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "trocar/plant/plant.hpp"

namespace trocar::plant {
namespace {

TEST(RigidModelAdapterTest, DescribesTheTrackedJoints) {
  RigidModelAdapter m(PlantConfig{});
  EXPECT_EQ(m.dof(), 2);
}

TEST(RigidModelAdapterTest, IsTheExactInverseOfARigidPlant) {
  // Stiff transmissions removed: τ = model(q, q̇, a) must produce θ̈ = a on the plant.
  PlantConfig c;
  for (JointConfig& j : c.joints) j.transmission = TransmissionConfig{};
  c.integration.substeps = 20;
  Plant p(c);
  RigidModelAdapter m(c);
  const std::vector<double> q0 = {0.3, -0.2};
  p.reset(q0);
  Eigen::VectorXd x = p.state();
  x[2] = 0.8;   // q̇10
  x[3] = -1.5;  // q̇11
  p.set_state(x);
  const std::vector<double> qd = {0.8, -1.5}, a = {4.0, -6.0};
  std::vector<double> tau(2);
  m.inverse_dynamics(q0, qd, a, tau);
  const double dt = 1e-3;
  p.step(tau);
  // One 1 ms step at constant torque: Δq̇ ≈ a·dt (the acceleration changes little in 1 ms).
  EXPECT_NEAR((p.link_velocity(0) - qd[0]) / dt, a[0], 0.02 * std::abs(a[0]));
  EXPECT_NEAR((p.link_velocity(1) - qd[1]) / dt, a[1], 0.02 * std::abs(a[1]));
}

TEST(RigidModelAdapterTest, LeavesTauUntouchedOnSizeMismatch) {
  RigidModelAdapter m(PlantConfig{});
  const std::vector<double> q(3, 0.0);
  std::vector<double> tau(3, 42.0);
  m.inverse_dynamics(q, q, q, tau);
  EXPECT_EQ(tau[0], 42.0);
}

}  // namespace
}  // namespace trocar::plant

// Rigid-body dynamics of Table 1's chain (eq 1) against Orocos KDL and closed forms.

#include "trocar/plant/rigid_body_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <numbers>
#include <random>

#include "trocar/plant/config.hpp"

namespace trocar::plant {
namespace {

/// The same chain as a KDL chain: per link a fixed RotX(α)·TransX(d) segment, then the joint
/// (RotZ or TransZ with the constant part as offset) whose tip is frame j, carrying body j.
KDL::Chain to_kdl(const ChainSpec& spec) {
  KDL::Chain chain;
  for (const LinkSpec& l : spec.links) {
    // KDL ignores the offset of translational joints: a prismatic joint's constant r goes here
    // (TransZ(r) commutes with the joint's TransZ(q)).
    const double pre_r = l.type == JointType::kPrismatic ? l.r : 0.0;
    chain.addSegment(KDL::Segment(l.name + "_pre", KDL::Joint(KDL::Joint::None),
                                  KDL::Frame(KDL::Rotation::RotX(l.alpha), KDL::Vector(l.d, 0, 0)) *
                                      KDL::Frame(KDL::Vector(0, 0, pre_r))));
    const Eigen::Matrix3d& i = l.body.inertia;
    const KDL::RigidBodyInertia inertia(
        l.body.mass, KDL::Vector(l.body.com.x(), l.body.com.y(), l.body.com.z()),
        KDL::RotationalInertia(i(0, 0), i(1, 1), i(2, 2), i(0, 1), i(0, 2), i(1, 2)));
    if (l.type == JointType::kRevolute) {
      chain.addSegment(KDL::Segment(l.name, KDL::Joint(l.name, KDL::Joint::RotZ, 1.0, l.theta),
                                    KDL::Frame(KDL::Vector(0, 0, l.r)), inertia));
    } else if (l.type == JointType::kPrismatic) {
      chain.addSegment(KDL::Segment(l.name, KDL::Joint(l.name, KDL::Joint::TransZ),
                                    KDL::Frame(KDL::Rotation::RotZ(l.theta)), inertia));
    } else {
      chain.addSegment(
          KDL::Segment(l.name, KDL::Joint(KDL::Joint::None),
                       KDL::Frame(KDL::Rotation::RotZ(l.theta), KDL::Vector(0, 0, l.r)), inertia));
    }
  }
  return chain;
}

KDL::JntArray to_kdl(const Eigen::VectorXd& v) {
  KDL::JntArray a(static_cast<unsigned>(v.size()));
  a.data = v;
  return a;
}

double relative_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

class RigidBodyModelTest : public ::testing::Test {
 protected:
  RigidBodyModelTest()
      : spec_(table1_chain(PlantConfig{})), model_(spec_), data_(model_.make_data()) {}

  Eigen::VectorXd random_vector(double scale) {
    std::uniform_real_distribution<double> u(-scale, scale);
    Eigen::VectorXd v(model_.dof());
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = u(rng_);
    return v;
  }

  ChainSpec spec_;
  RigidBodyModel model_;
  RigidBodyData data_;
  std::mt19937_64 rng_{20240611};
};

TEST_F(RigidBodyModelTest, Table1ChainHasElevenJointsAndPrismaticFirst) {
  EXPECT_EQ(model_.dof(), kTable1Joints);
  EXPECT_EQ(model_.joint_type(0), JointType::kPrismatic);
  for (int i = 1; i < kTable1Joints; ++i) EXPECT_EQ(model_.joint_type(i), JointType::kRevolute);
  int passive = 0;
  for (const Table1Row& r : kTable1) passive += r.active ? 0 : 1;
  EXPECT_EQ(passive, 3);  // η = 0 on joints 4–6
}

TEST_F(RigidBodyModelTest, ForwardKinematicsMatchesKdl) {
  const KDL::Chain chain = to_kdl(spec_);
  KDL::ChainFkSolverPos_recursive fk(chain);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = random_vector(2.0);
    model_.forward_kinematics(data_, q);
    KDL::Frame f;
    ASSERT_GE(fk.JntToCart(to_kdl(q), f), 0);
    // KDL's last segment tip is frame 11; append the end frame.
    const Eigen::Isometry3d end = data_.end_world;
    const KDL::Frame kdl_end = f * KDL::Frame(KDL::Vector(0, 0, PlantConfig{}.lengths.b3));
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(end.translation()[r], kdl_end.p(r), 1e-12);
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(end.linear()(r, c), kdl_end.M(r, c), 1e-12);
      }
    }
  }
}

TEST_F(RigidBodyModelTest, InverseDynamicsMatchesKdlForRandomStates) {
  const KDL::Chain chain = to_kdl(spec_);
  KDL::ChainIdSolver_RNE rne(chain,
                             KDL::Vector(spec_.gravity.x(), spec_.gravity.y(), spec_.gravity.z()));
  KDL::Wrenches wrenches(chain.getNrOfSegments(), KDL::Wrench::Zero());
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = random_vector(std::numbers::pi);
    const Eigen::VectorXd qd = random_vector(3.0);
    const Eigen::VectorXd qdd = random_vector(10.0);
    Eigen::VectorXd tau(model_.dof());
    model_.inverse_dynamics(data_, q, qd, qdd, tau);
    KDL::JntArray kdl_tau(chain.getNrOfJoints());
    ASSERT_GE(rne.CartToJnt(to_kdl(q), to_kdl(qd), to_kdl(qdd), wrenches, kdl_tau), 0);
    EXPECT_LT(relative_error(tau, kdl_tau.data), 1e-9)
        << "trial " << trial << "\nours " << tau.transpose() << "\nkdl  "
        << kdl_tau.data.transpose();
  }
}

TEST_F(RigidBodyModelTest, MassMatrixMatchesKdlForRandomStates) {
  const KDL::Chain chain = to_kdl(spec_);
  KDL::ChainDynParam dyn(chain,
                         KDL::Vector(spec_.gravity.x(), spec_.gravity.y(), spec_.gravity.z()));
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = random_vector(std::numbers::pi);
    model_.mass_matrix(data_, q);
    KDL::JntSpaceInertiaMatrix h(static_cast<int>(chain.getNrOfJoints()));
    ASSERT_GE(dyn.JntToMass(to_kdl(q), h), 0);
    EXPECT_LT(relative_error(data_.mass_matrix, h.data), 1e-9) << "trial " << trial;
    // Element-wise too, relative to the largest entry of its row and column.
    for (int r = 0; r < model_.dof(); ++r) {
      for (int c = 0; c < model_.dof(); ++c) {
        const double scale = std::sqrt(h.data(r, r) * h.data(c, c));
        EXPECT_LE(std::abs(data_.mass_matrix(r, c) - h.data(r, c)), 1e-9 * scale) << r << "," << c;
      }
    }
    // Gravity vector as well.
    KDL::JntArray g(chain.getNrOfJoints());
    ASSERT_GE(dyn.JntToGravity(to_kdl(q), g), 0);
    Eigen::VectorXd ours(model_.dof());
    model_.gravity_forces(data_, q, ours);
    EXPECT_LT(relative_error(ours, g.data), 1e-9);
  }
}

TEST_F(RigidBodyModelTest, MassMatrixIsSymmetricPositiveDefinite) {
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::VectorXd q = random_vector(std::numbers::pi);
    model_.mass_matrix(data_, q);
    const Eigen::MatrixXd& d = data_.mass_matrix;
    EXPECT_LE((d - d.transpose()).cwiseAbs().maxCoeff(), 1e-14 * d.cwiseAbs().maxCoeff());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(d);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0) << "trial " << trial;
  }
}

TEST_F(RigidBodyModelTest, MassMatrixColumnsAreInverseDynamicsOfUnitAccelerations) {
  const Eigen::VectorXd q = random_vector(2.0);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model_.dof());
  Eigen::VectorXd g(model_.dof()), tau(model_.dof());
  model_.gravity_forces(data_, q, g);
  model_.mass_matrix(data_, q);
  const Eigen::MatrixXd d = data_.mass_matrix;
  for (int i = 0; i < model_.dof(); ++i) {
    model_.inverse_dynamics(data_, q, zero, Eigen::VectorXd::Unit(model_.dof(), i), tau);
    // Relative to the gravity torque that is subtracted (cancellation in tiny columns).
    EXPECT_LE((tau - g - d.col(i)).norm(), 1e-12 * (g.norm() + d.col(i).norm())) << "column " << i;
  }
}

TEST_F(RigidBodyModelTest, ForwardDynamicsInvertsInverseDynamics) {
  const Eigen::VectorXd armature = Eigen::VectorXd::Constant(model_.dof(), 0.01);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = random_vector(2.0);
    const Eigen::VectorXd qd = random_vector(2.0);
    const Eigen::VectorXd qdd = random_vector(5.0);
    Eigen::VectorXd tau(model_.dof()), back(model_.dof());
    model_.inverse_dynamics(data_, q, qd, qdd, tau);
    tau += armature.cwiseProduct(qdd);
    ASSERT_TRUE(model_.forward_dynamics(data_, q, qd, tau, armature, back));
    EXPECT_LT((back - qdd).norm() / qdd.norm(), 1e-9);
  }
}

TEST_F(RigidBodyModelTest, KineticEnergyIsHalfQdTransposeDQd) {
  const Eigen::VectorXd q = random_vector(2.0);
  const Eigen::VectorXd qd = random_vector(2.0);
  model_.mass_matrix(data_, q);
  const double expected = 0.5 * qd.dot(data_.mass_matrix * qd);
  EXPECT_NEAR(model_.kinetic_energy(data_, q, qd), expected, 1e-12 * expected);
}

TEST_F(RigidBodyModelTest, LockedJointsGiveTheRestrictedDynamics) {
  // Joints 10–11 free, the rest fixed at q0: same D, G and τ as the full model's 10–11 block
  // when the other joints are at rest at q0.
  PlantConfig c;
  std::array<bool, kTable1Joints> free{};
  free[9] = free[10] = true;
  const RigidBodyModel reduced(table1_chain(c, free));
  EXPECT_EQ(reduced.dof(), 2);
  EXPECT_EQ(reduced.folded_links(), 9);
  RigidBodyData rd = reduced.make_data();
  Eigen::VectorXd q(model_.dof()), qd = Eigen::VectorXd::Zero(model_.dof()), qdd = qd;
  for (int i = 0; i < model_.dof(); ++i) q[i] = c.joints[static_cast<std::size_t>(i)].hold.position;
  const Eigen::Vector2d q2(0.3, -0.7), qd2(1.1, -0.4), qdd2(5.0, 2.0);
  q.tail<2>() = q2;
  qd.tail<2>() = qd2;
  qdd.tail<2>() = qdd2;
  Eigen::VectorXd full_tau(model_.dof()), tau2(2);
  model_.inverse_dynamics(data_, q, qd, qdd, full_tau);
  reduced.inverse_dynamics(rd, q2, qd2, qdd2, tau2);
  EXPECT_LT(relative_error(tau2, full_tau.tail<2>()), 1e-12);
  model_.mass_matrix(data_, q);
  reduced.mass_matrix(rd, q2);
  EXPECT_LT(relative_error(rd.mass_matrix, data_.mass_matrix.bottomRightCorner<2, 2>()), 1e-12);
  // The end frame is the same too.
  model_.forward_kinematics(data_, q);
  reduced.forward_kinematics(rd, q2);
  EXPECT_LT((rd.end_world.matrix() - data_.end_world.matrix()).norm(), 1e-12);
}

TEST(TwoLinkPlanarTest, GeneralCodeEqualsClosedFormDynamics) {
  // Planar two-link arm in the x–y plane, gravity along −y of the base (Spong & Vidyasagar):
  // links of length l1, l2, masses m1, m2 at lc1, lc2 along each link, inertias I1, I2 about z.
  const double l1 = 0.4, m1 = 1.3, m2 = 0.8, lc1 = 0.18, lc2 = 0.12, i1 = 0.021, i2 = 0.011,
               g0 = 9.81;
  ChainSpec spec;
  spec.gravity = Eigen::Vector3d(0.0, -g0, 0.0);
  LinkSpec a;
  a.name = "shoulder";
  a.body.mass = m1;
  a.body.com = Eigen::Vector3d(lc1, 0, 0);
  a.body.inertia = Eigen::Vector3d(0.001, i1, i1).asDiagonal();
  LinkSpec b;
  b.name = "elbow";
  b.d = l1;  // modified DH: frame 2 sits at distance l1 along x1
  b.body.mass = m2;
  b.body.com = Eigen::Vector3d(lc2, 0, 0);
  b.body.inertia = Eigen::Vector3d(0.0005, i2, i2).asDiagonal();
  spec.links = {a, b};
  const RigidBodyModel model(spec);
  RigidBodyData data = model.make_data();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector2d q(u(rng), u(rng)), qd(u(rng), u(rng)), qdd(u(rng), u(rng));
    const double c2 = std::cos(q[1]), s2 = std::sin(q[1]);
    Eigen::Matrix2d d;
    d(0, 0) = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + i1 + i2;
    d(0, 1) = d(1, 0) = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
    d(1, 1) = m2 * lc2 * lc2 + i2;
    const double hh = -m2 * l1 * lc2 * s2;
    const Eigen::Vector2d coriolis(hh * qd[1] * qd[1] + 2 * hh * qd[0] * qd[1],
                                   -hh * qd[0] * qd[0]);
    const Eigen::Vector2d gravity(
        (m1 * lc1 + m2 * l1) * g0 * std::cos(q[0]) + m2 * lc2 * g0 * std::cos(q[0] + q[1]),
        m2 * lc2 * g0 * std::cos(q[0] + q[1]));
    const Eigen::Vector2d expected = d * qdd + coriolis + gravity;
    Eigen::VectorXd tau(2);
    model.inverse_dynamics(data, q, qd, qdd, tau);
    EXPECT_LT((tau - expected).norm() / expected.norm(), 1e-12) << "trial " << trial;
    model.mass_matrix(data, q);
    EXPECT_LT((data.mass_matrix - d).norm() / d.norm(), 1e-12);
  }
}

TEST(RigidBodyModelErrorsTest, RefusesNegativeMass) {
  ChainSpec spec;
  LinkSpec l;
  l.name = "bad";
  l.body.mass = -1.0;
  spec.links = {l};
  try {
    const RigidBodyModel m(spec);
    FAIL() << "accepted a negative mass";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("-1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace trocar::plant

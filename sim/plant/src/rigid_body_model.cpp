#include "trocar/plant/rigid_body_model.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

namespace trocar::plant {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) noexcept {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

Eigen::Matrix3d rot_x(double a) noexcept {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
  return r;
}

/// Rx(α)·Rz(θ) without building Rz: columns of Rz are (c, s, 0), (−s, c, 0), (0, 0, 1).
void rot_xz(const Eigen::Matrix3d& rx, double theta, Eigen::Matrix3d& out) noexcept {
  const double c = std::cos(theta), s = std::sin(theta);
  out.col(0) = c * rx.col(0) + s * rx.col(1);
  out.col(1) = -s * rx.col(0) + c * rx.col(1);
  out.col(2) = rx.col(2);
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

/// Expresses a spatial inertia given in child coordinates in parent coordinates, with R the
/// child's orientation and p its origin in the parent.
SpatialInertia to_parent(const SpatialInertia& in, const Eigen::Matrix3d& rot,
                         const Eigen::Vector3d& p) noexcept {
  SpatialInertia out;
  out.mass = in.mass;
  const Eigen::Vector3d rh = rot * in.first_moment;
  out.first_moment = rh + in.mass * p;
  const Eigen::Matrix3d px = skew(p);
  const Eigen::Matrix3d rhx = skew(rh);
  // Σ m [p + s]×ᵀ[p + s]× expanded (parallel-axis theorem about the parent origin).
  out.rotational = rot * in.rotational * rot.transpose() - in.mass * px * px - px * rhx - rhx * px;
  return out;
}

void add(SpatialInertia& acc, const SpatialInertia& x) noexcept {
  acc.mass += x.mass;
  acc.first_moment += x.first_moment;
  acc.rotational += x.rotational;
}

}  // namespace

Eigen::Isometry3d modified_dh(double alpha, double d, double theta, double r) noexcept {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d rot;
  rot_xz(rot_x(alpha), theta, rot);
  t.linear() = rot;
  t.translation() = Eigen::Vector3d(d, 0.0, 0.0) + r * rot.col(2);
  return t;
}

SpatialInertia spatial_inertia(const BodyInertia& body) noexcept {
  SpatialInertia s;
  s.mass = body.mass;
  s.first_moment = body.mass * body.com;
  const Eigen::Matrix3d cx = skew(body.com);
  s.rotational = body.inertia - body.mass * cx * cx;
  return s;
}

void validate_body(const BodyInertia& body, const std::string& path) {
  if (!std::isfinite(body.mass) || !(body.mass > 0.0)) {
    throw ModelError(path + ".mass: " + num(body.mass) + " must be > 0 kg");
  }
  if (!body.com.allFinite()) throw ModelError(path + ".com: non-finite value");
  const Eigen::Matrix3d& i = body.inertia;
  std::ostringstream vals;
  vals << "[" << num(i(0, 0)) << ", " << num(i(1, 1)) << ", " << num(i(2, 2)) << ", "
       << num(i(0, 1)) << ", " << num(i(0, 2)) << ", " << num(i(1, 2)) << "]";
  if (!i.allFinite() ||
      (i - i.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + i.cwiseAbs().maxCoeff())) {
    throw ModelError(path + ".inertia: " + vals.str() + " is not a finite symmetric matrix");
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(i, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev.minCoeff() > 0.0)) {
    throw ModelError(path + ".inertia: " + vals.str() +
                     " is not positive definite (smallest principal moment " + num(ev.minCoeff()) +
                     " kg·m²)");
  }
  // A real mass distribution has principal moments obeying I1 + I2 >= I3.
  const double slack = 1e-9 * ev.maxCoeff();
  if (ev(0) + ev(1) < ev(2) - slack) {
    throw ModelError(path + ".inertia: " + vals.str() +
                     " violates the triangle inequality of principal moments (" + num(ev(0)) +
                     " + " + num(ev(1)) + " < " + num(ev(2)) + ")");
  }
}

RigidBodyModel::RigidBodyModel(const ChainSpec& spec)
    : base_(spec.base), end_(spec.end), gravity_(spec.gravity) {
  if (!gravity_.allFinite()) throw ModelError("gravity: non-finite value");
  const int n = static_cast<int>(spec.links.size());
  link_to_joint_.assign(spec.links.size(), -1);
  // Fold the leading fixed links into the base: they never move.
  int first = 0;
  while (first < n && spec.links[static_cast<std::size_t>(first)].type == JointType::kFixed) {
    const LinkSpec& l = spec.links[static_cast<std::size_t>(first)];
    base_ = base_ * modified_dh(l.alpha, l.d, l.theta, l.r);
    folded_poses_.push_back(base_);
    ++first;
  }
  folded_ = first;
  for (int k = 0; k < n; ++k) {
    const LinkSpec& l = spec.links[static_cast<std::size_t>(k)];
    const std::string where = "link " + std::to_string(k + 1) + " (" + l.name + ")";
    if (!std::isfinite(l.alpha) || !std::isfinite(l.d) || !std::isfinite(l.theta) ||
        !std::isfinite(l.r)) {
      throw ModelError(where + ": non-finite geometric parameter");
    }
    const BodyInertia& b = l.body;
    if (!std::isfinite(b.mass) || b.mass < 0.0) {
      throw ModelError(where + ": mass " + num(b.mass) + " must be >= 0");
    }
    if (!b.com.allFinite() || !b.inertia.allFinite() ||
        (b.inertia - b.inertia.transpose()).cwiseAbs().maxCoeff() > 1e-12) {
      throw ModelError(where + ": inertia must be finite and symmetric");
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(b.inertia, Eigen::EigenvaluesOnly);
    if (es.eigenvalues().minCoeff() < -1e-15) {
      throw ModelError(where + ": inertia has a negative principal moment " +
                       num(es.eigenvalues().minCoeff()));
    }
    if (k < first) continue;
    Body body{};
    body.type = l.type;
    body.alpha = l.alpha;
    body.d = l.d;
    body.theta = l.theta;
    body.r = l.r;
    body.parent = static_cast<int>(bodies_.size()) - 1;
    body.q_index = l.type == JointType::kFixed ? -1 : dof_;
    body.inertia = spatial_inertia(b);
    body.rot_x = rot_x(l.alpha);
    body.trans_x = Eigen::Vector3d(l.d, 0.0, 0.0);
    if (body.q_index >= 0) {
      link_to_joint_[static_cast<std::size_t>(k)] = dof_;
      joint_types_.push_back(l.type);
      ++dof_;
    }
    bodies_.push_back(body);
  }
}

int RigidBodyModel::joint_index_of_link(int link) const noexcept {
  if (link < 0 || link >= static_cast<int>(link_to_joint_.size())) return -1;
  return link_to_joint_[static_cast<std::size_t>(link)];
}

JointType RigidBodyModel::joint_type(int i) const noexcept {
  return joint_types_[static_cast<std::size_t>(i)];
}

RigidBodyData RigidBodyModel::make_data() const {
  RigidBodyData d;
  const std::size_t nb = bodies_.size();
  d.rotation.assign(nb, Eigen::Matrix3d::Identity());
  d.translation.assign(nb, Eigen::Vector3d::Zero());
  d.world.assign(nb, Eigen::Isometry3d::Identity());
  for (auto* v : {&d.omega, &d.vel, &d.domega, &d.acc, &d.force, &d.torque}) {
    v->assign(nb, Eigen::Vector3d::Zero());
  }
  d.composite.assign(nb, SpatialInertia{});
  d.zero = Eigen::VectorXd::Zero(dof_);
  d.bias = Eigen::VectorXd::Zero(dof_);
  d.mass_matrix = Eigen::MatrixXd::Identity(dof_, dof_);
  d.llt.compute(d.mass_matrix);
  return d;
}

void RigidBodyModel::kinematics_pass(RigidBodyData& data,
                                     const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept {
  for (std::size_t j = 0; j < bodies_.size(); ++j) {
    const Body& b = bodies_[j];
    double theta = b.theta;
    double r = b.r;
    if (b.q_index >= 0) {
      const double qi = q[b.q_index];
      if (b.type == JointType::kRevolute) {
        theta += qi;
      } else {
        r += qi;
      }
    }
    Eigen::Matrix3d& rot = data.rotation[j];
    rot_xz(b.rot_x, theta, rot);
    data.translation[j] = b.trans_x + r * rot.col(2);
    const Eigen::Isometry3d& parent =
        b.parent < 0 ? base_ : data.world[static_cast<std::size_t>(b.parent)];
    data.world[j].linear() = parent.linear() * rot;
    data.world[j].translation() = parent.translation() + parent.linear() * data.translation[j];
  }
  if (bodies_.empty()) {
    data.end_world = base_ * end_;
  } else {
    data.end_world = data.world.back() * end_;
  }
}

void RigidBodyModel::forward_kinematics(RigidBodyData& data,
                                        const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept {
  kinematics_pass(data, q);
}

Eigen::Isometry3d RigidBodyModel::link_pose(const RigidBodyData& data, int link) const noexcept {
  if (link < folded_) return folded_poses_[static_cast<std::size_t>(link)];
  return data.world[static_cast<std::size_t>(link - folded_)];
}

void RigidBodyModel::rnea(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& qd,
                          const Eigen::Ref<const Eigen::VectorXd>& qdd, bool with_gravity,
                          Eigen::Ref<Eigen::VectorXd> tau) const noexcept {
  // Gravity enters as a base acceleration −g (Featherstone's trick), in base coordinates.
  const Eigen::Vector3d a0 = with_gravity
                                 ? Eigen::Vector3d(-(base_.linear().transpose() * gravity_))
                                 : Eigen::Vector3d::Zero();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const std::size_t nb = bodies_.size();
  // Forward pass: spatial velocity (ω, v) and acceleration (ω̇, a) of every body.
  for (std::size_t j = 0; j < nb; ++j) {
    const Body& b = bodies_[j];
    const Eigen::Matrix3d& rot = data.rotation[j];
    const Eigen::Vector3d& p = data.translation[j];
    Eigen::Vector3d w, v, dw, a;
    if (b.parent < 0) {
      w.setZero();
      v.setZero();
      dw.setZero();
      a = rot.transpose() * a0;
    } else {
      const auto pj = static_cast<std::size_t>(b.parent);
      w = rot.transpose() * data.omega[pj];
      v = rot.transpose() * (data.vel[pj] + data.omega[pj].cross(p));
      dw = rot.transpose() * data.domega[pj];
      a = rot.transpose() * (data.acc[pj] + data.domega[pj].cross(p));
    }
    if (b.q_index >= 0) {
      const double qdi = qd[b.q_index];
      const double qddi = qdd[b.q_index];
      if (b.type == JointType::kRevolute) {
        w += qdi * z;
        dw += qddi * z + qdi * w.cross(z);  // S·q̈ + v ×m S·q̇, S = [z; 0]
        a += qdi * v.cross(z);
      } else {
        v += qdi * z;
        a += qddi * z + qdi * w.cross(z);  // S = [0; z]
      }
    }
    data.omega[j] = w;
    data.vel[j] = v;
    data.domega[j] = dw;
    data.acc[j] = a;
    // f = I·a + v ×* (I·v), with I·(ω, v) = (Ī·ω + h × v, m·v − h × ω).
    const SpatialInertia& in = b.inertia;
    const Eigen::Vector3d& h = in.first_moment;
    const Eigen::Vector3d l = in.rotational * w + h.cross(v);
    const Eigen::Vector3d pm = in.mass * v - h.cross(w);
    data.torque[j] = in.rotational * dw + h.cross(a) + w.cross(l) + v.cross(pm);
    data.force[j] = in.mass * a - h.cross(dw) + w.cross(pm);
  }
  // Backward pass: project on the joint axis, push the force to the parent.
  for (std::size_t jj = nb; jj-- > 0;) {
    const Body& b = bodies_[jj];
    if (b.q_index >= 0) {
      tau[b.q_index] = b.type == JointType::kRevolute ? data.torque[jj].z() : data.force[jj].z();
    }
    if (b.parent >= 0) {
      const auto pj = static_cast<std::size_t>(b.parent);
      const Eigen::Vector3d rf = data.rotation[jj] * data.force[jj];
      data.torque[pj] += data.rotation[jj] * data.torque[jj] + data.translation[jj].cross(rf);
      data.force[pj] += rf;
    }
  }
}

void RigidBodyModel::inverse_dynamics(RigidBodyData& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& qd,
                                      const Eigen::Ref<const Eigen::VectorXd>& qdd,
                                      Eigen::Ref<Eigen::VectorXd> tau) const noexcept {
  kinematics_pass(data, q);
  rnea(data, qd, qdd, true, tau);
}

void RigidBodyModel::bias_forces(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& qd) const noexcept {
  kinematics_pass(data, q);
  rnea(data, qd, data.zero, true, data.bias);
}

void RigidBodyModel::gravity_forces(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                                    Eigen::Ref<Eigen::VectorXd> g) const noexcept {
  kinematics_pass(data, q);
  rnea(data, data.zero, data.zero, true, g);
}

void RigidBodyModel::mass_matrix(RigidBodyData& data,
                                 const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept {
  kinematics_pass(data, q);
  const std::size_t nb = bodies_.size();
  for (std::size_t j = 0; j < nb; ++j) data.composite[j] = bodies_[j].inertia;
  for (std::size_t j = nb; j-- > 0;) {
    const int parent = bodies_[j].parent;
    if (parent >= 0) {
      add(data.composite[static_cast<std::size_t>(parent)],
          to_parent(data.composite[j], data.rotation[j], data.translation[j]));
    }
  }
  Eigen::MatrixXd& m = data.mass_matrix;
  for (std::size_t j = 0; j < nb; ++j) {
    const Body& b = bodies_[j];
    if (b.q_index < 0) continue;
    const SpatialInertia& ic = data.composite[j];
    // F = I^c_j · S_j as a spatial force (n, f) in frame j.
    Eigen::Vector3d n, f;
    if (b.type == JointType::kRevolute) {
      n = ic.rotational.col(2);
      f = -ic.first_moment.cross(Eigen::Vector3d::UnitZ());
      m(b.q_index, b.q_index) = n.z();
    } else {
      n = ic.first_moment.cross(Eigen::Vector3d::UnitZ());
      f = ic.mass * Eigen::Vector3d::UnitZ();
      m(b.q_index, b.q_index) = f.z();
    }
    std::size_t k = j;
    while (bodies_[k].parent >= 0) {
      const Eigen::Vector3d rf = data.rotation[k] * f;
      n = data.rotation[k] * n + data.translation[k].cross(rf);
      f = rf;
      k = static_cast<std::size_t>(bodies_[k].parent);
      const Body& bk = bodies_[k];
      if (bk.q_index >= 0) {
        const double v = bk.type == JointType::kRevolute ? n.z() : f.z();
        m(bk.q_index, b.q_index) = v;
        m(b.q_index, bk.q_index) = v;
      }
    }
  }
}

bool RigidBodyModel::forward_dynamics(RigidBodyData& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& qd,
                                      const Eigen::Ref<const Eigen::VectorXd>& tau,
                                      const Eigen::Ref<const Eigen::VectorXd>& armature,
                                      Eigen::Ref<Eigen::VectorXd> qdd) const noexcept {
  mass_matrix(data, q);  // also the kinematics used by the bias pass below
  rnea(data, qd, data.zero, true, data.bias);
  if (armature.size() == dof_) data.mass_matrix.diagonal() += armature;
  if (dof_ == 1 || dof_ == 2) {
    // Performance only: the 1- and 2-DOF chains the bench simulates every RK4 stage are solved
    // in closed form (Eigen's dynamic LLT cost more than the dynamics there). Same acceptance as
    // the Cholesky factorisation: a symmetric 2×2 matrix is positive definite iff m00 > 0 and
    // det > 0.
    const Eigen::MatrixXd& m = data.mass_matrix;
    if (!(m(0, 0) > 0.0)) return false;
    if (dof_ == 1) {
      qdd[0] = (tau[0] - data.bias[0]) / m(0, 0);
      return true;
    }
    if (dof_ == 2) {
      const double m01 = m(1, 0);
      const double det = m(0, 0) * m(1, 1) - m01 * m01;
      if (!(det > 0.0)) return false;
      const double b0 = tau[0] - data.bias[0];
      const double b1 = tau[1] - data.bias[1];
      const double inv = 1.0 / det;
      qdd[0] = (m(1, 1) * b0 - m01 * b1) * inv;
      qdd[1] = (m(0, 0) * b1 - m01 * b0) * inv;
      return true;
    }
  }
  data.llt.compute(data.mass_matrix);
  if (data.llt.info() != Eigen::Success) return false;
  qdd = tau - data.bias;
  data.llt.solveInPlace(qdd);
  return true;
}

double RigidBodyModel::kinetic_energy(RigidBodyData& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& qd) const noexcept {
  kinematics_pass(data, q);
  rnea(data, qd, data.zero, false, data.bias);
  double ke = 0.0;
  for (std::size_t j = 0; j < bodies_.size(); ++j) {
    const SpatialInertia& in = bodies_[j].inertia;
    const Eigen::Vector3d& w = data.omega[j];
    const Eigen::Vector3d& v = data.vel[j];
    const Eigen::Vector3d l = in.rotational * w + in.first_moment.cross(v);
    const Eigen::Vector3d pm = in.mass * v - in.first_moment.cross(w);
    ke += 0.5 * (w.dot(l) + v.dot(pm));
  }
  return ke;
}

double RigidBodyModel::potential_energy(RigidBodyData& data,
                                        const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept {
  kinematics_pass(data, q);
  double pe = 0.0;
  for (std::size_t j = 0; j < bodies_.size(); ++j) {
    const SpatialInertia& in = bodies_[j].inertia;
    const Eigen::Isometry3d& t = data.world[j];
    // m·c_world = m·p + R·h
    const Eigen::Vector3d mc = in.mass * t.translation() + t.linear() * in.first_moment;
    pe -= gravity_.dot(mc);
  }
  return pe;
}

void RigidBodyModel::end_point_jacobian(
    const RigidBodyData& data, const Eigen::Vector3d& point_in_end,
    Eigen::Ref<Eigen::Matrix<double, 3, Eigen::Dynamic>> jacobian) const noexcept {
  const Eigen::Vector3d p = data.end_world * point_in_end;
  for (std::size_t j = 0; j < bodies_.size(); ++j) {
    const Body& b = bodies_[j];
    if (b.q_index < 0) continue;
    const Eigen::Vector3d zw = data.world[j].linear().col(2);
    if (b.type == JointType::kRevolute) {
      jacobian.col(b.q_index) = zw.cross(p - data.world[j].translation());
    } else {
      jacobian.col(b.q_index) = zw;
    }
  }
}

}  // namespace trocar::plant

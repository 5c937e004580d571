#pragma once
/// @file
/// Rigid-body dynamics of a serial chain described with Khalil–Dombre modified DH parameters:
/// forward kinematics, inverse dynamics (recursive Newton–Euler) and the joint-space inertia
/// matrix D(θ) (composite rigid body), i.e. every term of eq (1) except friction and u_d.
///
/// The split follows Pinocchio: RigidBodyModel is const after construction, every evaluation
/// writes into a RigidBodyData workspace made once by the model, so evaluations never allocate.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace trocar::plant {

/// Type of the joint that moves body j relative to body j−1 (σ_j of Khalil–Dombre, ρ_j of Table 1).
enum class JointType : std::uint8_t {
  kRevolute,   ///< joint variable adds to θ_j
  kPrismatic,  ///< joint variable adds to r_j
  kFixed,      ///< no joint variable (a locked joint, or a rigid offset)
};

/// Inertial parameters of one body, expressed in the body's own frame j.
struct BodyInertia {
  double mass = 0.0;                              ///< [kg]
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  ///< centre of mass in frame j [m]
  Eigen::Matrix3d inertia =
      Eigen::Matrix3d::Zero();  ///< about the centre of mass, frame j axes [kg·m²]
};

/// One row of a modified-DH table and the body it moves:
///   ^{j−1}T_j = RotX(α_j) · TransX(d_j) · RotZ(θ_j) · TransZ(r_j)
/// with θ_j = theta + q_j for a revolute joint and r_j = r + q_j for a prismatic one.
struct LinkSpec {
  std::string name;
  JointType type = JointType::kRevolute;
  double alpha = 0.0;  ///< α_j (φ_j of Table 1) [rad]
  double d = 0.0;      ///< d_j (A_j of Table 1) [m]
  double theta = 0.0;  ///< constant part of θ_j [rad]
  double r = 0.0;      ///< constant part of r_j (B_j of Table 1) [m]
  BodyInertia body;
};

/// A serial chain: links from the base outwards, the base pose in the world and the end frame.
struct ChainSpec {
  std::vector<LinkSpec> links;
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();  ///< frame 0 in the world
  /// The end frame relative to the last link frame (Table 1's "end" row).
  Eigen::Isometry3d end = Eigen::Isometry3d::Identity();
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};  ///< in the world frame [m/s²]
};

/// A chain that cannot be modelled; what() names the link and the value.
class ModelError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// ^{j−1}T_j of the modified DH convention for the given θ_j and r_j.
Eigen::Isometry3d modified_dh(double alpha, double d, double theta, double r) noexcept;

/// Spatial inertia about a frame origin, stored compactly (mass, first moment m·c, rotational
/// inertia about the origin). Used for bodies and composite bodies.
struct SpatialInertia {
  double mass = 0.0;
  Eigen::Vector3d first_moment = Eigen::Vector3d::Zero();  ///< m·c
  Eigen::Matrix3d rotational = Eigen::Matrix3d::Zero();    ///< about the frame origin
};

/// Workspace of a RigidBodyModel. Create with RigidBodyModel::make_data(); one per thread.
struct RigidBodyData {
  // Per body (model order): parent → body transform, world pose.
  std::vector<Eigen::Matrix3d> rotation;     ///< ^{λ}R_j
  std::vector<Eigen::Vector3d> translation;  ///< origin of j in λ coordinates
  std::vector<Eigen::Isometry3d> world;      ///< world pose of frame j
  Eigen::Isometry3d end_world = Eigen::Isometry3d::Identity();
  // RNEA: spatial velocity, acceleration and force of every body, in its own frame.
  std::vector<Eigen::Vector3d> omega, vel, domega, acc, force, torque;
  // CRBA: composite inertias.
  std::vector<SpatialInertia> composite;
  Eigen::VectorXd zero;         ///< dof zeros
  Eigen::VectorXd bias;         ///< B(θ,θ̇)θ̇ + G(θ)
  Eigen::MatrixXd mass_matrix;  ///< D(θ)
  Eigen::LLT<Eigen::MatrixXd> llt;
};

/// Const rigid-body model of a serial chain (eq 1 without F and u_d).
///
/// Joints of type kFixed carry no variable; a leading run of fixed links is folded into the base
/// (those bodies never move, so they cannot affect the dynamics of the moving ones).
/// Vectors q, q̇, q̈, τ have dof() entries, in link order, fixed links skipped.
class RigidBodyModel {
 public:
  /// @throws ModelError for a negative mass, a non-symmetric or non-positive-definite inertia,
  /// or a non-finite parameter.
  explicit RigidBodyModel(const ChainSpec& spec);

  [[nodiscard]] int dof() const noexcept { return dof_; }
  /// Bodies actually simulated (links of the spec minus the folded fixed prefix).
  [[nodiscard]] int body_count() const noexcept { return static_cast<int>(bodies_.size()); }
  /// Links of the spec folded into the base.
  [[nodiscard]] int folded_links() const noexcept { return folded_; }
  [[nodiscard]] const Eigen::Vector3d& gravity() const noexcept { return gravity_; }
  /// Index in q of the joint of spec link `link`, or −1 for a fixed/folded link.
  [[nodiscard]] int joint_index_of_link(int link) const noexcept;
  /// Type of joint i (i in [0, dof)).
  [[nodiscard]] JointType joint_type(int i) const noexcept;

  /// A workspace sized for this model.
  [[nodiscard]] RigidBodyData make_data() const;

  /// Forward kinematics: data.world (every simulated frame) and data.end_world. RT-safe.
  void forward_kinematics(RigidBodyData& data,
                          const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept;

  /// World pose of spec link `link` after forward_kinematics (folded links included). RT-safe.
  [[nodiscard]] Eigen::Isometry3d link_pose(const RigidBodyData& data, int link) const noexcept;

  /// Recursive Newton–Euler: τ = D(θ)θ̈ + B(θ,θ̇)θ̇ + G(θ) (eq 1, F = u_d = 0). Also updates the
  /// forward kinematics. RT-safe.
  void inverse_dynamics(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                        const Eigen::Ref<const Eigen::VectorXd>& qd,
                        const Eigen::Ref<const Eigen::VectorXd>& qdd,
                        Eigen::Ref<Eigen::VectorXd> tau) const noexcept;

  /// Composite rigid body algorithm: D(θ) into data.mass_matrix (full, symmetric). Also updates
  /// the forward kinematics. RT-safe.
  void mass_matrix(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept;

  /// B(θ,θ̇)θ̇ + G(θ) into data.bias (inverse dynamics at θ̈ = 0). RT-safe.
  void bias_forces(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                   const Eigen::Ref<const Eigen::VectorXd>& qd) const noexcept;

  /// G(θ) into g. RT-safe.
  void gravity_forces(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                      Eigen::Ref<Eigen::VectorXd> g) const noexcept;

  /// Forward dynamics θ̈ = (D(θ) + diag(armature))⁻¹ (τ − B(θ,θ̇)θ̇ − G(θ)). `armature` adds
  /// a reflected rotor inertia to each joint (empty: none). @return false if the inertia is not
  /// positive definite (qdd untouched). RT-safe.
  bool forward_dynamics(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                        const Eigen::Ref<const Eigen::VectorXd>& qd,
                        const Eigen::Ref<const Eigen::VectorXd>& tau,
                        const Eigen::Ref<const Eigen::VectorXd>& armature,
                        Eigen::Ref<Eigen::VectorXd> qdd) const noexcept;

  /// ½·θ̇ᵀD(θ)θ̇ summed body by body. RT-safe.
  [[nodiscard]] double kinetic_energy(RigidBodyData& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& qd) const noexcept;
  /// −Σ m_j gᵀ c_j (world), zero at the world origin. RT-safe.
  [[nodiscard]] double potential_energy(RigidBodyData& data,
                                        const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept;

  /// Linear Jacobian (world coordinates, 3 × dof) of a point given in end-frame coordinates,
  /// after forward_kinematics. RT-safe.
  void end_point_jacobian(
      const RigidBodyData& data, const Eigen::Vector3d& point_in_end,
      Eigen::Ref<Eigen::Matrix<double, 3, Eigen::Dynamic>> jacobian) const noexcept;

 private:
  struct Body {
    JointType type;
    double alpha, d, theta, r;
    int q_index;  // −1 if fixed
    int parent;   // −1 for the base
    SpatialInertia inertia;
    // Constant part RotX(α)·TransX(d) of the transform.
    Eigen::Matrix3d rot_x;
    Eigen::Vector3d trans_x;
  };

  void kinematics_pass(RigidBodyData& data,
                       const Eigen::Ref<const Eigen::VectorXd>& q) const noexcept;
  void rnea(RigidBodyData& data, const Eigen::Ref<const Eigen::VectorXd>& qd,
            const Eigen::Ref<const Eigen::VectorXd>& qdd, bool with_gravity,
            Eigen::Ref<Eigen::VectorXd> tau) const noexcept;

  std::vector<Body> bodies_;
  std::vector<int> link_to_joint_;
  std::vector<Eigen::Isometry3d> folded_poses_;  // world poses of folded links
  std::vector<JointType> joint_types_;
  Eigen::Isometry3d base_;  // world pose of the frame preceding the first simulated body
  Eigen::Isometry3d end_;
  Eigen::Vector3d gravity_;
  int dof_ = 0;
  int folded_ = 0;
};

/// Spatial inertia about the body frame origin from mass, centre of mass and inertia at the
/// centre of mass (parallel-axis theorem).
SpatialInertia spatial_inertia(const BodyInertia& body) noexcept;

/// Checks one body's parameters; `path` prefixes the message (e.g. "joints.j3").
/// @throws ModelError naming the key and value.
void validate_body(const BodyInertia& body, const std::string& path);

}  // namespace trocar::plant

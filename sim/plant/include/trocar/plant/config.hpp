#pragma once
/// @file
/// Configuration of the simulated laparoscopic arm: Table 1's chain with the physical parameters
/// the paper leaves open (distances, masses, inertias, friction, transmissions, sensors) and the
/// scenario (hold pose, gravity, tracked joints, disturbances u_d).
///
/// Plain structs with defaults; laparoscopic_arm_defaults() is the documented default arm and is
/// identical to sim/plant/config/laparoscopic_arm.yaml. The YAML loader is strict: unknown keys,
/// missing joints and physically impossible values are refused with the key path and the value.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/plant/rigid_body_model.hpp"

namespace trocar::plant {

/// Number of joints of Table 1.
inline constexpr int kTable1Joints = 11;

/// One row of Table 1 (the chain's structure; not configurable).
struct Table1Row {
  bool active;       ///< η_j: joint has a motor
  bool prismatic;    ///< ρ_j (σ_j): 1 prismatic, 0 revolute
  double alpha_deg;  ///< φ_j (α_j)
  /// Which distance is d_j (A_j column) / r_j (B_j column): 0 none, else the Lengths member.
  int d_length;
  int r_length;
};

/// The distances of Table 1 and Figure 3 [m].
struct Lengths {
  double a1 = 0.35;  ///< d_3: shoulder link (horizontal SCARA arm)
  double a2 = 0.30;  ///< d_4: elbow link
  double b1 = 0.30;  ///< r_1 nominal column height (q_1 moves about it) and r_5 wrist offset
  double b2 = 0.40;  ///< r_7: drop from the passive wrist to the pivot above the incision
  double b3 = 0.27;  ///< r_end: instrument length inside the abdomen (section 4: 0.24–0.30 m)
};

/// Table 1, rows 1–11 (the end row is {passive, prismatic, 0°, none, B3}).
/// Length codes: 1 A1, 2 A2, 3 B1, 4 B2, 5 B3.
extern const std::array<Table1Row, kTable1Joints> kTable1;

/// Joint friction F(θ̇) of eq (1): viscous + smooth Coulomb + optional Stribeck bump,
///   F = b·v + (fc + fs·exp(−(v/vs)²))·tanh(v/vc).
struct FrictionConfig {
  double viscous = 0.0;             ///< b [N·m·s/rad] or [N·s/m]
  double coulomb = 0.0;             ///< fc [N·m] or [N]
  double coulomb_velocity = 0.01;   ///< vc, width of the smooth sign [rad/s] or [m/s]
  double stribeck = 0.0;            ///< fs, extra breakaway torque [N·m] (0: off)
  double stribeck_velocity = 0.05;  ///< vs [rad/s]
};

/// Friction torque for velocity v. RT-safe.
double friction_torque(const FrictionConfig& f, double v) noexcept;

/// The drive of an active joint, all quantities reflected to the joint (link) side.
struct MotorConfig {
  double inertia = 0.0;       ///< rotor inertia × N² [kg·m²] (or reflected mass [kg])
  FrictionConfig friction;    ///< gearbox / rotor friction, motor side
  double torque_limit = 1.0;  ///< saturation of U [N·m] (or [N])
  double gear_ratio = 1.0;    ///< N: motor turns per joint turn (encoder resolution)
  int counts_per_rev = 4096;  ///< encoder counts per motor turn (quadrature included)
  double screw_lead = 0.005;  ///< prismatic joints: travel per motor-side screw turn [m]
};

/// Spong flexible transmission between motor and link (eqs 6–9 with M12 = 0):
///   link: D(θ)θ̈ + B + G + F_link = K(θm − θ) + D_s(θ̇m − θ̇) − u_d
///   motor: J_m·θ̈m + F_m(θ̇m) + K(θm − θ) + D_s(θ̇m − θ̇) = U
struct TransmissionConfig {
  bool flexible = false;
  double stiffness = 0.0;  ///< K [N·m/rad]
  double damping = 0.0;    ///< D_s [N·m·s/rad]
};

/// The loop that holds a joint that is not tracked, at the scenario pose.
struct HoldConfig {
  double position = 0.0;  ///< hold pose [rad] or [m]
  double kp = 0.0;        ///< [N·m/rad] (pd hold mode, active joints)
  double kd = 0.0;        ///< [N·m·s/rad]
};

/// The brake of a passive joint (η = 0) simulated as a free body (ScenarioConfig::passive
/// kBraked): a locked brake is stiff, not rigid. Its torsional compliance (brake disc, shaft,
/// gearing) holds the joint at the hold position against gravity and the reactions of the
/// moving joints: τ = stiffness·(hold.position − θ) − damping·θ̇, acting continuously.
struct BrakeConfig {
  double stiffness = 2.0e4;  ///< [N·m/rad]
  double damping = 20.0;     ///< [N·m·s/rad]
};

/// Everything about one joint of Table 1.
struct JointConfig {
  BodyInertia body;         ///< body j (moved by joint j), in frame j
  FrictionConfig friction;  ///< link-side (bearing/seal) friction
  MotorConfig motor;        ///< active joints only
  TransmissionConfig transmission;
  HoldConfig hold;
  BrakeConfig brake;  ///< passive joints only (used when ScenarioConfig::passive is kBraked)
};

/// How joints that are not tracked are held.
enum class HoldMode : std::uint8_t {
  kLocked,  ///< every non-tracked joint is rigidly locked at its hold position (brakes)
  kPd,      ///< active non-tracked joints run their own PD + gravity feed-forward; passive locked
};

/// A disturbance u_d of eq (1).
struct DisturbanceConfig {
  enum class Type : std::uint8_t {
    kSinusoid,  ///< u_d,j = amplitude·sin(2π·frequency·t + phase) on `joint`
    kPayload,   ///< from `start` on, a point mass `mass` at `point` (end frame) is carried
    kContact,   ///< one-sided tissue spring at the end-frame `point`: plane through `anchor`
                ///< (world) with `normal` (world, pointing out of the tissue)
  };
  Type type = Type::kSinusoid;
  int joint = 11;                                     ///< sinusoid: Table 1 joint number
  double amplitude = 0.0;                             ///< sinusoid [N·m]
  double frequency = 1.0;                             ///< sinusoid [Hz]
  double phase = 0.0;                                 ///< sinusoid [rad]
  double start = 0.0;                                 ///< payload: grasp time [s]
  double mass = 0.0;                                  ///< payload [kg]
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    ///< end-frame point [m]
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();   ///< contact plane point, world [m]
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< contact plane normal, world
  double stiffness = 0.0;                             ///< contact [N/m]
  double damping = 0.0;                               ///< contact [N·s/m]
};

/// How the passive joints (η = 0 in Table 1) are simulated.
enum class PassiveMode : std::uint8_t {
  kLocked,  ///< rigidly locked at their hold positions (folded into the chain)
  /// Free, unactuated bodies of the coupled dynamics, each held by its brake's compliance
  /// (JointConfig::brake) and read by a joint-side encoder (SensorConfig): they move with the
  /// reactions of the actuated joints, and the plant reports where they are.
  kBraked,
};

struct ScenarioConfig {
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};  ///< world (frame 0) [m/s²]
  HoldMode hold_mode = HoldMode::kLocked;
  PassiveMode passive = PassiveMode::kLocked;
  std::vector<int> tracked{10, 11};  ///< Table 1 joint numbers driven by the controller
};

struct SensorConfig {
  double noise_counts = 0.0;  ///< std. dev. of Gaussian encoder noise [counts] (0: off)
  std::uint64_t seed = 42;    ///< seed of the noise (deterministic)
  /// Counts per joint turn of the passive joints' joint-side absolute encoders (20 bit: 6e-6 rad,
  /// 4 µm at the tip 0.7 m away; a braked joint deflects by micro-radians).
  int passive_counts_per_rev = 1048576;
};

struct IntegrationConfig {
  double control_period = 0.001;  ///< ZOH period of U and sample period of the sensors [s]
  int substeps = 10;              ///< RK4 steps per control period
};

/// The joints of the documented default arm (see sim/plant/config/laparoscopic_arm.yaml).
std::array<JointConfig, kTable1Joints> laparoscopic_arm_joints();

/// The whole plant. Default-constructed, it is the documented default laparoscopic arm.
struct PlantConfig {
  Lengths lengths;
  std::array<JointConfig, kTable1Joints> joints = laparoscopic_arm_joints();
  ScenarioConfig scenario;
  SensorConfig sensors;
  IntegrationConfig integration;
  std::vector<DisturbanceConfig> disturbances;
};

/// A configuration that cannot be used; what() names the key path and the value.
class PlantConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parses "locked" | "braked". @return false if unknown.
bool parse(const std::string& text, PassiveMode& out) noexcept;

/// The documented default arm (same values as sim/plant/config/laparoscopic_arm.yaml).
PlantConfig laparoscopic_arm_defaults();

/// Checks physical plausibility and consistency. @throws PlantConfigError naming key and value.
void validate(const PlantConfig& config);

/// Parses YAML text (strict). `source` names the origin in messages.
/// @throws PlantConfigError
PlantConfig parse_plant_config(const std::string& yaml_text,
                               const std::string& source = "<string>");

/// Reads and parses a YAML file. @throws PlantConfigError (also if the file cannot be read)
PlantConfig load_plant_config(const std::string& path);

/// The Table 1 chain with every joint free (q = hold positions gives the scenario pose).
ChainSpec table1_chain(const PlantConfig& config);

/// The Table 1 chain where joints whose `free[j]` is false are fixed at their hold positions.
ChainSpec table1_chain(const PlantConfig& config, const std::array<bool, kTable1Joints>& free);

/// Encoder resolution of joint j (1-based) in joint units (rad or m per count): the motor encoder
/// behind the gearbox on an active joint, the joint-side encoder on a passive one.
double encoder_resolution(const PlantConfig& config, int joint);

}  // namespace trocar::plant

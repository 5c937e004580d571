#include "trocar/plant/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

namespace trocar::plant {

// Table 1 of the paper: η, ρ, φ [deg], A (d) and B (r) columns. Length codes: 1 A1, 2 A2, 3 B1,
// 4 B2, 5 B3. Row 1's B1 is the nominal height about which the prismatic variable moves.
const std::array<Table1Row, kTable1Joints> kTable1 = {{
    {true, true, 0.0, 0, 3},      // 1
    {true, false, 0.0, 0, 0},     // 2
    {true, false, 0.0, 1, 0},     // 3
    {false, false, 90.0, 2, 0},   // 4
    {false, false, 90.0, 0, 3},   // 5
    {false, false, -90.0, 0, 0},  // 6
    {true, false, 90.0, 0, 4},    // 7
    {true, false, -90.0, 0, 0},   // 8
    {true, false, 90.0, 0, 0},    // 9
    {true, false, -90.0, 0, 0},   // 10
    {true, false, 90.0, 0, 0},    // 11
}};

namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string joint_path(int j) { return "joints.j" + std::to_string(j); }

[[noreturn]] void fail(const std::string& msg) { throw PlantConfigError(msg); }

void require(bool ok, const std::string& path, double value, const char* why) {
  if (!ok) fail(path + ": " + num(value) + " " + why);
}

double length_of(const Lengths& l, int code) {
  switch (code) {
    case 1:
      return l.a1;
    case 2:
      return l.a2;
    case 3:
      return l.b1;
    case 4:
      return l.b2;
    case 5:
      return l.b3;
    default:
      return 0.0;
  }
}

Eigen::Matrix3d inertia_matrix(double ixx, double iyy, double izz, double ixy, double ixz,
                               double iyz) {
  Eigen::Matrix3d m;
  m << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
  return m;
}

BodyInertia body(double mass, Eigen::Vector3d com, double ixx, double iyy, double izz,
                 double ixy = 0.0, double ixz = 0.0, double iyz = 0.0) {
  BodyInertia b;
  b.mass = mass;
  b.com = com;
  b.inertia = inertia_matrix(ixx, iyy, izz, ixy, ixz, iyz);
  return b;
}

FrictionConfig friction(double viscous, double coulomb, double vc) {
  FrictionConfig f;
  f.viscous = viscous;
  f.coulomb = coulomb;
  f.coulomb_velocity = vc;
  return f;
}

void validate_friction(const FrictionConfig& f, const std::string& path) {
  require(std::isfinite(f.viscous) && f.viscous >= 0.0, path + ".viscous", f.viscous,
          "must be >= 0");
  require(std::isfinite(f.coulomb) && f.coulomb >= 0.0, path + ".coulomb", f.coulomb,
          "must be >= 0");
  require(std::isfinite(f.coulomb_velocity) && f.coulomb_velocity > 0.0, path + ".coulomb_velocity",
          f.coulomb_velocity, "must be > 0");
  require(std::isfinite(f.stribeck) && f.stribeck >= 0.0, path + ".stribeck", f.stribeck,
          "must be >= 0");
  require(std::isfinite(f.stribeck_velocity) && f.stribeck_velocity > 0.0,
          path + ".stribeck_velocity", f.stribeck_velocity, "must be > 0");
}

// ---- strict YAML reading -------------------------------------------------------------------

std::string scalar_text(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a sequence";
  if (n.IsMap()) return "a map";
  return "null";
}

void expect_map(const YAML::Node& n, const std::string& path) {
  if (!n.IsMap()) fail(path + ": " + scalar_text(n) + " must be a map");
}

void check_keys(const YAML::Node& n, const std::string& path,
                std::initializer_list<const char*> allowed) {
  expect_map(n, path);
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    const bool known =
        std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; });
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail((path.empty() ? key : path + "." + key) + ": unknown key (value " +
           scalar_text(kv.second) + "); allowed: " + list);
    }
  }
}

std::string child(const std::string& path, const char* key) {
  return path.empty() ? std::string(key) : path + "." + key;
}

double as_double(const YAML::Node& n, const std::string& path) {
  if (!n.IsScalar()) fail(path + ": " + scalar_text(n) + " is not a number");
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) fail(path + ": " + scalar_text(n) + " is not finite");
    return v;
  } catch (const YAML::BadConversion&) {
    fail(path + ": " + scalar_text(n) + " is not a number");
  }
}

long long as_integer(const YAML::Node& n, const std::string& path) {
  if (!n.IsScalar()) fail(path + ": " + scalar_text(n) + " is not an integer");
  try {
    return n.as<long long>();
  } catch (const YAML::BadConversion&) {
    fail(path + ": " + scalar_text(n) + " is not an integer");
  }
}

void read(const YAML::Node& map, const char* key, const std::string& path, double& out) {
  if (const YAML::Node n = map[key]) out = as_double(n, child(path, key));
}

void read(const YAML::Node& map, const char* key, const std::string& path, int& out) {
  if (const YAML::Node n = map[key]) {
    const long long v = as_integer(n, child(path, key));
    if (v < -2147483647LL || v > 2147483647LL)
      fail(child(path, key) + ": " + scalar_text(n) + " is out of range");
    out = static_cast<int>(v);
  }
}

Eigen::Vector3d as_vector3(const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence() || n.size() != 3)
    fail(path + ": " + scalar_text(n) + " must be a list of 3 numbers");
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) {
    v[static_cast<Eigen::Index>(i)] = as_double(n[i], path + "[" + std::to_string(i) + "]");
  }
  return v;
}

void read_friction(const YAML::Node& n, const std::string& path, FrictionConfig& f) {
  check_keys(n, path, {"viscous", "coulomb", "coulomb_velocity", "stribeck", "stribeck_velocity"});
  read(n, "viscous", path, f.viscous);
  read(n, "coulomb", path, f.coulomb);
  read(n, "coulomb_velocity", path, f.coulomb_velocity);
  read(n, "stribeck", path, f.stribeck);
  read(n, "stribeck_velocity", path, f.stribeck_velocity);
}

void read_body(const YAML::Node& n, const std::string& path, BodyInertia& b) {
  check_keys(n, path, {"mass", "com", "inertia"});
  for (const char* k : {"mass", "com", "inertia"}) {
    if (!n[k]) fail(child(path, k) + ": missing (every body needs mass, com and inertia)");
  }
  b.mass = as_double(n["mass"], child(path, "mass"));
  b.com = as_vector3(n["com"], child(path, "com"));
  const YAML::Node in = n["inertia"];
  const std::string ip = child(path, "inertia");
  if (!in.IsSequence() || in.size() != 6) {
    fail(ip + ": " + scalar_text(in) + " must be [ixx, iyy, izz, ixy, ixz, iyz]");
  }
  double v[6];
  for (std::size_t i = 0; i < 6; ++i) v[i] = as_double(in[i], ip + "[" + std::to_string(i) + "]");
  b.inertia = inertia_matrix(v[0], v[1], v[2], v[3], v[4], v[5]);
}

void read_joint(const YAML::Node& n, int j, JointConfig& jc) {
  const std::string path = joint_path(j);
  const Table1Row& row = kTable1[static_cast<std::size_t>(j - 1)];
  check_keys(n, path, {"body", "friction", "motor", "transmission", "hold", "brake"});
  if (!n["body"]) fail(path + ".body: missing");
  read_body(n["body"], path + ".body", jc.body);
  if (const YAML::Node f = n["friction"]) read_friction(f, path + ".friction", jc.friction);
  if (const YAML::Node m = n["motor"]) {
    if (!row.active)
      fail(path + ".motor: joint " + std::to_string(j) + " is passive (η = 0 in Table 1)");
    const std::string mp = path + ".motor";
    check_keys(
        m, mp,
        {"inertia", "friction", "torque_limit", "gear_ratio", "counts_per_rev", "screw_lead"});
    read(m, "inertia", mp, jc.motor.inertia);
    if (const YAML::Node f = m["friction"]) read_friction(f, mp + ".friction", jc.motor.friction);
    read(m, "torque_limit", mp, jc.motor.torque_limit);
    read(m, "gear_ratio", mp, jc.motor.gear_ratio);
    read(m, "counts_per_rev", mp, jc.motor.counts_per_rev);
    read(m, "screw_lead", mp, jc.motor.screw_lead);
  } else if (row.active) {
    fail(path + ".motor: missing (joint " + std::to_string(j) + " is active, η = 1 in Table 1)");
  }
  if (const YAML::Node t = n["transmission"]) {
    if (!row.active) {
      fail(path + ".transmission: joint " + std::to_string(j) + " is passive (η = 0 in Table 1)");
    }
    const std::string tp = path + ".transmission";
    check_keys(t, tp, {"stiffness", "damping"});
    if (!t["stiffness"]) fail(tp + ".stiffness: missing");
    jc.transmission.flexible = true;
    read(t, "stiffness", tp, jc.transmission.stiffness);
    read(t, "damping", tp, jc.transmission.damping);
  }
  if (const YAML::Node h = n["hold"]) {
    const std::string hp = path + ".hold";
    if (row.active) {
      check_keys(h, hp, {"position", "kp", "kd"});
    } else {
      check_keys(h, hp, {"position"});  // passive joints are held by their brakes
    }
    read(h, "position", hp, jc.hold.position);
    read(h, "kp", hp, jc.hold.kp);
    read(h, "kd", hp, jc.hold.kd);
  }
  if (const YAML::Node b = n["brake"]) {
    const std::string bp = path + ".brake";
    if (row.active) {
      fail(bp + ": joint " + std::to_string(j) +
           " is active (η = 1 in Table 1): its motor holds it, not a passive brake");
    }
    check_keys(b, bp, {"stiffness", "damping"});
    read(b, "stiffness", bp, jc.brake.stiffness);
    read(b, "damping", bp, jc.brake.damping);
  }
}

}  // namespace

double friction_torque(const FrictionConfig& f, double v) noexcept {
  double coulomb = f.coulomb;
  if (f.stribeck > 0.0) {
    const double s = v / f.stribeck_velocity;
    coulomb += f.stribeck * std::exp(-s * s);
  }
  return f.viscous * v + coulomb * std::tanh(v / f.coulomb_velocity);
}

std::array<JointConfig, kTable1Joints> laparoscopic_arm_joints() {
  // Keep identical to sim/plant/config/laparoscopic_arm.yaml (a test compares them); the
  // justification of every number is in that file.
  std::array<JointConfig, kTable1Joints> j{};
  using V = Eigen::Vector3d;
  j[0].body = body(4.0, V(0.0, 0.0, -0.05), 0.01813, 0.01813, 0.0096);
  j[1].body = body(3.0, V(0.175, 0.0, 0.0), 0.0024, 0.031825, 0.031825);
  j[2].body = body(2.2, V(0.15, 0.0, 0.0), 0.0013475, 0.017174, 0.017174);
  j[3].body = body(1.5, V(0.0, -0.15, 0.0), 0.0115875, 0.000675, 0.0115875);
  j[4].body = body(0.8, V(0.0, 0.0, 0.02), 0.000512, 0.000512, 0.000512);
  j[5].body = body(1.2, V(0.0, -0.2, 0.0), 0.0161875, 0.000375, 0.0161875);
  j[6].body = body(0.6, V(0.0, 0.0, 0.0), 0.000294, 0.000294, 0.000294);
  j[7].body = body(0.4, V(0.0, 0.0, 0.0), 0.000144, 0.000144, 0.000144);
  j[8].body = body(0.3, V(0.0, 0.0, 0.0), 0.000075, 0.000075, 0.000075);
  j[9].body = body(0.05, V(0.0, 0.0, 0.0), 2.88e-6, 2.88e-6, 2.88e-6);
  j[10].body = body(0.12, V(0.002, 0.0, 0.15), 7.29e-4, 7.29e-4, 2.0e-5);

  j[0].friction = friction(50.0, 5.0, 0.002);
  for (int k : {1, 2}) j[static_cast<std::size_t>(k)].friction = friction(0.5, 0.5, 0.01);
  for (int k : {6, 7, 8}) j[static_cast<std::size_t>(k)].friction = friction(0.02, 0.02, 0.01);
  j[9].friction = friction(0.002, 0.005, 0.01);
  j[10].friction = friction(0.0005, 0.002, 0.01);

  // Column lift: ball screw (5 mm lead), reflected carriage/rotor mass.
  j[0].motor.inertia = 5.0;
  j[0].motor.friction = friction(200.0, 20.0, 0.002);
  j[0].motor.torque_limit = 600.0;
  j[0].motor.gear_ratio = 1.0;
  j[0].motor.counts_per_rev = 4096;
  j[0].motor.screw_lead = 0.005;
  for (int k : {1, 2}) {
    MotorConfig& m = j[static_cast<std::size_t>(k)].motor;
    m.inertia = 0.5;
    m.friction = friction(1.0, 1.0, 0.01);
    m.torque_limit = 60.0;
    m.gear_ratio = 100.0;
    m.counts_per_rev = 4096;
  }
  for (int k : {6, 7, 8}) {
    MotorConfig& m = j[static_cast<std::size_t>(k)].motor;
    m.inertia = 0.05;
    m.friction = friction(0.05, 0.1, 0.01);
    m.torque_limit = 10.0;
    m.gear_ratio = 100.0;
    m.counts_per_rev = 4096;
  }
  for (int k : {9, 10}) {
    MotorConfig& m = j[static_cast<std::size_t>(k)].motor;
    m.inertia = 0.03;
    m.friction = friction(0.02, 0.05, 0.01);
    m.torque_limit = 5.0;
    m.gear_ratio = 100.0;
    m.counts_per_rev = 4096;
  }
  j[9].transmission = {true, 30.0, 0.03};
  j[10].transmission = {true, 2.0, 6.4e-4};

  // Hold pose: column at B1, the arm reaching over the patient, instrument tilted into the
  // abdomen (see the YAML file).
  const std::array<double, kTable1Joints> pose = {0.0, 0.5, -1.2, 0.3, 0.4, -0.3,
                                                  0.2, 0.5, 0.3,  0.0, 0.0};
  const std::array<double, kTable1Joints> kp = {2.0e5, 3000.0, 3000.0, 0, 0, 0,
                                                400.0, 400.0,  400.0,  0, 0};
  const std::array<double, kTable1Joints> kd = {4.0e3, 80.0, 80.0, 0, 0, 0, 8.0, 8.0, 8.0, 0, 0};
  for (std::size_t k = 0; k < j.size(); ++k) j[k].hold = {pose[k], kp[k], kd[k]};
  // Passive joints' brakes (scenario passive: braked); joint 5's is smaller (see the YAML).
  j[4].brake = {2.5e3, 2.5};
  return j;
}

PlantConfig laparoscopic_arm_defaults() { return PlantConfig{}; }

bool parse(const std::string& text, PassiveMode& out) noexcept {
  if (text == "locked") {
    out = PassiveMode::kLocked;
  } else if (text == "braked") {
    out = PassiveMode::kBraked;
  } else {
    return false;
  }
  return true;
}

void validate(const PlantConfig& c) {
  const Lengths& l = c.lengths;
  const std::pair<const char*, double> lens[] = {
      {"A1", l.a1}, {"A2", l.a2}, {"B1", l.b1}, {"B2", l.b2}, {"B3", l.b3}};
  for (const auto& [name, v] : lens) {
    require(std::isfinite(v) && v >= 0.0 && v <= 2.0, std::string("lengths.") + name, v,
            "must be in [0, 2] m");
  }
  require(l.b3 > 0.0, "lengths.B3", l.b3, "must be > 0 m (instrument length)");
  for (int jn = 1; jn <= kTable1Joints; ++jn) {
    const JointConfig& jc = c.joints[static_cast<std::size_t>(jn - 1)];
    const Table1Row& row = kTable1[static_cast<std::size_t>(jn - 1)];
    const std::string p = joint_path(jn);
    try {
      validate_body(jc.body, p + ".body");
    } catch (const ModelError& e) {
      fail(e.what());
    }
    validate_friction(jc.friction, p + ".friction");
    require(std::isfinite(jc.hold.position), p + ".hold.position", jc.hold.position,
            "must be finite");
    if (row.active) {
      const MotorConfig& m = jc.motor;
      const std::string mp = p + ".motor";
      require(std::isfinite(m.inertia) && m.inertia >= 0.0, mp + ".inertia", m.inertia,
              "must be >= 0");
      validate_friction(m.friction, mp + ".friction");
      require(std::isfinite(m.torque_limit) && m.torque_limit > 0.0, mp + ".torque_limit",
              m.torque_limit, "must be > 0");
      require(std::isfinite(m.gear_ratio) && m.gear_ratio > 0.0, mp + ".gear_ratio", m.gear_ratio,
              "must be > 0");
      require(m.counts_per_rev > 0, mp + ".counts_per_rev", m.counts_per_rev, "must be > 0");
      if (row.prismatic) {
        require(std::isfinite(m.screw_lead) && m.screw_lead > 0.0, mp + ".screw_lead", m.screw_lead,
                "must be > 0 m");
      }
      if (jc.transmission.flexible) {
        const std::string tp = p + ".transmission";
        require(std::isfinite(jc.transmission.stiffness) && jc.transmission.stiffness > 0.0,
                tp + ".stiffness", jc.transmission.stiffness, "must be > 0");
        require(std::isfinite(jc.transmission.damping) && jc.transmission.damping >= 0.0,
                tp + ".damping", jc.transmission.damping, "must be >= 0");
        require(m.inertia > 0.0, mp + ".inertia", m.inertia,
                "must be > 0 on a flexible joint (the motor side has its own dynamics)");
      }
      if (c.scenario.hold_mode == HoldMode::kPd) {
        require(std::isfinite(jc.hold.kp) && jc.hold.kp >= 0.0, p + ".hold.kp", jc.hold.kp,
                "must be >= 0");
        require(std::isfinite(jc.hold.kd) && jc.hold.kd >= 0.0, p + ".hold.kd", jc.hold.kd,
                "must be >= 0");
      }
    } else if (jc.transmission.flexible) {
      fail(p + ".transmission: joint " + std::to_string(jn) + " is passive (η = 0 in Table 1)");
    } else if (c.scenario.passive == PassiveMode::kBraked) {
      // A free passive joint hangs on its brake: without stiffness it would fall.
      require(std::isfinite(jc.brake.stiffness) && jc.brake.stiffness > 0.0, p + ".brake.stiffness",
              jc.brake.stiffness,
              "must be > 0 (scenario.passive: braked holds the joint by its brake)");
      require(std::isfinite(jc.brake.damping) && jc.brake.damping >= 0.0, p + ".brake.damping",
              jc.brake.damping, "must be >= 0");
    }
  }
  const ScenarioConfig& s = c.scenario;
  if (!s.gravity.allFinite()) fail("scenario.gravity: non-finite value");
  if (s.tracked.empty()) fail("scenario.tracked: [] must name at least one joint");
  std::set<int> seen;
  for (std::size_t i = 0; i < s.tracked.size(); ++i) {
    const int t = s.tracked[i];
    const std::string tp = "scenario.tracked[" + std::to_string(i) + "]";
    require(t >= 1 && t <= kTable1Joints, tp, t, "must be a joint of Table 1 (1..11)");
    require(kTable1[static_cast<std::size_t>(t - 1)].active, tp, t,
            "is a passive joint (η = 0): it has no motor");
    require(seen.insert(t).second, tp, t, "is listed twice");
    require(c.joints[static_cast<std::size_t>(t - 1)].motor.inertia > 0.0 ||
                !c.joints[static_cast<std::size_t>(t - 1)].transmission.flexible,
            tp, t, "needs motor.inertia > 0");
  }
  require(std::isfinite(c.integration.control_period) && c.integration.control_period > 0.0 &&
              c.integration.control_period <= 0.1,
          "integration.control_period", c.integration.control_period, "must be in (0, 0.1] s");
  require(c.integration.substeps >= 1 && c.integration.substeps <= 1000, "integration.substeps",
          c.integration.substeps, "must be in [1, 1000]");
  require(std::isfinite(c.sensors.noise_counts) && c.sensors.noise_counts >= 0.0,
          "sensors.noise_counts", c.sensors.noise_counts, "must be >= 0");
  require(c.sensors.passive_counts_per_rev > 0, "sensors.passive_counts_per_rev",
          c.sensors.passive_counts_per_rev, "must be > 0");
  for (std::size_t i = 0; i < c.disturbances.size(); ++i) {
    const DisturbanceConfig& d = c.disturbances[i];
    const std::string dp = "disturbances[" + std::to_string(i) + "]";
    switch (d.type) {
      case DisturbanceConfig::Type::kSinusoid: {
        require(d.joint >= 1 && d.joint <= kTable1Joints, dp + ".joint", d.joint, "must be 1..11");
        const bool tracked =
            std::find(s.tracked.begin(), s.tracked.end(), d.joint) != s.tracked.end();
        const bool pd_held =
            s.hold_mode == HoldMode::kPd && kTable1[static_cast<std::size_t>(d.joint - 1)].active;
        require(tracked || pd_held, dp + ".joint", d.joint,
                "is locked in this scenario (a torque on it does nothing)");
        require(std::isfinite(d.amplitude), dp + ".amplitude", d.amplitude, "must be finite");
        require(std::isfinite(d.frequency) && d.frequency >= 0.0, dp + ".frequency", d.frequency,
                "must be >= 0 Hz");
        require(std::isfinite(d.phase), dp + ".phase", d.phase, "must be finite");
        break;
      }
      case DisturbanceConfig::Type::kPayload:
        require(std::isfinite(d.mass) && d.mass >= 0.0 && d.mass <= 5.0, dp + ".mass", d.mass,
                "must be in [0, 5] kg");
        require(std::isfinite(d.start) && d.start >= 0.0, dp + ".start", d.start, "must be >= 0 s");
        if (!d.point.allFinite()) fail(dp + ".point: non-finite value");
        break;
      case DisturbanceConfig::Type::kContact:
        require(std::isfinite(d.stiffness) && d.stiffness >= 0.0, dp + ".stiffness", d.stiffness,
                "must be >= 0");
        require(std::isfinite(d.damping) && d.damping >= 0.0, dp + ".damping", d.damping,
                "must be >= 0");
        require(d.normal.allFinite() && d.normal.norm() > 1e-9, dp + ".normal", d.normal.norm(),
                "(norm) must be a non-zero vector");
        if (!d.point.allFinite() || !d.anchor.allFinite())
          fail(dp + ": non-finite point or anchor");
        break;
    }
  }
}

PlantConfig parse_plant_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    fail(source + ": YAML error at line " + std::to_string(e.mark.line + 1) + ", column " +
         std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  try {
    PlantConfig c = laparoscopic_arm_defaults();
    if (!root.IsMap()) fail("(root): " + scalar_text(root) + " must be a map");
    check_keys(root, "",
               {"lengths", "joints", "scenario", "sensors", "integration", "disturbances"});
    if (const YAML::Node l = root["lengths"]) {
      check_keys(l, "lengths", {"A1", "A2", "B1", "B2", "B3"});
      read(l, "A1", "lengths", c.lengths.a1);
      read(l, "A2", "lengths", c.lengths.a2);
      read(l, "B1", "lengths", c.lengths.b1);
      read(l, "B2", "lengths", c.lengths.b2);
      read(l, "B3", "lengths", c.lengths.b3);
    }
    const YAML::Node joints = root["joints"];
    if (!joints) fail("joints: missing (Table 1 has 11 joints, j1..j11)");
    expect_map(joints, "joints");
    for (const auto& kv : joints) {
      const std::string key = kv.first.as<std::string>();
      bool ok = key.size() >= 2 && key[0] == 'j';
      int jn = 0;
      if (ok) {
        try {
          std::size_t used = 0;
          jn = std::stoi(key.substr(1), &used);
          ok = used == key.size() - 1 && jn >= 1 && jn <= kTable1Joints;
        } catch (const std::exception&) {
          ok = false;
        }
      }
      if (!ok) fail("joints." + key + ": unknown joint (Table 1 has j1..j11)");
    }
    for (int jn = 1; jn <= kTable1Joints; ++jn) {
      const YAML::Node n = joints["j" + std::to_string(jn)];
      if (!n) fail(joint_path(jn) + ": missing (Table 1 has 11 joints, j1..j11)");
      JointConfig jc;  // every joint is described completely by the file
      read_joint(n, jn, jc);
      c.joints[static_cast<std::size_t>(jn - 1)] = jc;
    }
    if (const YAML::Node s = root["scenario"]) {
      check_keys(s, "scenario", {"gravity", "hold_mode", "passive", "tracked"});
      if (s["gravity"]) c.scenario.gravity = as_vector3(s["gravity"], "scenario.gravity");
      if (const YAML::Node h = s["hold_mode"]) {
        const std::string v = h.IsScalar() ? h.Scalar() : "";
        if (v == "locked") {
          c.scenario.hold_mode = HoldMode::kLocked;
        } else if (v == "pd") {
          c.scenario.hold_mode = HoldMode::kPd;
        } else {
          fail("scenario.hold_mode: " + scalar_text(h) + " must be locked | pd");
        }
      }
      if (const YAML::Node pm = s["passive"]) {
        const std::string v = pm.IsScalar() ? pm.Scalar() : "";
        if (!parse(v, c.scenario.passive)) {
          fail("scenario.passive: " + scalar_text(pm) + " must be locked | braked");
        }
      }
      if (const YAML::Node t = s["tracked"]) {
        if (!t.IsSequence())
          fail("scenario.tracked: " + scalar_text(t) + " must be a list of joint numbers");
        c.scenario.tracked.clear();
        for (std::size_t i = 0; i < t.size(); ++i) {
          const long long v = as_integer(t[i], "scenario.tracked[" + std::to_string(i) + "]");
          c.scenario.tracked.push_back(static_cast<int>(std::clamp(v, -1LL, 1000LL)));
        }
      }
    }
    if (const YAML::Node s = root["sensors"]) {
      check_keys(s, "sensors", {"noise_counts", "seed", "passive_counts_per_rev"});
      read(s, "noise_counts", "sensors", c.sensors.noise_counts);
      read(s, "passive_counts_per_rev", "sensors", c.sensors.passive_counts_per_rev);
      if (s["seed"]) {
        const long long v = as_integer(s["seed"], "sensors.seed");
        if (v < 0) fail("sensors.seed: " + scalar_text(s["seed"]) + " must be >= 0");
        c.sensors.seed = static_cast<std::uint64_t>(v);
      }
    }
    if (const YAML::Node s = root["integration"]) {
      check_keys(s, "integration", {"control_period", "substeps"});
      read(s, "control_period", "integration", c.integration.control_period);
      read(s, "substeps", "integration", c.integration.substeps);
    }
    c.disturbances.clear();
    if (const YAML::Node ds = root["disturbances"]) {
      if (!ds.IsSequence()) fail("disturbances: " + scalar_text(ds) + " must be a list");
      for (std::size_t i = 0; i < ds.size(); ++i) {
        const std::string dp = "disturbances[" + std::to_string(i) + "]";
        const YAML::Node d = ds[i];
        expect_map(d, dp);
        DisturbanceConfig dc;
        const YAML::Node type = d["type"];
        if (!type) fail(dp + ".type: missing (sinusoid | payload | contact)");
        const std::string t = type.IsScalar() ? type.Scalar() : "";
        if (t == "sinusoid") {
          check_keys(d, dp, {"type", "joint", "amplitude", "frequency", "phase"});
          dc.type = DisturbanceConfig::Type::kSinusoid;
          read(d, "joint", dp, dc.joint);
          read(d, "amplitude", dp, dc.amplitude);
          read(d, "frequency", dp, dc.frequency);
          read(d, "phase", dp, dc.phase);
        } else if (t == "payload") {
          check_keys(d, dp, {"type", "mass", "start", "point"});
          dc.type = DisturbanceConfig::Type::kPayload;
          read(d, "mass", dp, dc.mass);
          read(d, "start", dp, dc.start);
          if (d["point"]) dc.point = as_vector3(d["point"], dp + ".point");
        } else if (t == "contact") {
          check_keys(d, dp, {"type", "point", "anchor", "normal", "stiffness", "damping"});
          dc.type = DisturbanceConfig::Type::kContact;
          if (d["point"]) dc.point = as_vector3(d["point"], dp + ".point");
          if (d["anchor"]) dc.anchor = as_vector3(d["anchor"], dp + ".anchor");
          if (d["normal"]) dc.normal = as_vector3(d["normal"], dp + ".normal");
          read(d, "stiffness", dp, dc.stiffness);
          read(d, "damping", dp, dc.damping);
        } else {
          fail(dp + ".type: " + scalar_text(type) + " must be sinusoid | payload | contact");
        }
        c.disturbances.push_back(dc);
      }
    }
    validate(c);
    return c;
  } catch (const PlantConfigError& e) {
    throw PlantConfigError(source + ": " + e.what());
  } catch (const YAML::Exception& e) {
    throw PlantConfigError(source + ": " + e.what());
  }
}

PlantConfig load_plant_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw PlantConfigError(path + ": cannot open the plant configuration");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_plant_config(ss.str(), path);
}

ChainSpec table1_chain(const PlantConfig& config) {
  std::array<bool, kTable1Joints> free{};
  free.fill(true);
  return table1_chain(config, free);
}

ChainSpec table1_chain(const PlantConfig& config, const std::array<bool, kTable1Joints>& free) {
  ChainSpec spec;
  spec.gravity = config.scenario.gravity;
  for (int jn = 1; jn <= kTable1Joints; ++jn) {
    const auto k = static_cast<std::size_t>(jn - 1);
    const Table1Row& row = kTable1[k];
    LinkSpec l;
    l.name = "j" + std::to_string(jn);
    l.alpha = row.alpha_deg * std::numbers::pi / 180.0;
    l.d = length_of(config.lengths, row.d_length);
    l.theta = 0.0;
    l.r = length_of(config.lengths, row.r_length);
    l.body = config.joints[k].body;
    if (free[k]) {
      l.type = row.prismatic ? JointType::kPrismatic : JointType::kRevolute;
    } else {
      l.type = JointType::kFixed;
      (row.prismatic ? l.r : l.theta) += config.joints[k].hold.position;
    }
    spec.links.push_back(l);
  }
  spec.end = modified_dh(0.0, 0.0, 0.0, config.lengths.b3);
  return spec;
}

double encoder_resolution(const PlantConfig& config, int joint) {
  const auto k = static_cast<std::size_t>(joint - 1);
  if (!kTable1[k].active) {
    return 2.0 * std::numbers::pi / static_cast<double>(config.sensors.passive_counts_per_rev);
  }
  const MotorConfig& m = config.joints[k].motor;
  const double counts = static_cast<double>(m.counts_per_rev) * m.gear_ratio;
  if (kTable1[k].prismatic) return m.screw_lead / counts;
  return 2.0 * std::numbers::pi / counts;
}

}  // namespace trocar::plant

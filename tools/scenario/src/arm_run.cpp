#include "trocar/scenario/arm_run.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "trocar/plant/plant.hpp"
#include "trocar/plant/tool_tip.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/sim_bus/sim_bus.hpp"

namespace trocar::scenario {
namespace {

// Sum of squares and count, for an RMS.
struct Rms {
  double sum = 0.0;
  long n = 0;
  void add(double e) noexcept {
    sum += e * e;
    ++n;
  }
  [[nodiscard]] double value() const noexcept {
    return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  }
};

struct MinMax {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) noexcept {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  [[nodiscard]] double range() const noexcept { return hi >= lo ? hi - lo : 0.0; }
};

// Quintic smoothstep w(x) = 10x³ − 15x⁴ + 6x⁵ on [0, 1] and its first two derivatives in x.
void smoothstep(double x, double& w, double& dw, double& ddw) noexcept {
  if (x >= 1.0) {
    w = 1.0;
    dw = ddw = 0.0;
    return;
  }
  x = std::max(x, 0.0);
  w = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
  dw = 30.0 * x * x * (1.0 - x) * (1.0 - x);
  ddw = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x);
}

}  // namespace

std::vector<PositioningMotion> default_positioning() {
  return {{"joint_1", 0.01, 0.2}, {"joint_2", 0.1, 0.15}, {"joint_3", 0.1, 0.2},
          {"joint_7", 0.1, 0.25}, {"joint_8", 0.1, 0.3},  {"joint_9", 0.1, 0.27}};
}

trajectory::JointTrajectory make_arm_trajectory(const ArmRunSpec& spec,
                                                const std::vector<std::string>& joints,
                                                const std::vector<double>& hold,
                                                double control_period_s) {
  const std::size_t n = joints.size();
  // What drives each joint: a reference (joints 10, 11), a positioning motion, or its hold.
  std::vector<int> reference_index(n, -1);
  std::vector<const PositioningMotion*> motion(n, nullptr);
  for (std::size_t j = 0; j < n; ++j) {
    if (joints[j] == "joint_10") reference_index[j] = 0;
    if (joints[j] == "joint_11") reference_index[j] = 1;
  }
  for (const PositioningMotion& m : spec.positioning) {
    const auto it = std::find(joints.begin(), joints.end(), m.joint);
    if (it == joints.end()) {
      throw std::invalid_argument("positioning motion on '" + m.joint +
                                  "', which is not one of the loop's joints");
    }
    motion[static_cast<std::size_t>(it - joints.begin())] = &m;
  }
  const double duration = spec.periods * spec.reference.period;
  std::vector<reference::Reference> refs;
  for (int i = 0; i < 2; ++i) {
    reference::ReferenceConfig rc = spec.reference;
    rc.duration = duration;
    rc.phase += 0.25 * i;  // joint 11 lags by a quarter period, as in the paper run
    refs.emplace_back(rc, control_period_s);
  }
  const auto decimate = std::max<long>(1, std::lround(spec.point_spacing_s / control_period_s));
  const long steps = std::lround(duration / control_period_s);
  trajectory::JointTrajectory t;
  t.joint_names = joints;
  for (long k = 0; k <= steps; ++k) {
    const reference::ReferenceSample r[2] = {refs[0].next(), refs[1].next()};
    if (k % decimate != 0) continue;
    const double time = static_cast<double>(k) * control_period_s;
    trajectory::TrajectoryPoint p;
    p.positions.resize(n);
    p.velocities.resize(n);
    p.accelerations.resize(n);
    for (std::size_t j = 0; j < n; ++j) {
      double pos = hold[j], vel = 0.0, acc = 0.0;
      if (reference_index[j] >= 0) {
        const reference::ReferenceSample& s = r[reference_index[j]];
        pos += s.position;
        vel = s.velocity;
        acc = s.acceleration;
      } else if (motion[j] != nullptr) {
        const double w0 = 2.0 * std::numbers::pi * motion[j]->frequency;
        const double a = motion[j]->amplitude;
        double w, dw, ddw;
        smoothstep(time / spec.ramp_s, w, dw, ddw);
        dw /= spec.ramp_s;
        ddw /= spec.ramp_s * spec.ramp_s;
        const double s = std::sin(w0 * time), c = std::cos(w0 * time);
        pos += a * s * w;
        vel = a * (w0 * c * w + s * dw);
        acc = a * (-w0 * w0 * s * w + 2.0 * w0 * c * dw + s * ddw);
      }
      p.positions[j] = pos;
      p.velocities[j] = vel;
      p.accelerations[j] = acc;
    }
    p.time_from_start = spec.approach_s + time;
    t.points.push_back(std::move(p));
  }
  return t;
}

ArmRunResult run_arm(const app::DaemonConfig& config, const ArmRunSpec& spec) {
  if (config.backend != "sim") {
    throw std::runtime_error("run_arm: backend '" + config.backend + "' is not sim");
  }
  app::DaemonConfig c = config;
  c.sim.real_time = false;  // simulated time: one plant period per tick
  c.controller.mode = spec.mode;
  c.safety.initial_mode = spec.mode;
  const std::vector<std::string> names = c.joint_names();
  const std::size_t n = names.size();
  const std::vector<int>& tracked = c.sim.plant.scenario.tracked;
  std::vector<double> hold(n);
  for (std::size_t j = 0; j < n; ++j) {
    hold[j] = c.sim.plant.joints[static_cast<std::size_t>(tracked[j] - 1)].hold.position;
  }
  trajectory::JointTrajectory traj = make_arm_trajectory(spec, names, hold, c.period_s);
  c.trajectory.max_points = std::max(c.trajectory.max_points, traj.points.size() + 8);

  sim_bus::SimBusConfig sc = c.sim;
  sc.joint_names = names;
  sim_bus::SimBus bus(sc);
  const std::unique_ptr<runtime::LoopModels> models = app::make_models(c);
  runtime::ControlLoop loop(c, bus, models ? models->model : nullptr,
                            models ? models->link_model : nullptr);
  bus.configure();
  bus.activate();
  plant::ToolTip tip(c.sim.plant);
  const plant::Plant& plant = bus.plant();
  plant::RigidBodyData truth = plant.model().make_data();
  const auto nf = static_cast<Eigen::Index>(plant.free_joints().size());

  std::int64_t now = 1'000'000'000;
  ArmRunResult result;
  result.mode = control::to_string(spec.mode);
  runtime::TelemetryRecord rec;
  trajectory::Outcome outcome;
  safety::CommandReply reply;
  auto tick = [&] {
    loop.tick(now, 0, false);
    now += loop.period_ns();
    ++result.ticks;
  };
  for (int i = 0; i < 50; ++i) tick();
  loop.send_command(safety::Command::kEnable);
  for (int i = 0; i < 2000 && loop.status().state != safety::State::kEnabled; ++i) tick();
  while (loop.poll_reply(reply)) {
  }
  while (loop.poll_telemetry(rec)) {
  }
  if (loop.status().state != safety::State::kEnabled) {
    result.outcome = "not enabled: " + loop.describe(loop.status().fault);
    return result;
  }
  const std::int64_t start_ns = now + 50'000'000;
  traj.start_time_ns = start_ns;
  const trajectory::SubmitResult sr = loop.submit(traj);
  if (!sr.accepted) throw std::runtime_error("run_arm: trajectory refused: " + sr.text);

  std::vector<Rms> motor(n), motor_steady(n), link(n), link_steady(n);
  std::vector<MinMax> desired(n);
  result.joints.resize(n);
  for (std::size_t j = 0; j < n; ++j) result.joints[j].joint = names[j];
  const int np = plant.passive_count();
  std::vector<MinMax> passive_true(static_cast<std::size_t>(np)),
      passive_read(static_cast<std::size_t>(np));
  result.passive.resize(static_cast<std::size_t>(np));
  std::vector<double> passive_reading(static_cast<std::size_t>(np));
  for (int k = 0; k < np; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    PassiveJointResult& p = result.passive[ku];
    p.joint = bus.passive_joint_names()[ku];
    const int number = plant.passive_joints()[ku];
    p.hold = c.sim.plant.joints[static_cast<std::size_t>(number - 1)].hold.position;
  }
  Rms tip_all, tip_steady, true_tip_steady;
  std::vector<double> q_link(n), q_desired(n);
  const double motion_from = spec.approach_s;
  const double steady_from = spec.approach_s + (spec.periods - 2) * spec.reference.period;
  const double end_s = spec.approach_s + spec.periods * spec.reference.period;
  const auto max_ticks = static_cast<long>((end_s + 5.0) / c.period_s) + result.ticks;
  bool done = false;
  while (!done && result.ticks < max_ticks) {
    // The plant's truth as the tick reads it (the record's desired belongs to this state).
    for (std::size_t j = 0; j < n; ++j) q_link[j] = plant.link_position(static_cast<int>(j));
    plant.model().forward_kinematics(truth, plant.state().head(nf));
    const Eigen::Vector3d true_tip = truth.end_world.translation();
    bus.read_passive(passive_reading);
    for (int k = 0; k < np; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const double q = plant.passive_position(k);
      passive_true[ku].add(q);
      passive_read[ku].add(passive_reading[ku]);
      PassiveJointResult& p = result.passive[ku];
      p.max_deflection = std::max(p.max_deflection, std::abs(q - p.hold));
      p.max_read_error = std::max(p.max_read_error, std::abs(passive_reading[ku] - q));
    }
    tick();
    while (loop.poll_telemetry(rec)) {
      if (rec.trajectory_id != sr.id) continue;
      const double t = static_cast<double>(rec.time_ns - start_ns) * 1e-9;
      if (t < motion_from) continue;
      const bool steady = t >= steady_from;
      for (std::size_t j = 0; j < n; ++j) {
        const tick::JointTick& jt = rec.joints[j];
        ArmJointResult& r = result.joints[j];
        motor[j].add(jt.error);
        if (steady) motor_steady[j].add(jt.error);
        r.max_abs_error = std::max(r.max_abs_error, std::abs(jt.error));
        r.peak_torque = std::max(r.peak_torque, std::abs(jt.torque));
        r.max_abs_w3 = std::max(r.max_abs_w3, jt.max_abs_output_weight);
        desired[j].add(jt.desired_position);
        if (c.controller.joints[j].transmission.flexible) {
          const double le = jt.desired_position - q_link[j];
          link[j].add(le);
          if (steady) link_steady[j].add(le);
        }
        q_desired[j] = jt.desired_position;
      }
      const double tip_mm = tip.distance_mm(q_link, q_desired);
      tip_all.add(tip_mm);
      if (steady) tip_steady.add(tip_mm);
      result.tip_max_mm = std::max(result.tip_max_mm, tip_mm);
      const double true_mm = 1e3 * (true_tip - tip.position(q_desired)).norm();
      if (steady) true_tip_steady.add(true_mm);
      result.true_tip_max_mm = std::max(result.true_tip_max_mm, true_mm);
    }
    while (loop.poll_outcome(outcome)) {
      if (outcome.id != sr.id) continue;
      result.succeeded = outcome.kind == trajectory::OutcomeKind::kSucceeded;
      result.outcome = result.succeeded ? "succeeded" : loop.describe(outcome);
      done = true;
    }
    if (loop.status().state == safety::State::kFault) {
      result.succeeded = false;
      result.outcome = "fault: " + loop.describe(loop.status().fault);
      done = true;
    }
  }
  if (!done) result.outcome = "no outcome within the run";
  for (std::size_t j = 0; j < n; ++j) {
    ArmJointResult& r = result.joints[j];
    r.rmse = motor[j].value();
    r.rmse_steady = motor_steady[j].value();
    r.travel = desired[j].range();
    if (c.controller.joints[j].transmission.flexible) {
      r.link_rmse = link[j].value();
      r.link_rmse_steady = link_steady[j].value();
    }
  }
  for (int k = 0; k < np; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    result.passive[ku].range = passive_true[ku].range();
    result.passive[ku].measured_range = passive_read[ku].range();
  }
  result.tip_rmse_mm = tip_all.value();
  result.tip_rmse_steady_mm = tip_steady.value();
  result.true_tip_rmse_steady_mm = true_tip_steady.value();
  return result;
}

}  // namespace trocar::scenario

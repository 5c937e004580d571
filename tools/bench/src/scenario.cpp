#include "scenario.hpp"

#include <algorithm>
#include <cmath>

#include "trocar/control/controller.hpp"
#include "trocar/plant/model_adapter.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/plant/tool_tip.hpp"

namespace trocar::bench {

const char* to_string(Strategy s) noexcept {
  switch (s) {
    case Strategy::kPd:
      return "pd";
    case Strategy::kPdAdaptiveGains:
      return "pd_adaptive_gains";
    case Strategy::kAdaptive:
      return "adaptive";
    case Strategy::kComputedTorque:
      return "computed_torque";
    case Strategy::kAdaptiveDeflection:
      return "adaptive_deflection";
    case Strategy::kAdaptiveLinkEncoder:
      return "adaptive_link_encoder";
    case Strategy::kComputedTorqueDeflection:
      return "computed_torque_deflection";
    case Strategy::kIdealElastic:
      return "ideal_elastic";
  }
  return "?";
}

bool learns(Strategy s) noexcept {
  return s == Strategy::kAdaptive || s == Strategy::kAdaptiveDeflection ||
         s == Strategy::kAdaptiveLinkEncoder;
}

bool parse(const std::string& text, Strategy& out) noexcept {
  for (Strategy s : kAllStrategies) {
    if (text == to_string(s)) {
      out = s;
      return true;
    }
  }
  return false;
}

control::ControllerConfig controller_config(Strategy s, const plant::PlantConfig& plant,
                                            std::uint64_t seed, double stiffness_scale) {
  control::ControllerConfig c;
  c.period_s = plant.integration.control_period;
  c.learning = true;
  // Section 4.1 (PD) and 4.2 (adaptive) gains for joints 10 and 11.
  const bool paper_pd = s == Strategy::kPd;
  const double kp[2] = {paper_pd ? 90.0 : 120.0, paper_pd ? 85.0 : 179.0};
  const double kd[2] = {paper_pd ? 10.0 : 8.0, paper_pd ? 12.0 : 7.0};
  switch (s) {
    case Strategy::kPd:
    case Strategy::kPdAdaptiveGains:
    case Strategy::kIdealElastic:
      c.mode = control::ControlMode::kPd;
      break;
    case Strategy::kAdaptive:
    case Strategy::kAdaptiveDeflection:
    case Strategy::kAdaptiveLinkEncoder:
      c.mode = control::ControlMode::kAdaptive;
      break;
    case Strategy::kComputedTorque:
    case Strategy::kComputedTorqueDeflection:
      c.mode = control::ControlMode::kComputedTorque;
      break;
  }
  c.deflection_compensation =
      s == Strategy::kAdaptiveDeflection || s == Strategy::kAdaptiveLinkEncoder ||
      s == Strategy::kComputedTorqueDeflection || s == Strategy::kIdealElastic;
  for (std::size_t i = 0; i < plant.scenario.tracked.size(); ++i) {
    control::JointControllerConfig j;
    j.name = "j" + std::to_string(plant.scenario.tracked[i]);
    j.kp = kp[std::min<std::size_t>(i, 1)];
    j.kd = kd[std::min<std::size_t>(i, 1)];
    // Computed torque (eq 3): critically damped error dynamics at 50 rad/s.
    j.kw = 2500.0;
    j.kv = 100.0;
    // The bench's DRNN (fair tuning, within Theorem 1; docs/BENCHMARKS.md has the scan): desired-
    // trajectory inputs, h = 10, δ3 = 0.19 < 2/h = 0.2 (0.95 of the eq 38 bound). The
    // acceleration scale of 10 rad/s² puts the smoothed step's peak θ̈d (≈ 80 rad/s² at the
    // default amplitude and prefilter) at |x3| ≈ 8, i.e. across the sigmoids' whole range: the
    // inertia torque, the largest term of the inverse dynamics, gets the steepest features.
    // (At 40 rad/s² the steady error was 2× higher after the same learning time.)
    j.drnn.hidden = 10;
    j.drnn.inputs = control::NetworkInputs::kDesired;
    j.drnn.position_scale = 0.5;
    j.drnn.velocity_scale = 2.0;
    j.drnn.acceleration_scale = 10.0;
    j.drnn.delta1 = 0.02;
    j.drnn.delta2 = 0.02;
    j.drnn.delta3 = 0.19;
    j.drnn.output_limit = 5.0;
    j.drnn.seed = seed + i;
    j.torque_limit =
        plant.joints[static_cast<std::size_t>(plant.scenario.tracked[i] - 1)].motor.torque_limit;
    const plant::TransmissionConfig& t =
        plant.joints[static_cast<std::size_t>(plant.scenario.tracked[i] - 1)].transmission;
    if (t.flexible) {
      j.transmission.flexible = true;
      // The ideal row knows the plant exactly; the others use the configured stiffness.
      j.transmission.stiffness =
          t.stiffness * (s == Strategy::kIdealElastic ? 1.0 : stiffness_scale);
      j.transmission.damping = t.damping;
      if (s == Strategy::kAdaptiveLinkEncoder) j.transmission.compliance_rate = kComplianceRate;
    }
    c.joints.push_back(j);
  }
  return c;
}

ScenarioResult run_scenario(const plant::PlantConfig& pc, const ScenarioSpec& spec,
                            int trace_every) {
  ScenarioResult res;
  res.spec = spec;
  plant::Plant plant(pc);
  const std::size_t n = pc.scenario.tracked.size();
  const double dt = pc.integration.control_period;
  std::vector<Reference> refs;
  for (std::size_t i = 0; i < n; ++i) {
    ReferenceConfig rc = spec.reference;
    rc.phase += 0.25 * static_cast<double>(i);  // joint 11 lags by a quarter period
    refs.emplace_back(rc, dt);
  }
  control::ControllerConfig cc =
      controller_config(spec.strategy, pc, spec.seed, spec.stiffness_scale);
  // What the reference hands over (a raw signal's derivatives are always instantaneous).
  cc.sampled_reference = spec.reference.variant == Variant::kSmoothed &&
                         spec.reference.timing == reference::Timing::kSampled;
  const bool instrument_law = spec.strategy == Strategy::kAdaptiveDeflection ||
                              spec.strategy == Strategy::kAdaptiveLinkEncoder;
  cc.anti_windup = instrument_law || (spec.anti_windup && spec.strategy == Strategy::kAdaptive);
  // The instrument-side law keeps Theorem 1's premise |ω3| < 1 online; the paper's adaptive law
  // is unbounded unless asked.
  const double w3_limit =
      instrument_law && spec.w3_limit == 0.0 ? kInstrumentW3Limit : spec.w3_limit;
  for (control::JointControllerConfig& j : cc.joints) j.drnn.output_weight_limit = w3_limit;
  control::Controller controller(cc);
  plant::RigidModelAdapter model(pc);
  plant::RigidModelAdapter link_model(pc, plant::link_side_model());
  if (spec.strategy == Strategy::kComputedTorque ||
      spec.strategy == Strategy::kComputedTorqueDeflection) {
    controller.set_model(&model);
  }
  controller.set_link_model(&link_model);
  // The ideal row's feedforward: the plant's own motor side (rotor inertia, gearbox friction).
  std::vector<double> rotor(n);
  std::vector<plant::FrictionConfig> gearbox(n);
  for (std::size_t i = 0; i < n; ++i) {
    const plant::JointConfig& jc = pc.joints[static_cast<std::size_t>(pc.scenario.tracked[i] - 1)];
    rotor[i] = jc.motor.inertia;
    gearbox[i] = jc.motor.friction;
  }

  // Tool tip: the Table 1 chain at the desired angles, the other joints at their hold pose.
  plant::ToolTip desired_tip(pc);
  std::vector<double> q_desired(n);

  std::vector<double> start(n);
  for (std::size_t i = 0; i < n; ++i) start[i] = refs[i].raw(0.0).position;
  plant.reset(start);

  std::vector<control::JointReference> r(n);
  std::vector<control::JointMeasurement> y(n);
  std::vector<control::JointControl> cmd(n);
  std::vector<double> u(n);
  const long steps = std::lround(spec.duration / dt);
  const long steady_from = steps - std::lround(2.0 * spec.reference.period / dt);
  std::vector<double> se(n), se_s(n), le(n), le_s(n), maxe(n), lmaxe(n), peak(n);
  std::vector<double> link_resolution(n);
  for (std::size_t i = 0; i < n; ++i) {
    link_resolution[i] = plant::encoder_resolution(pc, pc.scenario.tracked[i]);
  }
  std::vector<long> clamped(n), held(n);
  std::vector<double> w3max(n);
  double tip_se = 0.0, tip_se_s = 0.0, tip_max = 0.0;
  long n_steady = 0;
  res.measured_from = spec.reference.start_time + static_cast<double>(steady_from) * dt;
  for (long k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      const ReferenceSample s = refs[i].next();
      r[i] = {s.position, s.velocity, s.acceleration, s.jerk, s.snap};
      y[i] = {plant.measured_position(static_cast<int>(i)),
              plant.measured_velocity(static_cast<int>(i))};
      if (spec.strategy == Strategy::kAdaptiveLinkEncoder) {
        // A link encoder with the motor encoder's count size (its own quantisation).
        const double count = link_resolution[i];
        y[i].has_link_position = true;
        y[i].link_position = count * std::round(plant.link_position(static_cast<int>(i)) / count);
      }
    }
    // Errors of this tick: its reference against the true state at the tick.
    const bool steady = k >= steady_from;
    n_steady += steady ? 1 : 0;
    for (std::size_t i = 0; i < n; ++i) {
      const int ii = static_cast<int>(i);
      const double em = r[i].position - plant.motor_position(ii);
      const double el = r[i].position - plant.link_position(ii);
      se[i] += em * em;
      le[i] += el * el;
      if (steady) {
        se_s[i] += em * em;
        le_s[i] += el * el;
      }
      maxe[i] = std::max(maxe[i], std::abs(em));
      lmaxe[i] = std::max(lmaxe[i], std::abs(el));
    }
    for (std::size_t i = 0; i < n; ++i) q_desired[i] = r[i].position;
    const double tip_mm =
        1e3 * (plant.end_effector_pose().translation() - desired_tip.position(q_desired)).norm();
    tip_se += tip_mm * tip_mm;
    if (steady) tip_se_s += tip_mm * tip_mm;
    tip_max = std::max(tip_max, tip_mm);
    // The traced state is the one of this tick (the instant of r and of the metrics above);
    // recording it after plant.step() would put the next tick's angle beside this tick's
    // reference and draw a spurious v·T error (≈ 5e-3 rad at the smoothed step's peak speed).
    const bool traced = trace_every > 0 && k % trace_every == 0;
    TraceRow row{};
    if (traced) {
      row.t = static_cast<double>(k) * dt;
      row.tip_error_mm = tip_mm;
      for (std::size_t i = 0; i < std::min<std::size_t>(n, 2); ++i) {
        const int ii = static_cast<int>(i);
        row.ref[i] = r[i].position;
        row.motor[i] = plant.motor_position(ii);
        row.link[i] = plant.link_position(ii);
      }
    }
    if (controller.step(r, y, cmd) != control::StepStatus::kOk) ++res.faults;
    for (std::size_t i = 0; i < n; ++i) {
      u[i] = cmd[i].torque;
      if (spec.strategy == Strategy::kIdealElastic) {
        // Spong's motor equation along the shaped target: Jm·θ̈*d + Fm(θ̇*d) + K·δ + D·δ̇, the
        // last two being the predicted link torque.
        u[i] += rotor[i] * cmd[i].target_acceleration +
                plant::friction_torque(gearbox[i], cmd[i].target_velocity) + cmd[i].link_torque;
      }
      if ((cmd[i].flags & control::kFlagNnClamped) != 0) ++clamped[i];
      if ((cmd[i].flags & control::kFlagLearningHeld) != 0) ++held[i];
      if (cc.mode == control::ControlMode::kAdaptive) {
        w3max[i] =
            std::max(w3max[i], controller.network(static_cast<int>(i)).max_abs_output_weight());
      }
    }
    if (plant.step(u) == plant::PlantStatus::kSaturated) ++res.saturated_ticks;
    for (std::size_t i = 0; i < n; ++i) {
      peak[i] = std::max(peak[i], std::abs(plant.applied_torque(static_cast<int>(i))));
    }
    if (traced) {
      // The torque held over [k, k+1] (after saturation).
      for (std::size_t i = 0; i < std::min<std::size_t>(n, 2); ++i) {
        row.torque[i] = plant.applied_torque(static_cast<int>(i));
      }
      res.trace.push_back(row);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    JointMetrics m;
    m.joint = pc.scenario.tracked[i];
    m.rmse = std::sqrt(se[i] / static_cast<double>(steps));
    m.rmse_steady = std::sqrt(se_s[i] / static_cast<double>(std::max(1L, n_steady)));
    m.max_abs_error = maxe[i];
    m.peak_torque = peak[i];
    m.link_rmse = std::sqrt(le[i] / static_cast<double>(steps));
    m.link_rmse_steady = std::sqrt(le_s[i] / static_cast<double>(std::max(1L, n_steady)));
    m.link_max_abs_error = lmaxe[i];
    m.nn_clamped_ticks = clamped[i];
    m.learning_held_ticks = held[i];
    m.max_abs_w3 = w3max[i];
    m.final_stiffness = cmd[i].stiffness;
    res.joints.push_back(m);
  }
  res.tip.rmse_mm = std::sqrt(tip_se / static_cast<double>(steps));
  res.tip.rmse_steady_mm = std::sqrt(tip_se_s / static_cast<double>(std::max(1L, n_steady)));
  res.tip.max_mm = tip_max;
  return res;
}

}  // namespace trocar::bench

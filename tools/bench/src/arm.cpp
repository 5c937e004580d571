#include "arm.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <thread>
#include <vector>

#include "trocar/app/daemon_config.hpp"
#include "trocar/plant/plant.hpp"
#include "trocar/scenario/arm_run.hpp"

namespace trocar::bench {
namespace {

// The closed-loop bandwidth the shipped whole-arm gains are derived with (see the config).
constexpr double kBandwidth = 60.0;  // rad/s
constexpr double kDamping = 1.0;

const char* unit(const plant::PlantConfig& p, const std::string& name) {
  for (int n : p.scenario.tracked) {
    if (name == "joint_" + std::to_string(n)) {
      return plant::kTable1[static_cast<std::size_t>(n - 1)].prismatic ? "m" : "rad";
    }
  }
  return "rad";
}

// D_ii(q_home) + the reflected rotor of each tracked joint, in the loop's order.
std::vector<double> home_inertia(const plant::PlantConfig& pc) {
  plant::Plant p(pc);
  plant::RigidBodyData d = p.model().make_data();
  const auto nf = static_cast<Eigen::Index>(p.free_joints().size());
  p.model().mass_matrix(d, p.state().head(nf));
  std::vector<double> j(pc.scenario.tracked.size(), 0.0);
  for (Eigen::Index i = 0; i < nf; ++i) {
    const plant::FreeJoint& f = p.free_joints()[static_cast<std::size_t>(i)];
    if (f.tracked < 0) continue;
    j[static_cast<std::size_t>(f.tracked)] = d.mass_matrix(i, i) + f.armature + f.motor_inertia;
  }
  return j;
}

int print_gains(const app::DaemonConfig& c) {
  const std::vector<double> inertia = home_inertia(c.sim.plant);
  std::printf(
      "Home-pose inertia (D_ii of the %zu-body eq (1) mass matrix at the hold pose + reflected "
      "rotor) and the gains kp = J·ωn², kd = 2ζ·J·ωn (ωn = %.0f rad/s, ζ = %.0f)\n\n",
      c.sim.plant.scenario.tracked.size() +
          static_cast<std::size_t>(plant::Plant(c.sim.plant).passive_count()),
      kBandwidth, kDamping);
  std::printf("| joint | J | kp derived | kd derived | kp configured | kd configured | kd·T/J |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < inertia.size(); ++i) {
    const auto& jc = c.controller.joints[i];
    const double j = inertia[i];
    std::printf("| %s | %.4g %s | %.4g | %.4g | %.4g | %.4g | %.3f |\n", jc.name.c_str(), j,
                std::string(unit(c.sim.plant, jc.name)) == "m" ? "kg" : "kg·m²",
                j * kBandwidth * kBandwidth, 2.0 * kDamping * j * kBandwidth, jc.kp, jc.kd,
                jc.kd * c.period_s / j);
  }
  return 0;
}

std::string fmt(double v) {
  if (std::isnan(v)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

}  // namespace

int run_arm_bench(const ArmOptions& o) {
  app::DaemonConfig c;
  try {
    c = o.config_file.empty()
            ? app::parse_daemon_config(app::sim_arm_config_yaml(), "trocard-sim-arm.yaml")
            : app::load_daemon_config(o.config_file);
  } catch (const std::exception& e) {
    std::cerr << "trocar-bench: " << e.what() << "\n";
    return 2;
  }
  if (c.backend != "sim") {
    std::cerr << "trocar-bench: the config's backend is '" << c.backend << "', arm needs sim\n";
    return 2;
  }
  c.rt.heap_prefault_bytes = 1 << 20;
  if (o.gains) return print_gains(c);

  std::vector<reference::Shape> shapes;
  if (o.reference == "all") {
    shapes = {reference::Shape::kSquare, reference::Shape::kSawtooth};
  } else {
    reference::Shape s{};
    reference::parse(o.reference, s);
    shapes = {s};
  }
  std::vector<scenario::ArmRunSpec> specs;
  for (reference::Shape shape : shapes) {
    for (control::ControlMode mode : {control::ControlMode::kAdaptive, control::ControlMode::kPd}) {
      scenario::ArmRunSpec s;
      s.reference.shape = shape;
      s.reference.variant = reference::Variant::kSmoothed;
      s.periods = mode == control::ControlMode::kAdaptive ? o.adaptive_periods : o.periods;
      // The default motions of the joints this config drives (a config may drive fewer).
      const std::vector<std::string> names = c.joint_names();
      for (scenario::PositioningMotion m : scenario::default_positioning()) {
        if (std::find(names.begin(), names.end(), m.joint) == names.end()) continue;
        m.amplitude *= o.positioning_scale;
        s.positioning.push_back(m);
      }
      s.mode = mode;
      specs.push_back(s);
    }
  }
  std::vector<scenario::ArmRunResult> results(specs.size());
  std::vector<std::exception_ptr> errors(specs.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < specs.size(); i = next++) {
      try {
        results[i] = scenario::run_arm(c, specs[i]);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  {
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < std::min<unsigned>(o.jobs, static_cast<unsigned>(specs.size())); ++t)
      pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const std::exception_ptr& e : errors) {
    if (!e) continue;
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      std::cerr << "trocar-bench: " << x.what() << "\n";
    }
    return 1;
  }

  std::printf(
      "Whole arm on the sim backend in simulated time (%zu joints driven, %zu passive; "
      "%.1f s wall time)\n",
      c.controller.joints.size(), results.empty() ? 0 : results[0].passive.size(), seconds);
  std::printf(
      "End effector: the paper's smoothed references (amplitude %.2g rad, period %.3g "
      "s; joint_11 a quarter period later); positioning joints:",
      specs[0].reference.amplitude, specs[0].reference.period);
  if (specs[0].positioning.empty()) std::printf(" none;");
  for (const auto& m : specs[0].positioning) {
    std::printf(" %s %.3g %s at %.3g Hz;", m.joint.c_str(), m.amplitude, unit(c.sim.plant, m.joint),
                m.frequency);
  }
  std::printf(
      "\nRMS over the last two reference periods (adaptive after %d periods, PD after %d)"
      "\n",
      o.adaptive_periods, o.periods);
  bool all_ok = true;
  for (std::size_t k = 0; k + 1 < results.size(); k += 2) {
    const scenario::ArmRunResult& a = results[k];
    const scenario::ArmRunResult& p = results[k + 1];
    std::printf("\n### %s (smoothed)\n\n", reference::to_string(specs[k].reference.shape));
    std::printf("adaptive: %s; pd: %s\n\n", a.outcome.c_str(), p.outcome.c_str());
    all_ok = all_ok && a.succeeded && p.succeeded;
    std::printf(
        "| joint | unit | travel | motor adaptive | motor PD | PD/adaptive | link adaptive "
        "| link PD | PD/adaptive (link) | max \\|ω3\\| | peak \\|U\\| adaptive |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t j = 0; j < a.joints.size(); ++j) {
      const scenario::ArmJointResult& ja = a.joints[j];
      const scenario::ArmJointResult& jp = p.joints[j];
      std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", ja.joint.c_str(),
                  unit(c.sim.plant, ja.joint), fmt(ja.travel).c_str(), fmt(ja.rmse_steady).c_str(),
                  fmt(jp.rmse_steady).c_str(), fmt(jp.rmse_steady / ja.rmse_steady).c_str(),
                  fmt(ja.link_rmse_steady).c_str(), fmt(jp.link_rmse_steady).c_str(),
                  fmt(jp.link_rmse_steady / ja.link_rmse_steady).c_str(),
                  fmt(ja.max_abs_w3).c_str(), fmt(ja.peak_torque).c_str());
    }
    std::printf("\n| tool tip [mm] | adaptive | PD |\n|---|---|---|\n");
    std::printf("| actuated joints' link angles (passive at hold), RMS | %s | %s |\n",
                fmt(a.tip_rmse_steady_mm).c_str(), fmt(p.tip_rmse_steady_mm).c_str());
    std::printf("| same, max over the run | %s | %s |\n", fmt(a.tip_max_mm).c_str(),
                fmt(p.tip_max_mm).c_str());
    std::printf(
        "| true tip (every joint simulated, brakes' deflection included), RMS | %s | %s "
        "|\n",
        fmt(a.true_tip_rmse_steady_mm).c_str(), fmt(p.true_tip_rmse_steady_mm).c_str());
    std::printf(
        "\n| passive joint | hold [rad] | max deflection | range (true) | range "
        "(encoder) |\n|---|---|---|---|---|\n");
    for (const scenario::PassiveJointResult& q : a.passive) {
      std::printf("| %s | %.3g | %s | %s | %s |\n", q.joint.c_str(), q.hold,
                  fmt(q.max_deflection).c_str(), fmt(q.range).c_str(),
                  fmt(q.measured_range).c_str());
    }
  }
  return all_ok ? 0 : 1;
}

}  // namespace trocar::bench

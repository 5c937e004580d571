// trocar-demo: the control core on a single simulated joint, PD vs PD + DRNN (eq 14).
// Prints the steady-state tracking RMSE of both with the same gains.
#include "trocar/plant/single_joint.hpp"

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "trocar/control/controller.hpp"

namespace {

struct Result {
  double rmse_all = 0.0;
  double rmse_steady = 0.0;
  double max_abs_steady = 0.0;
  double peak_torque = 0.0;
};

Result run(trocar::control::ControlMode mode, const trocar::control::ControllerConfig& base,
           double duration, double amplitude, double frequency) {
  using namespace trocar;
  control::ControllerConfig cfg = base;
  cfg.mode = mode;
  control::Controller ctl(cfg);
  plant::SingleJointPlant joint;
  const double dt = cfg.period_s;
  const auto steps = static_cast<long>(std::lround(duration / dt));
  const auto steady_from = steps - static_cast<long>(std::lround(2.0 / frequency / dt));
  std::vector<control::JointReference> ref(1);
  std::vector<control::JointMeasurement> meas(1);
  std::vector<control::JointControl> cmd(1);
  Result r;
  double sum_all = 0.0, sum_steady = 0.0;
  const double w = 2.0 * std::numbers::pi * frequency;
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    // Starts at rest: θd = A·(1 − cos ωt).
    ref[0] = {amplitude * (1.0 - std::cos(w * t)), amplitude * w * std::sin(w * t),
              amplitude * w * w * std::cos(w * t)};
    meas[0] = {joint.position(), joint.velocity()};
    ctl.step(ref, meas, cmd);
    const double e = cmd[0].error;
    sum_all += e * e;
    if (k >= steady_from) {
      sum_steady += e * e;
      r.max_abs_steady = std::fmax(r.max_abs_steady, std::abs(e));
    }
    r.peak_torque = std::fmax(r.peak_torque, std::abs(cmd[0].torque));
    joint.step(cmd[0].torque, dt);
  }
  r.rmse_all = std::sqrt(sum_all / static_cast<double>(steps));
  r.rmse_steady = std::sqrt(sum_steady / static_cast<double>(steps - steady_from));
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trocar-joint-demo: PD vs PD + DRNN (eq 14) on one simulated joint"};
  double duration = 60.0, amplitude = 0.5, frequency = 0.5;
  int hidden = 10;
  double delta3 = 0.15;
  app.add_option("--duration", duration, "simulated seconds")->check(CLI::Range(1.0, 3600.0));
  app.add_option("--amplitude", amplitude, "reference amplitude [rad]")
      ->check(CLI::Range(0.0, 3.0));
  app.add_option("--frequency", frequency, "reference frequency [Hz]")
      ->check(CLI::Range(0.01, 10.0));
  app.add_option("--hidden", hidden, "hidden units h")->check(CLI::Range(1, 256));
  app.add_option("--delta3", delta3, "learning rate of w3 (< 2/h)");
  CLI11_PARSE(app, argc, argv);

  trocar::control::ControllerConfig cfg;
  trocar::control::JointControllerConfig j;
  j.name = "joint";
  j.drnn.hidden = hidden;
  j.drnn.delta3 = delta3;
  cfg.joints.push_back(j);
  try {
    trocar::control::validate(cfg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-joint-demo: %s\n", e.what());
    return 2;
  }
  const auto pd = run(trocar::control::ControlMode::kPd, cfg, duration, amplitude, frequency);
  const auto ad = run(trocar::control::ControlMode::kAdaptive, cfg, duration, amplitude, frequency);
  std::printf(
      "single joint (J=0.01 kg m^2, viscous + Coulomb + gravity), kp=%.0f kd=%.0f, "
      "%.0f s of %.2f rad A(1-cos wt) at %.2f Hz\n\n",
      j.kp, j.kd, duration, amplitude, frequency);
  std::printf(
      "| strategy | RMSE whole run [rad] | RMSE last 2 periods [rad] | max |e| steady [rad] | peak "
      "|U| [N m] |\n");
  std::printf("|---|---|---|---|---|\n");
  std::printf("| pd | %.6f | %.6f | %.6f | %.3f |\n", pd.rmse_all, pd.rmse_steady,
              pd.max_abs_steady, pd.peak_torque);
  std::printf("| adaptive (PD + DRNN) | %.6f | %.6f | %.6f | %.3f |\n", ad.rmse_all, ad.rmse_steady,
              ad.max_abs_steady, ad.peak_torque);
  std::printf("\nsteady-state RMSE ratio pd / adaptive: %.1fx\n", pd.rmse_steady / ad.rmse_steady);
  return 0;
}

#include "trocar/ctl/paper.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "trocar/ctl/arm_session.hpp"
#include "trocar/ctl/recorder.hpp"

namespace trocar::ctl {
namespace {

control::ControlMode parse_mode(const std::string& m) {
  if (m == "pd") return control::ControlMode::kPd;
  if (m == "adaptive") return control::ControlMode::kAdaptive;
  if (m == "computed_torque") return control::ControlMode::kComputedTorque;
  throw CtlError(kExitUsage, "mode '" + m + "' is not pd, adaptive or computed_torque");
}

}  // namespace

double point_spacing(double duration_s, double dt) {
  const double need = duration_s / (dds::kMaxPoints - 24);
  const double spacing = std::max(0.005, std::ceil(need / dt - 1e-9) * dt);
  return std::round(spacing / dt) * dt;
}

std::vector<scenario::RunResult> run_paper(Client& c, const PaperOptions& options) {
  if (options.periods < 3) throw CtlError(kExitUsage, "--periods must be at least 3");
  std::vector<reference::Shape> shapes;
  for (const auto& r : options.references) {
    reference::Shape s{};
    if (!reference::parse(r, s)) {
      throw CtlError(kExitUsage, "reference '" + r + "' is not square, sawtooth, sine or chirp");
    }
    shapes.push_back(s);
  }
  std::vector<control::ControlMode> modes;
  for (const auto& m : options.modes) modes.push_back(parse_mode(m));
  if (!options.out_dir.empty()) std::filesystem::create_directories(options.out_dir);

  ensure_enabled(c);
  Recorder rec(c, options.reliable);
  std::vector<scenario::RunResult> results;
  for (const control::ControlMode mode : modes) {
    ensure_mode(c, mode);
    for (const reference::Shape shape : shapes) {
      const dds::ArmState s = c.wait_status(c.options().timeout_s);
      const double dt = s.period_ns > 0 ? static_cast<double>(s.period_ns) * 1e-9 : 0.001;
      scenario::PaperRunSpec spec;
      spec.reference.shape = shape;
      spec.reference.variant = reference::Variant::kSmoothed;
      spec.periods = options.periods;
      // A sample carries at most kMaxPoints points: space them so the run fits (12 ms for the
      // 12 s of 6 periods; quintic interpolation through θd, θ̇d, θ̈d keeps the smoothed
      // reference exact to far below the tracking error).
      spec.point_spacing_s = point_spacing(spec.periods * spec.reference.period, dt);
      trajectory::JointTrajectory t = scenario::make_trajectory(spec, dt);
      const std::int64_t start_mono = monotonic_ns() + 300'000'000;  // 0.3 s ahead: on time
      t.start_time_ns = start_mono;
      const double ref_start = spec.approach_s;
      const double ref_end = spec.approach_s + spec.periods * spec.reference.period;
      const double steady_from = ref_end - 2.0 * spec.reference.period;

      char what[96];
      std::snprintf(what, sizeof what, "%s %s (smoothed)", mode_name(mode),
                    reference::to_string(shape));
      const dds::Reply final_status = follow_recording(c, rec, t, what);

      scenario::RunResult run;
      run.reference = reference::to_string(shape);
      run.variant = "smoothed";
      run.mode = mode_name(mode);
      run.succeeded = final_status.outcome == dds::Outcome::kSucceeded;
      run.outcome = run.succeeded ? "succeeded" : final_status.reason_text;
      for (const auto& jn : spec.joints) {
        const auto it = std::find(rec.joints().begin(), rec.joints().end(), jn);
        if (it == rec.joints().end()) {
          throw CtlError(kExitAborted, "no telemetry for joint " + jn);
        }
        const auto col = static_cast<std::size_t>(it - rec.joints().begin());
        scenario::JointResult jr;
        jr.joint = jn;
        double sum = 0, sum_steady = 0;
        std::uint64_t n_steady = 0;
        for (const auto& row : rec.rows()) {
          const double tt = static_cast<double>(row.monotonic_ns - start_mono) * 1e-9;
          if (tt < ref_start || tt > ref_end) continue;
          const double e = row.error[col];
          sum += e * e;
          ++jr.samples;
          if (tt >= steady_from) {
            sum_steady += e * e;
            ++n_steady;
          }
          jr.max_abs_error = std::max(jr.max_abs_error, std::abs(e));
          jr.peak_torque = std::max(jr.peak_torque, std::abs(row.effort[col]));
          jr.peak_nn_torque = std::max(jr.peak_nn_torque, std::abs(row.nn_torque[col]));
        }
        jr.rmse = jr.samples ? std::sqrt(sum / static_cast<double>(jr.samples)) : 0.0;
        jr.rmse_steady = n_steady ? std::sqrt(sum_steady / static_cast<double>(n_steady)) : 0.0;
        run.joints.push_back(jr);
      }
      const LossReport loss = rec.loss();
      std::fprintf(stderr, "trocarctl:   %s; %llu telemetry samples, %llu lost on the way\n",
                   run.succeeded ? "succeeded" : final_status.reason_text.c_str(),
                   static_cast<unsigned long long>(loss.received),
                   static_cast<unsigned long long>(loss.lost));
      if (!options.out_dir.empty()) {
        const std::string base = options.out_dir + "/" + run.mode + "-" + run.reference;
        rec.write_csv(base + ".csv");
        if (options.plots) {
          plot_csv(base + ".csv", base + ".png",
                   run.mode + ", " + run.reference + " (smoothed), over DDS");
        }
      }
      results.push_back(std::move(run));
      if (!results.back().succeeded) return results;
    }
  }
  const dds::Reply r = c.command(dds::CommandKind::kDisable);
  if (r.outcome == dds::Outcome::kRejected) {
    std::fprintf(stderr, "trocarctl: disable rejected: %s\n", r.reason_text.c_str());
  }
  return results;
}

}  // namespace trocar::ctl

#include "trocar/ctl/paper.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <thread>

#include "trocar/ctl/arm_session.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/plant/tool_tip.hpp"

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
  std::optional<plant::ToolTip> tip;
  try {
    tip.emplace(options.plant_file.empty() ? plant::laparoscopic_arm_defaults()
                                           : plant::load_plant_config(options.plant_file));
  } catch (const plant::PlantConfigError& e) {
    throw CtlError(kExitUsage, std::string("--plant: ") + e.what());
  }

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
      auto column_of = [&](const std::string& jn) -> std::optional<std::size_t> {
        const auto it = std::find(rec.joints().begin(), rec.joints().end(), jn);
        if (it == rec.joints().end()) return std::nullopt;
        return static_cast<std::size_t>(it - rec.joints().begin());
      };
      for (const auto& jn : spec.joints) {
        const std::optional<std::size_t> col_of = column_of(jn);
        if (!col_of) throw CtlError(kExitAborted, "no telemetry for joint " + jn);
        const std::size_t col = *col_of;
        scenario::JointResult jr;
        jr.joint = jn;
        scenario::JointErrorAccumulator acc;
        for (const auto& row : rec.rows()) {
          const double tt = static_cast<double>(row.monotonic_ns - start_mono) * 1e-9;
          if (tt < ref_start || tt > ref_end) continue;
          const double e = row.error[col];
          const auto source = static_cast<tick::LinkSource>(row.link_source[col]);
          acc.add(e, source, row.desired[col] - row.link_position[col], tt >= steady_from);
          jr.max_abs_error = std::max(jr.max_abs_error, std::abs(e));
          jr.peak_torque = std::max(jr.peak_torque, std::abs(row.effort[col]));
          jr.peak_nn_torque = std::max(jr.peak_nn_torque, std::abs(row.nn_torque[col]));
          if (std::isfinite(row.w3_max[col]))
            jr.max_abs_w3 = std::max(jr.max_abs_w3, row.w3_max[col]);
        }
        acc.finish(jr);
        run.joints.push_back(jr);
      }
      // The tool tip: every joint of the chain the daemon runs (telemetry "joint_<n>" for Table 1
      // joint n) at its link-side angle against its desired one, over the ticks where all of them
      // were known.
      std::vector<std::size_t> tip_cols;
      for (const int n : tip->tracked_joints()) {
        if (const auto col = column_of("joint_" + std::to_string(n))) tip_cols.push_back(*col);
      }
      if (tip_cols.size() == tip->tracked_joints().size()) {
        std::vector<double> q_link(tip_cols.size()), q_desired(tip_cols.size());
        double sum = 0, sum_steady = 0, max_mm = 0;
        std::uint64_t n_all = 0, n_steady = 0;
        for (const auto& row : rec.rows()) {
          const double tt = static_cast<double>(row.monotonic_ns - start_mono) * 1e-9;
          if (tt < ref_start || tt > ref_end) continue;
          bool known = true;
          for (std::size_t i = 0; i < tip_cols.size(); ++i) {
            known = known && row.link_source[tip_cols[i]] != 0;
            q_link[i] = row.link_position[tip_cols[i]];
            q_desired[i] = row.desired[tip_cols[i]];
          }
          if (!known) continue;
          const double mm = tip->distance_mm(q_link, q_desired);
          sum += mm * mm;
          ++n_all;
          if (tt >= steady_from) {
            sum_steady += mm * mm;
            ++n_steady;
          }
          max_mm = std::max(max_mm, mm);
        }
        if (n_all > 0) {
          run.tip_rmse_mm = std::sqrt(sum / static_cast<double>(n_all));
          run.tip_max_mm = max_mm;
        }
        if (n_steady > 0)
          run.tip_rmse_steady_mm = std::sqrt(sum_steady / static_cast<double>(n_steady));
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

#include "report.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>

namespace trocar::bench {
namespace {

std::string fmt(double v, const char* f = "%.6g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// Table 2 of the paper (EMC = RMSE), per reference shape.
const char* paper_value(Strategy s, Shape r) {
  if (s == Strategy::kPd)
    return r == Shape::kSawtooth ? "0.2458" : r == Shape::kSquare ? "0.3349" : "–";
  if (s == Strategy::kAdaptive)
    return r == Shape::kSawtooth ? "0.002101" : r == Shape::kSquare ? "0.00291" : "–";
  return "–";
}

std::string name(const ScenarioResult& r) {
  return std::string(to_string(r.spec.reference.shape)) + "_" +
         to_string(r.spec.reference.variant) + "_" + to_string(r.spec.strategy);
}

}  // namespace

void print_markdown(std::ostream& out, const std::vector<ScenarioResult>& results, double seconds) {
  out << "| reference | variant | strategy | joint | RMSE [rad] | RMSE steady [rad] | max abs e "
         "[rad] | peak abs U [N·m] | link RMSE [rad] | link RMSE steady [rad] | link max abs e "
         "[rad] | tip RMS [mm] | tip RMS steady [mm] | tip max [mm] | NN clamped ticks | "
         "learning held ticks | max abs w3 | K̂ at the end [N·m/rad] | saturated ticks | degraded "
         "ticks "
         "| paper Table 2 |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ScenarioResult& r : results) {
    for (const JointMetrics& m : r.joints) {
      out << "| " << to_string(r.spec.reference.shape) << " | "
          << to_string(r.spec.reference.variant) << " | " << to_string(r.spec.strategy) << " | "
          << m.joint << " | " << fmt(m.rmse) << " | " << fmt(m.rmse_steady) << " | "
          << fmt(m.max_abs_error) << " | " << fmt(m.peak_torque) << " | " << fmt(m.link_rmse)
          << " | " << fmt(m.link_rmse_steady) << " | " << fmt(m.link_max_abs_error) << " | "
          << fmt(r.tip.rmse_mm) << " | " << fmt(r.tip.rmse_steady_mm) << " | " << fmt(r.tip.max_mm)
          << " | " << m.nn_clamped_ticks << " | " << m.learning_held_ticks << " | "
          << fmt(m.max_abs_w3) << " | " << fmt(m.final_stiffness) << " | " << r.saturated_ticks
          << " | " << r.faults << " | " << paper_value(r.spec.strategy, r.spec.reference.shape)
          << " |\n";
    }
  }
  // The claim of the paper: adaptive vs PD, steady state on smoothed references.
  std::map<std::string, double> steady;
  for (const ScenarioResult& r : results) {
    double s = 0.0;
    for (const JointMetrics& m : r.joints) s += m.rmse_steady * m.rmse_steady;
    steady[name(r)] = std::sqrt(s / static_cast<double>(std::max<std::size_t>(1, r.joints.size())));
  }
  out << "\n| reference | variant | pd steady RMSE | adaptive steady RMSE | pd / adaptive | paper "
         "pd / adaptive |\n"
      << "|---|---|---|---|---|---|\n";
  for (const ScenarioResult& r : results) {
    if (r.spec.strategy != Strategy::kPd) continue;
    const std::string base = std::string(to_string(r.spec.reference.shape)) + "_" +
                             to_string(r.spec.reference.variant) + "_";
    const auto a = steady.find(base + "adaptive");
    if (a == steady.end()) continue;
    const double pd = steady[base + "pd"];
    const char* paper = r.spec.reference.shape == Shape::kSawtooth ? "0.2458 / 0.002101 = 117"
                        : r.spec.reference.shape == Shape::kSquare ? "0.3349 / 0.00291 = 115"
                                                                   : "–";
    out << "| " << to_string(r.spec.reference.shape) << " | " << to_string(r.spec.reference.variant)
        << " | " << fmt(pd) << " | " << fmt(a->second) << " | " << fmt(pd / a->second, "%.1f")
        << " | " << paper << " |\n";
  }
  // Run lengths per strategy (the adaptive one learns for longer) and the reference timing.
  std::map<std::string, double> lengths;
  for (const ScenarioResult& r : results) lengths[to_string(r.spec.strategy)] = r.spec.duration;
  out << "\nSteady = last two periods. RMSE and max abs e: motor side (the fed-back angle); link: "
         "the instrument side of the transmission; tip: the end frame (instrument tip) of the "
         "whole Table 1 chain at the link-side angles against the chain at the desired angles, "
         "one figure per scenario (both joints' rows). Joint values combined as RMS in the "
         "summary. Run length:";
  bool first = true;
  for (const auto& [strategy, length] : lengths) {
    out << (first ? " " : ", ") << strategy << " " << fmt(length) << " s";
    first = false;
  }
  if (!results.empty()) {
    out << "; smoothed-reference derivative timing: "
        << to_string(results.front().spec.reference.timing);
  }
  out << ". Run time: " << fmt(seconds, "%.2f") << " s for " << results.size() << " scenarios.\n";
}

void print_json(std::ostream& out, const std::vector<ScenarioResult>& results) {
  out << "[";
  bool first = true;
  for (const ScenarioResult& r : results) {
    for (const JointMetrics& m : r.joints) {
      out << (first ? "\n" : ",\n") << "  {\"reference\": \"" << to_string(r.spec.reference.shape)
          << "\", \"variant\": \"" << to_string(r.spec.reference.variant) << "\", \"strategy\": \""
          << to_string(r.spec.strategy) << "\", \"joint\": " << m.joint
          << ", \"rmse_rad\": " << fmt(m.rmse, "%.9g")
          << ", \"rmse_steady_rad\": " << fmt(m.rmse_steady, "%.9g")
          << ", \"max_abs_error_rad\": " << fmt(m.max_abs_error, "%.9g")
          << ", \"peak_torque_nm\": " << fmt(m.peak_torque, "%.9g")
          << ", \"link_rmse_rad\": " << fmt(m.link_rmse, "%.9g")
          << ", \"link_rmse_steady_rad\": " << fmt(m.link_rmse_steady, "%.9g")
          << ", \"link_max_abs_error_rad\": " << fmt(m.link_max_abs_error, "%.9g")
          << ", \"tip_rmse_mm\": " << fmt(r.tip.rmse_mm, "%.9g")
          << ", \"tip_rmse_steady_mm\": " << fmt(r.tip.rmse_steady_mm, "%.9g")
          << ", \"tip_max_mm\": " << fmt(r.tip.max_mm, "%.9g")
          << ", \"nn_clamped_ticks\": " << m.nn_clamped_ticks
          << ", \"learning_held_ticks\": " << m.learning_held_ticks
          << ", \"max_abs_w3\": " << fmt(m.max_abs_w3, "%.9g")
          << ", \"final_stiffness\": " << fmt(m.final_stiffness, "%.9g")
          << ", \"saturated_ticks\": " << r.saturated_ticks << ", \"degraded_ticks\": " << r.faults
          << ", \"duration_s\": " << fmt(r.spec.duration)
          << ", \"measured_from_s\": " << fmt(r.measured_from, "%.9g") << "}";
      first = false;
    }
  }
  out << "\n]\n";
}

bool write_plots(const std::string& dir, const std::vector<ScenarioResult>& results,
                 std::ostream& log) {
  std::filesystem::create_directories(dir);
  const std::string script = dir + "/figures.gp";
  std::ofstream gp(script);
  gp << "set terminal pngcairo size 1400,1300 font ',10' noenhanced\nset datafile separator "
        "','\nset grid\n";
  for (const ScenarioResult& r : results) {
    const std::string n = name(r);
    std::ofstream csv(dir + "/" + n + ".csv");
    csv << "t,ref10,motor10,link10,u10,ref11,motor11,link11,u11,tip_error_mm\n";
    for (const TraceRow& row : r.trace) {
      csv << row.t << "," << row.ref[0] << "," << row.motor[0] << "," << row.link[0] << ","
          << row.torque[0] << "," << row.ref[1] << "," << row.motor[1] << "," << row.link[1] << ","
          << row.torque[1] << "," << row.tip_error_mm << "\n";
    }
    // One PNG per scenario with the four figures of the paper for it: tracking of links 10 and
    // 11 (Figures 8–11 for PD, 16–19 for adaptive) and their errors (12–15, 20–23).
    gp << "set output '" << dir << "/" << n << ".png'\nset multiplot layout 3,2 title '"
       << to_string(r.spec.strategy) << " — " << to_string(r.spec.reference.shape) << " ("
       << to_string(r.spec.reference.variant) << ")'\nset xlabel 't [s]'\n";
    for (int j = 0; j < 2; ++j) {
      const int c = 2 + 4 * j;  // ref column
      gp << "set ylabel 'angle [rad]'\nset title 'Tracking of link " << 10 + j << "'\n"
         << "plot '" << dir << "/" << n << ".csv' every ::1 using 1:" << c
         << " w l lw 2 t 'reference', '' every ::1 using 1:" << c + 1
         << " w l t 'motor side (feedback)', '' every ::1 using 1:" << c + 2
         << " w l dt 2 t 'link side'\n";
    }
    for (int j = 0; j < 2; ++j) {
      const int c = 2 + 4 * j;
      gp << "set ylabel 'error [rad]'\nset title 'Error of link " << 10 + j << "'\n"
         << "plot '" << dir << "/" << n << ".csv' every ::1 using 1:($" << c << "-$" << c + 1
         << ") w l t 'e motor side', '' every ::1 using 1:($" << c << "-$" << c + 2
         << ") w l dt 2 t 'e link side'\n";
    }
    gp << "set ylabel 'tip error [mm]'\nset title 'Instrument tip error (link-side angles, "
          "whole chain)'\nplot '"
       << dir << "/" << n << ".csv' every ::1 using 1:10 w l t '|tip − desired tip|'\n";
    gp << "unset multiplot\n";
  }
  gp.close();
  const std::string cmd = "gnuplot '" + script + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    log << "trocar-bench: gnuplot failed (exit " << rc << ") on " << script << "\n";
    return false;
  }
  return true;
}

}  // namespace trocar::bench

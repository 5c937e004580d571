#include "trocar/runtime/loop_config.hpp"

#include <array>

#include "trocar/base/config_error.hpp"
#include "trocar/base/enum_table.hpp"

namespace trocar::runtime {

namespace {

constexpr std::array<base::EnumName<ReferenceTiming>, 2> kReferenceTimingNames{{
    {ReferenceTiming::kSampled, "sampled"},
    {ReferenceTiming::kInstant, "instant"},
}};

}  // namespace

const char* to_string(ReferenceTiming timing) noexcept {
  return base::enum_name(kReferenceTimingNames, timing, "instant");
}

bool parse(const std::string& text, ReferenceTiming& out) noexcept {
  return base::enum_parse(kReferenceTimingNames, text, out);
}

std::vector<std::string> LoopConfig::joint_names() const {
  std::vector<std::string> names;
  for (const auto& j : controller.joints) names.push_back(j.name);
  return names;
}

void validate(const LoopConfig& c) {
  if (!(c.period_s >= 250e-6 && c.period_s <= 10e-3)) {
    throw base::ConfigError("period_s: " + base::format_value(c.period_s) +
                            " must be in [0.00025, 0.01] s");
  }
  if (c.telemetry_decimation < 1) {
    throw base::ConfigError("telemetry_decimation: 0 must be >= 1");
  }
  // Upper bounds keep the preallocation possible: a config is refused here with its key, never
  // by bad_alloc at start.
  if (c.telemetry_ring < 16 || c.telemetry_ring > 65536 ||
      (c.telemetry_ring & (c.telemetry_ring - 1)) != 0) {
    throw base::ConfigError("telemetry_ring: " + std::to_string(c.telemetry_ring) +
                            " must be a power of two in [16, 65536]");
  }
  if (!(c.stats_window_s >= 0.001 && c.stats_window_s <= 10.0)) {
    throw base::ConfigError("stats_window_s: " + base::format_value(c.stats_window_s) +
                            " must be in [0.001, 10] s");
  }
  {
    constexpr double kMaxPlanBytes = 256.0 * 1024 * 1024;
    // Per plan and joint: a knot (3 doubles) and a segment (7 doubles) per point.
    const double bytes = static_cast<double>(c.trajectory.max_points) *
                         static_cast<double>(c.trajectory.submission_slots) *
                         static_cast<double>(c.controller.joints.size()) * 10.0 * sizeof(double);
    if (bytes > kMaxPlanBytes) {
      throw base::ConfigError("trajectory: max_points " + std::to_string(c.trajectory.max_points) +
                              " × submission_slots " +
                              std::to_string(c.trajectory.submission_slots) + " × " +
                              std::to_string(c.controller.joints.size()) + " joints needs " +
                              std::to_string(static_cast<long long>(bytes / (1024 * 1024))) +
                              " MiB of trajectory storage, at most 256 MiB");
    }
  }
  rt::validate(c.rt, "rt");
  control::validate(c.controller, "");
  trajectory::validate(c.trajectory, "trajectory");
  stream::validate(c.stream, c.period_s, c.trajectory, "stream");
  safety::validate(c.safety, "safety");
}

}  // namespace trocar::runtime

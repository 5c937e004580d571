#include "trocar/control/config.hpp"

#include <array>
#include <cmath>
#include <set>
#include <sstream>

#include "trocar/base/enum_table.hpp"

namespace trocar::control {
namespace {

constexpr std::array<base::EnumName<ControlMode>, 3> kControlModeNames{{
    {ControlMode::kPd, "pd"},
    {ControlMode::kAdaptive, "adaptive"},
    {ControlMode::kComputedTorque, "computed_torque"},
}};

constexpr std::array<base::EnumName<NetworkInputs>, 2> kNetworkInputsNames{{
    {NetworkInputs::kDesired, "desired"},
    {NetworkInputs::kMeasured, "measured"},
}};

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& why) {
  throw base::ConfigError(key + ": " + value + " " + why);
}

void require_positive(const std::string& key, double v) {
  if (!std::isfinite(v) || v <= 0.0)
    fail(key, base::format_value(v), "must be a finite number > 0");
}

void require_non_negative(const std::string& key, double v) {
  if (!std::isfinite(v) || v < 0.0)
    fail(key, base::format_value(v), "must be a finite number >= 0");
}

}  // namespace

int input_count(const DrnnConfig& config) noexcept { return config.bias_input ? 4 : 3; }

void validate(const DrnnConfig& c, const std::string& path) {
  if (c.hidden < 1 || c.hidden > 256) {
    fail(path + ".hidden", std::to_string(c.hidden), "must be in [1, 256]");
  }
  require_positive(path + ".position_scale", c.position_scale);
  require_positive(path + ".velocity_scale", c.velocity_scale);
  require_positive(path + ".acceleration_scale", c.acceleration_scale);
  require_positive(path + ".acceleration_filter_hz", c.acceleration_filter_hz);
  require_non_negative(path + ".delta1", c.delta1);
  require_non_negative(path + ".delta2", c.delta2);
  require_non_negative(path + ".delta3", c.delta3);
  // Theorem 1, eq 38: with 0 < H_j < 1, ‖∂O/∂ω(3)‖² < h, so Lemma 1 needs δ3 < 2/h. The bound is
  // tight (learning diverges right above it), so it is enforced here, not clipped.
  const double bound3 = 2.0 / c.hidden;
  if (c.delta3 >= bound3) {
    fail(path + ".delta3", base::format_value(c.delta3),
         "must be < 2/h = " + base::format_value(bound3) + " (h = " + std::to_string(c.hidden) +
             ", Theorem 1 eq 38)");
  }
  if (!std::isfinite(c.rate_safety) || c.rate_safety <= 0.0 || c.rate_safety >= 1.0) {
    fail(path + ".rate_safety", base::format_value(c.rate_safety), "must be in (0, 1)");
  }
  require_positive(path + ".output_limit", c.output_limit);
  require_non_negative(path + ".output_weight_limit", c.output_weight_limit);
  if (c.output_weight_limit > 0.0 && c.output_weight_limit < c.init_output_weight) {
    fail(path + ".output_weight_limit", base::format_value(c.output_weight_limit),
         "must be 0 (off) or >= init_output_weight = " + base::format_value(c.init_output_weight));
  }
  require_non_negative(path + ".init_input_weight", c.init_input_weight);
  require_non_negative(path + ".init_feedback_weight", c.init_feedback_weight);
  // Theorem 1 assumes 0 < |ω(3)_j| < 1.
  if (!std::isfinite(c.init_output_weight) || c.init_output_weight < 0.0 ||
      c.init_output_weight >= 1.0) {
    fail(path + ".init_output_weight", base::format_value(c.init_output_weight),
         "must be in [0, 1) (Theorem 1 assumes |w3| < 1)");
  }
}

void validate(const ControllerConfig& c, const std::string& path) {
  // An empty path names the keys from the document root ("joints[1].kp").
  const std::string prefix = path.empty() ? "" : path + ".";
  if (!std::isfinite(c.period_s) || c.period_s < 100e-6 || c.period_s > 0.1) {
    fail(prefix + "period_s", base::format_value(c.period_s), "must be in [0.0001, 0.1] s");
  }
  if (c.joints.empty()) fail(prefix + "joints", "[]", "must list at least one joint");
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.joints.size(); ++i) {
    const auto& j = c.joints[i];
    const std::string jp = prefix + "joints[" + std::to_string(i) + "]";
    if (j.name.empty()) fail(jp + ".name", "\"\"", "must not be empty");
    if (!names.insert(j.name).second) fail(jp + ".name", "\"" + j.name + "\"", "is a duplicate");
    require_positive(jp + ".kp", j.kp);
    require_positive(jp + ".kd", j.kd);
    require_positive(jp + ".kw", j.kw);
    require_positive(jp + ".kv", j.kv);
    validate(j.drnn, jp + ".drnn");
    require_non_negative(jp + ".torque_limit", j.torque_limit);
    if (j.transmission.flexible) {
      require_positive(jp + ".transmission.stiffness", j.transmission.stiffness);
      require_non_negative(jp + ".transmission.damping", j.transmission.damping);
      const double g = j.transmission.compliance_rate;
      if (!std::isfinite(g) || g < 0.0 || g >= 1.0) {
        fail(jp + ".transmission.compliance_rate", base::format_value(g), "must be in [0, 1)");
      }
    }
  }
}

const char* to_string(ControlMode mode) noexcept {
  return base::enum_name(kControlModeNames, mode, "invalid");
}

const char* to_string(NetworkInputs inputs) noexcept {
  return base::enum_name(kNetworkInputsNames, inputs, "invalid");
}

bool parse(const std::string& text, ControlMode& out) noexcept {
  return base::enum_parse(kControlModeNames, text, out);
}

bool parse(const std::string& text, NetworkInputs& out) noexcept {
  return base::enum_parse(kNetworkInputsNames, text, out);
}

}  // namespace trocar::control

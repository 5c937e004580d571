#include "trocar/stream/stream.hpp"

#include <cmath>
#include <sstream>

#include "trocar/base/joint_checks.hpp"
#include "trocar/rt/spsc_ring.hpp"

namespace trocar::stream {

const char* to_string(StreamKind kind) noexcept {
  switch (kind) {
    case StreamKind::kServo:
      return "servo";
    case StreamKind::kInterpolate:
      return "interpolate";
  }
  return "invalid";
}

const char* to_string(StreamReason reason) noexcept {
  switch (reason) {
    case StreamReason::kNone:
      return "none";
    case StreamReason::kNotOwner:
      return "not_owner";
    case StreamReason::kStale:
      return "stale";
    case StreamReason::kOutOfSequence:
      return "out_of_sequence";
    case StreamReason::kVelocityStep:
      return "velocity_step";
    case StreamReason::kAccelerationStep:
      return "acceleration_step";
    case StreamReason::kCapture:
      return "capture";
    case StreamReason::kWrongJoints:
      return "wrong_joints";
    case StreamReason::kNotEnabled:
      return "not_enabled";
    case StreamReason::kPreempted:
      return "preempted";
    case StreamReason::kDeadline:
      return "deadline";
    case StreamReason::kQueueFull:
      return "queue_full";
    case StreamReason::kHeld:
      return "held";
    case StreamReason::kStreamEnded:
      return "stream_ended";
    case StreamReason::kReplaced:
      return "replaced";
    case StreamReason::kVelocityCapture:
      return "velocity_capture";
  }
  return "invalid";
}

void validate(const StreamConfig& config, double period_s,
              const trajectory::TrajectoryLimits& limits, const std::string& path) {
  using base::fail_config;
  using base::format_value;
  base::require_positive(path + ".deadline_s", config.deadline_s);
  if (config.deadline_s < 2.0 * period_s || config.deadline_s > 1.0) {
    fail_config(path + ".deadline_s", format_value(config.deadline_s),
                "must be in [2 · period_s, 1] = [" + format_value(2.0 * period_s) + ", 1]");
  }
  base::require_positive(path + ".max_age_s", config.max_age_s);
  base::require_non_negative(path + ".max_lead_s", config.max_lead_s);
  base::require_positive(path + ".capture_tolerance", config.capture_tolerance);
  (void)limits;  // the capture tolerance is capped per joint at one tick's step (follower)
  if (!(config.interpolate_delay_s >= period_s && config.interpolate_delay_s <= 0.1)) {
    fail_config(path + ".interpolate_delay_s", format_value(config.interpolate_delay_s),
                "must be in [period_s, 0.1] = [" + format_value(period_s) + ", 0.1]");
  }
  base::require_positive(path + ".interpolate_bandwidth_hz", config.interpolate_bandwidth_hz);
  if (config.interpolate_bandwidth_hz > 200.0) {
    fail_config(path + ".interpolate_bandwidth_hz", format_value(config.interpolate_bandwidth_hz),
                "must be ≤ 200");
  }
  if (!rt::is_power_of_two(config.ring) || config.ring < 4) {
    fail_config(path + ".ring", std::to_string(config.ring), "must be a power of two ≥ 4");
  }
}

}  // namespace trocar::stream

#include "trocar/testing/stall_hold_client.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "trocar/base/clock.hpp"
#include "trocar/hal/joint_bus.hpp"

namespace trocar::testing {

void StallHoldClient::install(runtime::Service& service) {
  service.loop().set_fault_injector(&faults_);
  service.add_client(this);
}

std::string StallHoldClient::summary(double tolerance) const {
  char line[320];
  std::snprintf(line, sizeof line,
                "gap %.1f ms; overruns %llu -> %llu; max drift %.2e rad (joint %d, tolerance "
                "%.2e); state after: %s %s",
                static_cast<double>(max_gap_ns) * 1e-6,
                static_cast<unsigned long long>(overruns_before),
                static_cast<unsigned long long>(overruns_after), max_drift, drift_joint, tolerance,
                safety::to_string(state_after), fault_text.c_str());
  return line;
}

void StallHoldClient::on_start(runtime::ControlLoop& /*loop*/) {
  deadline_ns_ = base::monotonic_ns() + 30'000'000'000;
}

bool StallHoldClient::poll(runtime::ControlLoop& loop) {
  const std::int64_t now = base::monotonic_ns();
  if (now > deadline_ns_) {
    error = std::string("timed out in state ") + safety::to_string(loop.status().state) +
            " (enabled " + std::to_string(enabled_ticks_) + " ticks, stall armed at tick " +
            std::to_string(stall_tick) + ")";
    return false;
  }
  const runtime::StatusSnapshot& s = loop.status();
  if (stall_tick == 0) {
    // Enable once the drives have been steady for 50 ticks; again every 100 ms until enabled
    // (an enable refused while the first feedback settles).
    if (s.state == safety::State::kDisabled && steady_ticks_ >= 50 &&
        now - last_enable_ns_ > 100'000'000) {
      loop.send_command(safety::Command::kEnable);
      last_enable_ns_ = now;
    }
    if (enabled_ticks_ >= hold_ticks_) {
      overruns_before = s.overruns;
      stall_tick = loop.ticks();
      faults_.stall_once(stall_ms_);
    }
    return true;
  }
  if (last_tick_ < stall_tick + watch_ticks_) return true;
  overruns_after = s.overruns;
  state_after = s.state;
  if (s.state == safety::State::kFault) fault_text = loop.describe(s.fault);
  return false;
}

void StallHoldClient::on_telemetry(const runtime::TelemetryRecord& r) {
  if (stall_tick == 0 || r.tick <= stall_tick) {
    bool steady = r.joint_count > 0;
    bool enabled = r.joint_count > 0 && r.state == safety::State::kEnabled;
    held.assign(r.joint_count, 0.0);
    for (std::uint32_t j = 0; j < r.joint_count; ++j) {
      const hal::DriveState d = r.joints[j].drive_state;
      steady = steady && d != hal::DriveState::kUnknown && d != hal::DriveState::kFault;
      enabled = enabled && d == hal::DriveState::kEnabled;
      held[j] = r.joints[j].position;
    }
    steady_ticks_ = steady ? steady_ticks_ + 1 : 0;
    enabled_ticks_ = enabled ? enabled_ticks_ + 1 : 0;
  } else {
    if (last_time_ns_ != 0) max_gap_ns = std::max(max_gap_ns, r.time_ns - last_time_ns_);
    for (std::uint32_t j = 0; j < r.joint_count && j < held.size(); ++j) {
      const double drift = std::abs(r.joints[j].position - held[j]);
      if (drift > max_drift) {
        max_drift = drift;
        drift_joint = static_cast<int>(j);
      }
    }
  }
  last_tick_ = r.tick;
  last_time_ns_ = r.time_ns;
}

}  // namespace trocar::testing

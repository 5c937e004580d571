#pragma once
/// @file
/// A holding arm across a stall of the control loop: the service client behind the stall-hold
/// cases on the sim backend (tests/faults) and over CAN (tests/hil).

#include <cstdint>
#include <string>
#include <vector>

#include "trocar/runtime/control_loop.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/safety/supervisor.hpp"
#include "trocar/testing/loop_faults.hpp"

namespace trocar::testing {

/// Enables the arm once every drive reports a steady state, holds for `hold_ticks` ticks with
/// every drive enabled, then makes the RT thread sleep once for `stall_ms` (its own LoopFaults)
/// and watches `watch_ticks` more ticks. It measures how far each joint moved from where it held
/// just before the stall, whatever the arm did meanwhile (rode through, or was stopped by its
/// drives and the supervisor).
class StallHoldClient final : public runtime::ServiceClient {
 public:
  StallHoldClient(std::int64_t stall_ms, std::uint64_t hold_ticks, std::uint64_t watch_ticks)
      : stall_ms_(stall_ms), hold_ticks_(hold_ticks), watch_ticks_(watch_ticks) {}
  StallHoldClient(const StallHoldClient&) = delete;
  StallHoldClient& operator=(const StallHoldClient&) = delete;

  /// Installs this client and its fault injector on `service` (before Service::run; both must
  /// outlive the run).
  void install(runtime::Service& service);
  /// The figures in one line, the drift against `tolerance` [rad].
  [[nodiscard]] std::string summary(double tolerance) const;

  void on_start(runtime::ControlLoop& loop) override;
  bool poll(runtime::ControlLoop& loop) override;
  void on_telemetry(const runtime::TelemetryRecord& r) override;

  std::string error;             ///< empty unless the case could not run (timed out)
  std::uint64_t stall_tick = 0;  ///< the tick count when the stall was armed
  std::int64_t max_gap_ns = 0;   ///< longest time between consecutive ticks after the arming
  double max_drift = 0.0;        ///< largest |position - held| of any joint after the arming
  int drift_joint = -1;          ///< the joint of max_drift
  std::vector<double> held;      ///< each joint's position in the last record before arming
  std::uint64_t overruns_before = 0;
  std::uint64_t overruns_after = 0;
  safety::State state_after = safety::State::kDisabled;
  std::string fault_text;  ///< the latched fault after the stall, empty if none

 private:
  LoopFaults faults_;
  std::int64_t stall_ms_;
  std::uint64_t hold_ticks_;
  std::uint64_t watch_ticks_;
  std::uint64_t enabled_ticks_ = 0;
  std::uint64_t steady_ticks_ = 0;
  std::uint64_t last_tick_ = 0;
  std::int64_t last_time_ns_ = 0;
  std::int64_t last_enable_ns_ = 0;
  std::int64_t deadline_ns_ = 0;
};

}  // namespace trocar::testing

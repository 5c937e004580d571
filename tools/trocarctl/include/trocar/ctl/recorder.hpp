#pragma once
/// @file
/// Telemetry recording (`trocarctl record`, the paper run, the benchmark): every JointTelemetry
/// sample taken into rows, written as CSV (one row per tick, with a header), and plotted with
/// gnuplot.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "trocar/ctl/client.hpp"

namespace trocar::ctl {

/// One tick of one arm.
struct TelemetryRow {
  std::uint64_t tick = 0;
  std::int64_t stamp_ns = 0;      ///< CLOCK_REALTIME of the tick
  std::int64_t monotonic_ns = 0;  ///< the daemon's CLOCK_MONOTONIC of the tick
  std::int64_t received_ns = 0;   ///< CLOCK_REALTIME when taken here
  std::vector<double> desired, position, error, velocity, effort, pd_torque, nn_torque;
  /// Link side (the instrument) where link_source[j] ≠ 0 (1 measured, 2 estimated: the IDL's
  /// JointTelemetry.link_source); NaN where unknown, and for a daemon that does not send it.
  std::vector<double> link_position;
  std::vector<std::uint8_t> link_source;
  std::vector<double> w3_max;  ///< max |ω(3)| of the joint's network (NaN if not sent)
  /// The stream sample (servo_jp / interpolate_jp) this tick followed: its sequence number, 0
  /// when none drove the arm (and from a daemon that does not send it).
  std::uint64_t stream_sequence_number = 0;
};

/// Ticks expected, received and missing between the first and last received tick.
struct LossReport {
  std::uint64_t received = 0;
  std::uint64_t expected = 0;
  std::uint64_t lost = 0;
  std::uint64_t step = 1;  ///< tick step of the stream (its decimation).
  /// The missing ticks as closed ranges [first, last], in tick order.
  std::vector<std::pair<std::uint64_t, std::uint64_t>> gaps;
};

/// "1203-1210, 1500" for the first `max_ranges` gaps ("" when none), "..." after them.
[[nodiscard]] std::string format_gaps(const LossReport& loss, std::size_t max_ranges = 8);

class Recorder {
 public:
  /// Subscribes (best-effort stream, or the daemon's optional reliable one).
  explicit Recorder(Client& client, bool reliable = false);

  /// Takes every sample available. @return rows added.
  std::size_t poll();
  /// Polls until `seconds` passed (or forever while `stop` is false when seconds ≤ 0).
  void record_for(double seconds);

  [[nodiscard]] const std::vector<TelemetryRow>& rows() const noexcept { return rows_; }
  [[nodiscard]] const std::vector<std::string>& joints() const noexcept { return joints_; }
  void clear() { rows_.clear(); }
  /// Requested deadline misses (the daemon went silent) since construction.
  [[nodiscard]] std::uint64_t deadline_missed();

  /// Columns: tick,time_s,stamp_ns,monotonic_ns, then per joint <joint>.desired, .position,
  /// .error, .velocity, .effort, .pd_torque, .nn_torque, .link_position (nan where unknown),
  /// .link_source (0 none, 1 measured, 2 estimated), .w3_max.
  /// @throws CtlError(kExitUsage) if the file cannot be written.
  void write_csv(const std::string& path) const;
  [[nodiscard]] LossReport loss() const;

 private:
  Client& client_;
  bool reliable_;
  std::vector<std::string> joints_;
  std::vector<TelemetryRow> rows_;
  std::uint64_t deadline_missed_ = 0;
};

/// Plots a recorded CSV to a PNG with gnuplot: per joint the tracking (desired, motor side, and
/// the link side where the CSV has it) and the errors, motor side θd − θm beside link side
/// θd − θl.
/// @throws CtlError(kExitUsage) on a malformed CSV, CtlError(kExitError) if gnuplot fails.
void plot_csv(const std::string& csv_path, const std::string& png_path,
              const std::string& title = {});

}  // namespace trocar::ctl

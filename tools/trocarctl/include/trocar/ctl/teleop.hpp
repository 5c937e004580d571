#pragma once
/// @file
/// A test console over DDS (`trocarctl servo`, `trocar-dds-bench --teleop`): streams a hand's
/// motion as servo_jp or interpolate_jp on a planned schedule, records every tick's telemetry and
/// the daemon's StreamStatus, and judges the run: what the daemon accepted, the latency from a
/// sample's write to the first tick that followed it, how closely the instrument (the link side
/// of the flexible joints) tracked the hand once the stated delay is removed, the largest step of
/// θd between ticks, and how long after the last sample the arm began to hold.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "trocar/ctl/client.hpp"
#include "trocar/ctl/hand.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/ctl/stream_schedule.hpp"

namespace trocar::ctl {

enum class StreamKind { kServo, kInterpolate };
[[nodiscard]] const char* to_string(StreamKind kind) noexcept;

struct ServoOptions {
  StreamKind kind = StreamKind::kServo;
  ScheduleConfig schedule;
  /// Empty: "console-<host>-<pid>".
  std::string console_id;
  /// The first sample's sequence number (the plan's k-th sample gets first_sequence + k − 1).
  /// The daemon wants a console's numbers increasing across its streams too, so 0 (the default)
  /// takes microseconds since the epoch: a later run under the same console id starts above an
  /// earlier one's last number (a stream of ≤ 1 MHz never numbers faster than that clock).
  std::uint64_t first_sequence = 0;
  /// Enable a disabled arm first.
  bool enable = false;
  /// Send the hand's velocity (the daemon's θ̇d and extrapolation); false: positions only (the
  /// daemon differences them).
  bool send_velocity = true;
  /// Record from the reliable telemetry stream (trocard --dds-reliable-telemetry); without it
  /// the best-effort stream (said in the result).
  bool reliable_telemetry = true;
  /// Ticks within this long after the clutch are not part of the tracking RMS [s].
  double settle_s = 0.2;
  /// The delay fit searches [−max_lead_s, max_delay_s] (a negative delay: the link leads the
  /// hand).
  double max_delay_s = 0.05;
  double max_lead_s = 0.005;
  /// Recorded after the last sample [s] (≥ the stream deadline, to see the hold).
  double after_s = 0.3;
  /// Also write the recording here (trocarctl record's CSV); empty: not written.
  std::string csv;
};

/// The daemon's StreamStatus counters (a difference of two statuses for one run).
struct StreamCounts {
  std::uint64_t received = 0, accepted = 0, refused = 0, skipped = 0;
  std::uint64_t streams_started = 0, streams_ended = 0, deadline_holds = 0;
};

/// The latest StreamStatus, as plain values.
struct StreamStatusInfo {
  std::int64_t stamp_ns = 0;
  int state = 0;  ///< StreamState: 0 idle, 1 servo, 2 interpolate
  std::string owner;
  std::int64_t interpolate_delay_ns = 0;
  StreamCounts counts;
  std::string last_console;
  std::uint64_t last_sequence_number = 0;
  unsigned reason_code = 0;
  std::string reason_text;
};

/// One sample as written.
struct SentSample {
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;    ///< its sampling instant (CLOCK_REALTIME), as sent
  std::int64_t written_ns = 0;  ///< CLOCK_REALTIME right after the write returned
};

/// What the telemetry says about a stream (analyze_stream).
struct StreamAnalysis {
  std::size_t ticks = 0;         ///< rows analysed
  std::size_t stream_ticks = 0;  ///< of them, ticks that followed a sample of this stream
  /// Write → first tick that followed the sample (tick stamp − write), per sample that had one.
  std::vector<double> latency_us;
  std::size_t unused = 0;  ///< written samples no tick followed (superseded before a tick)
  /// The link-side joints judged (link_source ≠ 0) and their RMS at the fitted delay.
  std::vector<std::string> link_joints;
  std::vector<double> link_rms_joint;
  std::size_t rms_ticks = 0;
  double stated_delay_s = 0;
  double rms_at_stated = 0;  ///< [rad], all link joints together
  double fitted_delay_s = 0;
  double rms_at_fitted = 0;
  /// The largest |θd[k] − θd[k−1]| over consecutive ticks of the recording.
  double max_step = 0;
  std::string max_step_joint;
  std::uint64_t max_step_tick = 0;
  /// The largest step within kTransitionTicks of the stream's first tick (the clutch) and of the
  /// hold (the stop): where a bumpless transfer is judged.
  double max_step_start = 0;
  double max_step_stop = 0;
  /// The last sample's write → the first tick that followed no sample, when that tick and the
  /// one before it were both recorded.
  std::optional<double> hold_s;
  std::uint64_t hold_tick = 0;
  /// Ticks from the first tick that followed the last followed sample to the hold: the daemon's
  /// side of the hold in control cycles (it had that sample by then), free of the transport.
  std::uint64_t hold_ticks_after_use = 0;
};

/// Ticks on either side of the stream's start and of its hold that StreamAnalysis's
/// max_step_start / max_step_stop look at.
inline constexpr std::uint64_t kTransitionTicks = 50;

/// Judges a recording (`rows` of `joints`, in tick order) of a stream from the clutch at
/// `clutch_ns` (CLOCK_REALTIME, source time 0): the link side against source(t − delay).
/// Pure (no DDS), so that it is tested on made-up telemetry.
[[nodiscard]] StreamAnalysis analyze_stream(
    const std::vector<TelemetryRow>& rows, const std::vector<std::string>& joints,
    const std::vector<std::string>& source_joints, const MotionSource& source,
    const std::vector<SentSample>& sent, std::int64_t clutch_ns, double stated_delay_s,
    double settle_s, double max_delay_s, double max_lead_s = 0.005);

struct ServoResult {
  StreamKind kind = StreamKind::kServo;
  ServoOptions options;
  std::string console_id;
  std::size_t planned = 0, written = 0, dropped = 0, write_failures = 0;
  std::uint64_t first_sequence = 0;  ///< the number of the plan's first sample
  /// How late each write returned against its planned instant [us]: the console's own jitter
  /// (a loaded machine's), on top of the planned one.
  std::vector<double> write_late_us;
  double period_s = 0.001;  ///< the daemon's control period
  bool reliable_telemetry = false;
  LossReport telemetry_loss;
  std::optional<StreamStatusInfo> status;  ///< the last one seen
  StreamCounts counts;                     ///< during the run (last − the one before)
  StreamAnalysis analysis;
};

/// Makes the hand once the arm's joints and setpoint are known (the clutch).
using SourceFactory = std::function<std::unique_ptr<MotionSource>(
    const std::vector<std::string>& joints, const std::vector<double>& origin)>;

/// Runs one stream. @throws CtlError: kExitNoDaemon (no daemon, no stream reader, no setpoint),
/// kExitAborted (the arm not enabled / not at rest), kExitUsage (bad options).
[[nodiscard]] ServoResult run_servo(Client& client, const ServoOptions& options,
                                    const SourceFactory& make_source);

/// The result as text, one figure per line (parsed by the integration test: keep the words).
[[nodiscard]] std::string format_servo_result(const ServoResult& result);

/// p-quantile (0..1) of `v` (nearest rank); 0 when empty.
[[nodiscard]] double quantile(std::vector<double> v, double p);

}  // namespace trocar::ctl

#pragma once
/// @file
/// The DDS client side of trocar, shared by trocarctl and trocar-dds-bench: one participant on
/// the project's loopback config (unless told otherwise), the arm id as partition, commands with
/// their replies, trajectories with their statuses, the arm status and the telemetry stream.
/// Single-threaded; every wait is bounded.

#include <time.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/liveliness_keeper.hpp"
#include "trocar/dds/participant.hpp"

namespace trocar::ctl {

/// trocarctl's exit codes.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;     ///< an internal or DDS error.
inline constexpr int kExitUsage = 2;     ///< bad options or input files.
inline constexpr int kExitNoDaemon = 3;  ///< no daemon answered within the timeout.
inline constexpr int kExitRejected = 4;  ///< the daemon refused (reason printed).
inline constexpr int kExitAborted = 5;   ///< accepted, then ended without success.

/// A failure with the exit code it maps to.
class CtlError : public std::runtime_error {
 public:
  CtlError(int code, const std::string& what) : std::runtime_error(what), code_(code) {}
  [[nodiscard]] int code() const noexcept { return code_; }

 private:
  int code_;
};

struct ClientOptions {
  std::string arm = "arm0";
  double timeout_s = 5.0;
  int domain = 0;
  /// Cyclone config (file, URI or inline XML); empty: the built-in loopback config.
  std::string config;
  /// Liveliness lease offered by the trajectory/command writers (≤ the daemon's client_lease_s).
  double lease_s = 0.25;
  /// Deadline requested on the telemetry stream (≥ the daemon's stream_deadline_s).
  double telemetry_deadline_s = 0.5;
};

/// The arm's desired state at one tick (JointSetpoint).
struct SetpointInfo {
  std::uint64_t tick = 0;
  std::int64_t stamp_ns = 0;  ///< CLOCK_REALTIME of the tick
  std::vector<std::string> names;
  std::vector<double> position;  ///< θd
  std::vector<double> velocity;  ///< θ̇d
};

/// The answer to one command.
struct CommandResult {
  dds::Reply reply;
};

/// Seconds as nanoseconds.
[[nodiscard]] std::chrono::nanoseconds seconds(double s);
[[nodiscard]] std::int64_t monotonic_ns() noexcept;
[[nodiscard]] std::int64_t realtime_ns() noexcept;
/// "pd" | "adaptive" | "computed_torque".
[[nodiscard]] const char* mode_name(control::ControlMode mode) noexcept;

/// A REJECTED status with reason duplicate_id (105) is about a *new* sample that reused an id in
/// flight, never about the accepted trajectory of that id: its follower skips it.
[[nodiscard]] inline bool is_duplicate_refusal(const dds::Reply& r) noexcept {
  return r.outcome == dds::Outcome::kRejected && r.reason_code == 105;
}

class Client {
 public:
  /// @throws dds::Error if Cyclone refuses the domain or config.
  explicit Client(const ClientOptions& options);
  ~Client();

  [[nodiscard]] const ClientOptions& options() const noexcept { return options_; }
  [[nodiscard]] const dds::Participant& participant() const noexcept { return participant_; }

  /// The arm's status: waits up to `timeout_s` for the first one (transient-local: a running
  /// daemon answers at once). @throws CtlError(kExitNoDaemon) when none came.
  dds::ArmState wait_status(double timeout_s);
  /// Takes any newer status (non-blocking). @return the latest seen, if any.
  const std::optional<dds::ArmState>& poll_status();
  /// Waits until `pred(status)` holds. @return the status, or nullopt on timeout.
  template <class Pred>
  std::optional<dds::ArmState> wait_status_until(Pred pred, double timeout_s);

  /// Sends a command and waits for its reply. @throws CtlError(kExitNoDaemon) on no answer,
  /// CtlError(kExitError) naming the permission when DDS Security does not let this identity
  /// publish commands (a monitor).
  dds::Reply command(dds::CommandKind kind, control::ControlMode mode = control::ControlMode::kPd);

  /// Sends a trajectory; returns its (new, unique) trajectory id. Waits for the daemon's reader
  /// first. @throws CtlError(kExitNoDaemon), CtlError(kExitUsage) on an IDL bound,
  /// CtlError(kExitError) naming the permission when DDS Security refuses the endpoints.
  std::string send(const trajectory::JointTrajectory& trajectory, std::string id = {});
  /// The next TrajectoryStatus of `id` within `timeout_s` (others are skipped).
  std::optional<dds::Reply> next_status(const std::string& id, double timeout_s);

  /// Sends a JointMove (move_jp) of the named joints to `positions`; returns its new move id,
  /// whose outcome comes on TrajectoryStatus (next_status). Waits for the daemon's reader first.
  /// @throws CtlError(kExitNoDaemon), CtlError(kExitUsage) on an IDL bound.
  std::string send_move(const std::vector<std::string>& names,
                        const std::vector<double>& positions);

  /// The newest JointSetpoint within `timeout_s` (the best-effort stream; nullopt: none came).
  std::optional<SetpointInfo> latest_setpoint(double timeout_s);

  /// The writer of servo_jp (or interpolate_jp), matched to the daemon's reader (created on first
  /// use, QoS dds::servo_qos). @throws CtlError(kExitNoDaemon) when no reader matched in time.
  dds::Writer<dds::JointServoSample>& servo_writer(bool interpolate);
  /// The StreamStatus reader (created on first use, QoS dds::stream_status_qos).
  dds::Reader<dds::StreamStatusSample>& stream_status();

  /// The telemetry reader (created on first use: deep history, requested deadline).
  dds::Reader<dds::JointTelemetrySample>& telemetry(bool reliable = false);

  /// Waits until the command writer and reply reader matched the daemon (one participant that
  /// takes the requests and answers them, not only a recorder's reader).
  /// Waits until dds::request_peer_matched(writer, reader). @throws CtlError(kExitNoDaemon,
  /// what()) after the client's timeout.
  void wait_for_daemon(dds_entity_t writer, dds_entity_t reader,
                       const std::function<std::string()>& what);
  void wait_matched_commands();
  void wait_matched_trajectories();
  void wait_matched_moves();

  /// Time the writer of a trajectory was written at (CLOCK_REALTIME), for the benchmark.
  [[nodiscard]] std::int64_t last_write_realtime_ns() const noexcept { return last_write_ns_; }

 private:
  std::string next_id(const char* prefix);

  // Each topic is created on first use: DDS Security refuses a topic the identity has no
  // permission for, so a monitor (read-only) must never create the command or trajectory topics.
  template <class T>
  const dds::Topic<T>& topic(std::unique_ptr<dds::Topic<T>>& slot);
  const dds::Topic<dds::CommandSample>& command_topic() { return topic(command_topic_); }
  const dds::Topic<dds::CommandReplySample>& reply_topic() { return topic(reply_topic_); }
  const dds::Topic<dds::JointTrajectorySample>& trajectory_topic() {
    return topic(trajectory_topic_);
  }
  const dds::Topic<dds::TrajectoryStatusSample>& status_topic() { return topic(status_topic_); }

  ClientOptions options_;
  dds::Participant participant_;
  std::unique_ptr<dds::Topic<dds::CommandSample>> command_topic_;
  std::unique_ptr<dds::Topic<dds::CommandReplySample>> reply_topic_;
  std::unique_ptr<dds::Topic<dds::JointTrajectorySample>> trajectory_topic_;
  std::unique_ptr<dds::Topic<dds::TrajectoryStatusSample>> status_topic_;
  dds::Topic<dds::ArmStatusSample> arm_topic_;
  dds::Reader<dds::ArmStatusSample> arm_reader_;
  // Asserts this client's liveliness while it has a writer (see dds::LivelinessKeeper).
  std::unique_ptr<dds::LivelinessKeeper> keeper_;
  std::unique_ptr<dds::Writer<dds::CommandSample>> command_writer_;
  std::unique_ptr<dds::Reader<dds::CommandReplySample>> reply_reader_;
  std::unique_ptr<dds::Writer<dds::JointTrajectorySample>> trajectory_writer_;
  std::unique_ptr<dds::Reader<dds::TrajectoryStatusSample>> status_reader_;
  std::unique_ptr<dds::Topic<dds::JointMoveSample>> move_topic_;
  std::unique_ptr<dds::Writer<dds::JointMoveSample>> move_writer_;
  std::unique_ptr<dds::Topic<dds::JointSetpointSample>> setpoint_topic_;
  std::unique_ptr<dds::Reader<dds::JointSetpointSample>> setpoint_reader_;
  std::unique_ptr<dds::Topic<dds::JointServoSample>> servo_topic_;
  std::unique_ptr<dds::Writer<dds::JointServoSample>> servo_writer_;
  bool servo_interpolate_ = false;
  std::unique_ptr<dds::Topic<dds::StreamStatusSample>> stream_status_topic_;
  std::unique_ptr<dds::Reader<dds::StreamStatusSample>> stream_status_reader_;
  std::unique_ptr<dds::Topic<dds::JointTelemetrySample>> telemetry_topic_;
  std::unique_ptr<dds::Reader<dds::JointTelemetrySample>> telemetry_reader_;
  bool telemetry_reliable_ = false;
  std::optional<dds::ArmState> status_;
  std::vector<dds::Reply> status_backlog_;
  std::string id_prefix_;
  std::uint64_t counter_ = 0;
  std::int64_t last_write_ns_ = 0;
};

template <class Pred>
std::optional<dds::ArmState> Client::wait_status_until(Pred pred, double timeout_s) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    const auto& s = poll_status();
    if (s && pred(*s)) return s;
    if (monotonic_ns() > end) return std::nullopt;
    struct timespec ts {
      0, 2'000'000
    };
    nanosleep(&ts, nullptr);
  }
}

}  // namespace trocar::ctl

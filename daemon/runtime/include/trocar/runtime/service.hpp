#pragma once
/// @file
/// The non-RT side of trocard: builds the HAL backend (through the factory it is given) and the
/// control loop, then runs the service loop on the calling thread — operator commands and
/// trajectories in, outcomes, events and telemetry out, systemd notifications and watchdog, the
/// controlled stop.
///
/// Front ends (the DDS bridge, the in-process demo client) plug in as ServiceClient: they are
/// called on the service thread, so they use the loop's non-RT API without any locking.

#include <chrono>
#include <csignal>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "trocar/hal/joint_bus.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/runtime/loop_config.hpp"

namespace trocar::runtime {

/// A front end of the daemon, called on the service thread.
class ServiceClient {
 public:
  virtual ~ServiceClient() = default;
  /// Once, after the loop started (HAL active, READY sent).
  virtual void on_start(ControlLoop& loop) { (void)loop; }
  /// Every service cycle (≈ 1 ms). Return false to ask for a controlled stop.
  virtual bool poll(ControlLoop& loop) = 0;
  /// Every drained telemetry record, oldest first.
  virtual void on_telemetry(const TelemetryRecord& record) { (void)record; }
  /// Every trajectory outcome (the client that submitted it recognises the id).
  virtual void on_outcome(ControlLoop& loop, const trajectory::Outcome& outcome) {
    (void)loop;
    (void)outcome;
  }
  /// Every command reply.
  virtual void on_reply(const safety::CommandReply& reply) { (void)reply; }
  /// Once, after the loop stopped (before the HAL shuts down).
  virtual void on_stop(ControlLoop& loop) { (void)loop; }

  /// Input that must reach the very next control tick (a console's stream) rather than wait for
  /// the next service cycle, which comes up to a period later. A client that has such input
  /// returns true from waits_for_input(); the service then waits in wait_input() instead of
  /// sleeping (only the first such client is asked) and calls on_input() each time it returns
  /// true, at most kMaxEarlyWakes times per cycle.
  [[nodiscard]] virtual bool waits_for_input() const { return false; }
  /// Blocks until `until_ns` (CLOCK_MONOTONIC) or until urgent input arrived. @return true if
  /// input arrived. Must not throw.
  virtual bool wait_input(std::int64_t until_ns) noexcept {
    (void)until_ns;
    return false;
  }
  /// Takes the urgent input (on the service thread, like every call here).
  virtual void on_input(ControlLoop& loop) { (void)loop; }
};

/// Early wake-ups for urgent input in one service cycle at most (a flood of samples cannot starve
/// the cycle's other work).
inline constexpr int kMaxEarlyWakes = 16;

struct ServiceOptions {
  double duration_s = 0.0;                 ///< > 0: controlled stop after this long.
  const sigset_t* stop_signals = nullptr;  ///< blocked signals that ask for a controlled stop.
  double hold_timeout_s = 3.0;  ///< controlled stop: longest wait for the hold to settle.
};

/// What the service says of itself, and where it keeps the learned weights.
struct ServiceConfig {
  std::string arm_id = "arm0";  ///< for the log
  std::string backend;          ///< the HAL backend's name, for the log
  /// Learned-weight file: loaded at start, saved on a clean stop; empty: none.
  std::string weights_path;
};

/// Makes the HAL backend. Called once by Service, after the process-wide thread settings (stack
/// size) are made and before any other thread of the loop exists. @throws on a bad backend.
using BusFactory = std::function<std::unique_ptr<hal::JointBus>()>;

class Service {
 public:
  /// Builds the backend (`make_bus`) and the loop, whose controller uses `models` (kept for the
  /// service's lifetime; nullptr: no model). @throws std::runtime_error with the reason.
  Service(const LoopConfig& loop, ServiceConfig service, const BusFactory& make_bus,
          std::unique_ptr<LoopModels> models = nullptr);
  ~Service();

  void add_client(ServiceClient* client) { clients_.push_back(client); }
  /// Runs until a stop signal, the duration, a client's request or a fatal loop error; performs
  /// the controlled stop. @return the process exit code (0 after a controlled stop).
  int run(const ServiceOptions& options);

  [[nodiscard]] ControlLoop& loop() noexcept { return *loop_; }
  [[nodiscard]] hal::JointBus& bus() noexcept { return *bus_; }
  /// Path of the learned-weight file ("" when none is configured).
  [[nodiscard]] const std::string& weights_path() const noexcept { return service_.weights_path; }
  /// What happened to the learned weights at start: "loaded from …", "starting fresh: …".
  [[nodiscard]] const std::string& weights_status() const noexcept { return weights_status_; }
  /// control::weights_digest() of the weights the loop starts from (after load_weights, or the
  /// fresh ones), and how many weights it covers.
  [[nodiscard]] std::uint64_t weights_hash_start() const noexcept { return weights_hash_start_; }
  [[nodiscard]] std::size_t weight_count() const noexcept { return weight_count_; }

 private:
  void drain();
  void controlled_stop(const ServiceOptions& options);

  ServiceConfig service_;
  std::unique_ptr<LoopModels> models_;  // outlives loop_ (declared before it)
  std::unique_ptr<hal::JointBus> bus_;
  std::unique_ptr<ControlLoop> loop_;
  std::vector<ServiceClient*> clients_;
  std::string weights_status_ = "no state directory configured";
  std::uint64_t weights_hash_start_ = 0;
  std::size_t weight_count_ = 0;
  std::uint64_t overruns_unlogged_ = 0;
  std::chrono::steady_clock::time_point last_overrun_log_{};
};

}  // namespace trocar::runtime

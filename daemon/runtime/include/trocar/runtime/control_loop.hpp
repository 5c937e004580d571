#pragma once
/// @file
/// The fixed-rate control loop of trocard: one RT thread that, each period, reads the HAL, runs
/// the safety supervisor, samples the trajectory, runs the per-joint controller, applies the
/// limits, writes the HAL and pushes the tick's record (trocar::tick::TickRecord).
///
/// Threads: the RT thread runs tick(); ONE non-RT "service" thread owns every non-RT call below
/// (submit, command, polls, status). They meet only in preallocated wait-free rings and triple
/// buffers; the RT side never waits (a full ring is counted and skipped).

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "trocar/control/controller.hpp"
#include "trocar/hal/joint_bus.hpp"
#include "trocar/rt/latency_histogram.hpp"
#include "trocar/rt/rt_thread.hpp"
#include "trocar/rt/spsc_ring.hpp"
#include "trocar/rt/triple_buffer.hpp"
#include "trocar/runtime/fault_injector.hpp"
#include "trocar/runtime/loop_config.hpp"
#include "trocar/safety/supervisor.hpp"
#include "trocar/stream/follower.hpp"
#include "trocar/tick/tick_record.hpp"
#include "trocar/trajectory/manager.hpp"

namespace trocar::runtime {

/// Operator commands in flight between the service and the RT thread (and so replies).
inline constexpr std::size_t kCommandRingDepth = 64;
/// E-stops in flight (their own ring, emptied first).
inline constexpr std::size_t kEstopRingDepth = 8;
// The reply ring (2 × kCommandRingDepth, a power of two) holds a reply for every command of both
// rings, so the RT thread holds commands back only while the service thread is late.
static_assert(kEstopRingDepth <= kCommandRingDepth);
/// HAL events in flight to the journal (a node's re-configuration: a few per outage).
inline constexpr std::size_t kBusEventRingDepth = 64;

/// One tick's record, RT → non-RT through a ring: what the service thread's clients receive and
/// the DDS publisher writes out (the one type of a tick; at most tick::kMaxJoints joints a loop).
using TelemetryRecord = tick::TickRecord;

/// Loop state for the non-RT side (published by the RT thread every few ticks).
struct StatusSnapshot {
  std::uint64_t tick = 0;
  safety::State state = safety::State::kDisabled;
  control::ControlMode mode = control::ControlMode::kPd;
  safety::FaultInfo fault;
  bool tracking = false;
  bool at_rest = true;
  bool blending = false;
  std::uint64_t trajectory_id = 0;
  /// Wake-up latency and compute time over the last completed reporting window: the ticks that
  /// woke at t with start ≤ t < end, where the loop starts a window at its first tick and then at
  /// the first tick ≥ dds.status_period_s after the last start (so each periodic ArmStatus gets a
  /// fresh window); stopping the loop ends the last one. Zeros until the first window has ended.
  rt::LatencySummary wake_latency;
  rt::LatencySummary compute;
  /// The same two over every tick from the loop's first up to the end of that window.
  rt::LatencySummary wake_latency_lifetime;
  rt::LatencySummary compute_lifetime;
  /// end − start of that window (CLOCK_MONOTONIC) [ns]; 0 until the first window has ended.
  std::int64_t window_ns = 0;
  std::uint64_t overruns = 0;
  std::uint64_t saturations = 0;
  std::uint64_t warnings = 0;
  std::uint64_t hal_errors = 0;
  std::uint64_t telemetry_dropped = 0;
  std::uint32_t nn_fallback_mask = 0;  ///< bit j: joint j runs PD after a network trip
  /// Bit j: joint j's max |ω3| reached its bound since the last enable (latched warning).
  std::uint32_t output_weight_bound_mask = 0;
  /// A console's stream drives the arm (its kind, number and the sample the last tick used).
  bool streaming = false;
  stream::StreamKind stream_kind = stream::StreamKind::kServo;
  std::uint32_t stream = 0;
  std::uint64_t stream_sequence = 0;
  std::uint64_t stream_events_dropped = 0;
};

/// Every joint's network weights as the RT thread copied them (control::copy_weights() order: per
/// joint ω(1) column-major, ω(2), ω(3)), for the non-RT side to hash (control::weights_digest()).
/// Copied as the loop starts (tick 0) and then at the end of each status window's first tick.
struct WeightsSnapshot {
  std::uint64_t tick = 0;    ///< the tick after whose learning the weights were copied
  std::int64_t time_ns = 0;  ///< that tick's CLOCK_MONOTONIC (its deadline); the start for tick 0
  std::size_t count = 0;     ///< weights copied; 0: no copy yet
  std::vector<double> weights;  ///< sized once (control::weight_count()), never resized
};

/// The dynamics models of one arm's controller, built and owned by the composition root (the
/// runtime knows no plant): `model` for computed torque (Controller::set_model), `link_model` for
/// deflection shaping (Controller::set_link_model); nullptr where there is none. A Service keeps
/// them alive as long as its loop.
struct LoopModels {
  virtual ~LoopModels() = default;
  control::DynamicsModel* model = nullptr;
  control::DynamicsModel* link_model = nullptr;
};

/// The control loop of one arm.
class ControlLoop {
 public:
  /// Builds controller, trajectory follower and supervisor from config (preallocates all).
  /// @param bus the HAL; configured and activated by start(), not owned.
  /// @param model optional model for computed-torque mode (not owned).
  /// @param link_model optional link-side model of deflection shaping (not owned); without it
  ///        the controller runs the paper's law (the motor follows θd).
  /// @throws std::runtime_error if the config does not fit the bus (joint names differ) or a
  ///         model's dof() differs from the joint count.
  ControlLoop(const LoopConfig& config, hal::JointBus& bus, control::DynamicsModel* model = nullptr,
              control::DynamicsModel* link_model = nullptr);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  // ---------------- lifecycle (non-RT) ----------------
  /// Configures and activates the HAL, then starts the RT thread. @throws on HAL errors.
  void start();
  /// Asks the RT thread to end after its current tick and joins it; deactivates the HAL.
  void stop();
  [[nodiscard]] bool running() const noexcept { return running_.load(); }
  /// What the RT thread obtained (SCHED_FIFO, affinity, mlockall), read back on that thread;
  /// "RT settings not yet known (...)" until it has applied them (a slow start).
  [[nodiscard]] std::string rt_report() const;
  /// True once the RT thread has applied its settings (rt_report() then says what is in effect).
  [[nodiscard]] bool rt_report_known() const noexcept { return rt_setup_done_.load(); }

  // ---------------- service thread (non-RT, one thread) ----------------
  trajectory::SubmitResult submit(const trajectory::JointTrajectory& trajectory);
  bool poll_outcome(trajectory::Outcome& out) { return trajectories_.poll(out); }
  /// Hands a sample the StreamGate accepted to the RT side. @return false if its ring is full
  /// (the sample is not taken: refuse it with queue_full).
  bool push_stream(const stream::StreamSample& sample) noexcept { return stream_.push(sample); }
  /// Next event of the RT side's stream follower (started, refused at the tick, ended).
  bool poll_stream_event(stream::StreamEvent& out) noexcept { return stream_.poll_event(out); }
  /// The desired state the trajectory follower published last (stitch origin of a move).
  const trajectory::DesiredSnapshot& desired_snapshot() { return trajectories_.desired_snapshot(); }
  [[nodiscard]] std::string describe(const trajectory::Outcome& o) const {
    return trajectories_.describe(o);
  }
  /// Queues an operator command; its reply arrives through poll_reply() with the sequence.
  /// An e-stop travels in its own ring, which the RT thread empties before any other command, so
  /// it is never behind anything else and never waits for room the others took.
  /// @return the sequence number, or 0 if the command's ring is full (nothing was queued: keep
  ///         the command and send it again after the next poll_reply()).
  std::uint64_t send_command(safety::Command command,
                             control::ControlMode mode = control::ControlMode::kPd);
  bool poll_reply(safety::CommandReply& out) { return replies_.try_pop(out); }
  bool poll_telemetry(TelemetryRecord& out) { return telemetry_.try_pop(out); }
  bool poll_event(safety::SupervisorEvent& out) { return supervisor_.poll_event(out); }
  /// Next event of the HAL backend (hal::BusEvent: a node's re-configuration refused, failed or
  /// done), taken by the RT thread after each read(). Those the ring had no room for are counted
  /// in the next one's `dropped_before`.
  bool poll_bus_event(hal::BusEvent& out) noexcept { return bus_events_.try_pop(out); }
  /// The journal line of `e`, naming its joint.
  [[nodiscard]] std::string describe(const hal::BusEvent& e) const;
  [[nodiscard]] std::string describe(const safety::SupervisorEvent& e) const {
    return supervisor_.describe(e);
  }
  [[nodiscard]] std::string describe(const safety::FaultInfo& f) const {
    return supervisor_.describe(f);
  }
  /// The latest status published by the RT thread.
  const StatusSnapshot& status();
  /// The weights the RT thread copied last (count 0 until the loop ran). Service thread only.
  const WeightsSnapshot& weights_snapshot();
  /// Ticks completed (any thread): the watchdog pings only while this grows.
  [[nodiscard]] std::uint64_t ticks() const noexcept {
    return ticks_.load(std::memory_order_relaxed);
  }

  /// Saves every joint's network (call with the loop stopped). @throws WeightsFileError
  void save_weights(const std::string& path) const;
  /// Loads learned weights (call before start()). @throws WeightsFileError
  void load_weights(const std::string& path);
  /// The controller, to read its weights while the loop is stopped (the RT thread owns it
  /// while the loop runs).
  [[nodiscard]] const control::Controller& controller() const noexcept { return controller_; }

  // ---------------- RT ----------------
  /// One control period at CLOCK_MONOTONIC `now_ns`, woken `wake_latency_ns` after its deadline
  /// (recorded in the status's timing statistics, whose windows follow `now_ns`). Public so tests
  /// can step the loop in simulated time without the thread. RT-safe.
  void tick(std::int64_t now_ns, std::int64_t wake_latency_ns, bool overrun) noexcept;

  /// Installs (or, with nullptr, removes) a fault injector the RT thread calls every tick (not
  /// owned). Call while the loop is stopped.
  void set_fault_injector(FaultInjector* injector) noexcept { injector_ = injector; }

  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept { return names_; }
  /// The bus's passive joints (hal::JointBus::passive_joint_names()), in the order of
  /// TelemetryRecord::passive.
  [[nodiscard]] const std::vector<std::string>& passive_joint_names() const noexcept {
    return passive_names_;
  }
  [[nodiscard]] const LoopConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }

 private:
  void run() noexcept;
  void publish_status() noexcept;
  bool roll_window_if_due(std::int64_t now_ns) noexcept;
  // The steps of tick(), in order. RT-safe.
  void execute_commands() noexcept;
  void read_passive() noexcept;
  // The HAL's events into bus_events_ (after read()). RT-safe.
  void take_bus_events() noexcept;
  void apply(std::uint32_t supervisor_actions) noexcept;
  void follow_stream(std::int64_t now_ns, bool torque_on) noexcept;
  void sample_reference(std::int64_t now_ns) noexcept;
  void compute_torque(bool torque_on) noexcept;
  void record_telemetry(std::int64_t now_ns, std::int64_t wake_latency_ns) noexcept;
  void roll_window(std::int64_t now_ns) noexcept;
  void publish_weights(std::int64_t now_ns) noexcept;

  LoopConfig config_;
  hal::JointBus& bus_;
  std::vector<std::string> names_;
  std::vector<std::string> passive_names_;
  std::size_t n_;
  std::int64_t period_ns_;

  control::Controller controller_;
  trajectory::TrajectoryManager trajectories_;
  stream::StreamFollower stream_;
  std::uint64_t activations_seen_ = 0;  // trajectories_.activations() at the last tick
  safety::Supervisor supervisor_;

  rt::SpscRing<safety::CommandRecord> estops_;
  rt::SpscRing<safety::CommandRecord> commands_;
  rt::SpscRing<safety::CommandReply> replies_;
  rt::SpscRing<TelemetryRecord> telemetry_;
  rt::SpscRing<hal::BusEvent> bus_events_;
  std::uint32_t bus_events_dropped_ = 0;  // taken from the HAL, no room: told in the next one
  rt::TripleBuffer<StatusSnapshot> status_;
  rt::TripleBuffer<WeightsSnapshot> weights_;  // after controller_: sized from it
  std::uint64_t next_sequence_ = 1;

  // RT workspace (preallocated).
  std::vector<hal::JointFeedback> feedback_;
  std::vector<hal::PassiveFeedback> passive_;  // sized once to passive_names_
  std::vector<hal::JointCommand> hal_command_;
  std::vector<double> measured_position_;
  std::vector<trajectory::JointState> desired_;
  std::vector<control::JointReference> reference_;
  std::vector<control::JointMeasurement> measurement_;
  std::vector<control::JointControl> control_;
  std::vector<double> desired_position_;
  std::vector<trajectory::JointState> previous_desired_;  // for ReferenceTiming::kSampled
  bool have_previous_desired_ = false;
  std::vector<double> previous_jerk_;
  std::int64_t previous_tick_ns_ = 0;
  std::vector<double> torque_;
  std::vector<double> feedforward_;               // the stream's torque feed-forward per joint
  std::vector<trajectory::JointState> setpoint_;  // the trajectory follower's desired state
  std::vector<std::uint8_t> nn_fallback_;
  std::vector<double> output_weight_;  // max |ω3| per joint, for the supervisor
  std::vector<double> link_torque_;    // the link torque each transmission carries (predicted)
  // Timing statistics (RT-only; published as summaries in StatusSnapshot).
  rt::WindowedLatency wake_stats_;
  rt::WindowedLatency compute_stats_;
  std::int64_t window_length_ns_;     // stats_window_s
  std::int64_t window_start_ns_ = 0;  // wake-up of the current window's first tick
  bool window_started_ = false;
  std::int64_t last_window_ns_ = 0;  // length of the last completed window
  std::int64_t last_compute_ns_ = 0;
  std::uint64_t hal_errors_ = 0;
  std::uint64_t tick_count_ = 0;

  std::atomic<std::uint64_t> ticks_{0};
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_requested_{false};
  FaultInjector* injector_ = nullptr;
  rt::RtSetupReport rt_setup_;
  std::atomic<bool> rt_setup_done_{false};
  std::thread thread_;
};

}  // namespace trocar::runtime

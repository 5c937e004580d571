#pragma once
/// @file
/// Trajectory following across the non-RT / RT boundary.
///
/// The non-RT side (one thread: the command interface) validates and prepares a trajectory into
/// one of a fixed set of preallocated Plan slots and hands the slot to the RT side through a
/// wait-free SPSC ring. The RT side (the control thread) picks it up at its next update(), stitches
/// it to the current desired state, samples it allocation-free, checks the path and goal
/// tolerances and holds when it ends. Every submitted trajectory gets exactly one outcome:
/// - rejected by submit() (returned, with a violation and its text), or
/// - accepted by submit(), and later exactly one Outcome from poll(): rejected at activation (the
///   stitch from the actual desired state broke a limit), succeeded, aborted (with a reason),
///   replaced or cancelled.
/// Outcomes travel RT → non-RT through a second wait-free ring. A slot is reused only after its
/// outcome was drained, so at most `submission_slots` outcomes are ever queued and that ring (sized
/// for them) can never overflow: nothing is lost silently.
///
/// Policies:
/// - Replacement: a trajectory starting now replaces the active one at the next tick; the new one
///   starts from the desired state of that tick (p, v, a continuous, see stitch()).
/// - Start from a hold: when every joint a trajectory names holds (after a hold, cancel or abort,
///   or after the previous trajectory's end), its time 0 is when the last of their hold ramps has
///   come to rest, and it is stitched from those rest states. A ramp brakes at max_acceleration;
///   a stitch from mid-ramp would inherit that braking and could overshoot the soft limits on the
///   way to point 0 although every point is well inside. The wait is the rest of the longest of
///   those ramps (a full one from max_velocity without acceleration lasts 1.5 · max_velocity /
///   max_acceleration), and p, v, a stay continuous (the ramp ends at rest, where the stitch
///   starts). A future start waits likewise if it falls within a ramp. When it replaces a
///   trajectory that drives some of its joints, those start from their desired state at once, and
///   each of its joints still on a hold ramp starts from that ramp's rest when the ramp ends
///   (its stitch is shorter by the rest of the ramp; if the ramp outlasts point 0's time, from
///   the desired state).
/// - Future start: it waits as the single pending trajectory while the active one goes on; a newer
///   submission (pending or immediate) replaces the pending one (newest wins).
/// - Hold: at the end, on cancel and on abort every moving joint decelerates from its desired state
///   to rest within its acceleration limit (stop()) and holds the reached position. Joints a
///   trajectory does not name hold likewise.
/// - Path tolerance is checked from activation to the last point; then the goal tolerance must be
///   met within goal_time_tolerance, or the trajectory is aborted (kGoalTolerance) and held.

#include <cstdint>
#include <deque>
#include <span>
#include <string>
#include <vector>

#include "trocar/rt/spsc_ring.hpp"
#include "trocar/rt/triple_buffer.hpp"
#include "trocar/trajectory/limits.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::trajectory {

/// How an accepted trajectory ended.
enum class OutcomeKind : std::uint8_t {
  kRejected = 0,  ///< refused (by submit(), or at activation by the RT side).
  kSucceeded,     ///< reached the goal within tolerance and time.
  kAborted,       ///< violation.reason says why (path/goal tolerance, held, stopped).
  kReplaced,      ///< a newer trajectory took over (active or pending).
  kCancelled,     ///< cancel() (non-RT) or cancel_all() (RT).
};

const char* to_string(OutcomeKind kind) noexcept;

/// One outcome, plain data (RT → non-RT).
struct Outcome {
  std::uint64_t id = 0;
  OutcomeKind kind = OutcomeKind::kRejected;
  Violation violation;     ///< reason kNone for succeeded / replaced / cancelled.
  std::uint32_t slot = 0;  ///< internal: the plan slot this outcome frees.
};

/// What submit() says.
struct SubmitResult {
  std::uint64_t id = 0;   ///< the trajectory's id (also given to rejected ones).
  bool accepted = false;  ///< false: `violation`/`text` are its one outcome.
  Violation violation;
  std::string text;
};

/// Result of update().
enum class UpdateStatus : std::uint8_t {
  kOk = 0,
  kSizeMismatch,  ///< spans are not one per joint; nothing done.
};

/// The desired state the RT side published last (non-RT view).
struct DesiredSnapshot {
  std::vector<JointState> joints;
  /// Per joint: 1 while it holds (on its hold ramp or at rest), 0 while a trajectory drives it.
  std::vector<std::uint8_t> holding;
  /// Per joint: where its hold ramp comes to rest (p, 0, 0) while it holds, else its desired
  /// state: what a trajectory starting now is stitched from (stitch_origin()).
  std::vector<JointState> rest;
  std::uint64_t tick = 0;  ///< updates done when published; 0: never.
};

/// The state per joint a trajectory starting now is stitched from, what submit() checks: a
/// holding joint's hold ramp rest, else its desired state (DesiredSnapshot::rest). The RT side
/// re-checks at activation against the state then (and, when it replaces a trajectory, with the
/// stitch of a joint still on its ramp shortened by the rest of the ramp). Empty if the snapshot
/// was never published. Non-RT.
[[nodiscard]] std::span<const JointState> stitch_origin(const DesiredSnapshot& snapshot) noexcept;

/// Non-RT → RT trajectory handoff and the RT-side follower.
class TrajectoryManager {
 public:
  /// Preallocates `submission_slots` plans of max_points × joints, both rings and every RT buffer.
  /// @throws base::ConfigError if the limits are invalid.
  explicit TrajectoryManager(const TrajectoryLimits& limits);
  TrajectoryManager(const TrajectoryManager&) = delete;
  TrajectoryManager& operator=(const TrajectoryManager&) = delete;

  // ---------------- non-RT side (one thread) ----------------

  /// Validates and hands over a trajectory. An immediate start is also checked against the last
  /// published desired state (the RT side re-checks against the actual one at activation).
  SubmitResult submit(const JointTrajectory& trajectory);
  /// Asks the RT side to cancel the active and the pending trajectory (they report kCancelled).
  /// @return false if the command ring is full (retry later).
  bool cancel();
  /// Next outcome of an accepted trajectory, oldest first. @return false if none.
  bool poll(Outcome& out);
  /// Text of an outcome, e.g. "trajectory 7 aborted: joint 'j2': following error 0.12 …".
  [[nodiscard]] std::string describe(const Outcome& outcome) const;
  /// The desired state the RT side published last.
  const DesiredSnapshot& desired_snapshot();
  [[nodiscard]] const TrajectoryLimits& limits() const noexcept { return limits_; }

  // ---------------- RT side (the control thread) ----------------

  /// Advances to `now_ns` (CLOCK_MONOTONIC): takes new commands, starts a due pending trajectory,
  /// samples, checks tolerances against `measured_positions` and writes one desired state per
  /// joint. RT-safe: no allocation, lock, log or exception; bounded work.
  UpdateStatus update(std::int64_t now_ns, std::span<const double> measured_positions,
                      std::span<JointState> desired) noexcept;
  /// Sets the desired state to `positions` at rest (e.g. when torque is enabled) and aborts the
  /// active and pending trajectory with kStopped. Ignored if the size is wrong. RT-safe.
  void reset(std::span<const double> positions) noexcept;
  /// Aborts the active and pending trajectory with `reason` (kHeld, kStopped) and holds. RT-safe.
  void abort_all(Reason reason) noexcept;
  /// Cancels the active and pending trajectory (kCancelled) and holds. RT-safe.
  void cancel_all() noexcept;
  /// Another source (a console's stream) set every joint's desired state this tick, after
  /// update(): the active and the pending trajectory end (kReplaced) and `external` becomes the
  /// state every later start is stitched from — a trajectory activated next tick continues from
  /// it in p, v and a, and so does a hold. Ignored if the size is wrong. RT-safe.
  void follow(std::span<const JointState> external) noexcept;
  /// The other source stopped driving the joints: each one it drove holds from its last desired
  /// state, decelerating within its acceleration limit from `now_ns`. RT-safe.
  void release(std::int64_t now_ns) noexcept;
  /// Trajectories activated so far (a new value after update(): one took over this tick). RT side.
  [[nodiscard]] std::uint64_t activations() const noexcept { return activations_; }

  /// An accepted trajectory is active (moving or settling on its goal). RT side.
  [[nodiscard]] bool tracking() const noexcept { return active_ >= 0; }
  /// A future-start trajectory waits. RT side.
  [[nodiscard]] bool has_pending() const noexcept { return pending_ >= 0; }
  /// Id of the active trajectory, 0 if none. RT side.
  [[nodiscard]] std::uint64_t active_id() const noexcept;
  /// Every joint is at rest (holding, hold ramp finished). RT side.
  [[nodiscard]] bool at_rest() const noexcept;

 private:
  enum class CommandKind : std::uint8_t { kSubmit, kCancel };
  struct Command {
    CommandKind kind = CommandKind::kSubmit;
    std::uint32_t slot = 0;
  };
  enum class Phase : std::uint8_t { kIdle, kMoving, kSettling };

  // RT helpers.
  void sample(std::int64_t now_ns) noexcept;
  void activate(int slot, std::int64_t now_ns) noexcept;
  void finish(int& slot, OutcomeKind kind, const Violation& violation) noexcept;
  void hold_from_current(std::int64_t now_ns, bool only_followed) noexcept;
  void stop_all(OutcomeKind kind, Reason reason, std::int64_t now_ns) noexcept;
  void publish() noexcept;
  [[nodiscard]] double since_start(std::int64_t now_ns) const noexcept;

  // Non-RT helpers.
  void drain();

  TrajectoryLimits limits_;
  std::size_t joints_;
  std::vector<Plan> slots_;

  rt::SpscRing<Command> commands_;
  rt::SpscRing<Outcome> outcomes_;
  rt::TripleBuffer<DesiredSnapshot> snapshot_;

  // Non-RT state.
  std::vector<std::uint8_t> slot_busy_;
  std::deque<Outcome> outbox_;
  std::uint64_t next_id_ = 1;

  // RT state.
  std::vector<JointState> current_;      // desired state of the last sample
  std::vector<Segment> stitch_;          // active trajectory: current state → point 0
  std::vector<Segment> stitch_try_;      // candidate stitch during activation
  std::vector<JointState> stitch_from_;  // the state the candidate stitch starts from
  std::vector<double> stitch_delay_;     // active trajectory: per joint, when its stitch starts [s]
  std::vector<double> stitch_delay_try_;  // candidate stitch during activation
  std::vector<std::uint8_t> releasing_;   // 1: followed, on its hold ramp until its stitch starts
  std::vector<std::uint8_t> releasing_try_;  // candidate during activation
  std::vector<Segment> hold_;                // per joint hold ramp
  std::vector<std::int64_t> hold_start_ns_;
  std::vector<std::uint8_t> holding_;  // 1: joint samples hold_, 0: the active trajectory
  int active_ = -1;
  int pending_ = -1;
  std::int64_t active_start_ns_ = 0;
  // Some joints of the active trajectory still sample their hold ramps (releasing_).
  bool release_pending_ = false;
  std::int64_t last_now_ns_ = 0;
  bool started_ = false;
  std::size_t cursor_ = 0;
  Phase phase_ = Phase::kIdle;
  std::uint64_t ticks_ = 0;
  std::uint64_t activations_ = 0;
};

}  // namespace trocar::trajectory

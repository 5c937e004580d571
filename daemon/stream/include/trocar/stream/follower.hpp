#pragma once
/// @file
/// The RT side of streaming: takes the gate's accepted samples from a wait-free ring and turns
/// them into the desired state of every joint at each tick.
///
/// - servo: the newest sample, extrapolated with its velocity to the tick's instant (the console's
///   stamp is its sampling instant, so this removes the transport and tick delay of a smooth
///   motion): θd = p + v·(t − stamp), θ̇d = v, θ̈d = 0; its effort is a torque feed-forward.
/// - interpolate: the samples are played back interpolate_delay_s after their stamps along the
///   cubic Hermite through them (their velocities, or second-order estimates from the samples
///   before each) and
///   the result goes through a critically damped third-order filter with the reference's slope
///   and curvature as feed-forward, so θd, θ̇d and θ̈d are continuous whatever the spacing,
///   jitter or drops of the samples, and a ramp or a parabola passes without lag. Past the last
///   sample the reference goes on at its velocity (until the deadline).
///
/// Whatever the samples, θd stays inside an envelope (the last guard: the gate's checks judge
/// each sample, this bounds what their interpolation and extrapolation make of them): it moves by
/// at most max_velocity · period per tick, stays within the soft limits, and approaches a limit
/// no faster than it could stop there at max_acceleration. A stream that asks for more is
/// followed as closely as the envelope allows and catches up when it asks for less.
///
/// A stream starts with a sample within capture_tolerance of the set point the arm follows at
/// that tick — for servo, the sample as extrapolated to that tick (refused otherwise: the set
/// point never jumps), and ends when it is quiet for longer
/// than deadline_s (received, not stamped, time), when the loop ends it (a trajectory took over,
/// a hold, a stop) or when the owner starts another one. The loop then holds from the stream's
/// last desired state with the trajectory follower's bounded deceleration.

#include <array>
#include <cstdint>
#include <span>

#include "trocar/rt/spsc_ring.hpp"
#include "trocar/stream/stream.hpp"
#include "trocar/trajectory/polynomial.hpp"

namespace trocar::stream {

/// What update() did this tick.
enum class StreamTick : std::uint8_t {
  kIdle = 0,   ///< no stream: `desired` untouched.
  kStarted,    ///< a stream began this tick and wrote `desired`.
  kFollowing,  ///< the stream wrote `desired`.
  kEnded,      ///< the stream ended this tick (deadline, not enabled): `desired` untouched.
};

class StreamFollower {
 public:
  /// Preallocates the rings and the interpolation buffer. `period_s` is the loop's.
  /// @throws base::ConfigError on a bad config (see validate()).
  StreamFollower(const StreamConfig& config, const trajectory::TrajectoryLimits& limits,
                 double period_s);
  StreamFollower(const StreamFollower&) = delete;
  StreamFollower& operator=(const StreamFollower&) = delete;

  // ---------------- non-RT side (one thread) ----------------
  /// Hands an accepted sample to the RT side. @return false if the ring is full (refuse it).
  bool push(const StreamSample& sample) noexcept { return samples_.try_push(sample); }
  /// Next event of the RT side, oldest first. @return false if none.
  bool poll_event(StreamEvent& out) noexcept { return events_.try_pop(out); }
  /// Events the RT side had no room for (counted, never silently lost).
  [[nodiscard]] std::uint64_t events_dropped() const noexcept { return events_.dropped(); }

  // ---------------- RT side ----------------
  /// One tick at `now_ns`. `setpoint`: the desired state the arm follows this tick without the
  /// stream (the trajectory follower's), for the capture check and a smooth start. Writes
  /// `desired` and `feedforward` (torque per joint, 0 without) while a stream drives the arm.
  /// RT-safe: no allocation, lock, log or exception; bounded by the ring's capacity.
  StreamTick update(std::int64_t now_ns, std::span<const trajectory::JointState> setpoint,
                    bool torque_on, std::span<trajectory::JointState> desired,
                    std::span<double> feedforward) noexcept;
  /// Ends the active stream (a trajectory or move took over, a hold, a stop). RT-safe.
  void end(StreamReason reason, std::int64_t now_ns) noexcept;

  [[nodiscard]] bool active() const noexcept { return active_; }
  [[nodiscard]] StreamKind kind() const noexcept { return kind_; }
  /// Number of the active stream (or of the last one), 0 before the first.
  [[nodiscard]] std::uint32_t stream() const noexcept { return stream_; }
  /// Sequence number of the sample the last tick followed (0 while idle).
  [[nodiscard]] std::uint64_t applied_sequence() const noexcept {
    return active_ ? applied_sequence_ : 0;
  }
  /// The stated delay of interpolate [ns].
  [[nodiscard]] std::int64_t interpolate_delay_ns() const noexcept { return delay_ns_; }

 private:
  static constexpr std::size_t kKnots = 64;  // interpolate: samples kept (≥ 64 ms at 1 kHz)
  struct Knot {
    std::int64_t t_ns = 0;  // stamp + delay: when it is played
    std::uint64_t sequence = 0;
    bool has_velocity = false;
    bool has_effort = false;
    std::array<double, kMaxJoints> p{};
    std::array<double, kMaxJoints> v{};
    std::array<double, kMaxJoints> e{};
  };

  void emit(StreamEvent::Kind kind, const StreamSample* s, StreamReason reason, int joint,
            double value, double limit, std::int64_t now_ns) noexcept;
  void take(const StreamSample& s, std::span<const trajectory::JointState> setpoint, bool torque_on,
            std::int64_t now_ns) noexcept;
  void start(const StreamSample& s, std::span<const trajectory::JointState> setpoint,
             std::int64_t now_ns) noexcept;
  void accept(const StreamSample& s) noexcept;
  /// servo's desired state of joint `j` at `now_ns` from sample `s` (its extrapolation).
  [[nodiscard]] trajectory::JointState servo_state(const StreamSample& s, std::int64_t now_ns,
                                                   std::size_t j) const noexcept;
  void servo(std::int64_t now_ns, std::span<trajectory::JointState> desired,
             std::span<double> feedforward) noexcept;
  /// The envelope's velocity bounds of joint `j` at `position`: ±max_velocity, and towards a
  /// soft limit at most the speed from which max_acceleration stops at it.
  [[nodiscard]] double velocity_up(std::size_t j, double position) const noexcept;
  [[nodiscard]] double velocity_down(std::size_t j, double position) const noexcept;
  [[nodiscard]] const Knot& knot(std::size_t i) const noexcept {
    return knots_[(knot_head_ + i) % kKnots];
  }
  [[nodiscard]] double knot_velocity(std::size_t i, std::size_t j) const noexcept;
  struct Reference {
    double position = 0.0;
    double slope = 0.0;
    double curvature = 0.0;
    double effort = 0.0;
  };
  [[nodiscard]] Reference reference(std::int64_t t_ns, std::size_t j) const noexcept;
  void interpolate(std::int64_t now_ns, std::span<trajectory::JointState> desired,
                   std::span<double> feedforward) noexcept;

  StreamConfig config_;
  std::size_t n_;
  std::int64_t deadline_ns_;
  std::int64_t delay_ns_;
  double omega_;
  std::int64_t filter_step_ns_ = 0;           // the filter's longest integration step
  std::array<double, kMaxJoints> capture_{};  // per joint: min(capture_tolerance, one tick's step)
  std::array<double, kMaxJoints> velocity_capture_{};  // per joint: max_acceleration · period
  std::array<double, kMaxJoints> max_velocity_{};
  std::array<double, kMaxJoints> max_acceleration_{};
  std::array<double, kMaxJoints> min_position_{};  // soft limits
  std::array<double, kMaxJoints> max_position_{};
  double period_s_ = 0.0;

  rt::SpscRing<StreamSample> samples_;
  rt::SpscRing<StreamEvent> events_;

  bool active_ = false;
  bool started_this_tick_ = false;
  StreamKind kind_ = StreamKind::kServo;
  std::uint32_t stream_ = 0;
  std::uint32_t ended_stream_ = 0;  // samples of this stream number or older are refused
  std::uint64_t applied_sequence_ = 0;
  std::int64_t last_received_ns_ = 0;
  StreamSample latest_;  // servo: the newest sample
  // servo: θd of the last tick it wrote and that tick's time (the envelope's step reference).
  std::array<double, kMaxJoints> servo_position_{};
  std::int64_t servo_ns_ = 0;

  // interpolate
  std::array<Knot, kKnots> knots_{};
  std::size_t knot_head_ = 0;  // index of the oldest kept knot
  std::size_t knot_count_ = 0;
  std::array<trajectory::JointState, kMaxJoints> filter_{};  // the filter's state
  std::int64_t filter_ns_ = 0;                               // its time
};

}  // namespace trocar::stream

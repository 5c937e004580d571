#pragma once
/// @file
/// The non-RT checks of every streamed sample and the ownership of the arm's stream.
///
/// One console owns the stream at a time: the first console whose sample is accepted while no one
/// owns it becomes the owner, and stays it until the RT side reports its stream ended (deadline,
/// preempted, held, refused at capture) through ended(). A sample of another console meanwhile is
/// refused (not_owner), and the refusal names both, so both are told. Non-RT (allocates).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "trocar/stream/stream.hpp"

namespace trocar::stream {

/// One sample as it came in (already checked for what the wire allows: strings, sequence bounds).
struct StreamInput {
  std::string console_id;
  StreamKind kind = StreamKind::kServo;
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;     ///< CLOCK_MONOTONIC (mapped from the console's CLOCK_REALTIME).
  std::int64_t received_ns = 0;  ///< CLOCK_MONOTONIC when taken.
  std::vector<std::string> names;
  std::vector<double> position;
  std::vector<double> velocity;  ///< empty or one per name.
  std::vector<double> effort;    ///< empty or one per name.
};

/// The verdict on one sample: code 0 = accepted.
struct Verdict {
  std::uint16_t code = 0;
  std::string text;  ///< "<stable name>: <field>: <what is wrong>".
  [[nodiscard]] bool ok() const noexcept { return code == 0; }
};

/// Counts of the gate (monotonic since construction).
struct GateCounters {
  std::uint64_t received = 0;
  std::uint64_t accepted = 0;
  std::uint64_t refused = 0;
  /// Sequence numbers skipped within an accepted stream (samples the console sent that never
  /// arrived, or that it did not send).
  std::uint64_t skipped = 0;
};

class StreamGate {
 public:
  /// `joints` and their limits in the loop's order; `period_s`: the loop's.
  StreamGate(const StreamConfig& config, const trajectory::TrajectoryLimits& limits,
             double period_s);

  /// Checks `in`; accepted: fills `out` (joints in the loop's order, the stream's number) for the
  /// RT side. `torque_on`: the arm's state now (a disabled arm refuses with not_enabled).
  Verdict check(const StreamInput& in, bool torque_on, StreamSample& out);
  /// The RT side could not take the sample check() accepted last (its ring was full): the sample
  /// does not count as the stream's last (the next step is checked against the one before). If
  /// it began a stream, that stream never existed for the RT side: the owner and stream before it
  /// come back (none, or the owner's stream of the other kind), so no console keeps a stream the
  /// RT side will never start or end. Call at most once per accepted sample.
  void unaccept();
  /// The RT side ended stream `stream` (or refused its first sample): its owner is released.
  void ended(std::uint32_t stream);

  /// Console owning the stream; empty when none.
  [[nodiscard]] const std::string& owner() const noexcept { return owner_; }
  /// Number of the owner's stream (0 when none).
  [[nodiscard]] std::uint32_t stream() const noexcept { return stream_; }
  [[nodiscard]] const GateCounters& counters() const noexcept { return counters_; }

 private:
  Verdict refuse(std::uint16_t code, std::string text);
  Verdict check_joints(const StreamInput& in);
  Verdict check_values(const StreamInput& in, StreamSample& out);
  Verdict check_step(const StreamSample& s);
  Verdict check_stoppable(const StreamSample& s);

  StreamConfig config_;
  trajectory::TrajectoryLimits limits_;
  std::size_t n_;
  double period_s_;
  std::map<std::string, std::size_t> index_;  // joint name → loop index
  std::vector<int> column_;                   // scratch: loop index → input column

  std::string owner_;
  std::uint32_t stream_ = 0;       // the owner's stream (0: none)
  std::uint32_t next_stream_ = 1;  // numbers are never reused
  StreamKind kind_ = StreamKind::kServo;
  // The owner's last accepted sample (the step check's reference) and the one before it.
  bool have_last_ = false;
  StreamSample last_;
  StreamSample before_last_;
  bool have_before_last_ = false;
  double last_step_s_ = 0.0;  // the stamps' spacing of the owner's last accepted step (0: none)
  double spacing_s_ = 0.0;    // of the stream's first two samples received (0: not yet)
  // Per console: the last sequence number accepted, which the next sample must exceed, and the
  // highest one received in order (accepted, or refused after the order check), from which a gap
  // is counted as skipped (a refused sample arrived: it is not skipped). Bounded: beyond
  // kRememberedConsoles, an entry other than the owner's goes.
  struct ConsoleSequence {
    std::uint64_t accepted = 0;  // 0: none yet (numbers start at 1)
    std::uint64_t received = 0;
  };
  std::map<std::string, ConsoleSequence> last_sequence_;
  GateCounters counters_;
  // What unaccept() restores: the stream state before the last accepted sample.
  struct Before {
    bool began_stream = false;  // the sample began a stream: everything below comes back
    std::string owner;
    std::uint32_t stream = 0;
    StreamKind kind = StreamKind::kServo;
    bool have_last = false;
    StreamSample last;
    StreamSample before_last;
    bool have_before_last = false;
    double last_step_s = 0.0;
    double spacing_s = 0.0;
    std::string console;                  // the sample's console
    std::uint64_t accepted_sequence = 0;  // that console's last accepted number before it
  };
  Before before_;
};

}  // namespace trocar::stream

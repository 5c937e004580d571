// Fuzz target: operator commands and cycle inputs against the safety supervisor.
//
// Input: a byte stream decoded into a sequence of commands (any byte value, so also invalid
// commands and modes), begin_cycle() inputs (feedback per joint: drive state, position, velocity,
// age, fault code; HAL status; overrun; sometimes the wrong size) and end_cycle() inputs (desired
// positions, torques incl. NaN, NN fallback flags, trajectory activity, wrong sizes).
//
// Invariants (abort on violation):
// 1. A refused command changes nothing: a twin supervisor that never saw the refused commands
//    accepts every command the primary accepted and produces bit-identical cycle results, HAL
//    commands, state, mode, fault, counters and events (apart from the refusal events) forever.
// 2. The torque written is finite and within ±max_torque of its joint; with torque off (not
//    enabled/tracking) it is 0 and no drive is asked to enable.
// 3. State machine: e-stop is never refused and leaves the state kEstop; fault/e-stop are latched
//    (enable refused until reset); kFault always carries a fault code; enable is accepted only
//    from disabled with fresh, finite, in-limit feedback of drives not in fault.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/safety/supervisor.hpp"

namespace trocar::fuzz {
namespace {

using hal::DriveRequest;
using hal::DriveState;
using hal::HalStatus;
using hal::JointCommand;
using hal::JointFeedback;
using safety::Command;
using safety::CommandResult;
using safety::CycleResult;
using safety::State;
using safety::Supervisor;
using safety::SupervisorConfig;
using safety::SupervisorEvent;

SupervisorConfig config_variant(std::uint8_t which) {
  SupervisorConfig c;
  const std::size_t n = which % 2 == 0 ? 2 : 3;
  for (std::size_t j = 0; j < n; ++j) {
    safety::JointSafetyConfig jc;
    jc.name = "j" + std::to_string(j);
    jc.min_position = -1.0 - static_cast<double>(j);
    jc.max_position = 1.0 + 0.5 * static_cast<double>(j);
    jc.max_torque = 2.0 + static_cast<double>(j);
    jc.following_error_window = 0.1;
    c.joints.push_back(jc);
  }
  // Short timings, so that every timeout is reachable within a fuzz input.
  c.following_error_timeout_cycles = 1 + which % 4;
  c.max_feedback_age_cycles = 1 + (which >> 2) % 3;
  c.max_consecutive_overruns = 1 + (which >> 3) % 4;
  c.enable_timeout_cycles = 3;
  c.quick_stop_cycles = 4;
  c.fault_reset_cycles = 2;
  c.mode_blend_cycles = 1 + (which >> 4) % 5;
  c.nn_guard_is_fault = (which & 0x80) != 0;
  c.initial_mode = static_cast<control::ControlMode>((which >> 5) % 3);
  c.event_capacity = 16;  // small: drops must happen identically in both twins
  return c;
}

bool same_fault(const safety::FaultInfo& a, const safety::FaultInfo& b) {
  return a.code == b.code && a.joint == b.joint && same_bits(a.value, b.value) &&
         same_bits(a.limit, b.limit) && a.cycle == b.cycle;
}

bool same_event(const SupervisorEvent& a, const SupervisorEvent& b) {
  return a.kind == b.kind && a.cycle == b.cycle && a.from == b.from && a.to == b.to &&
         same_fault(a.fault, b.fault) && a.warning == b.warning && a.joint == b.joint &&
         a.command == b.command && a.refusal == b.refusal;
}

class Harness {
 public:
  explicit Harness(const SupervisorConfig& c)
      : c_(c), n_(c.joints.size()), a_(c), b_(c), feedback_(n_), out_a_(n_), out_b_(n_) {}

  void command(FuzzedDataProvider& in) {
    // Any byte: also values that are no Command / Mode (the ring carries plain data).
    const auto cmd = static_cast<Command>(in.ConsumeIntegralInRange<int>(0, 8));
    const auto mode = static_cast<control::ControlMode>(in.ConsumeIntegralInRange<int>(0, 4));
    const State before = a_.state();
    const CommandResult r = a_.command(cmd, mode);
    if (r.accepted) {
      TROCAR_FUZZ_CHECK(r.refusal == safety::Refusal::kNone, "accepted with a refusal");
      const CommandResult rb = b_.command(cmd, mode);
      TROCAR_FUZZ_CHECK(rb.accepted, std::string("twin refused ") + safety::to_string(cmd) + ": " +
                                         safety::to_string(rb.refusal));
      if (cmd == Command::kEnable) check_enable_allowed(before);
    } else {
      TROCAR_FUZZ_CHECK(r.refusal != safety::Refusal::kNone, "refused without a reason");
      TROCAR_FUZZ_CHECK(cmd != Command::kEstop, "e-stop refused");
      TROCAR_FUZZ_CHECK(a_.state() == before, "a refused command changed the state");
      ++refusals_;
    }
    if (cmd == Command::kEstop) {
      TROCAR_FUZZ_CHECK(a_.state() == State::kEstop, "e-stop did not enter kEstop");
    }
    if ((before == State::kFault || before == State::kEstop) && cmd == Command::kEnable) {
      TROCAR_FUZZ_CHECK(!r.accepted, "enable accepted while a fault or e-stop is latched");
    }
    compare();
  }

  void begin_cycle(FuzzedDataProvider& in) {
    for (std::size_t j = 0; j < n_; ++j) {
      JointFeedback& f = feedback_[j];
      if (!in.ConsumeBool()) continue;  // keep last cycle's value (a steady drive)
      f.state = static_cast<DriveState>(in.ConsumeIntegralInRange<int>(0, 4));
      f.position = in.ConsumeBool() ? fuzz_double(in, 2.0) : f.position;
      f.velocity = in.ConsumeBool() ? fuzz_double(in, 2.0) : 0.0;
      f.effort = fuzz_double(in);
      f.age_cycles = in.ConsumeIntegralInRange<std::uint32_t>(0, 5);
      f.fault_code = in.ConsumeIntegral<std::uint16_t>();
    }
    const auto status = static_cast<HalStatus>(in.ConsumeIntegralInRange<int>(0, 4));
    const bool overrun = in.ConsumeIntegralInRange<int>(0, 7) == 0;
    std::size_t size = n_;
    if (in.ConsumeIntegralInRange<int>(0, 31) == 0)
      size = in.ConsumeIntegralInRange<std::size_t>(0, n_);
    safety::CycleInput input{std::span<const JointFeedback>(feedback_.data(), size), status,
                             overrun};
    const CycleResult ra = a_.begin_cycle(input);
    const CycleResult rb = b_.begin_cycle(input);
    TROCAR_FUZZ_CHECK(same_result(ra, rb), "twins' begin_cycle() results differ");
    if (size == n_ && (status == HalStatus::kOk || status == HalStatus::kStale)) {
      have_feedback_ = true;
      last_read_ = feedback_;
    }
    compare();
  }

  void end_cycle(FuzzedDataProvider& in) {
    std::vector<double> desired(n_);
    std::vector<double> torque(n_);
    std::vector<std::uint8_t> nn(n_, 0);
    for (std::size_t j = 0; j < n_; ++j) {
      desired[j] = last_read_.empty() ? 0.0 : last_read_[j].position;
      if (in.ConsumeBool()) desired[j] += fuzz_double(in, 0.2);
      torque[j] = fuzz_double(in, 4.0);
      nn[j] = in.ConsumeIntegralInRange<std::uint8_t>(0, 7) == 0 ? 1 : 0;
    }
    const bool with_nn = in.ConsumeBool();
    const bool active = in.ConsumeBool();
    std::size_t out_size = n_;
    if (in.ConsumeIntegralInRange<int>(0, 31) == 0)
      out_size = in.ConsumeIntegralInRange<std::size_t>(0, n_);
    safety::ControlInput input{
        desired, torque,
        with_nn ? std::span<const std::uint8_t>(nn) : std::span<const std::uint8_t>(), active};
    const CycleResult ra = a_.end_cycle(input, std::span<JointCommand>(out_a_.data(), out_size));
    const CycleResult rb = b_.end_cycle(input, std::span<JointCommand>(out_b_.data(), out_size));
    TROCAR_FUZZ_CHECK(same_result(ra, rb), "twins' end_cycle() results differ");
    for (std::size_t j = 0; j < out_size; ++j) {
      TROCAR_FUZZ_CHECK(
          same_bits(out_a_[j].torque, out_b_[j].torque) && out_a_[j].request == out_b_[j].request,
          "twins' HAL commands differ at joint " + std::to_string(j));
      const JointCommand& o = out_a_[j];
      TROCAR_FUZZ_CHECK(std::isfinite(o.torque) && std::abs(o.torque) <= c_.joints[j].max_torque,
                        "torque " + num(o.torque) + " of joint " + std::to_string(j) +
                            " beyond its limit " + num(c_.joints[j].max_torque));
      const bool torque_on = ra.state == State::kEnabled || ra.state == State::kTracking;
      if (!torque_on) {
        TROCAR_FUZZ_CHECK(o.torque == 0.0 && o.request != DriveRequest::kEnable,
                          std::string("torque off (") + safety::to_string(ra.state) +
                              ") but joint " + std::to_string(j) + " gets " + num(o.torque));
      }
    }
    compare();
  }

  [[nodiscard]] std::uint64_t refusals() const noexcept { return refusals_; }

 private:
  static bool same_result(const CycleResult& a, const CycleResult& b) {
    return a.state == b.state && a.actions == b.actions && a.fault_tripped == b.fault_tripped &&
           a.saturated_joints == b.saturated_joints;
  }

  void check_enable_allowed(State before) {
    TROCAR_FUZZ_CHECK(before == State::kDisabled,
                      std::string("enable accepted in state ") + safety::to_string(before));
    TROCAR_FUZZ_CHECK(have_feedback_, "enable accepted without feedback");
    for (std::size_t j = 0; j < n_; ++j) {
      const JointFeedback& f = last_read_[j];
      const auto& jc = c_.joints[j];
      TROCAR_FUZZ_CHECK(f.state != DriveState::kFault && std::isfinite(f.position) &&
                            std::isfinite(f.velocity) &&
                            f.age_cycles <= c_.max_feedback_age_cycles &&
                            f.position >= jc.min_position && f.position <= jc.max_position,
                        "enable accepted with unusable feedback of joint " + std::to_string(j));
    }
  }

  // Everything observable must be identical in both twins; events too, without the refusals.
  void compare() {
    TROCAR_FUZZ_CHECK(a_.state() == b_.state(), "twins' states differ");
    TROCAR_FUZZ_CHECK(a_.mode() == b_.mode(), "twins' modes differ");
    TROCAR_FUZZ_CHECK(a_.blending() == b_.blending(), "twins' blending differs");
    TROCAR_FUZZ_CHECK(same_fault(a_.fault(), b_.fault()), "twins' faults differ");
    TROCAR_FUZZ_CHECK(a_.cycle() == b_.cycle(), "twins' cycles differ");
    TROCAR_FUZZ_CHECK(a_.warning_count() == b_.warning_count() &&
                          a_.overrun_count() == b_.overrun_count() &&
                          a_.saturation_total() == b_.saturation_total(),
                      "twins' counters differ");
    for (std::size_t j = 0; j < n_; ++j) {
      TROCAR_FUZZ_CHECK(a_.saturation_count(j) == b_.saturation_count(j),
                        "twins' saturation counts differ");
    }
    TROCAR_FUZZ_CHECK(a_.state() != State::kFault || a_.fault().code != safety::FaultCode::kNone,
                      "fault state without a fault code");
    // F3: a fault latched before an e-stop survives the e-stop's reset.
    TROCAR_FUZZ_FINDING(a_.state() == State::kFault || a_.state() == State::kEstop ||
                            a_.fault().code == safety::FaultCode::kNone,
                        "F3",
                        std::string("fault '") + safety::to_string(a_.fault().code) +
                            "' still reported in state " + safety::to_string(a_.state()));
    SupervisorEvent ea;
    SupervisorEvent eb;
    // The primary's ring also holds refusal events (and may drop more); compare the others only
    // while neither ring dropped anything.
    const bool no_drops = a_.events_dropped() == 0 && b_.events_dropped() == 0;
    while (a_.poll_event(ea)) {
      if (ea.kind == SupervisorEvent::Kind::kRefusal) {
        TROCAR_FUZZ_CHECK(!a_.describe(ea).empty(), "refusal event without text");
        continue;
      }
      if (!no_drops) {
        b_.poll_event(eb);
        continue;
      }
      TROCAR_FUZZ_CHECK(b_.poll_event(eb), "twin B has fewer events");
      TROCAR_FUZZ_CHECK(same_event(ea, eb), "twins' events differ: '" + a_.describe(ea) + "' vs '" +
                                                b_.describe(eb) + "'");
      TROCAR_FUZZ_CHECK(!a_.describe(ea).empty(), "event without text");
    }
    while (b_.poll_event(eb)) {
      TROCAR_FUZZ_CHECK(!no_drops, "twin B has more events: '" + b_.describe(eb) + "'");
    }
  }

  SupervisorConfig c_;
  std::size_t n_;
  Supervisor a_;
  Supervisor b_;
  std::vector<JointFeedback> feedback_;
  std::vector<JointFeedback> last_read_;
  bool have_feedback_ = false;
  std::vector<JointCommand> out_a_;
  std::vector<JointCommand> out_b_;
  std::uint64_t refusals_ = 0;
};

void run(FuzzedDataProvider& in);

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace trocar::fuzz;
  FuzzedDataProvider in(data, size);
  try {
    run(in);
  } catch (const KnownFinding&) {
    // An allowed open finding: not checked further.
  }
  return 0;
}

namespace trocar::fuzz {
namespace {
void run(FuzzedDataProvider& in) {
  Harness h(config_variant(in.ConsumeIntegral<std::uint8_t>()));
  int steps = 0;
  while (in.remaining_bytes() > 0 && steps++ < 512) {
    switch (in.ConsumeIntegralInRange<int>(0, 3)) {
      case 0:
        h.command(in);
        break;
      case 1:
        h.begin_cycle(in);
        break;
      case 2:
        h.end_cycle(in);
        break;
      default:  // a whole cycle: read, then write
        h.begin_cycle(in);
        h.end_cycle(in);
        break;
    }
  }
}
}  // namespace
}  // namespace trocar::fuzz

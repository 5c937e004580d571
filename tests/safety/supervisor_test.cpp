#include "trocar/safety/supervisor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "trocar/testing/allocation_counter.hpp"

namespace trocar::safety {
namespace {

using hal::DriveRequest;
using hal::DriveState;

SupervisorConfig test_config() {
  SupervisorConfig c;
  for (const char* name : {"a", "b"}) {
    JointSafetyConfig j;
    j.name = name;
    j.min_position = -2.0;
    j.max_position = 2.0;
    j.max_torque = 5.0;
    j.following_error_window = 0.1;
    c.joints.push_back(j);
  }
  c.following_error_timeout_cycles = 5;
  c.max_feedback_age_cycles = 3;
  c.max_consecutive_overruns = 3;
  c.enable_timeout_cycles = 10;
  c.quick_stop_cycles = 4;
  c.fault_reset_cycles = 2;
  c.mode_blend_cycles = 10;
  c.initial_mode = control::ControlMode::kAdaptive;
  c.event_capacity = 64;
  return c;
}

class SupervisorTest : public ::testing::Test {
 protected:
  SupervisorConfig config_ = test_config();
  Supervisor supervisor_{config_};
  std::vector<hal::JointFeedback> feedback_ = std::vector<hal::JointFeedback>(2, enabled_at(0.0));
  std::vector<double> desired_ = {0.0, 0.0};
  std::vector<double> torque_ = {1.0, -1.0};
  std::vector<std::uint8_t> nn_ = {0, 0};
  std::vector<hal::JointCommand> out_ = std::vector<hal::JointCommand>(2);
  hal::HalStatus hal_status_ = hal::HalStatus::kOk;
  bool overrun_ = false;
  bool trajectory_active_ = false;
  CycleResult begin_;
  CycleResult end_;

  static hal::JointFeedback enabled_at(double position) {
    hal::JointFeedback f;
    f.position = position;
    f.state = DriveState::kEnabled;
    return f;
  }

  void cycle() {
    begin_ = supervisor_.begin_cycle({feedback_, hal_status_, overrun_});
    end_ = supervisor_.end_cycle({desired_, torque_, nn_, trajectory_active_}, out_);
  }
  void cycles(int n) {
    for (int i = 0; i < n; ++i) cycle();
  }
  void enable() {
    cycle();  // feedback first
    ASSERT_TRUE(supervisor_.command(Command::kEnable).accepted);
    cycle();
    ASSERT_EQ(supervisor_.state(), State::kEnabled);
  }
  void expect_refused(Command c, Refusal r, control::ControlMode m = control::ControlMode::kPd) {
    const CommandResult result = supervisor_.command(c, m);
    EXPECT_FALSE(result.accepted) << to_string(c) << " in " << to_string(supervisor_.state());
    EXPECT_EQ(result.refusal, r) << to_string(c) << " in " << to_string(supervisor_.state())
                                 << ": got " << to_string(result.refusal);
  }
  void expect_fault(FaultCode code, int joint) {
    EXPECT_EQ(supervisor_.state(), State::kFault);
    EXPECT_EQ(supervisor_.fault().code, code) << to_string(supervisor_.fault().code);
    EXPECT_EQ(supervisor_.fault().joint, joint);
    EXPECT_EQ(out_[0].torque, 0.0);
    EXPECT_EQ(out_[0].request, DriveRequest::kDisable);
  }
};

TEST_F(SupervisorTest, StartsDisabledWithTorqueOffWhateverTheControllerAsks) {
  EXPECT_EQ(supervisor_.state(), State::kDisabled);
  torque_ = {4.0, 4.0};
  cycle();
  EXPECT_EQ(end_.state, State::kDisabled);
  for (const auto& c : out_) {
    EXPECT_EQ(c.torque, 0.0);
    EXPECT_EQ(c.request, DriveRequest::kDisable);
  }
  // A restart is a new supervisor: disabled again even after having been enabled.
  enable();
  Supervisor restarted(config_);
  EXPECT_EQ(restarted.state(), State::kDisabled);
}

TEST_F(SupervisorTest, EnableTurnsTorqueOnAndAsksForAReferenceReset) {
  cycle();
  const CommandResult r = supervisor_.command(Command::kEnable);
  EXPECT_TRUE(r.accepted);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  cycle();
  EXPECT_TRUE(begin_.actions & kActionResetReference);
  EXPECT_EQ(out_[0].request, DriveRequest::kEnable);
  EXPECT_DOUBLE_EQ(out_[0].torque, 1.0);
  EXPECT_DOUBLE_EQ(out_[1].torque, -1.0);
  cycle();
  EXPECT_EQ(begin_.actions, kActionNone);  // reported once
}

TEST_F(SupervisorTest, TracksWhileATrajectoryIsActiveAndHoldsAfter) {
  enable();
  trajectory_active_ = true;
  cycle();
  EXPECT_EQ(supervisor_.state(), State::kTracking);
  trajectory_active_ = false;
  cycle();
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
}

TEST_F(SupervisorTest, DisableTurnsTorqueOffAndStopsTheTrajectory) {
  enable();
  trajectory_active_ = true;
  cycle();
  EXPECT_TRUE(supervisor_.command(Command::kDisable).accepted);
  cycle();
  EXPECT_EQ(supervisor_.state(), State::kDisabled);
  EXPECT_TRUE(begin_.actions & kActionStopTrajectory);
  EXPECT_EQ(out_[0].torque, 0.0);
  EXPECT_EQ(out_[0].request, DriveRequest::kDisable);
}

TEST_F(SupervisorTest, HoldAndCancelAreForwardedAsTrajectoryActions) {
  enable();
  EXPECT_TRUE(supervisor_.command(Command::kHold).accepted);
  cycle();
  EXPECT_TRUE(begin_.actions & kActionHoldTrajectory);
  EXPECT_TRUE(supervisor_.command(Command::kCancel).accepted);
  cycle();
  EXPECT_TRUE(begin_.actions & kActionCancelTrajectory);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
}

TEST_F(SupervisorTest, RefusesEveryCommandInvalidInDisabled) {
  expect_refused(Command::kEnable, Refusal::kNoFeedback);
  cycle();
  expect_refused(Command::kDisable, Refusal::kAlreadyDisabled);
  expect_refused(Command::kHold, Refusal::kNotEnabled);
  expect_refused(Command::kCancel, Refusal::kNotEnabled);
  expect_refused(Command::kReset, Refusal::kNothingToReset);
  expect_refused(Command::kSetMode, Refusal::kAlreadyInMode, control::ControlMode::kAdaptive);
  expect_refused(Command::kSetMode, Refusal::kInvalidMode, static_cast<control::ControlMode>(7));
  expect_refused(static_cast<Command>(42), Refusal::kInvalidCommand);
  EXPECT_EQ(supervisor_.state(), State::kDisabled);
}

TEST_F(SupervisorTest, ResetIsAcceptedWhileDisabledWhenADriveReportsAFaultOrIsNotReady) {
  cycle();
  feedback_[1].state = DriveState::kFault;
  feedback_[1].fault_code = 0xF804;
  cycle();
  ASSERT_EQ(supervisor_.state(), State::kDisabled);
  expect_refused(Command::kEnable, Refusal::kDriveFault);
  ASSERT_TRUE(supervisor_.command(Command::kReset).accepted);
  cycle();
  EXPECT_EQ(out_[1].request, DriveRequest::kFaultReset);
  cycle();
  EXPECT_EQ(out_[0].request, DriveRequest::kFaultReset);
  cycle();
  EXPECT_EQ(out_[1].request, DriveRequest::kDisable);  // fault_reset_cycles = 2
  // The drive is back and clear: enable.
  feedback_[1] = enabled_at(0.0);
  feedback_[1].state = DriveState::kDisabled;
  cycle();
  expect_refused(Command::kReset, Refusal::kNothingToReset);
  // Not ready (no fresh feedback) is reason enough too.
  feedback_[0].age_cycles = 10;
  cycle();
  EXPECT_TRUE(supervisor_.command(Command::kReset).accepted);
}

TEST_F(SupervisorTest, RefusesEveryCommandInvalidInEnabledAndTracking) {
  enable();
  expect_refused(Command::kEnable, Refusal::kAlreadyEnabled);
  expect_refused(Command::kReset, Refusal::kNothingToReset);
  trajectory_active_ = true;
  cycle();
  ASSERT_EQ(supervisor_.state(), State::kTracking);
  expect_refused(Command::kEnable, Refusal::kAlreadyEnabled);
  expect_refused(Command::kReset, Refusal::kNothingToReset);
  ASSERT_TRUE(supervisor_.command(Command::kSetMode, control::ControlMode::kPd).accepted);
  expect_refused(Command::kSetMode, Refusal::kModeSwitchInProgress,
                 control::ControlMode::kComputedTorque);
}

TEST_F(SupervisorTest, RefusesEveryCommandInvalidInFault) {
  enable();
  torque_[0] = std::numeric_limits<double>::quiet_NaN();
  cycle();
  ASSERT_EQ(supervisor_.state(), State::kFault);
  expect_refused(Command::kEnable, Refusal::kFaultLatched);
  expect_refused(Command::kDisable, Refusal::kFaultLatched);
  expect_refused(Command::kHold, Refusal::kFaultLatched);
  expect_refused(Command::kCancel, Refusal::kFaultLatched);
  EXPECT_EQ(supervisor_.state(), State::kFault);
}

TEST_F(SupervisorTest, RefusesEveryCommandInvalidInEstop) {
  enable();
  ASSERT_TRUE(supervisor_.command(Command::kEstop).accepted);
  expect_refused(Command::kEnable, Refusal::kEstopLatched);
  expect_refused(Command::kDisable, Refusal::kEstopLatched);
  expect_refused(Command::kHold, Refusal::kEstopLatched);
  expect_refused(Command::kCancel, Refusal::kEstopLatched);
  expect_refused(Command::kReset, Refusal::kQuickStopInProgress);
  EXPECT_TRUE(supervisor_.command(Command::kEstop).accepted);  // an e-stop is never refused
  EXPECT_EQ(supervisor_.state(), State::kEstop);
}

TEST_F(SupervisorTest, RefusesEnableWhileADriveIsFaultedStaleInvalidOrOutsideHardLimits) {
  feedback_[1].state = DriveState::kFault;
  cycle();
  expect_refused(Command::kEnable, Refusal::kDriveFault);
  feedback_[1] = enabled_at(0.0);
  feedback_[1].age_cycles = 4;
  cycle();
  expect_refused(Command::kEnable, Refusal::kFeedbackStale);
  feedback_[1] = enabled_at(std::numeric_limits<double>::infinity());
  cycle();
  expect_refused(Command::kEnable, Refusal::kFeedbackInvalid);
  feedback_[1] = enabled_at(2.5);
  cycle();
  expect_refused(Command::kEnable, Refusal::kOutsideHardLimits);
  feedback_[1] = enabled_at(1.9);
  cycle();
  EXPECT_TRUE(supervisor_.command(Command::kEnable).accepted);
}

TEST_F(SupervisorTest, HardLimitTripsWithItsCode) {
  enable();
  feedback_[1].position = 2.01;
  cycle();
  expect_fault(FaultCode::kHardLimit, 1);
  EXPECT_TRUE(begin_.fault_tripped);
  EXPECT_TRUE(begin_.actions & kActionStopTrajectory);
  EXPECT_EQ(supervisor_.describe(supervisor_.fault()),
            "hard_limit: joint 'b': position 2.01 outside the hard limits [-2, 2]");
}

TEST_F(SupervisorTest, FollowingErrorTripsOnlyAfterItsTimeout) {
  enable();
  desired_[0] = 0.15;  // beyond the 0.1 window
  cycles(5);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);  // 5 cycles: still within the timeout
  desired_[0] = 0.05;
  cycle();  // back inside: the count restarts
  desired_[0] = 0.15;
  cycles(5);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  cycle();  // 6th cycle in a row
  expect_fault(FaultCode::kFollowingError, 0);
  EXPECT_NEAR(supervisor_.fault().value, 0.15, 1e-12);
  EXPECT_TRUE(end_.actions & kActionStopTrajectory);
  EXPECT_EQ(supervisor_.describe(supervisor_.fault()),
            "following_error: joint 'a': following error 0.15 beyond the window 0.1 for more "
            "than 5 cycles");
}

TEST_F(SupervisorTest, StaleFeedbackTripsWhenSampleAgeExceedsLimit) {
  enable();
  feedback_[0].age_cycles = 3;
  cycle();
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  feedback_[0].age_cycles = 4;
  cycle();
  expect_fault(FaultCode::kStaleFeedback, 0);
  EXPECT_EQ(supervisor_.describe(supervisor_.fault()),
            "stale_feedback: joint 'a': sample age 4 cycles > 3");
}

TEST_F(SupervisorTest, FailedHalReadsInARowCountAsStaleFeedback) {
  enable();
  hal_status_ = hal::HalStatus::kBusError;
  cycles(3);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  cycle();
  expect_fault(FaultCode::kStaleFeedback, -1);
}

TEST_F(SupervisorTest, DriveFaultFromHalTripsWithTheDriveCode) {
  enable();
  feedback_[1].state = DriveState::kFault;
  feedback_[1].fault_code = 0x2310;
  cycle();
  expect_fault(FaultCode::kDriveFault, 1);
  EXPECT_EQ(supervisor_.describe(supervisor_.fault()),
            "drive_fault: joint 'b': drive reports a fault (error code 0x2310)");
}

TEST_F(SupervisorTest, DriveLeavingOperationEnabledTrips) {
  enable();
  feedback_[0].state = DriveState::kQuickStop;
  cycle();
  expect_fault(FaultCode::kDriveDisabled, 0);
}

TEST_F(SupervisorTest, DrivesNotEnabledInTimeTrip) {
  for (auto& f : feedback_) f.state = DriveState::kDisabled;
  cycle();
  ASSERT_TRUE(supervisor_.command(Command::kEnable).accepted);
  cycles(10);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  EXPECT_EQ(out_[0].request, DriveRequest::kEnable);
  cycle();
  expect_fault(FaultCode::kEnableTimeout, 0);
}

TEST_F(SupervisorTest, NonFiniteFeedbackTrips) {
  enable();
  feedback_[1].velocity = std::numeric_limits<double>::quiet_NaN();
  cycle();
  expect_fault(FaultCode::kNonFiniteFeedback, 1);
}

TEST_F(SupervisorTest, NonFiniteCommandTripsAndNoTorqueIsSent) {
  enable();
  torque_[1] = std::numeric_limits<double>::infinity();
  cycle();
  expect_fault(FaultCode::kNonFiniteCommand, 1);
  EXPECT_EQ(out_[1].torque, 0.0);
}

TEST_F(SupervisorTest, NnGuardTripIsAWarningByDefault) {
  enable();
  nn_[0] = 1;
  cycle();
  cycle();  // still tripped: warned once
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  EXPECT_EQ(supervisor_.warning_count(), 1u);
  bool found = false;
  SupervisorEvent e;
  while (supervisor_.poll_event(e)) {
    if (e.kind == SupervisorEvent::Kind::kWarning && e.warning == WarningCode::kNnFallback) {
      found = true;
      EXPECT_NE(supervisor_.describe(e).find("joint 'a' falls back to PD"), std::string::npos);
    }
  }
  EXPECT_TRUE(found);
}

TEST_F(SupervisorTest, NnGuardTripIsAFaultWhenConfigured) {
  config_.nn_guard_is_fault = true;
  Supervisor strict(config_);
  strict.begin_cycle({feedback_, hal_status_, false});
  strict.end_cycle({desired_, torque_, nn_, false}, out_);
  ASSERT_TRUE(strict.command(Command::kEnable).accepted);
  nn_[1] = 1;
  strict.begin_cycle({feedback_, hal_status_, false});
  const CycleResult r = strict.end_cycle({desired_, torque_, nn_, false}, out_);
  EXPECT_TRUE(r.fault_tripped);
  EXPECT_EQ(strict.state(), State::kFault);
  EXPECT_EQ(strict.fault().code, FaultCode::kNnGuard);
  EXPECT_EQ(strict.fault().joint, 1);
}

TEST_F(SupervisorTest, ConsecutiveOverrunsTripButIsolatedOnesOnlyWarn) {
  enable();
  overrun_ = true;
  cycles(2);
  overrun_ = false;
  cycle();  // breaks the run
  overrun_ = true;
  cycles(2);
  EXPECT_EQ(supervisor_.state(), State::kEnabled);
  EXPECT_EQ(supervisor_.overrun_count(), 4u);
  cycle();  // third in a row
  expect_fault(FaultCode::kOverruns, -1);
  EXPECT_EQ(supervisor_.describe(supervisor_.fault()),
            "overruns: 3 consecutive overruns (limit 3)");
}

TEST_F(SupervisorTest, FaultLatchesAndNeedsResetThenEnable) {
  enable();
  feedback_[0].position = -2.5;
  cycle();
  ASSERT_EQ(supervisor_.state(), State::kFault);
  feedback_[0].position = -1.5;  // the cause is gone, the fault stays latched
  cycles(5);
  EXPECT_EQ(supervisor_.state(), State::kFault);
  expect_refused(Command::kEnable, Refusal::kFaultLatched);
  ASSERT_TRUE(supervisor_.command(Command::kReset).accepted);
  EXPECT_EQ(supervisor_.state(), State::kDisabled);
  EXPECT_EQ(supervisor_.fault().code, FaultCode::kNone);
  cycle();
  EXPECT_EQ(out_[0].request, DriveRequest::kFaultReset);
  cycle();
  EXPECT_EQ(out_[0].request, DriveRequest::kFaultReset);
  cycle();
  EXPECT_EQ(out_[0].request, DriveRequest::kDisable);  // a 2-cycle pulse
  EXPECT_TRUE(supervisor_.command(Command::kEnable).accepted);
}

TEST_F(SupervisorTest, EstopQuickStopsThenTurnsTorqueOffAndLatchesUntilReset) {
  enable();
  trajectory_active_ = true;
  cycle();
  ASSERT_TRUE(supervisor_.command(Command::kEstop).accepted);
  for (int i = 0; i < 4; ++i) {
    cycle();
    EXPECT_EQ(out_[0].request, DriveRequest::kQuickStop) << i;
    EXPECT_EQ(out_[0].torque, 0.0);
    if (i == 0) {
      EXPECT_TRUE(begin_.actions & kActionStopTrajectory);
    }
    if (i < 3) {
      expect_refused(Command::kReset, Refusal::kQuickStopInProgress);
    }
  }
  cycle();
  EXPECT_EQ(out_[0].request, DriveRequest::kDisable);
  EXPECT_EQ(supervisor_.state(), State::kEstop);
  ASSERT_TRUE(supervisor_.command(Command::kReset).accepted);
  EXPECT_EQ(supervisor_.state(), State::kDisabled);
  cycles(3);
  EXPECT_TRUE(supervisor_.command(Command::kEnable).accepted);
}

TEST_F(SupervisorTest, TorqueLimitsAreAppliedLastAndSaturationIsCounted) {
  enable();
  torque_ = {7.0, -9.0};
  cycles(3);
  EXPECT_DOUBLE_EQ(out_[0].torque, 5.0);
  EXPECT_DOUBLE_EQ(out_[1].torque, -5.0);
  EXPECT_EQ(end_.saturated_joints, 2);
  torque_ = {4.9, -6.0};
  cycle();
  EXPECT_DOUBLE_EQ(out_[0].torque, 4.9);
  EXPECT_EQ(end_.saturated_joints, 1);
  EXPECT_EQ(supervisor_.saturation_count(0), 3u);
  EXPECT_EQ(supervisor_.saturation_count(1), 4u);
  EXPECT_EQ(supervisor_.saturation_total(), 7u);
}

TEST_F(SupervisorTest, ModeSwitchWithTorqueOnBlendsWithoutATorqueStep) {
  enable();
  torque_ = {3.0, 0.5};  // old law
  cycles(3);
  ASSERT_TRUE(supervisor_.command(Command::kSetMode, control::ControlMode::kPd).accepted);
  EXPECT_EQ(supervisor_.mode(), control::ControlMode::kPd);
  torque_ = {-1.0, 0.5};  // the new law asks for 4 N·m less on joint a
  double previous = 3.0;
  double max_step = 0.0;
  for (int i = 0; i < 10; ++i) {
    cycle();
    if (i == 0) {
      EXPECT_TRUE(begin_.actions & kActionModeChanged);
      EXPECT_DOUBLE_EQ(out_[0].torque, 3.0);  // continuous at the switch
    }
    max_step = std::max(max_step, std::abs(out_[0].torque - previous));
    previous = out_[0].torque;
    EXPECT_DOUBLE_EQ(out_[1].torque, 0.5);
  }
  // Smoothstep over 10 cycles: per-cycle change ≤ 1.5 · 4 / 10 instead of a 4 N·m step.
  EXPECT_LE(max_step, 1.5 * 4.0 / 10.0 + 1e-12);
  EXPECT_GT(max_step, 0.0);
  cycle();
  EXPECT_DOUBLE_EQ(out_[0].torque, -1.0);
  EXPECT_FALSE(supervisor_.blending());
  EXPECT_TRUE(
      supervisor_.command(Command::kSetMode, control::ControlMode::kComputedTorque).accepted);
}

TEST_F(SupervisorTest, ModeSwitchWithTorqueOffIsImmediate) {
  cycle();
  ASSERT_TRUE(
      supervisor_.command(Command::kSetMode, control::ControlMode::kComputedTorque).accepted);
  EXPECT_FALSE(supervisor_.blending());
  cycle();
  EXPECT_TRUE(begin_.actions & kActionModeChanged);
  EXPECT_TRUE(supervisor_.command(Command::kSetMode, control::ControlMode::kPd).accepted);
}

TEST_F(SupervisorTest, WrongSizedSpansTripWithTorqueOnAndSendNothingButDisable) {
  enable();
  std::vector<double> one = {0.0};
  supervisor_.begin_cycle({feedback_, hal_status_, false});
  const CycleResult r = supervisor_.end_cycle({one, torque_, nn_, false}, out_);
  EXPECT_TRUE(r.fault_tripped);
  EXPECT_EQ(supervisor_.fault().code, FaultCode::kSizeMismatch);
  EXPECT_EQ(out_[0].request, DriveRequest::kDisable);
}

TEST_F(SupervisorTest, EventsReportStateChangesFaultsAndRefusals) {
  enable();
  feedback_[0].position = 3.0;
  cycle();
  supervisor_.command(Command::kEnable);
  std::vector<std::string> texts;
  SupervisorEvent e;
  while (supervisor_.poll_event(e)) texts.push_back(supervisor_.describe(e));
  ASSERT_GE(texts.size(), 4u);
  EXPECT_NE(texts[0].find("state disabled → enabled"), std::string::npos) << texts[0];
  EXPECT_NE(texts[1].find("fault hard_limit: joint 'a'"), std::string::npos) << texts[1];
  EXPECT_NE(texts[2].find("state enabled → fault"), std::string::npos) << texts[2];
  EXPECT_NE(texts[3].find("command enable refused in state fault"), std::string::npos) << texts[3];
}

TEST_F(SupervisorTest, CommandsAndCyclesDoNotAllocate) {
  cycle();
  testing::ScopedAllocationCounter counter;
  for (int round = 0; round < 50; ++round) {
    supervisor_.command(Command::kEnable);
    trajectory_active_ = round % 2 == 0;
    cycles(3);
    supervisor_.command(Command::kSetMode,
                        round % 2 ? control::ControlMode::kPd : control::ControlMode::kAdaptive);
    torque_ = {6.0, -2.0};
    cycles(12);
    supervisor_.command(Command::kHold);
    overrun_ = true;
    cycles(3);  // overrun fault
    overrun_ = false;
    supervisor_.command(Command::kReset);
    cycles(3);
    supervisor_.command(Command::kEstop);
    cycles(6);
    supervisor_.command(Command::kReset);
    cycles(3);
    SupervisorEvent e;
    while (supervisor_.poll_event(e)) {
    }
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(supervisor_.saturation_total(), 0u);
}

TEST(SupervisorConfigTest, ValidateNamesKeyPathAndValue) {
  SupervisorConfig c = test_config();
  EXPECT_NO_THROW(validate(c));
  c.joints[1].max_torque = 0.0;
  try {
    validate(c);
    FAIL();
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(), "safety.joints[1].max_torque: 0 must be > 0");
  }
  c = test_config();
  c.joints[0].max_position = -3.0;
  try {
    validate(c, "daemon.safety");
    FAIL();
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "daemon.safety.joints[0].max_position: -3 must be finite and > min_position (-2)");
  }
  c = test_config();
  c.mode_blend_cycles = 0;
  EXPECT_THROW(validate(c), base::ConfigError);
  c = test_config();
  c.event_capacity = 100;
  EXPECT_THROW(validate(c), base::ConfigError);
  EXPECT_THROW(Supervisor{c}, base::ConfigError);
  control::ControlMode m = control::ControlMode::kPd;
  EXPECT_TRUE(parse("computed_torque", m));
  EXPECT_EQ(m, control::ControlMode::kComputedTorque);
  EXPECT_FALSE(parse("pid", m));
}

}  // namespace
// A flexible joint (K = 30 N·m/rad, joint 10's) with a link-side encoder: the supervisor sees the
// motor at θl + τ/K + `noise` and the controller's predicted link torque τ.
class LinkConsistencyTest : public SupervisorTest {
 protected:
  LinkConsistencyTest() {
    config_.joints[0].stiffness = 30.0;
    config_.link_consistency_tolerance = 0.02;
    config_.link_consistency_cycles = 50;
  }
  void SetUp() override { supervisor_ptr_ = std::make_unique<Supervisor>(config_); }
  // `predicted`: the link torque the controller reports (NaN: none; default: the true one).
  void link_cycle(double link, double tau, double motor_offset, double predicted = kTrueTorque) {
    feedback_[0].position = link + tau / 30.0 + motor_offset;
    feedback_[0].has_link_position = true;
    feedback_[0].link_position = link;
    link_torque_[0] = predicted == kTrueTorque ? tau : predicted;
    Supervisor& s = *supervisor_ptr_;
    begin_ = s.begin_cycle({feedback_, hal_status_, overrun_});
    ControlInput in{desired_, torque_, nn_, trajectory_active_};
    in.link_torque = link_torque_;
    desired_[0] = feedback_[0].position;
    end_ = s.end_cycle(in, out_);
  }
  void enable_linked() {
    link_cycle(0.0, 0.0, 0.0);
    ASSERT_TRUE(supervisor_ptr_->command(Command::kEnable).accepted);
    link_cycle(0.0, 0.0, 0.0);
  }
  static constexpr double kTrueTorque = 1e300;
  std::unique_ptr<Supervisor> supervisor_ptr_;
  std::vector<double> link_torque_ = {0.0, 0.0};
};

TEST_F(LinkConsistencyTest, NormalDeflectionUnderLoadNeverTrips) {
  enable_linked();
  // 10 s at 1 kHz: the link swings ±0.5 rad under up to 1.5 N·m (a deflection of 0.05 rad, more
  // than twice the tolerance), the prediction off by up to 0.015 rad (a torque error of 0.45 N·m).
  for (int k = 0; k < 10000; ++k) {
    const double s = std::sin(2.0 * M_PI * k / 2000.0);
    link_cycle(0.5 * s, 1.5 * s, 0.015 * std::cos(2.0 * M_PI * k / 700.0));
  }
  EXPECT_EQ(supervisor_ptr_->state(), State::kEnabled);
  EXPECT_EQ(supervisor_ptr_->fault().code, FaultCode::kNone);
  // A transient beyond the tolerance shorter than the window (50 cycles) passes too.
  for (int k = 0; k < 50; ++k) link_cycle(0.2, 1.0, 0.03);
  link_cycle(0.2, 1.0, 0.0);
  for (int k = 0; k < 50; ++k) link_cycle(0.2, 1.0, 0.03);
  EXPECT_EQ(supervisor_ptr_->state(), State::kEnabled);
}

TEST_F(LinkConsistencyTest, EncoderOffsetTripsAfterTheWindowNamingJointAndBothDeflections) {
  enable_linked();
  // 15/16 N·m through K = 30: 1/32 rad of explained deflection (values exact in binary).
  for (int k = 0; k < 100; ++k) link_cycle(0.0, 0.9375, 0.0);
  // The motor encoder jumps by 1/16 rad (slipped counts): the PD cannot see it, the link can.
  for (int k = 0; k < 50; ++k) link_cycle(0.0, 0.9375, 0.0625);
  EXPECT_EQ(supervisor_ptr_->state(), State::kEnabled);  // 50 cycles: still within the window
  link_cycle(0.0, 0.9375, 0.0625);                       // the 51st in a row
  EXPECT_EQ(supervisor_ptr_->state(), State::kFault);
  const FaultInfo& f = supervisor_ptr_->fault();
  EXPECT_EQ(f.code, FaultCode::kLinkConsistency);
  EXPECT_EQ(f.joint, 0);
  EXPECT_EQ(f.value, 0.09375);     // measured θm − θl
  EXPECT_EQ(f.expected, 0.03125);  // τ/K
  EXPECT_EQ(f.limit, 0.02);
  EXPECT_EQ(out_[0].torque, 0.0);
  EXPECT_EQ(supervisor_ptr_->describe(f),
            "link_consistency: joint 'a': deflection θm − θl 0.09375 rad but the link torque "
            "explains 0.03125 rad (difference beyond 0.02 for more than 50 cycles)");
}

TEST_F(LinkConsistencyTest, RigidJointExpectsNoDeflectionAndJointsWithoutLinkEncoderAreSkipped) {
  enable_linked();
  // Joint b is rigid (stiffness 0): with a link encoder 0.05 rad apart it trips.
  feedback_[1].has_link_position = true;
  feedback_[1].link_position = feedback_[1].position - 0.05;
  for (int k = 0; k < 51; ++k) link_cycle(0.0, 0.0, 0.0);
  EXPECT_EQ(supervisor_ptr_->fault().code, FaultCode::kLinkConsistency);
  EXPECT_EQ(supervisor_ptr_->fault().joint, 1);
  EXPECT_NEAR(supervisor_ptr_->fault().expected, 0.0, 0.0);
}

TEST_F(LinkConsistencyTest, AJointWithoutATorquePredictionIsNotChecked) {
  enable_linked();
  // NaN: the controller predicted no link torque for joint a; 200 cycles 0.1 rad apart pass.
  for (int k = 0; k < 200; ++k) {
    link_cycle(0.0, 0.5, 0.1, std::numeric_limits<double>::quiet_NaN());
  }
  EXPECT_EQ(supervisor_ptr_->state(), State::kEnabled);
  EXPECT_EQ(supervisor_ptr_->fault().code, FaultCode::kNone);
}

TEST_F(SupervisorTest, OutputWeightAtItsBoundWarnsOncePerEnableNamingJointAndValue) {
  SupervisorConfig c = config_;
  c.joints[1].output_weight_bound = 0.99;
  Supervisor s(c);
  std::vector<double> w3 = {0.5, 0.5};
  auto step = [&] {
    s.begin_cycle({feedback_, hal_status_, overrun_});
    ControlInput in{desired_, torque_, nn_, trajectory_active_};
    in.output_weight = w3;
    s.end_cycle(in, out_);
  };
  step();
  ASSERT_TRUE(s.command(Command::kEnable).accepted);
  step();
  w3[1] = 0.98;
  step();
  EXPECT_EQ(s.warning_count(), 0u);
  EXPECT_EQ(s.output_weight_bound_mask(), 0u);
  w3[1] = 0.99;  // the projection holds it exactly at the box
  w3[0] = 5.0;   // joint a has no bound configured (0): never warned
  for (int k = 0; k < 100; ++k) step();
  EXPECT_EQ(s.warning_count(), 1u);
  EXPECT_EQ(s.output_weight_bound_mask(), 0b10u);
  EXPECT_EQ(s.state(), State::kEnabled);  // a warning, not a fault
  SupervisorEvent e, warning;
  while (s.poll_event(e)) {
    if (e.kind == SupervisorEvent::Kind::kWarning) warning = e;
  }
  EXPECT_EQ(warning.warning, WarningCode::kOutputWeightBound);
  EXPECT_EQ(warning.joint, 1);
  EXPECT_EQ(warning.value, 0.99);
  EXPECT_EQ(warning.limit, 0.99);
  EXPECT_NE(s.describe(warning).find("warning output_weight_bound: joint 'b': max |ω3| 0.99 "
                                     "reached its bound 0.99"),
            std::string::npos)
      << s.describe(warning);
  // A new enable re-arms it.
  ASSERT_TRUE(s.command(Command::kDisable).accepted);
  step();
  ASSERT_TRUE(s.command(Command::kEnable).accepted);
  step();
  EXPECT_EQ(s.warning_count(), 2u);
  // RT-safe: no allocation while held at the bound.
  testing::ScopedAllocationCounter counter;
  for (int k = 0; k < 100; ++k) step();
  EXPECT_EQ(counter.count(), 0u);
}

TEST(SupervisorConfigTest, RejectsBadLinkConsistencyAndStiffnessNamingKeyAndValue) {
  SupervisorConfig c = test_config();
  c.link_consistency_tolerance = 0.0;
  EXPECT_THROW(
      {
        try {
          validate(c);
        } catch (const base::ConfigError& e) {
          EXPECT_STREQ(e.what(), "safety.link_consistency_tolerance: 0 must be > 0");
          throw;
        }
      },
      base::ConfigError);
  c = test_config();
  c.link_consistency_cycles = 0;
  EXPECT_THROW(validate(c), base::ConfigError);
  c = test_config();
  c.joints[1].stiffness = -1.0;
  try {
    validate(c);
    ADD_FAILURE() << "accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(), "safety.joints[1].stiffness: -1 must be ≥ 0");
  }
}

}  // namespace trocar::safety

#include "trocar/canopen/cia402.hpp"

#include <gtest/gtest.h>

#include <array>
#include <utility>

namespace trocar::canopen {
namespace {

using hal::DriveRequest;

TEST(StatuswordTest, DecodesEveryStateFromItsCanonicalBits) {
  EXPECT_EQ(decode_statusword(0x0000), State::kNotReadyToSwitchOn);
  EXPECT_EQ(decode_statusword(0x0040), State::kSwitchOnDisabled);
  EXPECT_EQ(decode_statusword(0x0021), State::kReadyToSwitchOn);
  EXPECT_EQ(decode_statusword(0x0023), State::kSwitchedOn);
  EXPECT_EQ(decode_statusword(0x0027), State::kOperationEnabled);
  EXPECT_EQ(decode_statusword(0x0007), State::kQuickStopActive);
  EXPECT_EQ(decode_statusword(0x000F), State::kFaultReactionActive);
  EXPECT_EQ(decode_statusword(0x0008), State::kFault);
}

TEST(StatuswordTest, IgnoresDontCareBitsAsRealDrivesSetThem) {
  EXPECT_EQ(decode_statusword(0x0250), State::kSwitchOnDisabled);  // remote + voltage.
  EXPECT_EQ(decode_statusword(0x0231), State::kReadyToSwitchOn);
  EXPECT_EQ(decode_statusword(0x1237), State::kOperationEnabled);  // + follows command.
  EXPECT_EQ(decode_statusword(0x0617), State::kQuickStopActive);   // + target reached.
  EXPECT_EQ(decode_statusword(0x0228), State::kFault);             // quick stop bit is don't-care.
  EXPECT_EQ(decode_statusword(0xFFB0), State::kNotReadyToSwitchOn);  // all upper bits set.
}

TEST(StatuswordTest, EveryStatuswordMatchesAtMostOneStateAndTheRestAreInvalid) {
  // Independent reference: the (mask, value) pairs of the CiA 402 state coding table.
  constexpr std::array<std::pair<std::uint16_t, std::uint16_t>, 8> kTable = {{{0x4F, 0x00},
                                                                              {0x4F, 0x40},
                                                                              {0x6F, 0x21},
                                                                              {0x6F, 0x23},
                                                                              {0x6F, 0x27},
                                                                              {0x6F, 0x07},
                                                                              {0x4F, 0x0F},
                                                                              {0x4F, 0x08}}};
  int invalid = 0;
  for (std::uint32_t s = 0; s <= 0xFFFF; ++s) {
    int matches = 0;
    int which = -1;
    for (std::size_t i = 0; i < kTable.size(); ++i) {
      if ((s & kTable[i].first) == kTable[i].second) {
        ++matches;
        which = static_cast<int>(i);
      }
    }
    ASSERT_LE(matches, 1) << std::hex << s;
    const State decoded = decode_statusword(static_cast<std::uint16_t>(s));
    if (matches == 0) {
      ASSERT_EQ(decoded, State::kInvalid) << std::hex << s;
      ++invalid;
    } else {
      ASSERT_EQ(static_cast<int>(decoded), which) << std::hex << s;
    }
  }
  EXPECT_GT(invalid, 0);
  for (const int s : {0x0001, 0x0003, 0x0041, 0x0048, 0x0009, 0x0061, 0x0067}) {
    EXPECT_EQ(decode_statusword(static_cast<std::uint16_t>(s)), State::kInvalid) << std::hex << s;
  }
}

TEST(StatuswordTest, MapsStatesToHalDriveStates) {
  EXPECT_EQ(to_drive_state(State::kSwitchOnDisabled), hal::DriveState::kDisabled);
  EXPECT_EQ(to_drive_state(State::kSwitchedOn), hal::DriveState::kDisabled);
  EXPECT_EQ(to_drive_state(State::kOperationEnabled), hal::DriveState::kEnabled);
  EXPECT_EQ(to_drive_state(State::kQuickStopActive), hal::DriveState::kQuickStop);
  EXPECT_EQ(to_drive_state(State::kFaultReactionActive), hal::DriveState::kFault);
  EXPECT_EQ(to_drive_state(State::kFault), hal::DriveState::kFault);
  EXPECT_EQ(to_drive_state(State::kInvalid), hal::DriveState::kUnknown);
}

TEST(ControlwordTest, DecodesCommandsWithPriorityOfDisableVoltageAndQuickStop) {
  EXPECT_EQ(decode_controlword(0x0000), Command::kDisableVoltage);
  EXPECT_EQ(decode_controlword(0x000D), Command::kDisableVoltage);  // bit 1 clear wins.
  EXPECT_EQ(decode_controlword(0x0002), Command::kQuickStop);
  EXPECT_EQ(decode_controlword(0x000B), Command::kQuickStop);
  EXPECT_EQ(decode_controlword(0x0006), Command::kShutdown);
  EXPECT_EQ(decode_controlword(0x000E), Command::kShutdown);
  EXPECT_EQ(decode_controlword(0x0007), Command::kSwitchOn);
  EXPECT_EQ(decode_controlword(0x000F), Command::kEnableOperation);
}

class DriveStateMachineTest : public ::testing::Test {
 protected:
  void SetUp() override { m.power_up(); }
  void reach(State target) {
    if (target == State::kSwitchOnDisabled) return;
    m.apply_controlword(cw::kShutdown);
    if (target == State::kReadyToSwitchOn) return;
    m.apply_controlword(cw::kSwitchOn);
    if (target == State::kSwitchedOn) return;
    m.apply_controlword(cw::kEnableOperation);
    if (target == State::kOperationEnabled) return;
    m.apply_controlword(cw::kQuickStop);
  }
  DriveStateMachine m;
};

TEST_F(DriveStateMachineTest, PowersUpIntoSwitchOnDisabled) {
  DriveStateMachine fresh;
  EXPECT_EQ(fresh.state(), State::kNotReadyToSwitchOn);
  EXPECT_FALSE(fresh.apply_controlword(cw::kShutdown));  // commands ignored before power-up.
  fresh.power_up();
  EXPECT_EQ(fresh.state(), State::kSwitchOnDisabled);
  EXPECT_EQ(decode_statusword(fresh.statusword()), State::kSwitchOnDisabled);
}

TEST_F(DriveStateMachineTest, Transitions2To4EnableOperation) {
  EXPECT_TRUE(m.apply_controlword(cw::kShutdown));
  EXPECT_EQ(m.state(), State::kReadyToSwitchOn);
  EXPECT_TRUE(m.apply_controlword(cw::kSwitchOn));
  EXPECT_EQ(m.state(), State::kSwitchedOn);
  EXPECT_TRUE(m.apply_controlword(cw::kEnableOperation));
  EXPECT_EQ(m.state(), State::kOperationEnabled);
  EXPECT_EQ(decode_statusword(m.statusword()), State::kOperationEnabled);
  EXPECT_NE(m.statusword() & sw::kVoltageEnabled, 0);
  EXPECT_TRUE(m.power_stage_on());
}

TEST_F(DriveStateMachineTest, EnableOperationFromReadySwitchesOnFirst) {
  reach(State::kReadyToSwitchOn);
  m.apply_controlword(cw::kEnableOperation);  // transition 3 only.
  EXPECT_EQ(m.state(), State::kSwitchedOn);
  m.apply_controlword(cw::kEnableOperation);  // then 4.
  EXPECT_EQ(m.state(), State::kOperationEnabled);
}

TEST_F(DriveStateMachineTest, Transitions5To10LeaveOperationAndSwitchedOn) {
  reach(State::kOperationEnabled);
  m.apply_controlword(cw::kSwitchOn);  // 5 (disable operation)
  EXPECT_EQ(m.state(), State::kSwitchedOn);
  m.apply_controlword(cw::kShutdown);  // 6
  EXPECT_EQ(m.state(), State::kReadyToSwitchOn);
  m.apply_controlword(cw::kDisableVoltage);  // 7
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
  reach(State::kOperationEnabled);
  m.apply_controlword(cw::kShutdown);  // 8
  EXPECT_EQ(m.state(), State::kReadyToSwitchOn);
  reach(State::kOperationEnabled);
  m.apply_controlword(cw::kDisableVoltage);  // 9
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
  reach(State::kSwitchedOn);
  m.apply_controlword(cw::kQuickStop);  // 10
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
}

TEST_F(DriveStateMachineTest, Transitions11And12QuickStopThenDisabled) {
  reach(State::kOperationEnabled);
  m.apply_controlword(cw::kQuickStop);  // 11
  EXPECT_EQ(m.state(), State::kQuickStopActive);
  EXPECT_EQ(decode_statusword(m.statusword()), State::kQuickStopActive);
  m.apply_controlword(cw::kEnableOperation);  // 16 not allowed with option 2.
  EXPECT_EQ(m.state(), State::kQuickStopActive);
  m.complete_quick_stop();  // 12 automatic after the ramp
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
  reach(State::kQuickStopActive);
  m.apply_controlword(cw::kDisableVoltage);  // 12 by command
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
}

TEST_F(DriveStateMachineTest, QuickStopOptionsDecideTheEndState) {
  m.set_quick_stop_option(6);
  reach(State::kQuickStopActive);
  m.complete_quick_stop();
  EXPECT_EQ(m.state(), State::kQuickStopActive);  // 5..7 stay in quick stop active.
  m.apply_controlword(cw::kEnableOperation);      // 16
  EXPECT_EQ(m.state(), State::kOperationEnabled);
  m.set_quick_stop_option(0);
  m.apply_controlword(cw::kQuickStop);  // option 0: disable drive function at once.
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
}

TEST_F(DriveStateMachineTest, Transitions13To15FaultReactionFaultAndResetOnRisingEdge) {
  reach(State::kOperationEnabled);
  m.raise_fault(0x2310);  // 13
  EXPECT_EQ(m.state(), State::kFaultReactionActive);
  EXPECT_FALSE(m.power_stage_on());
  EXPECT_FALSE(m.apply_controlword(cw::kFaultReset));  // no reset during the reaction.
  m.complete_fault_reaction();                         // 14
  EXPECT_EQ(m.state(), State::kFault);
  EXPECT_EQ(m.error_code(), 0x2310);
  EXPECT_FALSE(m.apply_controlword(cw::kFaultReset));  // bit 7 held high: no rising edge.
  m.apply_controlword(cw::kDisableVoltage);
  EXPECT_TRUE(m.apply_controlword(cw::kFaultReset));  // 15 on the edge.
  EXPECT_EQ(m.state(), State::kSwitchOnDisabled);
  EXPECT_EQ(m.error_code(), 0);
}

TEST_F(DriveStateMachineTest, FaultIsReachableFromEveryOperatingState) {
  for (const State s : {State::kSwitchOnDisabled, State::kReadyToSwitchOn, State::kSwitchedOn,
                        State::kOperationEnabled, State::kQuickStopActive}) {
    DriveStateMachine d;
    d.power_up();
    m = d;
    reach(s);
    ASSERT_EQ(m.state(), s);
    m.raise_fault(0x1000);
    EXPECT_EQ(m.state(), State::kFaultReactionActive) << to_string(s);
  }
}

TEST(SequencerTest, WalksADriveToOperationEnabled) {
  Sequencer seq;
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kSwitchOnDisabled), cw::kShutdown);
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kReadyToSwitchOn), cw::kSwitchOn);
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kSwitchedOn), cw::kEnableOperation);
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kOperationEnabled), cw::kEnableOperation);
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kFault), cw::kDisableVoltage);  // no auto-reset.
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kQuickStopActive), cw::kDisableVoltage);
  EXPECT_EQ(seq.next(DriveRequest::kEnable, State::kInvalid), cw::kDisableVoltage);
}

TEST(SequencerTest, DisableAndQuickStopMapToTheirCommands) {
  Sequencer seq;
  EXPECT_EQ(seq.next(DriveRequest::kDisable, State::kOperationEnabled), cw::kDisableVoltage);
  EXPECT_EQ(seq.next(DriveRequest::kQuickStop, State::kOperationEnabled), cw::kQuickStop);
}

TEST(SequencerTest, FaultResetIsARisingEdgeRepeatedWhileInFault) {
  Sequencer seq;
  EXPECT_EQ(seq.next(DriveRequest::kFaultReset, State::kFault), cw::kFaultReset);
  EXPECT_EQ(seq.next(DriveRequest::kFaultReset, State::kFault), cw::kDisableVoltage);
  EXPECT_EQ(seq.next(DriveRequest::kFaultReset, State::kFault), cw::kFaultReset);
  EXPECT_EQ(seq.next(DriveRequest::kFaultReset, State::kSwitchOnDisabled), cw::kDisableVoltage);
}

TEST(SequencerTest, ClosedLoopWithDriveEnablesInThreeCyclesAndResetsAFault) {
  Sequencer seq;
  DriveStateMachine drive;
  drive.power_up();
  int cycles = 0;
  while (drive.state() != State::kOperationEnabled && cycles < 10) {
    drive.apply_controlword(seq.next(DriveRequest::kEnable, decode_statusword(drive.statusword())));
    ++cycles;
  }
  EXPECT_EQ(cycles, 3);
  drive.raise_fault(0x3210);
  drive.complete_fault_reaction();
  cycles = 0;
  while (drive.state() != State::kSwitchOnDisabled && cycles < 10) {
    drive.apply_controlword(
        seq.next(DriveRequest::kFaultReset, decode_statusword(drive.statusword())));
    ++cycles;
  }
  EXPECT_EQ(drive.state(), State::kSwitchOnDisabled);
  EXPECT_LE(cycles, 2);
}

}  // namespace
}  // namespace trocar::canopen

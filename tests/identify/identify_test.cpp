#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "trocar/identify/excitation.hpp"
#include "trocar/identify/stiffness.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/sim_bus/sim_bus.hpp"

namespace trocar::identify {
namespace {

// One tracked joint of the simulated arm (the default Table 1 plant, joints 10 and 11) stepped
// by the step excitation under the shipped PD gains while the other is held at rest, recorded as
// a drive reports it: motor encoder (and link encoder when configured), actual torque.
class StiffnessTest : public ::testing::Test {
 protected:
  static JointRecording record(int joint, double link_resolution) {
    sim_bus::SimBusConfig c;
    c.link_encoder_resolution = link_resolution;
    sim_bus::SimBus bus(c);
    bus.configure();
    bus.activate();
    const double t = bus.period();
    // The shipped sim config's gains of joints 10 and 11.
    const double kp[2] = {120.0, 179.0}, kd[2] = {8.0, 7.0};
    std::vector<hal::JointFeedback> fb(2);
    std::vector<hal::JointCommand> cmd(2);
    (void)bus.read(fb);
    const double start[2] = {fb[0].position, fb[1].position};
    const std::vector<RestPoint> train = step_excitation(start[joint], StepExcitationConfig{});
    const double duration = train.back().time_s;
    JointRecording r;
    r.period_s = t;
    std::vector<double> effort;
    double prev[2] = {start[0], start[1]};
    for (int k = 0; k * t <= duration; ++k) {
      (void)bus.read(fb);
      r.motor_position.push_back(fb[static_cast<std::size_t>(joint)].position);
      effort.push_back(fb[static_cast<std::size_t>(joint)].effort);
      if (link_resolution > 0.0) {
        EXPECT_TRUE(fb[static_cast<std::size_t>(joint)].has_link_position);
        r.link_position.push_back(fb[static_cast<std::size_t>(joint)].link_position);
      }
      for (std::size_t j = 0; j < 2; ++j) {
        const double target =
            static_cast<int>(j) == joint ? excitation_position(train, k * t) : start[j];
        const double vel = (fb[j].position - prev[j]) / t;  // what a 1 kHz loop differentiates
        prev[j] = fb[j].position;
        cmd[j].request = hal::DriveRequest::kEnable;
        cmd[j].torque = kp[j] * (target - fb[j].position) - kd[j] * vel;
      }
      (void)bus.write(cmd);
    }
    // The drive reports at k+1 the torque it applied over [k, k+1).
    for (std::size_t k = 0; k + 1 < effort.size(); ++k) r.torque.push_back(effort[k + 1]);
    r.motor_position.pop_back();
    if (!r.link_position.empty()) r.link_position.pop_back();
    return r;
  }
};

StiffnessOptions opts() { return StiffnessOptions{}; }

// sim/plant/config/laparoscopic_arm.yaml: K of joints 10 and 11, and joint 11's link inertia
// about its own axis (roll inertia plus the jaw's 2 mm offset: what its CAD gives).
const double kTrueStiffness[2] = {30.0, 2.0};
const double kJoint11LinkInertia = 2.0e-5 + 0.12 * 0.002 * 0.002;

void print(const char* what, const StiffnessEstimate& e) {
  std::printf(
      "%s (%s): K %.4g ± %.2g N·m/rad, D %.3g ± %.2g, Jm %.4g, Jl %.4g, locked-rotor "
      "%.3g Hz, link mode %.3g Hz, K from torque %.4g ± %.2g; residual %.3g (rigid %.3g) "
      "of %.3g N·m\n",
      what, e.method.c_str(), e.stiffness, e.stiffness_sigma, e.damping, e.damping_sigma,
      e.motor_inertia, e.link_inertia, e.locked_rotor_hz, e.link_mode_hz, e.stiffness_from_torque,
      e.stiffness_from_torque_sigma, e.residual_rms, e.rigid_residual_rms, e.torque_rms);
}

// Joint 10's link (3.4e-3 kg·m²) is a ninth of its rotor: the 15 Hz pair of anti-resonance and
// resonance is in the motor's own data, and the two-mass fit finds K, Jl and the mode.
TEST_F(StiffnessTest, FindsJoint10StiffnessFromMotorSideDataAlone) {
  const StiffnessEstimate e = estimate_stiffness(record(0, 0.0), opts());
  print("joint 10, motor encoder", e);
  EXPECT_EQ(e.method, "motor side only");
  EXPECT_NEAR(e.stiffness, kTrueStiffness[0], 0.05 * kTrueStiffness[0]);
  EXPECT_NEAR(e.link_inertia, 3.4e-3, 0.2 * 3.4e-3);
  EXPECT_NEAR(e.locked_rotor_hz, 15.0, 1.5);
  EXPECT_LT(e.stiffness_sigma, 0.05 * e.stiffness);
  // The transmission mode explains most of what a rigid joint cannot.
  EXPECT_LT(e.residual_rms, 0.5 * e.rigid_residual_rms);
}

// A recording with missed ticks: 3 samples cut out every 0.9 s, as an overrun leaves it. Each
// stretch is fitted on its own (the link simulated anew), and K is found as from the whole.
TEST_F(StiffnessTest, FindsJoint10StiffnessAcrossMissedTicks) {
  const JointRecording whole = record(0, 0.0);
  JointRecording r;
  r.period_s = whole.period_s;
  for (std::size_t k = 0; k < whole.motor_position.size(); ++k) {
    if (k % 900 < 3 && k > 3) {
      if (k % 900 == 0) r.breaks.push_back(r.motor_position.size());
      continue;
    }
    r.motor_position.push_back(whole.motor_position[k]);
    r.torque.push_back(whole.torque[k]);
  }
  ASSERT_EQ(r.breaks.size(), 9u);
  const StiffnessEstimate e = estimate_stiffness(r, opts());
  print("joint 10, motor encoder, 10 stretches", e);
  EXPECT_NEAR(e.stiffness, kTrueStiffness[0], 0.05 * kTrueStiffness[0]);
  // 10 stretches of 0.9 s less 0.55 s each.
  EXPECT_LT(e.samples, 3600u);
}

// Late ticks as the real-time plant makes them: every 40th tick a period is missed, the drive
// holding its torque over both while the recording has no sample between. Filled in (position
// interpolated, torque held) and left out of the fit, the physics stays one stretch.
TEST_F(StiffnessTest, FindsJoint10StiffnessAcrossFilledLatePeriods) {
  const JointRecording whole = record(0, 0.0);
  JointRecording r;
  r.period_s = whole.period_s;
  for (std::size_t k = 0; k < whole.motor_position.size(); ++k) {
    if (k % 40 == 39) {
      // What the recording misses: interpolated; its torque is the one held over it.
      r.filled.push_back(r.motor_position.size());
      const double next = k + 1 < whole.motor_position.size() ? whole.motor_position[k + 1]
                                                              : whole.motor_position[k];
      r.motor_position.push_back(0.5 * (whole.motor_position[k - 1] + next));
    } else {
      r.motor_position.push_back(whole.motor_position[k]);
    }
    r.torque.push_back(whole.torque[k]);
  }
  const StiffnessEstimate e = estimate_stiffness(r, opts());
  print("joint 10, motor encoder, every 40th period filled", e);
  EXPECT_NEAR(e.stiffness, kTrueStiffness[0], 0.05 * kTrueStiffness[0]);
  // 11 of every 40 rows left out around the fills.
  EXPECT_LT(e.samples, whole.motor_position.size() * 3 / 4);
}

// Joint 11's link (2e-5 kg·m²) is 1/1500 of its rotor and its torque (~2e-3 N·m) is below the
// drive's own friction (0.05 N·m): the motor cannot weigh it. The estimator says so instead of
// returning a number.
TEST_F(StiffnessTest, RefusesJoint11FromMotorSideDataAloneNamingWhy) {
  try {
    const StiffnessEstimate e = estimate_stiffness(record(1, 0.0), opts());
    print("joint 11, motor encoder", e);
    ADD_FAILURE() << "an estimate from data that shows no transmission mode";
  } catch (const std::runtime_error& ex) {
    std::printf("joint 11, motor encoder: %s\n", ex.what());
    EXPECT_THAT(ex.what(), ::testing::HasSubstr("shows no transmission mode"));
    EXPECT_THAT(ex.what(), ::testing::HasSubstr("use a link encoder"));
  }
}

TEST_F(StiffnessTest, FindsJoint10StiffnessFromTorqueVersusDeflection) {
  const StiffnessEstimate e = estimate_stiffness(record(0, 1.5e-5), opts());
  print("joint 10, link encoder", e);
  EXPECT_TRUE(e.link_encoder);
  EXPECT_EQ(e.method, "torque vs deflection");
  EXPECT_NEAR(e.stiffness, kTrueStiffness[0], 0.05 * kTrueStiffness[0]);
  EXPECT_NEAR(e.link_mode_hz, 15.0, 1.5);
}

// With a link encoder joint 11's own mode (50 Hz) is plain in the link's data; with the
// instrument's inertia from its model, K follows. The torque against the deflection is printed
// as the cross-check it is (biased here by the drive's friction, which dwarfs the spring's).
TEST_F(StiffnessTest, FindsJoint11StiffnessFromTheLinkModeAndTheModelInertia) {
  StiffnessOptions o = opts();
  o.link_inertia = kJoint11LinkInertia;
  const StiffnessEstimate e = estimate_stiffness(record(1, 1.5e-5), o);
  print("joint 11, link encoder", e);
  EXPECT_EQ(e.method, "link mode and model inertia");
  EXPECT_NEAR(e.stiffness, kTrueStiffness[1], 0.05 * kTrueStiffness[1]);
  EXPECT_NEAR(e.link_mode_hz, 50.0, 2.5);
  EXPECT_LT(e.stiffness_sigma, 0.05 * e.stiffness);
}

TEST(StiffnessInputTest, RefusesRecordingsItCannotJudgeNamingWhat) {
  JointRecording r;
  r.motor_position.assign(3000, 0.0);
  r.torque.assign(2999, 0.0);
  EXPECT_THROW(
      {
        try {
          (void)estimate_stiffness(r);
        } catch (const std::invalid_argument& e) {
          EXPECT_THAT(e.what(), ::testing::HasSubstr("3000 motor positions, 2999 torques"));
          throw;
        }
      },
      std::invalid_argument);
  r.torque.assign(3000, 0.0);
  r.torque[7] = std::nan("");
  try {
    (void)estimate_stiffness(r);
    ADD_FAILURE() << "a NaN sample was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("sample 7 is not finite"));
  }
  r.torque[7] = 0.0;
  r.motor_position.resize(2400);
  r.torque.resize(2400);
  try {
    (void)estimate_stiffness(r);  // 2.4 s: 0.55 s left out, less than 2 s remain
    ADD_FAILURE() << "2.4 s were judged";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("leave 1.85 s to fit: too few"));
  }
  r.breaks = {1200, 1100};
  try {
    (void)estimate_stiffness(r);
    ADD_FAILURE() << "breaks out of order were taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("break 1 at sample 1100"));
  }
  r.breaks.clear();
  r.motor_position.assign(5000, 0.0);
  r.torque.assign(5000, 0.0);
  try {
    (void)estimate_stiffness(r);  // long enough, but nothing moved
    ADD_FAILURE() << "a joint at rest was identified";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("does not determine the stiffness"));
  }
}

TEST(StiffnessInputTest, WritesTheEstimateInTheConfigFormat) {
  StiffnessEstimate e;
  e.stiffness = 29.86;
  e.stiffness_sigma = 0.022;
  e.damping = 0.0325;
  e.samples = 7600;
  e.method = "motor side only";
  const std::string y = transmission_yaml("joint_10", e);
  EXPECT_THAT(y, ::testing::HasSubstr("transmission: {stiffness: 29.86, damping: 0.0325}"));
  EXPECT_THAT(y, ::testing::HasSubstr("K = 29.86 ± 0.022"));
  EXPECT_THAT(y, ::testing::HasSubstr("motor side only"));
}

}  // namespace
}  // namespace trocar::identify

// Hardware-in-the-loop: the CANopen master (trocar::canopen::CanopenBus) against the drive
// emulator process (trocar-sim-drive) on a kernel vcan0. Runs inside the qemu guest
// (run-in-qemu.sh); timing there is noisy, so budgets are stated in cycles of a 4 ms period.

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "timer_probe.hpp"
#include "trocar/canopen/canopen_bus.hpp"
#include "trocar/canopen/sdo_client.hpp"
#ifdef TROCAR_HAVE_TEST_ALLOC
#include "trocar/testing/allocation_counter.hpp"
#endif

extern char** environ;

namespace trocar::canopen {
namespace {

using hal::DriveRequest;
using hal::DriveState;
using hil::judge_period;
using hil::PeriodVerdict;
using hil::TimerFigures;
using hil::TimerProbe;
using ::testing::HasSubstr;

constexpr double kPeriod = 0.004;
constexpr const char* kEmulatorOut = "/tmp/trocar-sim-drive.out";

bool vcan_available() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1);
  if (fd < 0) return false;
  ::close(fd);
  return ::if_nametoindex("vcan0") != 0;
}

CanopenBusConfig hil_config() {
  CanopenBusConfig c;
  c.interface = "vcan0";
  c.period_s = kPeriod;
  c.master_heartbeat_ms = 20;
  c.drive_consumer_timeout_ms = 100;
  c.drive_heartbeat_ms = 50;
  c.heartbeat_timeout_ms = 250;
  c.stale_fault_cycles = 25;
  c.sdo_timeout = std::chrono::milliseconds(200);
  c.boot_timeout = std::chrono::milliseconds(3000);
  DriveConfig a;
  a.name = "j10";
  a.node_id = 1;
  DriveConfig b;
  b.name = "j11";
  b.node_id = 2;
  c.drives = {a, b};
  return c;
}

/// Absolute-deadline periodic timer (CLOCK_MONOTONIC).
class Ticker {
 public:
  explicit Ticker(double period) : period_ns_(static_cast<long>(period * 1e9)) {
    clock_gettime(CLOCK_MONOTONIC, &next_);
  }
  void wait() {
    next_.tv_nsec += period_ns_;
    while (next_.tv_nsec >= 1'000'000'000L) {
      next_.tv_nsec -= 1'000'000'000L;
      ++next_.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next_, nullptr);
  }

 private:
  long period_ns_;
  timespec next_{};
};

class HilTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!vcan_available()) {
      if (std::getenv("TROCAR_REQUIRE_VCAN") != nullptr) FAIL() << "vcan0 is not usable";
      GTEST_SKIP() << "no vcan0: run through tests/hil/run-in-qemu.sh";
    }
    const char* path = std::getenv("TROCAR_DRIVE_EMULATOR");
    std::vector<std::string> args = {path != nullptr ? path : "trocar-sim-drive",
                                     "--interface",
                                     "vcan0",
                                     "--node",
                                     "1",
                                     "--node",
                                     "2"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, kEmulatorOut, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_EQ(posix_spawnp(&emulator_, argv[0], &actions, nullptr, argv.data(), environ), 0)
        << "cannot start " << argv[0];
    posix_spawn_file_actions_destroy(&actions);
    // Ready when it answers an SDO read of 0x1000.
    SocketcanTransport probe("vcan0", {});
    SdoClient sdo(probe, std::chrono::milliseconds(100));
    for (int i = 0; i < 50; ++i) {
      try {
        if (sdo.upload(2, od::kDeviceType, 0) == 0x00020192U) return;
      } catch (const SdoError&) {
      }
    }
    FAIL() << "the drive emulator did not answer within 5 s";
  }
  void TearDown() override {
    if (emulator_ > 0) {
      ::kill(emulator_, SIGTERM);
      int status = 0;
      ::waitpid(emulator_, &status, 0);
      emulator_ = 0;
    }
  }
  std::string emulator_summary() {
    TearDown();
    std::ifstream in(kEmulatorOut);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  pid_t emulator_ = 0;
};

TEST_F(HilTest, BootsEnablesFollowsCstTorqueAndQuickStopsOnMasterHeartbeatLoss) {
  // An independent observer on the wire (what candump would log), drained every cycle.
  socketcan::Channel wire("vcan0");
  std::vector<Frame> log;
  log.reserve(50000);
  const auto drain_wire = [&] {
    Frame f;
    while (wire.receive(f) == IoStatus::kOk) log.push_back(f);
  };
  CanopenBus bus(hil_config());
  const auto t0 = std::chrono::steady_clock::now();
  bus.configure();
  bus.activate();
  const auto boot_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.0, DriveRequest::kEnable});
  Ticker ticker(kPeriod);

  int enable_cycles = 0;
  for (; enable_cycles < 100; ++enable_cycles) {
    static_cast<void>(bus.read(fb));
    if (fb[0].state == DriveState::kEnabled && fb[1].state == DriveState::kEnabled) break;
    static_cast<void>(bus.write(cmd));
    ticker.wait();
    drain_wire();
  }
  ASSERT_LT(enable_cycles, 100) << "drives not enabled: " << hal::to_string(fb[0].state) << ", "
                                << hal::to_string(fb[1].state);

  // CST torque exchange: 0.2 N·m for 250 cycles (1 s).
  for (auto& c : cmd) c.torque = 0.2;
  int fresh = 0;
  std::uint32_t worst_age = 0;
  const int kTorqueCycles = 250;
  std::uint64_t rt_allocations = 0;
  drain_wire();
  const std::size_t torque_from = log.size();
  // The machine's own timing over the same cycles: a bare sleeper at the same period.
  TimerProbe timer_probe(kPeriod);
  for (int i = 0; i < kTorqueCycles; ++i) {
#ifdef TROCAR_HAVE_TEST_ALLOC
    const trocar::testing::ScopedAllocationCounter counter;
#endif
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
#ifdef TROCAR_HAVE_TEST_ALLOC
    rt_allocations += counter.count();
#endif
    fresh += fb[0].age_cycles == 0 ? 1 : 0;
    worst_age = std::max(worst_age, fb[0].age_cycles);
    ASSERT_EQ(fb[0].fault_code, 0) << CanopenBus::fault_text(fb[0].fault_code) << " at cycle " << i;
    ASSERT_EQ(fb[1].fault_code, 0) << CanopenBus::fault_text(fb[1].fault_code) << " at cycle " << i;
    ticker.wait();
    drain_wire();
  }
  const TimerFigures machine = timer_probe.stop();
  drain_wire();
  EXPECT_EQ(rt_allocations, 0U) << "read()/write() over SocketCAN allocated";

  // On the wire: the controlword sequence of node 1, the SYNC period, every expected COB-ID.
  std::vector<std::uint16_t> controlwords;
  std::vector<std::int64_t> sync_ns;
  std::array<bool, 0x800> seen{};
  for (const Frame& f : log) {
    seen[f.id & 0x7FF] = true;
    if (f.id == 0x201 && f.length == 4) {
      const auto c = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
      if (controlwords.empty() || controlwords.back() != c) controlwords.push_back(c);
    }
  }
  // One SYNC per cycle written, counted over the torque cycles (the observer is drained after
  // each cycle's write: frames of a cycle are never counted in another).
  for (std::size_t k = torque_from; k < log.size(); ++k) {
    if (log[k].id == 0x080 && log[k].length == 0) sync_ns.push_back(log[k].timestamp_ns);
  }
  EXPECT_EQ(controlwords, (std::vector<std::uint16_t>{cw::kDisableVoltage, cw::kShutdown,
                                                      cw::kSwitchOn, cw::kEnableOperation}));
  for (const std::uint32_t id : {0x000U, 0x080U, 0x181U, 0x182U, 0x201U, 0x202U, 0x281U, 0x282U,
                                 0x581U, 0x582U, 0x601U, 0x602U, 0x701U, 0x702U, 0x77FU}) {
    EXPECT_TRUE(seen[id]) << "no frame with COB-ID 0x" << std::hex << id;
  }
  ASSERT_EQ(sync_ns.size(), static_cast<std::size_t>(kTorqueCycles)) << "SYNCs per cycle";
  const double mean_ms = static_cast<double>(sync_ns.back() - sync_ns.front()) / 1e6 /
                         static_cast<double>(sync_ns.size() - 1);
  double worst_ms = 0;
  for (std::size_t k = 1; k < sync_ns.size(); ++k) {
    worst_ms = std::max(worst_ms, static_cast<double>(sync_ns[k] - sync_ns[k - 1]) / 1e6);
  }
  // The SYNC period in wall time, judged against what this run's machine did to a bare sleeper.
  const PeriodVerdict sync_period = judge_period("SYNC period", mean_ms, machine);
  std::printf("HIL wire: %zu frames, %zu SYNCs in %d cycles, period mean %.3f ms, worst %.3f ms\n",
              log.size(), sync_ns.size(), kTorqueCycles, mean_ms, worst_ms);
  std::printf("HIL timing: %s\n", sync_period.text.c_str());
  EXPECT_TRUE(sync_period.judgeable) << sync_period.text;
  EXPECT_TRUE(!sync_period.judgeable || sync_period.ok) << sync_period.text;
  for (const auto& f : fb) {
    EXPECT_EQ(f.state, DriveState::kEnabled);
    EXPECT_NEAR(f.effort, 0.2, 1e-9);
    EXPECT_GT(f.velocity, 0.5);
    EXPECT_GT(f.position, 0.2);
  }
  // Under TCG on a shared host some TPDOs arrive a cycle late; the stale-fault limit above is
  // the hard bound, this only catches a loop that is mostly stale.
  EXPECT_GT(fresh, kTorqueCycles / 4)
      << "fewer than a quarter of the TPDOs arrived within one cycle";

  // The master goes silent (as if the daemon died): drives must quick-stop on their own within
  // the consumer time (100 ms = 25 cycles) plus the 20 ms heartbeat period and scheduling slack.
  int reaction = 0;
  const int kReactionBudget = 25 + 5 + 25;
  for (; reaction < 500; ++reaction) {
    static_cast<void>(bus.read(fb));
    if (bus.diagnostics(0).last_emcy.error_code == kEmcyHeartbeat &&
        bus.diagnostics(1).last_emcy.error_code == kEmcyHeartbeat) {
      break;
    }
    ticker.wait();
  }
  EXPECT_LE(reaction, kReactionBudget)
      << "master-heartbeat loss reaction took " << reaction << " cycles";

  // Observe the drive's state by SDO (no SYNC while the master is silent): quick stop active,
  // then switch on disabled after the ramp.
  SocketcanTransport probe("vcan0", {});
  SdoClient sdo(probe, std::chrono::milliseconds(200));
  State s = State::kInvalid;
  int polls = 0;
  for (; polls < 100; ++polls) {
    s = decode_statusword(static_cast<std::uint16_t>(sdo.upload(1, od::kStatusword, 0)));
    if (s == State::kSwitchOnDisabled) break;
    ticker.wait();
  }
  EXPECT_EQ(s, State::kSwitchOnDisabled) << to_string(s);
  EXPECT_EQ(sdo.upload(2, od::kVelocityActual, 0), 0U);
  bus.shutdown();
  const std::string summary = emulator_summary();
  EXPECT_THAT(summary, HasSubstr("node 1: state='switch on disabled'"));
  EXPECT_THAT(summary, HasSubstr("quick_stops=1 master_heartbeat_losses=1"));
  std::printf(
      "HIL: boot %.0f ms; enable %d cycles; %d/%d TPDOs fresh (worst age %u cycles); "
      "master-heartbeat loss -> quick stop EMCY in %d cycles (%.0f ms); disabled after %d "
      "more polls\n%s",
      boot_ms, enable_cycles, fresh, kTorqueCycles, worst_age, reaction, reaction * kPeriod * 1e3,
      polls, summary.c_str());
}

TEST_F(HilTest, DriveFaultArrivesAsEmcyAndClearsWithFaultReset) {
  CanopenBus bus(hil_config());
  bus.configure();
  bus.activate();
  std::vector<hal::JointFeedback> fb(2);
  std::vector<hal::JointCommand> cmd(2, {0.0, DriveRequest::kEnable});
  Ticker ticker(kPeriod);
  int i = 0;
  for (; i < 100 && !(fb[0].state == DriveState::kEnabled && fb[1].state == DriveState::kEnabled);
       ++i) {
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
    ticker.wait();
  }
  ASSERT_LT(i, 100);
  ASSERT_EQ(::kill(emulator_, SIGUSR1), 0);  // over-current on every node.
  for (i = 0; i < 100 && !(fb[0].fault_code == 0x2310 && fb[0].state == DriveState::kFault); ++i) {
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
    ticker.wait();
  }
  EXPECT_EQ(fb[0].fault_code, 0x2310);
  EXPECT_EQ(fb[0].state, DriveState::kFault);
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  for (i = 0; i < 100 && !(fb[0].state == DriveState::kDisabled && fb[0].fault_code == 0); ++i) {
    static_cast<void>(bus.read(fb));
    static_cast<void>(bus.write(cmd));
    ticker.wait();
  }
  EXPECT_EQ(fb[0].state, DriveState::kDisabled);
  EXPECT_EQ(fb[0].fault_code, 0);
  std::printf("HIL: fault reset took %d cycles\n", i);
  bus.shutdown();
}

TEST_F(HilTest, ConfigureNamesTheNodeWhenADriveIsMissing) {
  auto c = hil_config();
  c.drives[1].node_id = 3;  // not served by the emulator.
  CanopenBus bus(c);
  try {
    bus.configure();
    FAIL() << "configure() accepted a missing drive";
  } catch (const SdoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("drive 'j11' (node 3) at step 'identify"));
    EXPECT_TRUE(e.timed_out());
  }
}

}  // namespace
}  // namespace trocar::canopen

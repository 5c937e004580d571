// Hardware-in-the-loop: the whole arm over two CAN FD buses (trocar::canopen::CanopenLayoutBus)
// against one trocar-sim-drive process per bus on the kernel's vcan0 and vcan1 (mtu 72). Runs
// inside the qemu guest (run-in-qemu.sh: mtu 72 on both); timing there is noisy, so the loop runs
// at 4 ms and budgets are stated in cycles. The bus figures are measured on the wire per cycle
// (frames, their bits by phase) and stated at 1 kHz: bits per cycle do not depend on the rate.
//
// Layout (drivers/canopen/config/arm-fd-2bus.layout.yaml, Table 1's numbering): vcan0 drives
// 1-3, 7 and 10 (link encoder), vcan1 drives 8, 9 and 11 (link encoder) and the CiA 406 encoders
// of the passive joints 4-6.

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
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "trocar/canopen/bus_load.hpp"
#include "trocar/canopen/fd_pdo.hpp"
#include "trocar/canopen/layout_bus.hpp"
#include "trocar/canopen/sdo_client.hpp"
#include "trocar/socketcan/channel.hpp"

extern char** environ;

namespace trocar::canopen {
namespace {

using hal::DriveRequest;
using hal::DriveState;
using ::testing::HasSubstr;

constexpr double kPeriod = 0.004;
constexpr double kTwoPi = 6.283185307179586;

bool vcan_available() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1);
  if (fd < 0) return false;
  ::close(fd);
  return ::if_nametoindex("vcan0") != 0 && ::if_nametoindex("vcan1") != 0;
}

DriveConfig drive(const std::string& joint, std::uint8_t node, bool link = false) {
  DriveConfig d;
  d.name = joint;
  d.node_id = node;
  d.link_encoder.enabled = link;
  return d;
}

CanBusConfig fd_bus(const std::string& name, const std::string& interface) {
  CanBusConfig b;
  b.name = name;
  b.interface = interface;
  b.fd = true;
  b.bit_rate = 1'000'000;
  b.data_bit_rate = 5'000'000;
  return b;
}

CanopenBusConfig arm_layout() {
  CanopenBusConfig c;
  c.period_s = kPeriod;
  // Three processes share the guest's one vCPU under TCG on a loaded host, which freezes the
  // guest for hundreds of ms at times (a drive emulator then drains its backlog 16 frames at a
  // time and judges the master's heartbeat before it reaches the queued one: 250 ms was seen to
  // trip): the timeouts leave room for that; the faults injected below exceed them.
  c.master_heartbeat_ms = 20;
  c.drive_consumer_timeout_ms = 1000;
  c.drive_heartbeat_ms = 50;
  c.heartbeat_timeout_ms = 1000;
  c.stale_fault_cycles = 100;
  c.sdo_timeout = std::chrono::milliseconds(200);
  c.boot_timeout = std::chrono::milliseconds(3000);
  CanBusConfig a = fd_bus("bus_a", "vcan0");
  a.drives = {drive("joint_1", 1), drive("joint_2", 2), drive("joint_3", 3), drive("joint_7", 7),
              drive("joint_10", 10, true)};
  CanBusConfig b = fd_bus("bus_b", "vcan1");
  b.drives = {drive("joint_8", 8), drive("joint_9", 9), drive("joint_11", 11, true)};
  for (std::uint8_t n = 4; n <= 6; ++n) {
    EncoderNodeConfig e;
    e.joint = "joint_" + std::to_string(n);
    e.node_id = n;
    b.encoders.push_back(e);
  }
  c.buses = {a, b};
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

struct Emulator {
  pid_t pid = 0;
  std::string fifo;
  std::string out;
};

Emulator spawn(const std::string& interface, const std::vector<std::string>& nodes,
               const std::string& tag) {
  const char* path = std::getenv("TROCAR_DRIVE_EMULATOR");
  Emulator e;
  e.fifo = "/tmp/trocar-sim-drive-" + tag + ".fifo";
  e.out = "/tmp/trocar-sim-drive-" + tag + ".out";
  std::vector<std::string> args = {path != nullptr ? path : "trocar-sim-drive",
                                   "--interface",
                                   interface,
                                   "--fd",
                                   "--link-counts-per-rad",
                                   "651.8986469044033",
                                   "--control",
                                   e.fifo,
                                   "--quiet"};
  args.insert(args.end(), nodes.begin(), nodes.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, e.out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (posix_spawnp(&e.pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) e.pid = 0;
  posix_spawn_file_actions_destroy(&actions);
  return e;
}

void stop(Emulator& e) {
  if (e.pid <= 0) return;
  ::kill(e.pid, SIGTERM);
  int status = 0;
  ::waitpid(e.pid, &status, 0);
  e.pid = 0;
}

void control(const Emulator& e, const std::string& line) {
  std::ofstream f(e.fifo);
  f << line << "\n";
}

bool answers(const std::string& interface, std::uint8_t node, std::uint32_t device_type) {
  SocketcanTransport probe(interface, {});
  SdoClient sdo(probe, std::chrono::milliseconds(100));
  for (int i = 0; i < 50; ++i) {
    try {
      if (sdo.upload(node, od::kDeviceType, 0) == device_type) return true;
    } catch (const SdoError&) {
    }
  }
  return false;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
  return v[std::min(k, v.size() - 1)];
}

/// What one bus's wire showed over the tracking cycles.
struct WireFigures {
  double frames_per_cycle = 0.0;  ///< SYNC + master RPDO + TPDOs (heartbeats apart)
  FrameBits bits_per_cycle;       ///< worst-case stuffing, those frames, mean
  double heartbeats_per_s = 0.0;
  double load_1khz = 0.0;  ///< (bits per cycle + heartbeats at the measured rate) at 1 kHz
  std::size_t cycles = 0;
  std::size_t complete = 0;  ///< cycles with every node's TPDO
  double sync_to_tpdos_median_us = 0.0;
  double sync_to_tpdos_p99_us = 0.0;
};

/// The frames of one bus's wire: frames and bits per cycle (a cycle: from one SYNC to the next),
/// heartbeats, and SYNC -> all TPDOs: node n's k-th TPDO after SYNC k answers it (each SYNC is
/// answered once per node, in order, however late), so a late answer under TCG is matched to
/// its own SYNC rather than lost at the next.
WireFigures judge_wire(const std::vector<Frame>& log, const std::vector<std::uint8_t>& nodes,
                       double seconds) {
  WireFigures w;
  std::uint64_t frames = 0;
  std::uint64_t nominal = 0;
  std::uint64_t data = 0;
  std::size_t heartbeats = 0;
  std::vector<std::int64_t> syncs;
  std::vector<std::vector<std::int64_t>> tpdos(nodes.size());
  for (const Frame& f : log) {
    if (f.error) continue;
    const std::uint32_t function = f.id & 0x780;
    if (function == kHeartbeatBase) {
      ++heartbeats;
      continue;
    }
    // SDO, NMT and EMCY are not the cycle's traffic.
    if (function == kSdoTxBase || function == kSdoRxBase || f.id == kNmtCobId ||
        (f.id > kSyncCobId && f.id <= 0x0FF)) {
      continue;
    }
    if (f.id == kSyncCobId) syncs.push_back(f.timestamp_ns);
    if (syncs.empty()) continue;  // before the first SYNC logged: a cycle begun earlier
    ++frames;
    const FrameBits b =
        f.fd ? fd_frame_bits(f.length, true) : FrameBits{classic_frame_bits(f.length, true), 0};
    nominal += b.nominal;
    data += b.data;
    if (function == kTpdo1Base) {
      for (std::size_t i = 0; i < nodes.size(); ++i) {
        if ((f.id & 0x7F) == nodes[i]) tpdos[i].push_back(f.timestamp_ns);
      }
    }
  }
  w.cycles = syncs.size();
  if (w.cycles == 0) return w;
  std::vector<double> latency_us;
  std::vector<std::size_t> next(nodes.size(), 0);
  for (const std::int64_t sync : syncs) {
    std::int64_t last = sync;
    bool complete = true;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      while (next[i] < tpdos[i].size() && tpdos[i][next[i]] < sync) ++next[i];
      if (next[i] >= tpdos[i].size()) {
        complete = false;
        continue;
      }
      last = std::max(last, tpdos[i][next[i]]);
      ++next[i];
    }
    if (complete) latency_us.push_back(static_cast<double>(last - sync) / 1e3);
  }
  w.complete = latency_us.size();
  const double n = static_cast<double>(w.cycles);
  w.frames_per_cycle = static_cast<double>(frames) / n;
  w.bits_per_cycle = {static_cast<std::uint32_t>(std::lround(static_cast<double>(nominal) / n)),
                      static_cast<std::uint32_t>(std::lround(static_cast<double>(data) / n))};
  w.heartbeats_per_s = static_cast<double>(heartbeats) / seconds;
  // At 1 kHz: the cycle's bits every ms; the heartbeats as their producers' periods make them
  // (they do not scale with the rate), each a classic 1-byte frame.
  w.load_1khz = 1000.0 * frame_seconds(w.bits_per_cycle, 1e6, 5e6) +
                w.heartbeats_per_s * classic_frame_bits(1, true) / 1e6;
  w.sync_to_tpdos_median_us = percentile(latency_us, 0.5);
  w.sync_to_tpdos_p99_us = percentile(latency_us, 0.99);
  return w;
}

class HilLayoutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!vcan_available()) {
      if (std::getenv("TROCAR_REQUIRE_VCAN") != nullptr) FAIL() << "vcan0/vcan1 not usable";
      GTEST_SKIP() << "no vcan0/vcan1: run through tests/hil/run-in-qemu.sh";
    }
    a_ = spawn("vcan0",
               {"--node", "1", "--node", "2", "--node", "3", "--node", "7", "--node", "10"}, "a");
    b_ = spawn("vcan1",
               {"--node", "8", "--node", "9", "--node", "11", "--encoder", "4", "--encoder", "5",
                "--encoder", "6"},
               "b");
    ASSERT_GT(a_.pid, 0);
    ASSERT_GT(b_.pid, 0);
    ASSERT_TRUE(answers("vcan0", 10, 0x00020192U)) << "the vcan0 emulator did not answer";
    ASSERT_TRUE(answers("vcan1", 6, od::kDeviceProfile406)) << "the vcan1 emulator did not answer";
  }
  void TearDown() override {
    stop(a_);
    stop(b_);
  }
  std::string summary(const Emulator& e) {
    std::ifstream in(e.out);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  Emulator a_;
  Emulator b_;
};

TEST_F(HilLayoutTest, WholeArmOverTwoFdBusesBootsTracksAndStopsEveryBusOnAFaultOfOne) {
  socketcan::ChannelOptions listen;
  listen.fd = true;
  std::vector<socketcan::Channel> wires;
  wires.emplace_back("vcan0", listen);
  wires.emplace_back("vcan1", listen);
  std::vector<std::vector<Frame>> logs(2);
  for (auto& l : logs) l.reserve(60000);
  bool logging = false;
  const auto drain = [&] {
    for (std::size_t b = 0; b < 2; ++b) {
      Frame f;
      while (wires[b].receive(f) == IoStatus::kOk) {
        if (logging) logs[b].push_back(f);
      }
    }
  };

  CanopenLayoutBus arm(arm_layout());
  const auto t0 = std::chrono::steady_clock::now();
  arm.configure();
  arm.activate();
  const double boot_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const std::size_t n = arm.joint_names().size();
  ASSERT_EQ(n, 8U);
  std::vector<hal::JointFeedback> fb(n);
  std::vector<hal::JointCommand> cmd(n, {0.0, DriveRequest::kEnable});
  Ticker ticker(kPeriod);
  const auto all = [&](DriveState s) {
    return std::all_of(fb.begin(), fb.end(),
                       [&](const hal::JointFeedback& f) { return f.state == s; });
  };
  const auto cycle = [&] {
    static_cast<void>(arm.read(fb));
    static_cast<void>(arm.write(cmd));
    ticker.wait();
    drain();
  };
  const auto enable = [&]() -> int {
    for (auto& c : cmd) c = {0.0, DriveRequest::kEnable};
    int k = 0;
    for (; k < 150 && !all(DriveState::kEnabled); ++k) cycle();
    return k;
  };
  const int enable_cycles = enable();
  ASSERT_TRUE(all(DriveState::kEnabled)) << "not every drive enabled in 150 cycles";

  // Track: every joint follows 0.3 sin(2π · 0.5 t) with a PD on its own feedback for 3 s.
  const int kTrackCycles = 750;
  std::vector<double> q0(n);
  for (std::size_t i = 0; i < n; ++i) q0[i] = fb[i].position;
  double sq = 0.0;
  std::size_t samples = 0;
  std::size_t fresh = 0;
  drain();
  logging = true;
  const auto track_start = std::chrono::steady_clock::now();
  for (int k = 0; k < kTrackCycles; ++k) {
    static_cast<void>(arm.read(fb));
    const double t = k * kPeriod;
    const double qd = 0.3 * std::sin(kTwoPi * 0.5 * t);
    const double vd = 0.3 * kTwoPi * 0.5 * std::cos(kTwoPi * 0.5 * t);
    for (std::size_t i = 0; i < n; ++i) {
      if (fb[i].fault_code != 0) {
        for (std::size_t j = 0; j < n; ++j) {
          const hal::JointFeedback& g = fb[j];
          const auto slot = arm.slot(j);
          std::printf("  %s: state %s code %s age %u tpdos %llu\n", arm.joint_names()[j].c_str(),
                      hal::to_string(g.state), CanopenBus::fault_text(g.fault_code).c_str(),
                      g.age_cycles,
                      static_cast<unsigned long long>(
                          arm.bus(slot.bus).diagnostics(slot.index).tpdo_count));
        }
        for (std::size_t b = 0; b < 2; ++b) {
          const BusCounters& c = arm.bus(b).counters();
          std::printf("  bus %zu: cycles %llu send_failures %llu unexpected %llu errors %llu\n", b,
                      static_cast<unsigned long long>(c.cycles),
                      static_cast<unsigned long long>(c.send_failures),
                      static_cast<unsigned long long>(c.unexpected_frames),
                      static_cast<unsigned long long>(c.error_frames));
        }
        TearDown();
        std::printf("%s%s", summary(a_).c_str(), summary(b_).c_str());
        FAIL() << arm.joint_names()[i] << ": " << CanopenBus::fault_text(fb[i].fault_code) << " at "
               << k;
      }
      const double e = q0[i] + qd - fb[i].position;
      cmd[i].torque = 2.0 * e + 0.2 * (vd - fb[i].velocity);
      fresh += fb[i].age_cycles == 0 ? 1U : 0U;
      if (k >= kTrackCycles / 3) {
        sq += e * e;
        ++samples;
      }
    }
    static_cast<void>(arm.write(cmd));
    ticker.wait();
    drain();
  }
  const double track_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - track_start).count();
  logging = false;
  const double rmse = std::sqrt(sq / static_cast<double>(samples));
  EXPECT_LT(rmse, 0.05) << "tracking RMSE [rad] over every joint";
  // Under TCG many TPDOs arrive a cycle late (the emulators share the guest's one vCPU); the
  // stale-fault limit is the hard bound, this only catches a loop that is mostly stale.
  EXPECT_GT(fresh, n * kTrackCycles / 4) << "fewer than a quarter of the samples fresh";
  // The end effector's link encoders (joints 10 and 11) and no other drive's.
  for (std::size_t i = 0; i < n; ++i) {
    const bool link = arm.joint_names()[i] == "joint_10" || arm.joint_names()[i] == "joint_11";
    EXPECT_EQ(fb[i].has_link_position, link) << arm.joint_names()[i];
  }
  const CanopenBus& bus_b = arm.bus(1);
  ASSERT_EQ(bus_b.encoder_count(), 3U);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_LT(bus_b.encoder_age(i), 25U);

  const WireFigures wa = judge_wire(logs[0], {1, 2, 3, 7, 10}, track_s);
  const WireFigures wb = judge_wire(logs[1], {8, 9, 11, 4, 5, 6}, track_s);
  // The layout's own budget of the same buses at 1 kHz (heartbeats as configured here).
  CanopenBusConfig at_1khz = arm_layout();
  at_1khz.period_s = 0.001;
  for (std::size_t b = 0; b < 2; ++b) {
    const WireFigures& w = b == 0 ? wa : wb;
    const BusLoad computed = bus_load(at_1khz.buses[b], at_1khz);
    std::printf("HIL bus %s computed: %s\n", b == 0 ? "bus_a" : "bus_b",
                format_bus_load(computed).c_str());
    // Every cycle's frames as the layout computes them (a cycle cut by the log's end aside).
    EXPECT_NEAR(w.frames_per_cycle, static_cast<double>(computed.frames_per_cycle), 0.05);
    EXPECT_NEAR(w.bits_per_cycle.data, computed.bits_per_cycle.data, 10.0) << "bus " << b;
    EXPECT_NEAR(w.bits_per_cycle.nominal, computed.bits_per_cycle.nominal, 5.0) << "bus " << b;
    std::printf(
        "HIL bus %s: %zu cycles (%zu with every TPDO), %.2f frames/cycle (SYNC, master RPDO, "
        "TPDOs), worst case %u nominal + %u data bits/cycle, %.1f heartbeats/s; at 1 kHz "
        "(1/5 Mbit/s): load %.1f %%; SYNC -> all TPDOs median %.0f us, p99 %.0f us\n",
        b == 0 ? "bus_a (vcan0)" : "bus_b (vcan1)", w.cycles, w.complete, w.frames_per_cycle,
        w.bits_per_cycle.nominal, w.bits_per_cycle.data, w.heartbeats_per_s, w.load_1khz * 100.0,
        w.sync_to_tpdos_median_us, w.sync_to_tpdos_p99_us);
    EXPECT_LE(w.load_1khz, 0.5) << "bus " << b;
    EXPECT_GT(w.complete, w.cycles * 9 / 10) << "bus " << b << ": SYNCs without every answer";
  }

  // Fault 1: bus-off on bus_a. The whole arm stops: bus_a's joints report it, bus_b's drives are
  // quick-stopped although every command still asks kEnable.
  for (auto& c : cmd) c = {0.0, DriveRequest::kEnable};
  control(a_, "error-frame busoff");
  int trip = 0;
  for (; trip < 100 && arm.tripped_bus() != 0; ++trip) cycle();
  ASSERT_EQ(arm.tripped_bus(), 0) << "bus-off on bus_a did not trip the layout";
  for (int k = 0; k < 50; ++k) cycle();
  for (std::size_t i = 0; i < n; ++i) {
    const bool on_a = arm.slot(i).bus == 0;
    if (on_a) {
      EXPECT_EQ(fb[i].fault_code, kEmcyBusOff) << arm.joint_names()[i];
    }
    EXPECT_NE(fb[i].state, DriveState::kEnabled) << arm.joint_names()[i];
    if (!on_a) {
      EXPECT_NE(fb[i].state, DriveState::kFault) << arm.joint_names()[i];
    }
  }
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  for (int k = 0; k < 10; ++k) cycle();
  EXPECT_EQ(arm.tripped_bus(), -1);
  const int reenable_cycles = enable();
  ASSERT_TRUE(all(DriveState::kEnabled)) << "not re-enabled after the bus-off reset";

  // Encoder 4 (bus_b) reboots: it comes back pre-operational with its default mapping. The
  // layout trips (the kinematics need it), the master configures it again (no TPDO of it taken
  // until then), and a reset then clears the trip.
  control(b_, "nmt 4 reset");
  int encoder_trip = 0;
  for (; encoder_trip < 200 && arm.tripped_bus() != 1; ++encoder_trip) cycle();
  ASSERT_EQ(arm.tripped_bus(), 1) << "the encoder's boot-up did not trip the layout";
  int reconfigured = 0;
  for (; reconfigured < 500 && arm.bus(1).encoder_diagnostics(0).reconfigurations == 0;
       ++reconfigured) {
    cycle();
  }
  ASSERT_EQ(arm.bus(1).encoder_diagnostics(0).reconfigurations, 1U)
      << "the rebooted encoder was not configured again";
  for (int k = 0; k < 25; ++k) cycle();
  EXPECT_LT(arm.bus(1).encoder_age(0), 25U);
  for (auto& c : cmd) c.request = DriveRequest::kFaultReset;
  for (int k = 0; k < 10; ++k) cycle();
  EXPECT_EQ(arm.tripped_bus(), -1);
  enable();
  ASSERT_TRUE(all(DriveState::kEnabled)) << "not re-enabled after the encoder's reboot";

  // Fault 2: drive 9's heartbeat stops on bus_b: after heartbeat_timeout_ms (250 cycles) the
  // layout trips and bus_a's drives are quick-stopped too.
  control(b_, "heartbeat 9 off");
  int hb = 0;
  for (; hb < 500 && arm.tripped_bus() != 1; ++hb) cycle();
  ASSERT_EQ(arm.tripped_bus(), 1) << "heartbeat loss on bus_b did not trip the layout";
  for (int k = 0; k < 50; ++k) cycle();
  for (std::size_t i = 0; i < n; ++i) {
    if (arm.joint_names()[i] == "joint_9") {
      EXPECT_EQ(fb[i].fault_code, kEmcyHeartbeat);
    }
    EXPECT_NE(fb[i].state, DriveState::kEnabled) << arm.joint_names()[i];
  }
  arm.shutdown();
  TearDown();
  const std::string sa = summary(a_);
  const std::string sb = summary(b_);
  EXPECT_THAT(sa, HasSubstr("node 1: state='switch on disabled'"));
  std::printf(
      "HIL layout: boot %.0f ms; enable %d cycles; tracking RMSE %.4f rad over %zu joints, "
      "%zu/%zu samples fresh; bus-off -> trip in %d cycles, re-enable %d cycles; encoder reboot "
      "-> trip in %d cycles, re-configured %d cycles later; heartbeat loss -> trip in %d "
      "cycles\n%s%s",
      boot_ms, enable_cycles, rmse, n, fresh, n * kTrackCycles, trip, reenable_cycles, encoder_trip,
      reconfigured, hb, sa.c_str(), sb.c_str());
}

}  // namespace
}  // namespace trocar::canopen

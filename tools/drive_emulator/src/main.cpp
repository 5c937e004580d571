// trocar-drive-emulator: emulated CiA 402 drives on a CAN interface (issue 6).
//
//   trocar-drive-emulator [--interface vcan0] [--node N]... [--duration S] [--rated-torque NM]
//                         [--counts-per-rad C] [--drop-tpdos K] [--no-heartbeat] [--quiet]
// Signals: SIGUSR1 injects a fault 0x2310 (over-current) on every node; SIGUSR2 toggles "silent";
// SIGTERM/SIGINT end the process. State changes are logged on stderr; the exit summary on stdout
// ("node 1: ... quick_stops=1 master_heartbeat_losses=1") is parsed by the HIL tests.

#include <poll.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "trocar/drive_emulator/drive_emulator.hpp"

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_faults{0};
std::atomic<int> g_silence_toggles{0};

extern "C" void on_stop(int) { g_stop = true; }
extern "C" void on_fault(int) { g_faults.fetch_add(1); }
extern "C" void on_silence(int) { g_silence_toggles.fetch_add(1); }

void usage() {
  std::fprintf(stderr,
               "usage: trocar-drive-emulator [--interface IF] [--node N]... [--duration S]\n"
               "       [--rated-torque NM] [--counts-per-rad C] [--drop-tpdos K] [--no-heartbeat]"
               " [--quiet]\n");
}

}  // namespace

int main(int argc, char** argv) {
  using trocar::drive_emulator::DriveEmulator;
  using trocar::drive_emulator::DriveEmulatorConfig;
  std::string interface = "vcan0";
  std::vector<int> nodes;
  double duration = 0.0;
  DriveEmulatorConfig base;
  unsigned drop = 0;
  bool heartbeat = true;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--interface") {
      interface = value();
    } else if (a == "--node") {
      nodes.push_back(std::stoi(value()));
    } else if (a == "--duration") {
      duration = std::stod(value());
    } else if (a == "--rated-torque") {
      base.rated_torque = std::stod(value());
    } else if (a == "--counts-per-rad") {
      base.counts_per_unit = base.velocity_counts_per_unit = std::stod(value());
    } else if (a == "--drop-tpdos") {
      drop = static_cast<unsigned>(std::stoul(value()));
    } else if (a == "--no-heartbeat") {
      heartbeat = false;
    } else if (a == "--quiet") {
      quiet = true;
    } else {
      usage();
      return 2;
    }
  }
  if (nodes.empty()) nodes.push_back(1);

  try {
    trocar::socketcan::ChannelOptions options;
    options.timestamps = false;
    trocar::canopen::SocketcanTransport bus(interface, options);
    std::vector<std::unique_ptr<DriveEmulator>> drives;
    const auto clock = [] {
      return std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::steady_clock::now().time_since_epoch());
    };
    for (const int n : nodes) {
      if (!trocar::canopen::valid_node_id(static_cast<unsigned>(n))) {
        std::fprintf(stderr, "trocar-drive-emulator: --node %d is outside 1..127\n", n);
        return 2;
      }
      DriveEmulatorConfig c = base;
      c.node_id = static_cast<std::uint8_t>(n);
      drives.push_back(std::make_unique<DriveEmulator>(c, nullptr));
      drives.back()->drop_tpdos(drop);
      drives.back()->set_heartbeat_enabled(heartbeat);
      drives.back()->power_on(clock(), bus);
    }
    std::signal(SIGTERM, on_stop);
    std::signal(SIGINT, on_stop);
    std::signal(SIGUSR1, on_fault);
    std::signal(SIGUSR2, on_silence);
    std::fprintf(stderr, "trocar-drive-emulator: %zu node(s) on %s\n", drives.size(),
                 interface.c_str());
    std::fflush(stderr);

    const auto start = clock();
    std::vector<trocar::canopen::State> last_state(drives.size(), trocar::canopen::State::kInvalid);
    std::vector<trocar::canopen::NmtState> last_nmt(drives.size(),
                                                    trocar::canopen::NmtState::kBootUp);
    int faults_done = 0;
    int silence_done = 0;
    bool silent = false;
    while (!g_stop) {
      const auto now = clock();
      if (duration > 0 && now - start > std::chrono::duration<double>(duration)) break;
      for (; faults_done < g_faults.load(); ++faults_done) {
        for (auto& d : drives) d->inject_fault(0x2310, bus);
      }
      for (; silence_done < g_silence_toggles.load(); ++silence_done) {
        silent = !silent;
        for (auto& d : drives) d->set_silent(silent);
      }
      static_cast<void>(bus.wait_readable(std::chrono::milliseconds(1)));
      trocar::canopen::Frame f;
      for (;;) {
        const auto s = bus.receive(f);
        if (s == trocar::socketcan::IoStatus::kEmpty || s == trocar::socketcan::IoStatus::kClosed ||
            s == trocar::socketcan::IoStatus::kIoError) {
          break;
        }
        if (s != trocar::socketcan::IoStatus::kOk) continue;
        const auto t = clock();
        for (auto& d : drives) d->handle(f, t, bus);
      }
      const auto t = clock();
      for (std::size_t i = 0; i < drives.size(); ++i) {
        drives[i]->tick(t, bus);
        if (!quiet &&
            (drives[i]->state() != last_state[i] || drives[i]->nmt_state() != last_nmt[i])) {
          std::fprintf(stderr, "[%9.3f] node %u: %s, %s\n",
                       std::chrono::duration<double>(t - start).count(), drives[i]->node_id(),
                       trocar::canopen::to_string(drives[i]->nmt_state()),
                       trocar::canopen::to_string(drives[i]->state()));
          std::fflush(stderr);
        }
        last_state[i] = drives[i]->state();
        last_nmt[i] = drives[i]->nmt_state();
      }
    }
    for (const auto& d : drives) {
      const auto& c = d->counters();
      std::printf(
          "node %u: state='%s' syncs=%llu rpdos=%llu tpdos=%llu sdo=%llu emcy=%llu "
          "quick_stops=%llu master_heartbeat_losses=%llu\n",
          d->node_id(), trocar::canopen::to_string(d->state()),
          static_cast<unsigned long long>(c.syncs), static_cast<unsigned long long>(c.rpdos),
          static_cast<unsigned long long>(c.tpdos), static_cast<unsigned long long>(c.sdo_requests),
          static_cast<unsigned long long>(c.emcys), static_cast<unsigned long long>(c.quick_stops),
          static_cast<unsigned long long>(c.master_heartbeat_losses));
    }
    std::fflush(stdout);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-drive-emulator: %s\n", e.what());
    return 1;
  }
  return 0;
}

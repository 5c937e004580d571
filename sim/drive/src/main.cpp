// trocar-sim-drive: emulated CiA 402 drives on a CAN interface.
//
//   trocar-sim-drive [--interface vcan0] [--node N]... [--encoder N]... [--fd]
//                         [--plant default|FILE] [--duration S] [--rated-torque NM]
//                         [--counts-per-rad C]
//                         [--velocity-counts-per-rad C] [--link-counts-per-rad C]
//                         [--drop-tpdos K] [--no-heartbeat] [--control FIFO]
//                         [--control-ack FILE] [--max-substep S] [--priority N] [--quiet]
//
// Physics: without --plant every node moves its own InertiaFrictionJoint. With --plant, the
// process serves the plant's tracked joints (trocar::plant, e.g. joints 10 and 11 of the default
// arm: the same physics as the daemon's sim backend) and the i-th --node drives tracked joint i;
// one plant, coupled, stepped at each SYNC by the periods that elapsed since the previous one
// (wall clock, at most 4: a longer gap is a stall of this host, dropped) with every drive's torque
// (see DriveGroup), with RK4 steps of at most --max-substep seconds (default 1e-4, the sim
// backend's; the HIL under qemu uses 2e-4: TCG makes each step ~100x dearer, and 2e-4 s is still
// inside RK4's stability bound of the stiffest term, the smoothed Coulomb seal friction of joint
// 11, h < 2.8e-4 s).
//
// Several buses: one process per bus (e.g. the whole arm on vcan0 and vcan1), each serving the
// nodes of its bus. --fd: the bus is CAN FD: the channel takes FD frames, every PDO the node sends
// is an FD frame with bit rate switch, and a PDO mapping may hold up to 64 entries and 64 bytes
// (the master's shared RPDO, each drive mapping its own slice behind dummy entries 0x0005..7).
// --encoder N: a CiA 406 encoder node N (a passive joint): 0x1000 says profile 406, 0x6004
// position value in --counts-per-rad counts, TPDO1 mapped by the master; its joint stands still
// (move it with "jump N RAD"); with --plant it is no tracked joint of the plant.
//
// --link-counts-per-rad C: every node has a link-side encoder, served as CiA 402 0x60E4 sub 1
// (additional position actual value, INTEGER32) in C counts per link radian: with --plant the
// plant's link angle behind the flexible transmission, else the joint's own position. The master
// maps it (SDO) into a TPDO like any other object.
//
// Fault injection at run time: signals (SIGUSR1: fault 0x2310 on every node; SIGUSR2: toggle
// "silent") or, with --control FIFO, one command per line written to that named pipe (created if
// missing); NODE 0 means every node:
//   fault NODE CODE          EMCY + Fault with CODE (e.g. 0x2310)
//   drop-tpdos NODE K        drop the TPDOs (TPDO1 and TPDO2) of the next K SYNCs
//   delay-tpdos NODE MS      send each TPDO MS ms after its SYNC from now on (0: at once)
//   heartbeat NODE on|off    start/stop the heartbeat producer only
//   silent NODE on|off       send nothing at all (dead node)
//   jump NODE RAD            encoder jump: add RAD to the reported position
//   nmt NODE start|stop|preop|reset|reset-comm
//                            act on that NMT command as if only this node had received it (the
//                            master sees no NMT frame, only the node's reaction: its heartbeat
//                            state, a boot-up, the 0x6007 reaction to NMT stop)
//   error-frame busoff|passive   put an error frame on the bus (what a controller reports)
// Each command is echoed on stderr ("[t] control: ..."). With --control-ack FILE, each command
// also appends one line "<CLOCK_MONOTONIC ns> <command>[: error]" to FILE once applied, the
// instant being when it was taken (just before it was applied): a test on the same host measures
// a fault's reaction from that instant, not from its own write (which a loaded host may deliver
// periods later). State changes are logged on stderr;
// the exit summary on stdout ("node 1: ... quick_stops=1 master_heartbeat_losses=1") is parsed by
// the HIL tests.

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "trocar/plant/plant.hpp"
#include "trocar/sim_drive/drive_group.hpp"
#include "trocar/text/printable.hpp"

namespace {

using trocar::sim_drive::DriveEmulator;
using trocar::sim_drive::DriveGroup;
using trocar::sim_drive::Nanos;
using trocar::sim_drive::PlantArm;

std::atomic<bool> g_stop{false};
std::atomic<int> g_faults{0};
std::atomic<int> g_silence_toggles{0};

extern "C" void on_stop(int) { g_stop = true; }
extern "C" void on_fault(int) { g_faults.fetch_add(1); }
extern "C" void on_silence(int) { g_silence_toggles.fetch_add(1); }

void usage() {
  std::fprintf(stderr,
               "usage: trocar-sim-drive [--interface IF] [--node N]... [--encoder N]... [--fd]\n"
               "       [--plant default|FILE]\n"
               "       [--duration S] [--rated-torque NM] [--counts-per-rad C]\n"
               "       [--velocity-counts-per-rad C] [--link-counts-per-rad C]\n"
               "       [--drop-tpdos K] [--no-heartbeat] [--control FIFO] [--control-ack FILE]\n"
               "       [--max-substep S] [--priority N] [--quiet]\n");
}

struct FileCloser {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

/// The --control named pipe: non-blocking, with our own write end open so that it never reads
/// EOF when the writer closes.
class ControlPipe {
 public:
  explicit ControlPipe(const std::string& path) {
    if (::mkfifo(path.c_str(), 0600) != 0 && errno != EEXIST) {
      throw std::runtime_error("--control " + path + ": " + std::strerror(errno));
    }
    rd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (rd_ < 0) throw std::runtime_error("--control " + path + ": " + std::strerror(errno));
    wr_ = ::open(path.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
  }
  ~ControlPipe() {
    if (rd_ >= 0) ::close(rd_);
    if (wr_ >= 0) ::close(wr_);
  }
  ControlPipe(const ControlPipe&) = delete;
  ControlPipe& operator=(const ControlPipe&) = delete;
  /// Complete lines received so far.
  std::vector<std::string> lines() {
    char buf[512];
    for (;;) {
      const ssize_t n = ::read(rd_, buf, sizeof buf);
      if (n <= 0) break;
      pending_.append(buf, static_cast<std::size_t>(n));
    }
    std::vector<std::string> out;
    for (std::size_t nl = pending_.find('\n'); nl != std::string::npos; nl = pending_.find('\n')) {
      out.push_back(pending_.substr(0, nl));
      pending_.erase(0, nl + 1);
    }
    return out;
  }

 private:
  int rd_ = -1;
  int wr_ = -1;
  std::string pending_;
};

bool on_off(const std::string& v, bool& out) {
  if (v == "on") {
    out = true;
  } else if (v == "off") {
    out = false;
  } else {
    return false;
  }
  return true;
}

/// Applies one control command. @return an error text, empty on success.
std::string apply_control(const std::string& line, DriveGroup& group,
                          trocar::canopen::Transport& bus, std::chrono::nanoseconds now) {
  std::istringstream in(line);
  std::string verb;
  in >> verb;
  if (verb.empty()) return "";
  if (verb == "error-frame") {
    std::string kind;
    in >> kind;
    trocar::canopen::Frame e;
    e.error = true;
    e.length = 8;
    if (kind == "busoff") {
      e.id = 0x40;  // CAN_ERR_BUSOFF
    } else if (kind == "passive") {
      e.id = 0x04;       // CAN_ERR_CRTL
      e.data[1] = 0x30;  // CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE
    } else {
      return "error-frame: '" + kind + "' is neither busoff nor passive";
    }
    return bus.send(e) == trocar::socketcan::IoStatus::kOk ? "" : "error-frame: send failed";
  }
  std::string node_text, arg;
  in >> node_text >> arg;
  unsigned long node = 0;
  try {
    node = std::stoul(node_text, nullptr, 0);
  } catch (const std::exception&) {
    return verb + ": NODE '" + node_text + "' is not a number";
  }
  std::vector<DriveEmulator*> targets;
  for (std::size_t i = 0; i < group.size(); ++i) {
    if (node == 0 || group.drive(i).node_id() == node) targets.push_back(&group.drive(i));
  }
  if (targets.empty()) return verb + ": no node " + node_text;
  try {
    if (verb == "fault") {
      const auto code = static_cast<std::uint16_t>(std::stoul(arg, nullptr, 0));
      for (auto* d : targets) d->inject_fault(code, bus);
    } else if (verb == "drop-tpdos") {
      const auto k = static_cast<std::uint32_t>(std::stoul(arg, nullptr, 0));
      for (auto* d : targets) d->drop_tpdos(2 * k);  // TPDO1 and TPDO2 of each SYNC
    } else if (verb == "delay-tpdos") {
      const double ms = std::stod(arg);
      if (!(ms >= 0.0 && ms <= 10000.0)) return verb + ": '" + arg + "' ms is outside 0..10000";
      for (auto* d : targets) {
        d->delay_tpdos(std::chrono::microseconds(std::llround(ms * 1e3)));
      }
    } else if (verb == "heartbeat" || verb == "silent") {
      bool v = false;
      if (!on_off(arg, v)) return verb + ": '" + arg + "' is neither on nor off";
      for (auto* d : targets) {
        if (verb == "heartbeat") {
          d->set_heartbeat_enabled(v);
        } else {
          d->set_silent(v);
        }
      }
    } else if (verb == "jump") {
      const double offset = std::stod(arg);
      for (auto* d : targets) d->jump_encoder(offset);
    } else if (verb == "nmt") {
      using trocar::canopen::NmtCommand;
      NmtCommand command = NmtCommand::kStart;
      if (arg == "start") {
        command = NmtCommand::kStart;
      } else if (arg == "stop") {
        command = NmtCommand::kStop;
      } else if (arg == "preop") {
        command = NmtCommand::kEnterPreOperational;
      } else if (arg == "reset") {
        command = NmtCommand::kResetNode;
      } else if (arg == "reset-comm") {
        command = NmtCommand::kResetCommunication;
      } else {
        return verb + ": '" + arg + "' is none of start, stop, preop, reset, reset-comm";
      }
      for (auto* d : targets) d->nmt(command, now, bus);
    } else {
      return "unknown command '" + verb + "'";
    }
  } catch (const std::exception&) {
    return verb + ": bad argument '" + arg + "'";
  }
  return "";
}

/// The command line (see the file comment).
struct Options {
  std::string interface = "vcan0";
  std::vector<int> nodes;     ///< -1: not a node number (refused once the bus is open)
  std::vector<int> encoders;  ///< CiA 406 encoder nodes, as `nodes`
  bool fd = false;            ///< CAN FD bus
  double duration = 0.0;      ///< [s]; 0: until SIGTERM or SIGINT
  trocar::sim_drive::DriveEmulatorConfig base;
  unsigned drop = 0;
  bool heartbeat = true;
  bool quiet = false;
  std::string plant_source;
  std::string control_path;
  std::string ack_path;
  double max_substep = 0.0;  ///< 0: PlantArmOptions' default
  int priority = 0;          ///< 0: the default scheduler
};

/// Reads the command line into `o`; a missing value or a malformed number prints why and exits 2.
/// @return the exit code when the options are refused, nullopt to go on.
std::optional<int> parse_options(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    // Numbers must parse whole and be finite: "--duration 5s" is refused, not read as 5.
    const auto number = [&](const std::string& text) {
      std::size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != text.size() || !std::isfinite(v)) {
        std::fprintf(stderr, "trocar-sim-drive: %s: %s is not a number\n",
                     trocar::text::printable(a).c_str(), trocar::text::quoted(text).c_str());
        std::exit(2);
      }
      return v;
    };
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--interface") {
      o.interface = value();
    } else if (a == "--node") {
      const double n = number(value());
      o.nodes.push_back(n == std::floor(n) && std::fabs(n) < 1e6 ? static_cast<int>(n) : -1);
    } else if (a == "--encoder") {
      const double n = number(value());
      o.encoders.push_back(n == std::floor(n) && std::fabs(n) < 1e6 ? static_cast<int>(n) : -1);
    } else if (a == "--fd") {
      o.fd = true;
      o.base.fd = true;
    } else if (a == "--duration") {
      o.duration = number(value());
    } else if (a == "--rated-torque") {
      o.base.rated_torque = number(value());
    } else if (a == "--counts-per-rad") {
      o.base.counts_per_unit = o.base.velocity_counts_per_unit = number(value());
    } else if (a == "--velocity-counts-per-rad") {
      o.base.velocity_counts_per_unit = number(value());
    } else if (a == "--link-counts-per-rad") {
      o.base.link_counts_per_unit = number(value());
      if (!(o.base.link_counts_per_unit > 0.0)) {
        std::fprintf(stderr, "trocar-sim-drive: --link-counts-per-rad %g: must be > 0\n",
                     o.base.link_counts_per_unit);
        return 2;
      }
    } else if (a == "--drop-tpdos") {
      const double k = number(value());
      if (k < 0 || k != std::floor(k) || k > 1e9) {
        std::fprintf(stderr, "trocar-sim-drive: --drop-tpdos: %g is not a count\n", k);
        return 2;
      }
      o.drop = static_cast<unsigned>(k);
    } else if (a == "--priority") {
      const double p = number(value());
      if (p < 1 || p > 98 || p != std::floor(p)) {
        std::fprintf(stderr, "trocar-sim-drive: --priority %g: must be 1..98 (SCHED_FIFO)\n", p);
        return 2;
      }
      o.priority = static_cast<int>(p);
    } else if (a == "--max-substep") {
      o.max_substep = number(value());
      if (!(o.max_substep > 0.0 && o.max_substep <= 0.01)) {
        std::fprintf(stderr, "trocar-sim-drive: --max-substep %g s: must be in (0, 0.01]\n",
                     o.max_substep);
        return 2;
      }
    } else if (a == "--no-heartbeat") {
      o.heartbeat = false;
    } else if (a == "--plant") {
      o.plant_source = value();
    } else if (a == "--control") {
      o.control_path = value();
    } else if (a == "--control-ack") {
      o.ack_path = value();
    } else if (a == "--quiet") {
      o.quiet = true;
    } else {
      usage();
      return 2;
    }
  }
  if (o.nodes.empty()) o.nodes.push_back(1);
  if (!o.ack_path.empty() && o.control_path.empty()) {
    std::fprintf(stderr, "trocar-sim-drive: --control-ack needs --control\n");
    return 2;
  }
  return std::nullopt;
}

/// --priority: runs this process SCHED_FIFO at `priority`. @return false (reason printed) if the
/// kernel refuses.
bool set_fifo_priority(int priority) {
  // A drive is its own hardware: on a bench host shared with the daemon (the HIL guest), run
  // the emulator SCHED_FIFO below the daemon's control thread so that the daemon's non-RT
  // threads (service, logging, candump) cannot delay a SYNC's answer.
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    std::fprintf(stderr, "trocar-sim-drive: --priority %d: sched_setscheduler: %s\n", priority,
                 std::strerror(errno));
    return false;
  }
  return true;
}

/// The emulator's clock: CLOCK_MONOTONIC (what --control-ack stamps).
Nanos monotonic_now() {
  return std::chrono::duration_cast<Nanos>(std::chrono::steady_clock::now().time_since_epoch());
}

/// --plant: the one coupled plant all nodes move (null without --plant: per-node physics).
/// @throws what loading the plant file throws.
std::unique_ptr<PlantArm> make_plant_arm(const Options& o) {
  if (o.plant_source.empty()) return nullptr;
  trocar::sim_drive::PlantArmOptions arm_options;
  if (o.plant_source != "default") {
    arm_options.plant = trocar::plant::load_plant_config(o.plant_source);
  }
  if (o.max_substep > 0.0) arm_options.max_substep = o.max_substep;
  return std::make_unique<PlantArm>(arm_options);
}

/// Adds one drive per --node to `group`, with --drop-tpdos and --no-heartbeat applied.
/// @return false (reason printed) on a node number outside 1..127.
bool add_drives(const Options& o, DriveGroup& group) {
  for (const int n : o.nodes) {
    if (!trocar::canopen::valid_node_id(static_cast<unsigned>(n))) {
      std::fprintf(stderr, "trocar-sim-drive: --node %d is outside 1..127\n", n);
      return false;
    }
    trocar::sim_drive::DriveEmulatorConfig c = o.base;
    c.node_id = static_cast<std::uint8_t>(n);
    DriveEmulator& d = group.add(c);
    d.drop_tpdos(o.drop);
    d.set_heartbeat_enabled(o.heartbeat);
  }
  for (const int n : o.encoders) {
    if (!trocar::canopen::valid_node_id(static_cast<unsigned>(n)) ||
        group.find(static_cast<std::uint8_t>(n)) != nullptr) {
      std::fprintf(stderr, "trocar-sim-drive: --encoder %d is outside 1..127 or a --node\n", n);
      return false;
    }
    trocar::sim_drive::DriveEmulatorConfig c = o.base;
    c.node_id = static_cast<std::uint8_t>(n);
    c.encoder = true;
    c.link_counts_per_unit = 0.0;
    DriveEmulator& d = group.add_encoder(c);
    d.set_heartbeat_enabled(o.heartbeat);
  }
  return true;
}

/// What the main loop carries from one pass to the next.
struct LoopState {
  Nanos start{0};        ///< when the loop started (log stamps count from it)
  int faults_done = 0;   ///< SIGUSR1s applied
  int silence_done = 0;  ///< SIGUSR2s applied
  bool silent = false;
  std::vector<trocar::canopen::State> last_state;  ///< per drive, as last logged
  std::vector<trocar::canopen::NmtState> last_nmt;

  /// Seconds since start (the "[t]" of the log lines).
  [[nodiscard]] double stamp(Nanos t) const {
    return std::chrono::duration<double>(t - start).count();
  }
};

/// Applies the SIGUSR1 faults and SIGUSR2 silence toggles counted since the previous pass.
void apply_signals(DriveGroup& group, trocar::canopen::Transport& bus, LoopState& s) {
  for (; s.faults_done < g_faults.load(); ++s.faults_done) {
    for (std::size_t i = 0; i < group.size(); ++i) group.drive(i).inject_fault(0x2310, bus);
  }
  for (; s.silence_done < g_silence_toggles.load(); ++s.silence_done) {
    s.silent = !s.silent;
    for (std::size_t i = 0; i < group.size(); ++i) group.drive(i).set_silent(s.silent);
  }
}

/// Applies every complete --control line received, appends its acknowledgement to `ack` (when
/// given) and echoes it on stderr.
void serve_control(ControlPipe& control, std::FILE* ack, DriveGroup& group,
                   trocar::canopen::Transport& bus, const LoopState& s) {
  for (const std::string& line : control.lines()) {
    // Stamped before it is applied: nothing it causes (an EMCY, an error frame) can reach
    // the master before the instant the acknowledgement names.
    const auto taken = monotonic_now();
    const std::string error = apply_control(line, group, bus, taken);
    if (ack != nullptr) {
      std::fprintf(ack, "%lld %s%s%s\n", static_cast<long long>(taken.count()),
                   trocar::text::printable(line).c_str(), error.empty() ? "" : ": ",
                   trocar::text::printable(error).c_str());
      std::fflush(ack);
    }
    // The line comes from whoever writes to the FIFO: escaped, so it cannot forge log lines.
    std::fprintf(stderr, "[%9.3f] control: %s%s%s\n", s.stamp(monotonic_now()),
                 trocar::text::printable(line).c_str(), error.empty() ? "" : ": ",
                 trocar::text::printable(error).c_str());
    std::fflush(stderr);
  }
}

/// Hands up to 16 received frames to the drives. Bounded so that tick() runs: when stepping the
/// plant on a SYNC takes most of a period (a starved TCG guest), frames never stop arriving, and
/// an unbounded drain starved tick() - the heartbeat producer and the master-heartbeat consumer -
/// for seconds (measured: no drive heartbeat for 1.2 s while every SYNC was answered).
void drain_frames(trocar::canopen::Transport& bus, DriveGroup& group) {
  trocar::canopen::Frame f;
  for (int drained = 0; drained < 16; ++drained) {
    const auto s = bus.receive(f);
    if (s == trocar::socketcan::IoStatus::kEmpty || s == trocar::socketcan::IoStatus::kClosed ||
        s == trocar::socketcan::IoStatus::kIoError) {
      break;
    }
    if (s != trocar::socketcan::IoStatus::kOk) continue;
    group.handle(f, monotonic_now(), bus);
  }
}

/// Logs each node whose NMT or CiA 402 state changed since the previous pass (not with --quiet).
void log_state_changes(DriveGroup& group, Nanos t, bool quiet, LoopState& s) {
  for (std::size_t i = 0; i < group.size(); ++i) {
    DriveEmulator& d = group.drive(i);
    if (!quiet && (d.state() != s.last_state[i] || d.nmt_state() != s.last_nmt[i])) {
      std::fprintf(stderr, "[%9.3f] node %u: %s, %s\n", s.stamp(t), d.node_id(),
                   trocar::canopen::to_string(d.nmt_state()),
                   trocar::canopen::to_string(d.state()));
      std::fflush(stderr);
    }
    s.last_state[i] = d.state();
    s.last_nmt[i] = d.nmt_state();
  }
}

/// The exit summary on stdout, parsed by the HIL tests: each node's counters, the channel's and,
/// with a plant, its stepping figures.
void print_summary(DriveGroup& group, trocar::canopen::SocketcanTransport& bus) {
  for (std::size_t i = 0; i < group.size(); ++i) {
    const DriveEmulator& d = group.drive(i);
    const auto& c = d.counters();
    std::printf(
        "node %u: state='%s' syncs=%llu rpdos=%llu tpdos=%llu sdo=%llu emcy=%llu "
        "quick_stops=%llu master_heartbeat_losses=%llu tpdos_delayed=%llu own_stalls=%llu "
        "position=%.6f\n",
        d.node_id(), trocar::canopen::to_string(d.state()),
        static_cast<unsigned long long>(c.syncs), static_cast<unsigned long long>(c.rpdos),
        static_cast<unsigned long long>(c.tpdos), static_cast<unsigned long long>(c.sdo_requests),
        static_cast<unsigned long long>(c.emcys), static_cast<unsigned long long>(c.quick_stops),
        static_cast<unsigned long long>(c.master_heartbeat_losses),
        static_cast<unsigned long long>(c.tpdos_delayed),
        static_cast<unsigned long long>(c.own_stalls), d.joint().position());
  }
  // The channel's own counters: a frame the kernel refused (queue full) never reached the
  // master, which then sees a late heartbeat or a missing TPDO.
  const trocar::socketcan::ChannelCounters& cc = bus.channel().counters();
  std::printf("channel: sent=%llu received=%llu queue_full=%llu io_errors=%llu kernel_drops=%u\n",
              static_cast<unsigned long long>(cc.sent),
              static_cast<unsigned long long>(cc.received),
              static_cast<unsigned long long>(cc.queue_full),
              static_cast<unsigned long long>(cc.io_errors), cc.kernel_drops);
  if (group.arm() != nullptr) {
    const auto* plant_arm = group.arm();
    std::printf(
        "plant: %llu steps (%llu catching up late SYNCs, %llu periods dropped in stalls), period "
        "%.6f s, %d substeps, step mean %.0f us, max %.0f us\n",
        static_cast<unsigned long long>(plant_arm->steps()),
        static_cast<unsigned long long>(group.catch_up_steps()),
        static_cast<unsigned long long>(group.dropped_periods()), plant_arm->period(),
        plant_arm->plant().substeps(),
        plant_arm->steps() ? static_cast<double>(plant_arm->step_ns_total()) * 1e-3 /
                                 static_cast<double>(plant_arm->steps())
                           : 0.0,
        static_cast<double>(plant_arm->step_ns_max()) * 1e-3);
  }
  std::fflush(stdout);
}

/// The emulator: opens the bus, sets the drives up, serves the bus until SIGTERM, SIGINT or
/// --duration, prints the summary. @return the exit code.
/// @throws what opening the bus, the plant file or the --control FIFO throws.
int run(const Options& o) {
  trocar::socketcan::ChannelOptions options;
  options.timestamps = false;
  options.fd = o.fd;
  trocar::canopen::SocketcanTransport bus(o.interface, options);
  std::unique_ptr<PlantArm> arm = make_plant_arm(o);
  if (arm != nullptr && static_cast<int>(o.nodes.size()) != arm->joint_count()) {
    std::fprintf(stderr, "trocar-sim-drive: --plant tracks %d joints: give as many --node\n",
                 arm->joint_count());
    return 2;
  }
  DriveGroup group(std::move(arm));
  std::unique_ptr<ControlPipe> control;
  if (!o.control_path.empty()) control = std::make_unique<ControlPipe>(o.control_path);
  std::unique_ptr<std::FILE, FileCloser> ack;
  if (!o.ack_path.empty()) {
    ack.reset(std::fopen(o.ack_path.c_str(), "a"));
    if (!ack) {
      std::fprintf(stderr, "trocar-sim-drive: --control-ack %s: %s\n",
                   trocar::text::printable(o.ack_path).c_str(), std::strerror(errno));
      return 1;
    }
  }
  if (!add_drives(o, group)) return 2;
  group.power_on(monotonic_now(), bus);
  std::signal(SIGTERM, on_stop);
  std::signal(SIGINT, on_stop);
  std::signal(SIGUSR1, on_fault);
  std::signal(SIGUSR2, on_silence);
  std::fprintf(stderr, "trocar-sim-drive: %zu node(s) on %s, physics: %s\n", group.size(),
               trocar::text::printable(o.interface).c_str(),
               group.arm() != nullptr ? "trocar::plant (one coupled plant)" : "inertia+friction");
  std::fflush(stderr);

  LoopState s;
  s.start = monotonic_now();
  s.last_state.assign(group.size(), trocar::canopen::State::kInvalid);
  s.last_nmt.assign(group.size(), trocar::canopen::NmtState::kBootUp);
  while (!g_stop) {
    const auto now = monotonic_now();
    if (o.duration > 0 && now - s.start > std::chrono::duration<double>(o.duration)) break;
    apply_signals(group, bus, s);
    if (control) serve_control(*control, ack.get(), group, bus, s);
    static_cast<void>(bus.wait_readable(std::chrono::milliseconds(1)));
    drain_frames(bus, group);
    const auto t = monotonic_now();
    group.tick(t, bus);
    log_state_changes(group, t, o.quiet, s);
  }
  print_summary(group, bus);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  if (const std::optional<int> refused = parse_options(argc, argv, options)) return *refused;
  if (options.priority > 0 && !set_fifo_priority(options.priority)) return 1;
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-sim-drive: %s\n", trocar::text::printable(e.what()).c_str());
    return 1;
  }
}

#include "trocar/runtime/service.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "trocar/base/clock.hpp"
#include "trocar/control/weights_digest.hpp"
#include "trocar/process/notify.hpp"
#include "trocar/rt/rt_thread.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::runtime {
namespace {

using Clock = std::chrono::steady_clock;
// The service cycle: a trajectory or command written by a client reaches the RT thread within
// about one of these (plus DDS latency); 1 ms keeps that at the control period.
constexpr std::int64_t kServicePeriodNs = 1'000'000;
// The service thread wakes this long before a control tick is due, so what it takes from DDS and
// submits is used by that very tick: a sample then waits for the next tick only (uniform over one
// period), not for the next service cycle and then the next tick (two such waits, the 1.3 ms
// median of trocar-dds-bench with a free-running 1 ms sleep). 200 µs covers a service cycle's
// work (drain, DDS take, validate, submit) and the service thread's own wake-up latency at p50 on
// a loaded 2-vCPU VM; a cycle that wakes late only costs one more tick.
constexpr std::int64_t kServiceLeadNs = 200'000;

// Learns when the RT loop's ticks are due from the telemetry the service drains anyway (each
// record carries its tick's deadline on the loop's CLOCK_MONOTONIC grid).
class TickPhase final : public ServiceClient {
 public:
  bool poll(ControlLoop& /*loop*/) override { return true; }
  void on_telemetry(const TelemetryRecord& record) override { deadline_ns_ = record.time_ns; }
  /// Deadline of the latest tick seen, 0 before the first record.
  [[nodiscard]] std::int64_t deadline_ns() const noexcept { return deadline_ns_; }

 private:
  std::int64_t deadline_ns_ = 0;
};

// A service cycle of about 1 ms that stays in step with the tick grid: a whole number of periods
// when the period is shorter than 1 ms, a whole fraction of it when longer.
std::int64_t service_cycle_ns(std::int64_t period_ns) noexcept {
  if (period_ns <= 0) return kServicePeriodNs;
  if (period_ns <= kServicePeriodNs) return period_ns * (kServicePeriodNs / period_ns);
  return period_ns / ((period_ns + kServicePeriodNs - 1) / kServicePeriodNs);
}

// The first wake-up after `now`: `lead` before a tick of the grid through `deadline`, stepping by
// `cycle`; a plain cycle from now while no tick has been seen.
std::int64_t next_wake_ns(std::int64_t now, std::int64_t deadline, std::int64_t cycle,
                          std::int64_t lead) noexcept {
  if (deadline <= 0) return now + cycle;
  const std::int64_t base = deadline - lead;
  if (now < base) return base;
  return base + ((now - base) / cycle + 1) * cycle;
}

void sleep_until_ns(std::int64_t when) noexcept {
  const timespec ts = base::to_timespec(when);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool wait_for(ControlLoop& loop, double seconds, bool (*done)(const StatusSnapshot&)) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < until) {
    if (done(loop.status())) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done(loop.status());
}

}  // namespace

Service::Service(const LoopConfig& loop, ServiceConfig service, const BusFactory& make_bus,
                 std::unique_ptr<LoopModels> models)
    : service_(std::move(service)), models_(std::move(models)) {
  // Before any thread exists (HAL, RT thread, DDS): mlockall makes every thread's whole stack
  // resident, and glibc's 8 MiB default made the stacks most of trocard's RSS.
  const std::size_t stack = rt::thread_stack_bytes(loop.rt);
  const rt::RtResult stack_set = rt::set_default_thread_stack(stack);
  if (!stack_set.permitted) {
    spdlog::warn("thread stack size {} bytes not set (error {}); threads keep glibc's default",
                 stack, stack_set.error);
  }
  bus_ = make_bus();
  if (!bus_) throw std::runtime_error("hal: the backend factory made no bus");
  loop_ = models_ ? std::make_unique<ControlLoop>(loop, *bus_, models_->model, models_->link_model)
                  : std::make_unique<ControlLoop>(loop, *bus_);
  const std::string path = weights_path();
  if (!path.empty()) {
    if (std::filesystem::exists(path)) {
      try {
        loop_->load_weights(path);
        weights_status_ = "loaded from " + text::printable(path);
        spdlog::info("learned weights {}", weights_status_);
      } catch (const std::exception& e) {
        weights_status_ = std::string("starting fresh: ") + text::printable(e.what());
        spdlog::warn("learned weights not used, {}", weights_status_);
      }
    } else {
      weights_status_ = "starting fresh: no learned weights at " + text::printable(path);
      spdlog::info("{}", weights_status_);
    }
  }
  weights_hash_start_ = control::weights_digest(loop_->controller());
  weight_count_ = control::weight_count(loop_->controller());
}

Service::~Service() = default;

void Service::drain() {
  ControlLoop& loop = *loop_;
  safety::SupervisorEvent ev;
  while (loop.poll_event(ev)) {
    if (ev.kind == safety::SupervisorEvent::Kind::kWarning &&
        ev.warning == safety::WarningCode::kOverrun) {
      ++overruns_unlogged_;  // one line per second at most, with the count (see below)
      continue;
    }
    // Event and outcome texts carry joint names and trajectory ids from outside: escaped, so an
    // id cannot forge a log line or send escape sequences to the terminal.
    const std::string line = text::printable(loop.describe(ev));
    if (ev.kind == safety::SupervisorEvent::Kind::kFault) {
      spdlog::error("{}", line);
    } else if (ev.kind == safety::SupervisorEvent::Kind::kWarning ||
               ev.kind == safety::SupervisorEvent::Kind::kRefusal) {
      spdlog::warn("{}", line);
    } else {
      spdlog::info("{}", line);
    }
  }
  hal::BusEvent bus_event;
  while (loop.poll_bus_event(bus_event)) {
    // Joint names come from the config: escaped as the supervisor's texts are.
    const std::string line = text::printable(loop.describe(bus_event));
    if (bus_event.kind == hal::BusEvent::Kind::kNodeReconfigured) {
      spdlog::info("{}", line);
    } else {
      spdlog::error("{}", line);
    }
  }
  const auto now = std::chrono::steady_clock::now();
  if (overruns_unlogged_ > 0 && now - last_overrun_log_ >= std::chrono::seconds(1)) {
    spdlog::warn("{} control period overrun(s) since the last report (total {})",
                 overruns_unlogged_, loop.status().overruns);
    overruns_unlogged_ = 0;
    last_overrun_log_ = now;
  }
  safety::CommandReply reply;
  while (loop.poll_reply(reply)) {
    for (auto* c : clients_) c->on_reply(reply);
  }
  trajectory::Outcome outcome;
  while (loop.poll_outcome(outcome)) {
    spdlog::info("{}", text::printable(loop.describe(outcome)));
    for (auto* c : clients_) c->on_outcome(loop, outcome);
  }
  TelemetryRecord rec;
  while (loop.poll_telemetry(rec)) {
    for (auto* c : clients_) c->on_telemetry(rec);
  }
}

void Service::controlled_stop(const ServiceOptions& options) {
  ControlLoop& loop = *loop_;
  const auto state = loop.status().state;
  if (state == safety::State::kTracking) {
    loop.send_command(safety::Command::kHold);
    wait_for(loop, 0.5, [](const StatusSnapshot& s) { return !s.tracking; });
  }
  if (state == safety::State::kTracking || state == safety::State::kEnabled) {
    if (!wait_for(loop, options.hold_timeout_s,
                  [](const StatusSnapshot& s) { return s.at_rest; })) {
      spdlog::warn("controlled stop: hold did not settle within {} s; disabling anyway",
                   options.hold_timeout_s);
    }
    loop.send_command(safety::Command::kDisable);
    if (!wait_for(loop, 1.0, [](const StatusSnapshot& s) {
          return s.state != safety::State::kEnabled && s.state != safety::State::kTracking;
        })) {
      spdlog::error("controlled stop: the arm did not disable within 1 s");
    }
  }
  drain();
}

int Service::run(const ServiceOptions& options) {
  ControlLoop& loop = *loop_;
  // First client: sees every telemetry record (the tick grid) before the front ends run.
  TickPhase phase;
  clients_.insert(clients_.begin(), &phase);
  struct Unregister {
    std::vector<ServiceClient*>& clients;
    ServiceClient* client;
    ~Unregister() { std::erase(clients, client); }
  } unregister{clients_, &phase};
  const std::int64_t cycle_ns = service_cycle_ns(loop.period_ns());
  const std::int64_t lead_ns = std::min(kServiceLeadNs, loop.period_ns() / 2);
  process::Notifier notifier;
  loop.start();
  spdlog::info("trocard {}: {} joints on the {} backend, period {} us, mode {}",
               text::printable(service_.arm_id), loop.joint_names().size(),
               text::printable(service_.backend), loop.period_ns() / 1000,
               control::to_string(loop.status().mode));
  // Said once at start (or once the RT thread has applied its settings, if it was slow to
  // start); the daemon goes on without what was not permitted.
  bool rt_reported = loop.rt_report_known();
  spdlog::info("control thread: {}", loop.rt_report());
  // Clients start once the loop has read the HAL (the supervisor refuses enable before that).
  for (int i = 0; i < 1000 && loop.ticks() < 2; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  notifier.ready();
  notifier.status("disabled");
  for (auto* c : clients_) c->on_start(loop);

  ServiceClient* waiter = nullptr;
  for (auto* c : clients_) {
    if (c->waits_for_input()) {
      waiter = c;
      break;
    }
  }
  const auto started = Clock::now();
  const auto watchdog_every = notifier.watchdog_interval() ? *notifier.watchdog_interval() / 4
                                                           : std::chrono::microseconds(0);
  auto last_ping = Clock::now();
  std::uint64_t last_ping_tick = 0;
  safety::State last_state = loop.status().state;
  const char* stop_reason = nullptr;

  while (stop_reason == nullptr) {
    const std::int64_t wake =
        next_wake_ns(base::monotonic_ns(), phase.deadline_ns(), cycle_ns, lead_ns);
    if (waiter != nullptr) {
      for (int i = 0; i < kMaxEarlyWakes && base::monotonic_ns() < wake && waiter->wait_input(wake);
           ++i) {
        waiter->on_input(loop);
      }
    }
    sleep_until_ns(wake);
    if (options.stop_signals != nullptr) {
      const timespec zero{0, 0};
      const int sig = sigtimedwait(options.stop_signals, nullptr, &zero);
      if (sig == SIGTERM) stop_reason = "SIGTERM";
      if (sig == SIGINT) stop_reason = "SIGINT";
    }
    drain();
    for (auto* c : clients_) {
      if (!c->poll(loop)) stop_reason = "a client asked to stop";
    }
    if (!rt_reported && loop.rt_report_known()) {
      spdlog::info("control thread: {}", loop.rt_report());
      rt_reported = true;
    }
    const std::uint64_t ticks = loop.ticks();
    // WATCHDOG=1 only while the RT loop makes progress: a stalled loop stops the pings and
    // systemd restarts the service (which comes up disabled).
    if (watchdog_every.count() > 0 && Clock::now() - last_ping >= watchdog_every &&
        ticks > last_ping_tick) {
      notifier.watchdog();
      last_ping = Clock::now();
      last_ping_tick = ticks;
    }
    const StatusSnapshot& s = loop.status();
    if (s.state != last_state) {
      notifier.status(safety::to_string(s.state));
      last_state = s.state;
    }
    if (options.duration_s > 0 &&
        Clock::now() - started >= std::chrono::duration<double>(options.duration_s)) {
      stop_reason = "duration elapsed";
    }
  }

  spdlog::info("controlled stop ({})", stop_reason);
  notifier.stopping();
  controlled_stop(options);
  loop.stop();
  drain();
  for (auto* c : clients_) c->on_stop(loop);
  bus_->shutdown();
  const std::string path = weights_path();
  if (!path.empty()) {
    try {
      const std::filesystem::path dir = std::filesystem::path(path).parent_path();
      if (!dir.empty()) std::filesystem::create_directories(dir);
      loop.save_weights(path);
      spdlog::info("learned weights saved to {}", text::printable(path));
    } catch (const std::exception& e) {
      spdlog::error("learned weights not saved: {}", text::printable(e.what()));
    }
  }
  const auto& st = loop.status();
  spdlog::info(
      "stopped after {} ticks; wake-up latency p99 {} us max {} us; compute p99 {} us; "
      "{} overruns",
      st.tick, st.wake_latency_lifetime.p99_ns / 1000, st.wake_latency_lifetime.max_ns / 1000,
      st.compute_lifetime.p99_ns / 1000, st.overruns);
  return 0;
}

}  // namespace trocar::runtime

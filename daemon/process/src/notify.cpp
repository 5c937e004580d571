#include "trocar/process/notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstdint>
#include <cstdlib>

namespace trocar::process {

Notifier::Notifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  enabled_ = socket != nullptr && socket[0] != '\0';
  std::uint64_t usec = 0;
  // sd_watchdog_enabled() checks WATCHDOG_PID against our pid as systemd sets it.
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    watchdog_ = std::chrono::microseconds(static_cast<std::int64_t>(usec));
  }
}

void Notifier::send(const std::string& message) {
  if (enabled_) sd_notify(0, message.c_str());
}

void Notifier::ready() { send("READY=1"); }
void Notifier::watchdog() { send("WATCHDOG=1"); }
void Notifier::stopping() { send("STOPPING=1"); }
void Notifier::status(const std::string& text) { send("STATUS=" + text); }

}  // namespace trocar::process

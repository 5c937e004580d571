#pragma once
/// @file
/// systemd service integration: sd_notify(3) messages (READY, WATCHDOG, STATUS, STOPPING) and the
/// watchdog interval systemd asked for. Without NOTIFY_SOCKET every call is a no-op, so the same
/// binary runs by hand and under systemd. Non-RT: called from the daemon's supervisor thread.

#include <chrono>
#include <optional>
#include <string>

namespace trocar::process {

class Notifier {
 public:
  /// Reads NOTIFY_SOCKET and WATCHDOG_USEC from the environment.
  Notifier();

  /// True when systemd (or a test) listens on NOTIFY_SOCKET.
  [[nodiscard]] bool enabled() const noexcept { return enabled_; }
  /// The watchdog interval requested by WatchdogSec= (WATCHDOG_USEC), if any.
  [[nodiscard]] std::optional<std::chrono::microseconds> watchdog_interval() const noexcept {
    return watchdog_;
  }

  void ready();                          ///< READY=1
  void watchdog();                       ///< WATCHDOG=1
  void stopping();                       ///< STOPPING=1
  void status(const std::string& text);  ///< STATUS=<text>

 private:
  void send(const std::string& message);

  bool enabled_ = false;
  std::optional<std::chrono::microseconds> watchdog_;
};

}  // namespace trocar::process

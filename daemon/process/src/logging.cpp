#include "trocar/process/logging.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <stdexcept>

#include "trocar/text/printable.hpp"

namespace trocar::process {

std::shared_ptr<spdlog::logger> setup_logging(const std::string& level, bool force_stderr) {
  const auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off") {
    throw std::invalid_argument("log level " + text::quoted(level) +
                                " is not one of trace, debug, info, warn, error, critical, off");
  }
  std::shared_ptr<spdlog::logger> logger;
  const char* journal = std::getenv("JOURNAL_STREAM");
  spdlog::drop("trocar");
  if (!force_stderr && journal != nullptr && journal[0] != '\0') {
    logger = std::make_shared<spdlog::logger>(
        "trocar", std::make_shared<spdlog::sinks::systemd_sink_mt>("trocard"));
    logger->set_pattern("%v");
  } else {
    logger = std::make_shared<spdlog::logger>(
        "trocar", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  }
  logger->set_level(lvl);
  logger->flush_on(spdlog::level::warn);
  spdlog::register_logger(logger);
  spdlog::set_default_logger(logger);
  return logger;
}

}  // namespace trocar::process

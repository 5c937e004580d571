#pragma once
/// @file
/// Logging setup. The RT thread never logs: it pushes POD events into a ring that a non-RT thread
/// drains into spdlog. Under systemd (JOURNAL_STREAM set) logs go to the journal, else to stderr.

#include <spdlog/logger.h>

#include <memory>
#include <string>

namespace trocar::process {

/// Creates and registers the process logger "trocar" at `level` ("trace" … "critical", "off").
/// @throws std::invalid_argument on an unknown level.
std::shared_ptr<spdlog::logger> setup_logging(const std::string& level, bool force_stderr = false);

}  // namespace trocar::process

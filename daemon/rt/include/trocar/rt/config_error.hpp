#pragma once
/// @file
/// The RT-side configs (rt, trajectory, safety) throw trocar's one ConfigError (trocar/base).

#include "trocar/base/config_error.hpp"

namespace trocar::rt {

using base::ConfigError;
using base::format_value;

}  // namespace trocar::rt

#pragma once
/// @file
/// `trocar-bench replay FILE`: a trocar-record MCAP file replayed into the simulated arm (the real
/// trocard, on a fresh DDS domain on loopback) and the replayed run compared with the recorded
/// one: per joint the tracking error and the network torque, per request the outcome.

#include <string>

namespace trocar::bench {

struct ReplayOptions {
  std::string file;         ///< the recording (read only)
  std::string config_file;  ///< replaces the recorded daemon config (empty: the recorded one)
  std::string out_csv;      ///< the per-tick comparison (empty: none)
  std::string trocard;      ///< the daemon (empty: trocard next to trocar-bench)
  std::string arm_id;       ///< the replay's arm (empty: the recorded arm's id)
  bool sim = false;         ///< replace a hardware backend by sim (same joints)
  int domain = -1;          ///< DDS domain of the replay (-1: one derived from the pid)
  /// A joint passes when |RMS_replayed − RMS_recorded| of its position error is within
  /// max(tolerance · RMS_recorded, floor · RMS motion of the joint, kAbsoluteFloor).
  double tolerance = 0.2;
  double floor = 0.01;
  /// Ticks the replayed daemon runs past the recording's last one before it is stopped.
  unsigned margin_ticks = 500;
};

/// Runs the replay. @return 0 every outcome and every joint's error matched, 1 something
/// differed (named on stdout and stderr), 2 bad input (named on stderr; nothing was run, or the
/// daemon refused the recorded config).
int run_replay(const ReplayOptions& options);

}  // namespace trocar::bench

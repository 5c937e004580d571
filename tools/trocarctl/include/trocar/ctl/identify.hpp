#pragma once
/// @file
/// `trocarctl identify JOINT`: runs the step excitation on one joint of the arm (PD, the others
/// held), records every tick, and fits the joint's stiffness (trocar::identify).

#include <string>

#include "trocar/ctl/client.hpp"
#include "trocar/identify/excitation.hpp"
#include "trocar/identify/stiffness.hpp"

namespace trocar::ctl {

struct IdentifyOptions {
  std::string joint;                          ///< the joint's name, as the daemon has it
  identify::StepExcitationConfig excitation;  ///< the train of steps
  identify::StiffnessOptions fit;             ///< the estimator's options
  std::string csv;        ///< where the recording is written (empty: not written)
  bool reliable = false;  ///< record from the daemon's reliable telemetry stream
};

struct IdentifyResult {
  identify::StiffnessEstimate estimate;
  std::size_t gap_free_samples = 0;  ///< the longest stretch (ticks) without a lost record
  std::size_t gaps = 0;              ///< lost records or long stalls inside the excitation
  std::size_t stretches = 0;         ///< stretches of one sample per period fitted
  std::size_t filled_periods = 0;    ///< late ticks whose missed periods were filled in
};

/// Runs the procedure. The arm must be Enabled or Disabled (it is enabled), is left in the law
/// it had, and is held where it started.
/// @throws CtlError: kExitUsage (unknown joint), kExitRejected (a refused step), kExitAborted
///   (a trajectory that did not succeed, or too few samples between missed ticks to judge),
///   kExitError (the data does not determine K: the estimator's reason).
IdentifyResult run_identify(Client& client, const IdentifyOptions& options);

}  // namespace trocar::ctl

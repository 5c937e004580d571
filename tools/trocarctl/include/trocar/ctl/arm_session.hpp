#pragma once
/// @file
/// Steps every procedure that drives the arm over DDS shares (the paper run, identification):
/// bring it to Enabled, put it in a control law, follow a trajectory to its outcome.

#include <string>

#include "trocar/control/config.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/trajectory/trajectory.hpp"

namespace trocar::ctl {

/// Enables a disabled arm and waits until it is Enabled.
/// @throws CtlError kExitAborted (fault, e-stop, no Enabled in time) or kExitRejected.
void ensure_enabled(Client& client);

/// Switches the control law when it differs, and waits out the bumpless transfer.
/// @throws CtlError kExitRejected or kExitAborted (no switch within 5 s).
void ensure_mode(Client& client, control::ControlMode mode);

/// Sends `t`, records telemetry into `rec` (cleared first) until the trajectory's outcome and
/// 50 ms after. @return the final outcome.
/// @throws CtlError kExitRejected (refused), kExitNoDaemon (no status), kExitAborted (no outcome
///   within its duration + 30 s).
dds::Reply follow_recording(Client& client, Recorder& rec, const trajectory::JointTrajectory& t,
                            const std::string& what);

}  // namespace trocar::ctl

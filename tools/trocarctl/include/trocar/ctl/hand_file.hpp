#pragma once
/// @file
/// Recorded hand motion for `trocarctl servo --file` (strict: malformed input is refused with the
/// file, line/key, column and value, and why).
///
/// CSV: a header `time,<joint>,...[,<joint>.velocity,...]` (velocities for every joint or none),
/// one row per sample; `#` starts a comment line. YAML: `joint_names: [..]` and `samples:` of
/// `{time, position: [..], velocity?: [..]}`; unknown keys are refused. Times [s] are finite,
/// ≥ 0 and strictly increasing; positions [rad] and velocities [rad/s] finite.
///
/// Played as a clutched console does: the arm's setpoint at the clutch plus the motion since
/// the file's first sample (so the stream starts exactly on the setpoint), joints the file does
/// not name held there.

#include <string>
#include <vector>

#include "trocar/ctl/hand.hpp"

namespace trocar::ctl {

struct HandRecording {
  std::vector<std::string> joint_names;
  std::vector<double> time;                   ///< [s], strictly increasing
  std::vector<std::vector<double>> position;  ///< [sample][joint]
  std::vector<std::vector<double>> velocity;  ///< empty, or [sample][joint]
};

/// @throws CtlError(kExitUsage) naming source:line, the column and the value.
[[nodiscard]] HandRecording parse_hand_csv(const std::string& text, const std::string& source);
/// @throws CtlError(kExitUsage) naming source, the key path and the value.
[[nodiscard]] HandRecording parse_hand_yaml(const std::string& text, const std::string& source);
/// Reads a .csv, .yaml or .yml file. @throws CtlError(kExitUsage).
[[nodiscard]] HandRecording load_hand_file(const std::string& path);

/// A recording played from the clutch: cubic Hermite between samples (the file's velocities, or
/// central differences), so position and velocity are continuous; after the last sample it holds.
class RecordedHand final : public MotionSource {
 public:
  /// @param arm_joints the arm's joints in stream order; @param origin their setpoint.
  /// @throws CtlError(kExitUsage) when the file names a joint the arm does not have.
  RecordedHand(HandRecording recording, const std::vector<std::string>& arm_joints,
               std::vector<double> origin, const std::string& source);

  [[nodiscard]] std::size_t joints() const noexcept override { return origin_.size(); }
  void sample(double t, std::span<double> position,
              std::span<double> velocity) const noexcept override;
  /// Time from the first sample to the last [s].
  [[nodiscard]] double duration_s() const noexcept;

 private:
  HandRecording rec_;
  std::vector<double> origin_;
  std::vector<int> column_;  ///< per arm joint: the recording's joint, or -1 (held)
};

}  // namespace trocar::ctl

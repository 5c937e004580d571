// Fuzz target: the daemon's YAML configuration (trocar::app::parse_daemon_config, through
// trocar::config::YamlReader and yaml-cpp).
//
// Input: the YAML text.
//
// Invariants (abort on violation):
// 1. Only trocar::base::ConfigError leaves the loader (no yaml-cpp exception, no
//    std::out_of_range, no crash), and its message starts with the source name.
// 2. An accepted configuration is consistent and usable: validate() accepts it again; the joints
//    are the same, in the same order, in the controller, trajectory and safety sections; the
//    safety supervisor, the trajectory manager and the controller can be built from it.
// 3. F4 (open, tests/fuzz/README.md): what an accepted configuration preallocates (trajectory
//    plans, telemetry ring, RT prefault) fits in 1 GiB.
// plant_file is not fuzzed into paths outside the corpus (the loader would read them).

#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "trocar/app/daemon_config.hpp"
#include "trocar/config/yaml_reader.hpp"
#include "trocar/control/controller.hpp"
#include "trocar/runtime/control_loop.hpp"
#include "trocar/safety/supervisor.hpp"
#include "trocar/trajectory/manager.hpp"

namespace trocar::fuzz {
namespace {

constexpr double kMemoryBudget = 1024.0 * 1024.0 * 1024.0;  // 1 GiB

void check_accepted(const app::DaemonConfig& c) {
  app::validate(c);  // throws → escapes → abort: accepted once, accepted again
  const auto names = c.joint_names();
  TROCAR_FUZZ_CHECK(!names.empty(), "accepted without joints");
  TROCAR_FUZZ_CHECK(c.controller.joints.size() == names.size() &&
                        c.trajectory.joints.size() == names.size() &&
                        c.safety.joints.size() == names.size(),
                    "sections have different joint counts");
  for (std::size_t j = 0; j < names.size(); ++j) {
    TROCAR_FUZZ_CHECK(c.controller.joints[j].name == names[j] &&
                          c.trajectory.joints[j].name == names[j] &&
                          c.safety.joints[j].name == names[j],
                      "joint " + std::to_string(j) + " named differently across sections");
    TROCAR_FUZZ_CHECK(c.trajectory.joints[j].min_position >= c.safety.joints[j].min_position &&
                          c.trajectory.joints[j].max_position <= c.safety.joints[j].max_position,
                      "joint '" + names[j] + "': soft limits outside the hard limits");
  }
  // What the daemon preallocates from this configuration.
  const double n = static_cast<double>(names.size());
  const double plans = static_cast<double>(c.trajectory.submission_slots) *
                       static_cast<double>(c.trajectory.max_points) * n *
                       static_cast<double>(sizeof(trajectory::JointState) +
                                           sizeof(trajectory::Segment) + sizeof(double));
  const double telemetry =
      static_cast<double>(c.telemetry_ring) * static_cast<double>(sizeof(runtime::TelemetryRecord));
  const double prefault = static_cast<double>(c.rt.heap_prefault_bytes) +
                          static_cast<double>(c.rt.stack_prefault_bytes);
  const double total = plans + telemetry + prefault;
  TROCAR_FUZZ_FINDING(total <= kMemoryBudget, "F4",
                      "accepted configuration preallocates " + num(total / 1048576.0) +
                          " MiB (plans " + num(plans / 1048576.0) + ", telemetry ring " +
                          num(telemetry / 1048576.0) + ", prefault " + num(prefault / 1048576.0) +
                          ")");
  safety::Supervisor supervisor(c.safety);
  trajectory::TrajectoryManager manager(c.trajectory);
  control::Controller controller(c.controller);
  TROCAR_FUZZ_CHECK(controller.joint_count() == static_cast<int>(names.size()),
                    "controller joint count");
}

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // A plant file would be read from disk; keep the fuzzer on the text itself.
  const auto count = [&text](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
      ++n;
    return n;
  };
  if (count("plant_file") != count("plant_file: \"\"")) return 0;
  trocar::app::DaemonConfig config;
  try {
    config = trocar::app::parse_daemon_config(text, "fuzz.yaml");
  } catch (const trocar::base::ConfigError& e) {
    const std::string what = e.what();
    TROCAR_FUZZ_CHECK(what.rfind("fuzz.yaml:", 0) == 0, "message without the source: " + what);
    return 0;
  }
  try {
    trocar::fuzz::check_accepted(config);
  } catch (const trocar::fuzz::KnownFinding&) {
    // An allowed open finding.
  }
  return 0;
}

// Fuzz target: trocarctl's trajectory files (trocar::ctl::parse_trajectory_csv and
// parse_trajectory_yaml, tools/trocarctl/src/trajectory_file.cpp), what `trocarctl send --file`
// reads before anything goes on the wire.
//
// Input: the file's text, read as a CSV file and as a YAML file (both readers see every input, so
// one corpus serves both; the seeds are real .csv and .yaml files).
//
// Invariants (abort on violation):
// 1. A refused file throws ctl::CtlError with code kExitUsage and nothing else (no yaml-cpp
//    exception, no std::out_of_range); the message names the file and where: CSV
//    "fuzz.csv:<line>: <why>" with <line> a line of the input, or "fuzz.csv: <why>" for the whole
//    file; YAML "fuzz.yaml<key path>: <why>" or "fuzz.yaml: line <n>: <why>"; one printable
//    line (control bytes of the input shown escaped).
// 2. An accepted file is a trajectory: at least one joint and one point, every time, position,
//    velocity and acceleration finite. CSV also guarantees the layout (one value per joint per
//    given field, the same fields at every point, accelerations only with velocities, distinct
//    non-empty joint names) and that every cell of a data row is a whole number: strtod consumed
//    the cell's every byte.
// 3. What trocarctl then does with it: dds::to_sample() either builds the sample or throws
//    std::invalid_argument (an IDL bound), and the daemon's side of the wire (from_sample, then
//    trajectory::validate() against the shipped sim config's limits) either accepts it — then
//    its times are > 0 and strictly increasing, every field has one value per joint — or refuses
//    it with a reason and a text. Validation of the file's own trajectory agrees with the wire's
//    whenever the times survive the wire's nanosecond quantisation.
// 4. Round trips: an accepted CSV written back (%.17g) reads back bit-identical; an accepted YAML
//    that CSV can express (consistent layout, names without , . or edge blanks) reads back from
//    that CSV bit-identical; an accepted CSV with printable ASCII names written as YAML
//    (yaml-cpp's emitter) reads back bit-identical. So both readers agree on what a file means.
//
// Open findings (tests/fuzz/README.md) are reported under their id (TROCAR_FUZZ_ALLOW):
// F6: a YAML number is wholly a number (no embedded NUL byte).
// F7: the YAML reader takes a subnormal number in decimal as it does in hex.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/app/daemon_config.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/ctl/trajectory_file.hpp"
#include "trocar/dds/convert.hpp"
#include "trocar/trajectory/plan.hpp"

namespace trocar::fuzz {
namespace {

using trajectory::JointTrajectory;

const trajectory::TrajectoryLimits& daemon_limits() {
  static const trajectory::TrajectoryLimits limits = [] {
    auto c = app::parse_daemon_config(app::default_config_yaml(), "<default config>");
    // Fewer points than the shipped 4096 keep each validation's temporary plan small; it only
    // moves where too_many_points starts.
    c.trajectory.max_points = 64;
    return c.trajectory;
  }();
  return limits;
}

bool verbose() { return std::getenv("TROCAR_FUZZ_VERBOSE") != nullptr; }

std::string hex(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}

bool same_values(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!same_bits(a[i], b[i])) return false;
  }
  return true;
}

/// "" if equal, else what differs.
std::string difference(const JointTrajectory& a, const JointTrajectory& b) {
  if (a.joint_names != b.joint_names) return "joint names differ";
  if (a.points.size() != b.points.size()) {
    return std::to_string(a.points.size()) + " vs " + std::to_string(b.points.size()) + " points";
  }
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const auto &p = a.points[i], &q = b.points[i];
    const std::string at = "points[" + std::to_string(i) + "]";
    if (!same_bits(p.time_from_start, q.time_from_start)) {
      return at + ".time_from_start " + hex(p.time_from_start) + " vs " + hex(q.time_from_start);
    }
    if (!same_values(p.positions, q.positions)) return at + ".positions differ";
    if (!same_values(p.velocities, q.velocities)) return at + ".velocities differ";
    if (!same_values(p.accelerations, q.accelerations)) return at + ".accelerations differ";
  }
  return "";
}

/// Everything the reader returned is finite (invariant 2, both formats).
void check_finite(const JointTrajectory& t, const char* what) {
  TROCAR_FUZZ_CHECK(!t.joint_names.empty(), std::string(what) + ": accepted without joints");
  TROCAR_FUZZ_CHECK(!t.points.empty(), std::string(what) + ": accepted without points");
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const auto& p = t.points[i];
    TROCAR_FUZZ_CHECK(std::isfinite(p.time_from_start),
                      std::string(what) + ": non-finite time at point " + std::to_string(i));
    for (const auto* v : {&p.positions, &p.velocities, &p.accelerations}) {
      for (double x : *v) {
        TROCAR_FUZZ_CHECK(std::isfinite(x), std::string(what) + ": non-finite value " + num(x) +
                                                " at point " + std::to_string(i));
      }
    }
  }
}

/// The same fields at every point, one value per joint, accelerations only with velocities.
bool regular_layout(const JointTrajectory& t) {
  const std::size_t n = t.joint_names.size();
  if (t.points.empty()) return false;
  const bool vel = !t.points.front().velocities.empty();
  const bool acc = !t.points.front().accelerations.empty();
  if (acc && !vel) return false;
  for (const auto& p : t.points) {
    if (p.positions.size() != n) return false;
    if (p.velocities.size() != (vel ? n : 0)) return false;
    if (p.accelerations.size() != (acc ? n : 0)) return false;
  }
  return true;
}

/// A name the CSV header can carry unchanged.
bool csv_name(const std::string& s) {
  if (s.empty() || s.find_first_of(",.\n") != std::string::npos) return false;
  const std::string blanks = " \t\r";
  return blanks.find(s.front()) == std::string::npos && blanks.find(s.back()) == std::string::npos;
}

bool csv_expressible(const JointTrajectory& t) {
  if (!regular_layout(t)) return false;
  std::set<std::string> seen;
  for (const auto& n : t.joint_names) {
    if (!csv_name(n) || !seen.insert(n).second || n == "time_from_start") return false;
  }
  return true;
}

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string to_csv(const JointTrajectory& t) {
  std::string s = "time_from_start";
  const bool vel = !t.points.front().velocities.empty();
  const bool acc = !t.points.front().accelerations.empty();
  for (const auto& n : t.joint_names) s += "," + n;
  if (vel)
    for (const auto& n : t.joint_names) s += "," + n + ".velocity";
  if (acc)
    for (const auto& n : t.joint_names) s += "," + n + ".acceleration";
  s += "\n";
  for (const auto& p : t.points) {
    s += g17(p.time_from_start);
    for (double x : p.positions) s += "," + g17(x);
    for (double x : p.velocities) s += "," + g17(x);
    for (double x : p.accelerations) s += "," + g17(x);
    s += "\n";
  }
  return s;
}

std::string to_yaml(const JointTrajectory& t) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap << YAML::Key << "joint_names" << YAML::Value << YAML::Flow
      << YAML::BeginSeq;
  for (const auto& n : t.joint_names) out << YAML::DoubleQuoted << n;
  out << YAML::EndSeq << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : t.points) {
    out << YAML::BeginMap << YAML::Key << "time_from_start" << YAML::Value << p.time_from_start;
    out << YAML::Key << "positions" << YAML::Value << YAML::Flow << p.positions;
    if (!p.velocities.empty())
      out << YAML::Key << "velocities" << YAML::Value << YAML::Flow << p.velocities;
    if (!p.accelerations.empty()) {
      out << YAML::Key << "accelerations" << YAML::Value << YAML::Flow << p.accelerations;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return out.c_str();
}

/// Invariant 1: a message is one printable line (a NUL would cut it where it is printed).
void check_printable(const std::string& what) {
  for (const char c : what) {
    const auto u = static_cast<unsigned char>(c);
    TROCAR_FUZZ_CHECK(u >= 0x20 && u != 0x7f,
                      "refusal message holds control byte " + std::to_string(u) + ": " + what);
  }
}

/// Invariant 1: the message names the file and the line (CSV).
void check_csv_message(const std::string& what, const std::string& text) {
  check_printable(what);
  const std::string src = "fuzz.csv";
  TROCAR_FUZZ_CHECK(what.rfind(src + ":", 0) == 0, "CSV refusal without the file: " + what);
  std::size_t at = src.size() + 1;
  if (what.compare(at, 1, " ") == 0) {
    TROCAR_FUZZ_CHECK(what.size() > at + 1, "CSV refusal without a reason: " + what);
    return;
  }
  std::size_t digits = 0;
  long line = 0;
  while (at + digits < what.size() && what[at + digits] >= '0' && what[at + digits] <= '9' &&
         digits < 12) {
    line = line * 10 + (what[at + digits] - '0');
    ++digits;
  }
  TROCAR_FUZZ_CHECK(
      digits > 0 && what.compare(at + digits, 2, ": ") == 0 && what.size() > at + digits + 2,
      "CSV refusal not 'fuzz.csv:<line>: <why>': " + what);
  long lines = 1;
  for (char c : text) lines += c == '\n';
  TROCAR_FUZZ_CHECK(line >= 1 && line <= lines, "CSV refusal names line " + std::to_string(line) +
                                                    " of " + std::to_string(lines) + ": " + what);
}

void check_yaml_message(const std::string& what) {
  check_printable(what);
  const std::string src = "fuzz.yaml";
  TROCAR_FUZZ_CHECK(what.rfind(src, 0) == 0 && what.size() > src.size() &&
                        (what[src.size()] == ':' || what[src.size()] == '.'),
                    "YAML refusal without the file: " + what);
  const auto colon = what.find(": ", src.size());
  TROCAR_FUZZ_CHECK(colon != std::string::npos && what.size() > colon + 2,
                    "YAML refusal without a key/line and a reason: " + what);
}

/// Invariant 2 (CSV): every data cell of the text is a whole number, i.e. the reader took every
/// byte of it (strtod stops at an embedded NUL; such a cell is not a number).
void check_csv_cells(const std::string& text) {
  std::size_t start = 0, line_no = 0;
  bool header = true;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    ++line_no;
    start = end + 1;
    const auto b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') {
      if (end == text.size()) break;
      continue;
    }
    if (!header) {
      TROCAR_FUZZ_CHECK(line.find('\0') == std::string::npos,
                        "CSV accepted line " + std::to_string(line_no) + " holding a NUL byte");
    }
    header = false;
    if (end == text.size()) break;
  }
}

/// Invariant 3: what trocarctl and the daemon do with an accepted trajectory.
void check_wire(const JointTrajectory& t) {
  const auto& limits = daemon_limits();
  const trajectory::ValidationResult local = trajectory::validate(t, limits);
  if (local.ok()) {
    const std::size_t n = t.joint_names.size();
    double prev = 0.0;
    for (const auto& p : t.points) {
      TROCAR_FUZZ_CHECK(p.time_from_start > prev, "validated with non-increasing times");
      prev = p.time_from_start;
      TROCAR_FUZZ_CHECK(p.positions.size() == n &&
                            (p.velocities.empty() || p.velocities.size() == n) &&
                            (p.accelerations.empty() || p.accelerations.size() == n),
                        "validated with a size mismatch");
    }
  } else {
    TROCAR_FUZZ_CHECK(!local.text.empty(), "refused without a text");
  }
  dds::TrajectoryRequest req{"fuzz", t};
  dds::Sample<dds::JointTrajectorySample> sample;
  try {
    dds::to_sample("arm0", req, *sample, 0);
  } catch (const std::invalid_argument&) {
    return;  // trocarctl reports it (exit 2); nothing is sent
  }
  dds::IncomingOptions in;
  in.arm_id = "arm0";
  auto got = dds::from_sample(*sample, in);
  if (!got) {
    TROCAR_FUZZ_CHECK(got.rejection().code != 0 && !got.rejection().text.empty(),
                      "wire refusal without a code or text");
    return;
  }
  const trajectory::ValidationResult wire = trajectory::validate(got.value().trajectory, limits);
  if (!wire.ok()) TROCAR_FUZZ_CHECK(!wire.text.empty(), "wire trajectory refused without a text");
  // The wire carries times as whole nanoseconds: only times that survive that agree.
  bool exact_times = true;
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    exact_times = exact_times && same_bits(t.points[i].time_from_start,
                                           got.value().trajectory.points[i].time_from_start);
  }
  if (exact_times) {
    TROCAR_FUZZ_CHECK(local.ok() == wire.ok(),
                      "the file validates " + std::string(local.ok() ? "ok" : local.text) +
                          " but on the wire " + (wire.ok() ? "ok" : wire.text));
  }
}

JointTrajectory reread_csv(const std::string& csv, const char* what) {
  try {
    return ctl::parse_trajectory_csv(csv, "reread.csv");
  } catch (const ctl::CtlError& e) {
    invariant_failed(
        __FILE__, __LINE__,
        std::string(what) + ": written back as CSV, refused: " + e.what() + "\n" + csv);
  }
}

JointTrajectory reread_yaml(const std::string& yaml, const char* what) {
  try {
    return ctl::parse_trajectory_yaml(yaml, "reread.yaml");
  } catch (const ctl::CtlError& e) {
    invariant_failed(__FILE__, __LINE__,
                     std::string(what) + ": written as YAML, refused: " + e.what() + "\n" + yaml);
  }
}

void run_csv(const std::string& text) {
  JointTrajectory t;
  try {
    t = ctl::parse_trajectory_csv(text, "fuzz.csv");
  } catch (const ctl::CtlError& e) {
    TROCAR_FUZZ_CHECK(e.code() == ctl::kExitUsage,
                      "CSV refusal with exit code " + std::to_string(e.code()) + ": " + e.what());
    check_csv_message(e.what(), text);
    if (verbose()) std::fprintf(stderr, "csv refused: %s\n", e.what());
    return;
  }
  if (verbose()) {
    std::fprintf(stderr, "csv accepted: %zu joints, %zu points\n", t.joint_names.size(),
                 t.points.size());
  }
  check_finite(t, "CSV");
  TROCAR_FUZZ_CHECK(regular_layout(t), "CSV accepted an irregular layout");
  std::set<std::string> names(t.joint_names.begin(), t.joint_names.end());
  TROCAR_FUZZ_CHECK(names.size() == t.joint_names.size() && !names.count(""),
                    "CSV accepted duplicate or empty joint names");
  check_csv_cells(text);
  check_wire(t);
  const std::string back = to_csv(t);  // before the YAML leg, which may end in a KnownFinding
  const std::string d = difference(t, reread_csv(back, "CSV"));
  TROCAR_FUZZ_CHECK(d.empty(), "CSV round trip: " + d + "\n" + back);
  // YAML is Unicode text: yaml-cpp's emitter turns bytes that are not UTF-8 into U+FFFD (a
  // limit of the harness's writer, not of the reader), so only printable ASCII names go there.
  bool ascii = true;
  for (const auto& n : t.joint_names) {
    for (const char c : n) ascii = ascii && c >= 0x20 && c < 0x7f;
  }
  if (!ascii) return;
  const std::string yaml = to_yaml(t);
  bool subnormal = false;
  for (const auto& p : t.points) {
    for (const auto* v : {&p.positions, &p.velocities, &p.accelerations}) {
      for (double x : *v) subnormal = subnormal || std::fpclassify(x) == FP_SUBNORMAL;
    }
    subnormal = subnormal || std::fpclassify(p.time_from_start) == FP_SUBNORMAL;
  }
  if (subnormal) {
    bool refused = false;
    try {
      (void)ctl::parse_trajectory_yaml(yaml, "reread.yaml");
    } catch (const ctl::CtlError&) {
      refused = true;
    }
    TROCAR_FUZZ_FINDING(!refused, "F7",
                        "CSV → YAML: a subnormal value written in decimal is refused by the YAML "
                        "reader\n" +
                            yaml);
  }
  const std::string dy = difference(t, reread_yaml(yaml, "CSV"));
  TROCAR_FUZZ_CHECK(dy.empty(), "CSV → YAML: " + dy + "\n" + yaml);
}

/// F6 (open, tests/fuzz/README.md): every number the YAML reader took is wholly a number. The
/// shared config::YamlReader checks strtod's end with `*end != '\0'`, so a double-quoted scalar
/// with a \0 escape ("1\0x") reads as 1.
void check_yaml_numbers(const std::string& text) {
  const YAML::Node root = YAML::Load(text);  // the reader parsed it already
  const auto whole = [](const YAML::Node& n, const std::string& where) {
    if (!n || !n.IsScalar()) return;
    TROCAR_FUZZ_FINDING(n.Scalar().find('\0') == std::string::npos, "F6",
                        "YAML accepted " + where + " holding a NUL byte as a number");
  };
  for (std::size_t i = 0; i < root["points"].size(); ++i) {
    const YAML::Node p = root["points"][i];
    const std::string at = "points[" + std::to_string(i) + "]";
    whole(p["time_from_start"], at + ".time_from_start");
    for (const char* key : {"positions", "velocities", "accelerations"}) {
      const YAML::Node v = p[key];
      if (!v || !v.IsSequence()) continue;
      for (std::size_t k = 0; k < v.size(); ++k) {
        whole(v[k], at + "." + key + "[" + std::to_string(k) + "]");
      }
    }
  }
}

void run_yaml(const std::string& text) {
  JointTrajectory t;
  try {
    t = ctl::parse_trajectory_yaml(text, "fuzz.yaml");
  } catch (const ctl::CtlError& e) {
    TROCAR_FUZZ_CHECK(e.code() == ctl::kExitUsage,
                      "YAML refusal with exit code " + std::to_string(e.code()) + ": " + e.what());
    check_yaml_message(e.what());
    if (verbose()) std::fprintf(stderr, "yaml refused: %s\n", e.what());
    return;
  }
  if (verbose()) {
    std::fprintf(stderr, "yaml accepted: %zu joints, %zu points\n", t.joint_names.size(),
                 t.points.size());
  }
  check_finite(t, "YAML");
  try {
    check_yaml_numbers(text);
  } catch (const KnownFinding&) {
    return;  // an allowed open finding
  }
  check_wire(t);
  if (csv_expressible(t)) {
    const std::string csv = to_csv(t);
    const std::string d = difference(t, reread_csv(csv, "YAML"));
    TROCAR_FUZZ_CHECK(d.empty(), "YAML → CSV: " + d + "\n" + csv);
  }
}

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    trocar::fuzz::run_csv(text);
  } catch (const trocar::fuzz::KnownFinding&) {
    // An allowed open finding.
  }
  trocar::fuzz::run_yaml(text);
  return 0;
}

#include "trocar/ctl/trajectory_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "trocar/config/yaml_reader.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::ctl {
namespace {

// Messages quote what the file holds, escaped so they stay one printable line (a newline would
// forge another line, an ESC drive the terminal, a NUL cut a C string short).
using text::printable;

[[noreturn]] void bad(const std::string& where, const std::string& why) {
  throw CtlError(kExitUsage, printable(where + ": " + why));
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

double number(const std::string& cell, const std::string& where) {
  if (cell.empty()) bad(where, "empty cell");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  // The whole cell must be the number: strtod stops at an embedded NUL byte, which `*end != 0`
  // would take for the end of the cell ("0\0junk" read as 0; found by fuzz_trajectory_file).
  if (end == cell.c_str() || end != cell.c_str() + cell.size()) {
    bad(where, "'" + cell + "' is not a number");
  }
  // ERANGE on overflow (±HUGE_VAL) is refused; on underflow strtod returns the correctly rounded
  // tiny value (subnormal or 0), which is the cell's number as closely as a double holds it —
  // refusing it made "4.9406564584124654e-324" a non-number while "0x1p-1074", the same double,
  // was accepted (found by fuzz_trajectory_file: %.17g of an accepted value did not read back).
  if (errno == ERANGE && std::fabs(v) > 1.0) bad(where, "'" + cell + "' is out of range");
  if (!std::isfinite(v)) bad(where, "'" + cell + "' is not finite");
  return v;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) bad(path, "cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void check_points(const trajectory::JointTrajectory& t, const std::string& source) {
  if (t.joint_names.empty()) bad(source, "no joints");
  if (t.points.empty()) bad(source, "no points");
}

}  // namespace

trajectory::JointTrajectory parse_trajectory_csv(const std::string& text,
                                                 const std::string& source) {
  trajectory::JointTrajectory t;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  // Column roles: index into positions / velocities / accelerations of a joint.
  enum class Role { kTime, kPosition, kVelocity, kAcceleration };
  struct Column {
    Role role;
    std::size_t joint;
  };
  std::vector<Column> columns;
  std::size_t velocity_columns = 0, acceleration_columns = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = source + ":" + std::to_string(line_no);
    const std::string l = trim(line);
    if (l.empty() || l.front() == '#') continue;
    const std::vector<std::string> cells = split(l);
    if (header.empty()) {
      header = cells;
      if (header.front() != "time_from_start") {
        bad(where,
            "the first header column must be 'time_from_start', not '" + header.front() + "'");
      }
      columns.push_back({Role::kTime, 0});
      std::map<std::string, std::size_t> joint_index;
      std::map<std::string, int> seen;
      for (std::size_t c = 1; c < header.size(); ++c) {
        const std::string& h = header[c];
        if (h.empty()) bad(where, "header column " + std::to_string(c + 1) + " is empty");
        if (seen[h]++ > 0) bad(where, "header column '" + h + "' given twice");
        const auto dot = h.find('.');
        if (dot == std::string::npos) {
          if (velocity_columns + acceleration_columns > 0) {
            bad(where, "position column '" + h + "' after velocity/acceleration columns");
          }
          joint_index[h] = t.joint_names.size();
          columns.push_back({Role::kPosition, t.joint_names.size()});
          t.joint_names.push_back(h);
          continue;
        }
        const std::string joint = h.substr(0, dot), field = h.substr(dot + 1);
        const auto it = joint_index.find(joint);
        if (it == joint_index.end()) {
          bad(where, "column '" + h + "': no position column '" + joint + "' before it");
        }
        if (field == "velocity") {
          columns.push_back({Role::kVelocity, it->second});
          ++velocity_columns;
        } else if (field == "acceleration") {
          columns.push_back({Role::kAcceleration, it->second});
          ++acceleration_columns;
        } else {
          bad(where, "column '" + h + "': unknown field '" + field +
                         "' (use <joint>, <joint>.velocity or <joint>.acceleration)");
        }
      }
      const std::size_t n = t.joint_names.size();
      if (n == 0) bad(where, "no joint columns after time_from_start");
      if (velocity_columns != 0 && velocity_columns != n) {
        bad(where, std::to_string(velocity_columns) + " velocity columns for " + std::to_string(n) +
                       " joints (give one per joint or none)");
      }
      if (acceleration_columns != 0 && acceleration_columns != n) {
        bad(where, std::to_string(acceleration_columns) + " acceleration columns for " +
                       std::to_string(n) + " joints (give one per joint or none)");
      }
      if (acceleration_columns != 0 && velocity_columns == 0) {
        bad(where, "acceleration columns need velocity columns");
      }
      continue;
    }
    if (cells.size() != header.size()) {
      bad(where,
          std::to_string(cells.size()) + " cells, the header has " + std::to_string(header.size()));
    }
    trajectory::TrajectoryPoint p;
    const std::size_t n = t.joint_names.size();
    p.positions.assign(n, 0.0);
    if (velocity_columns) p.velocities.assign(n, 0.0);
    if (acceleration_columns) p.accelerations.assign(n, 0.0);
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const double v = number(cells[c], where + ": column '" + header[c] + "'");
      switch (columns[c].role) {
        case Role::kTime:
          p.time_from_start = v;
          break;
        case Role::kPosition:
          p.positions[columns[c].joint] = v;
          break;
        case Role::kVelocity:
          p.velocities[columns[c].joint] = v;
          break;
        case Role::kAcceleration:
          p.accelerations[columns[c].joint] = v;
          break;
      }
    }
    t.points.push_back(std::move(p));
  }
  if (header.empty()) bad(source, "empty file (no header)");
  check_points(t, source);
  return t;
}

trajectory::JointTrajectory parse_trajectory_yaml(const std::string& text,
                                                  const std::string& source) {
  trajectory::JointTrajectory t;
  try {
    YAML::Node root = config::load_string(text, source);
    if (!root.IsMap()) bad(source, "the document must be a mapping with joint_names and points");
    config::YamlReader r(root, source);
    r.require("joint_names");
    r.require("points");
    r.read("joint_names", t.joint_names);
    for (auto& p : r.sequence("points")) {
      trajectory::TrajectoryPoint point;
      p.require("time_from_start");
      p.require("positions");
      p.read("time_from_start", point.time_from_start);
      p.read("positions", point.positions);
      p.read("velocities", point.velocities);
      p.read("accelerations", point.accelerations);
      p.finish();
      for (const auto* v : {&point.positions, &point.velocities, &point.accelerations}) {
        for (double x : *v) {
          if (!std::isfinite(x)) bad(p.path(), "non-finite value");
        }
      }
      if (!std::isfinite(point.time_from_start)) bad(p.path(), "time_from_start is not finite");
      t.points.push_back(std::move(point));
    }
    r.finish();
  } catch (const base::ConfigError& e) {
    throw CtlError(kExitUsage, printable(e.what()));
  } catch (const YAML::Exception& e) {
    throw CtlError(kExitUsage, printable(source + ": " + e.what()));
  }
  check_points(t, source);
  return t;
}

trajectory::JointTrajectory load_trajectory_file(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext != "csv" && ext != "yaml" && ext != "yml") {
    bad(path, "unknown file type (use .csv, .yaml or .yml)");
  }
  const std::string text = read_all(path);
  return ext == "csv" ? parse_trajectory_csv(text, path) : parse_trajectory_yaml(text, path);
}

}  // namespace trocar::ctl

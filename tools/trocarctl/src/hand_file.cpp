#include "trocar/ctl/hand_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "trocar/config/yaml_reader.hpp"
#include "trocar/ctl/client.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::ctl {
namespace {

// Messages quote what the file holds, escaped so they stay one printable line.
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
  // The whole cell must be the number (strtod stops at an embedded NUL).
  if (end == cell.c_str() || end != cell.c_str() + cell.size()) {
    bad(where, "'" + cell + "' is not a number");
  }
  if (errno == ERANGE && std::fabs(v) > 1.0) bad(where, "'" + cell + "' is out of range");
  if (!std::isfinite(v)) bad(where, "'" + cell + "' is not finite");
  return v;
}

std::string shown(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

// The checks both formats share: a time after the one before; finite values.
void check_time(const HandRecording& r, double t, const std::string& where) {
  if (t < 0) bad(where, "time " + shown(t) + " is negative");
  if (!r.time.empty() && !(t > r.time.back())) {
    bad(where, "time " + shown(t) + " is not after the previous sample's " + shown(r.time.back()));
  }
}

void check_complete(const HandRecording& r, const std::string& source) {
  if (r.joint_names.empty()) bad(source, "no joints");
  if (r.time.size() < 2) bad(source, "fewer than 2 samples (a motion needs a start and an end)");
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) bad(path, "cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

HandRecording parse_hand_csv(const std::string& text, const std::string& source) {
  HandRecording r;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  // Per column after time: the joint and whether it is its velocity.
  std::vector<std::pair<std::size_t, bool>> columns;
  std::size_t velocity_columns = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = source + ":" + std::to_string(line_no);
    const std::string l = trim(line);
    if (l.empty() || l.front() == '#') continue;
    const std::vector<std::string> cells = split(l);
    if (header.empty()) {
      header = cells;
      if (header.front() != "time") {
        bad(where, "the first header column must be 'time', not '" + header.front() + "'");
      }
      std::map<std::string, std::size_t> joint_index;
      std::map<std::string, int> seen;
      for (std::size_t c = 1; c < header.size(); ++c) {
        const std::string& h = header[c];
        if (h.empty()) bad(where, "header column " + std::to_string(c + 1) + " is empty");
        if (seen[h]++ > 0) bad(where, "header column '" + h + "' given twice");
        const auto dot = h.find('.');
        if (dot == std::string::npos) {
          if (velocity_columns > 0)
            bad(where, "position column '" + h + "' after velocity columns");
          joint_index[h] = r.joint_names.size();
          columns.emplace_back(r.joint_names.size(), false);
          r.joint_names.push_back(h);
          continue;
        }
        const std::string joint = h.substr(0, dot), field = h.substr(dot + 1);
        const auto it = joint_index.find(joint);
        if (it == joint_index.end()) {
          bad(where, "column '" + h + "': no position column '" + joint + "' before it");
        }
        if (field != "velocity") {
          bad(where, "column '" + h + "': unknown field '" + field +
                         "' (use <joint> or <joint>.velocity)");
        }
        columns.emplace_back(it->second, true);
        ++velocity_columns;
      }
      if (r.joint_names.empty()) bad(where, "no joint columns after time");
      if (velocity_columns != 0 && velocity_columns != r.joint_names.size()) {
        bad(where, std::to_string(velocity_columns) + " velocity columns for " +
                       std::to_string(r.joint_names.size()) +
                       " joints (give one per joint or none)");
      }
      continue;
    }
    if (cells.size() != header.size()) {
      bad(where,
          std::to_string(cells.size()) + " cells, the header has " + std::to_string(header.size()));
    }
    const double t = number(cells[0], where + ": column 'time'");
    check_time(r, t, where + ": column 'time'");
    const std::size_t n = r.joint_names.size();
    std::vector<double> p(n, 0.0), v(velocity_columns ? n : 0, 0.0);
    for (std::size_t c = 1; c < cells.size(); ++c) {
      const double x = number(cells[c], where + ": column '" + header[c] + "'");
      const auto [joint, is_velocity] = columns[c - 1];
      (is_velocity ? v : p)[joint] = x;
    }
    r.time.push_back(t);
    r.position.push_back(std::move(p));
    if (velocity_columns) r.velocity.push_back(std::move(v));
  }
  if (header.empty()) bad(source, "empty file (no header)");
  check_complete(r, source);
  return r;
}

HandRecording parse_hand_yaml(const std::string& text, const std::string& source) {
  HandRecording r;
  try {
    YAML::Node root = config::load_string(text, source);
    if (!root.IsMap()) bad(source, "the document must be a mapping with joint_names and samples");
    config::YamlReader y(root, source);
    y.require("joint_names");
    y.require("samples");
    y.read("joint_names", r.joint_names);
    {
      std::map<std::string, int> seen;
      for (const auto& j : r.joint_names) {
        if (j.empty()) bad(y.path() + ".joint_names", "an empty joint name");
        if (seen[j]++ > 0) bad(y.path() + ".joint_names", "'" + j + "' given twice");
      }
    }
    const std::size_t n = r.joint_names.size();
    std::optional<bool> with_velocity;
    for (auto& s : y.sequence("samples")) {
      double t = 0;
      std::vector<double> p, v;
      s.require("time");
      s.require("position");
      s.read("time", t);
      s.read("position", p);
      s.read("velocity", v);
      s.finish();
      if (!std::isfinite(t)) bad(s.path() + ".time", shown(t) + " is not finite");
      check_time(r, t, s.path() + ".time");
      if (p.size() != n) {
        bad(s.path() + ".position",
            std::to_string(p.size()) + " values for " + std::to_string(n) + " joint_names");
      }
      if (!v.empty() && v.size() != n) {
        bad(s.path() + ".velocity", std::to_string(v.size()) + " values for " + std::to_string(n) +
                                        " joint_names (give one per joint or none)");
      }
      if (!with_velocity) with_velocity = !v.empty();
      if (*with_velocity != !v.empty()) {
        bad(s.path() + ".velocity", "given in some samples only (every sample or none)");
      }
      for (const auto* values : {&p, &v}) {
        for (std::size_t j = 0; j < values->size(); ++j) {
          if (!std::isfinite((*values)[j])) {
            bad(s.path() + (values == &p ? ".position[" : ".velocity[") + std::to_string(j) + "]",
                shown((*values)[j]) + " is not finite");
          }
        }
      }
      r.time.push_back(t);
      r.position.push_back(std::move(p));
      if (!v.empty()) r.velocity.push_back(std::move(v));
    }
    y.finish();
  } catch (const base::ConfigError& e) {
    throw CtlError(kExitUsage, printable(e.what()));
  } catch (const YAML::Exception& e) {
    throw CtlError(kExitUsage, printable(source + ": " + e.what()));
  }
  check_complete(r, source);
  return r;
}

HandRecording load_hand_file(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext != "csv" && ext != "yaml" && ext != "yml") {
    bad(path, "unknown file type (use .csv, .yaml or .yml)");
  }
  const std::string text = read_all(path);
  return ext == "csv" ? parse_hand_csv(text, path) : parse_hand_yaml(text, path);
}

RecordedHand::RecordedHand(HandRecording recording, const std::vector<std::string>& arm_joints,
                           std::vector<double> origin, const std::string& source)
    : rec_(std::move(recording)), origin_(std::move(origin)), column_(arm_joints.size(), -1) {
  check_complete(rec_, source);
  for (std::size_t c = 0; c < rec_.joint_names.size(); ++c) {
    const auto it = std::find(arm_joints.begin(), arm_joints.end(), rec_.joint_names[c]);
    if (it == arm_joints.end()) {
      std::string have;
      for (const auto& j : arm_joints) have += (have.empty() ? "" : ", ") + j;
      bad(source, "joint '" + rec_.joint_names[c] + "' is not one of the arm's (" + have + ")");
    }
    column_[static_cast<std::size_t>(it - arm_joints.begin())] = static_cast<int>(c);
  }
  // Without velocities: central differences (one-sided at the ends), for a C1 Hermite.
  if (rec_.velocity.empty()) {
    const std::size_t n = rec_.time.size();
    rec_.velocity.assign(n, std::vector<double>(rec_.joint_names.size(), 0.0));
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? k : k + 1;
      for (std::size_t j = 0; j < rec_.joint_names.size(); ++j) {
        rec_.velocity[k][j] =
            (rec_.position[b][j] - rec_.position[a][j]) / (rec_.time[b] - rec_.time[a]);
      }
    }
  }
}

double RecordedHand::duration_s() const noexcept { return rec_.time.back() - rec_.time.front(); }

void RecordedHand::sample(double t, std::span<double> position,
                          std::span<double> velocity) const noexcept {
  const double at = rec_.time.front() + std::max(0.0, t);
  const bool after = at >= rec_.time.back();
  // The segment [k, k + 1] that holds `at`.
  const auto it = std::upper_bound(rec_.time.begin(), rec_.time.end(), at);
  const std::size_t k =
      after ? rec_.time.size() - 2
            : static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, (it - rec_.time.begin()) - 1));
  const double h = rec_.time[k + 1] - rec_.time[k];
  const double s = after ? 1.0 : (at - rec_.time[k]) / h;
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2,
               h11 = s3 - s2;
  const double d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -6 * s2 + 6 * s,
               d11 = 3 * s2 - 2 * s;
  for (std::size_t j = 0; j < origin_.size(); ++j) {
    const int c = column_[j];
    if (c < 0) {
      position[j] = origin_[j];
      velocity[j] = 0.0;
      continue;
    }
    const auto cj = static_cast<std::size_t>(c);
    const double p0 = rec_.position[k][cj], p1 = rec_.position[k + 1][cj];
    const double v0 = rec_.velocity[k][cj], v1 = rec_.velocity[k + 1][cj];
    const double x = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1;
    position[j] = origin_[j] + (x - rec_.position.front()[cj]);
    velocity[j] = after ? 0.0 : (d00 * p0 + d10 * h * v0 + d01 * p1 + d11 * h * v1) / h;
  }
}

}  // namespace trocar::ctl

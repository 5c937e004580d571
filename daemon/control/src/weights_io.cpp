#include "trocar/control/weights_io.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>
#include <vector>

namespace trocar::control {
namespace {

constexpr const char* kMagic = "trocar-drnn-weights";

// Hex floats (%a) round-trip every double bit-exactly.
void write_values(std::ostream& out, const char* key, const double* v, Eigen::Index count) {
  out << key;
  char buf[64];
  for (Eigen::Index i = 0; i < count; ++i) {
    std::snprintf(buf, sizeof buf, " %a", v[i]);
    out << buf;
  }
  out << '\n';
}

void write_network(std::ostream& out, const Drnn& net, const std::string& name) {
  const DrnnState& s = net.state();
  out << "joint " << name << " hidden " << net.hidden() << " inputs " << net.inputs() << '\n';
  // The file keeps ω(1) and β column-major (a unit's inputs together), whatever the network's own
  // storage order: converting to Eigen's default layout is the transposition.
  const Eigen::MatrixXd w1 = s.w1;
  const Eigen::MatrixXd beta = s.beta;
  write_values(out, "w1", w1.data(), w1.size());
  write_values(out, "w2", s.w2.data(), s.w2.size());
  write_values(out, "w3", s.w3.data(), s.w3.size());
  write_values(out, "h_prev", s.h_prev.data(), s.h_prev.size());
  write_values(out, "alpha", s.alpha.data(), s.alpha.size());
  write_values(out, "beta", beta.data(), beta.size());
}

/// Line-oriented strict reader that names the source and line in every error.
class Reader {
 public:
  Reader(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {}

  std::vector<std::string> next_line() {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      if (line.empty()) continue;
      std::istringstream s(line);
      std::vector<std::string> words;
      for (std::string w; s >> w;) words.push_back(w);
      if (!words.empty()) return words;
    }
    fail("unexpected end of file");
  }

  [[noreturn]] void fail(const std::string& why) const {
    throw WeightsFileError(source_ + ":" + std::to_string(line_no_) + ": " + why);
  }

  void expect_key(const std::vector<std::string>& w, const char* key) const {
    if (w.empty() || w[0] != key) {
      fail(std::string("expected '") + key + "', found '" + (w.empty() ? "" : w[0]) + "'");
    }
  }

  long parse_int(const std::string& text, const char* what) const {
    errno = 0;
    char* end = nullptr;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (errno != 0 || end == text.c_str() || *end != '\0') {
      fail(std::string(what) + " '" + text + "' is not an integer");
    }
    return v;
  }

  void read_values(const char* key, double* out, Eigen::Index count) {
    const auto w = next_line();
    expect_key(w, key);
    if (static_cast<Eigen::Index>(w.size()) - 1 != count) {
      fail(std::string(key) + ": expected " + std::to_string(count) + " values, found " +
           std::to_string(w.size() - 1));
    }
    for (Eigen::Index i = 0; i < count; ++i) {
      const std::string& t = w[static_cast<std::size_t>(i) + 1];
      char* end = nullptr;
      const double v = std::strtod(t.c_str(), &end);
      if (end == t.c_str() || *end != '\0' || !std::isfinite(v)) {
        fail(std::string(key) + "[" + std::to_string(i) + "]: '" + t + "' is not a finite number");
      }
      out[i] = v;
    }
  }

  void read_header(long& joints) {
    const auto w = next_line();
    if (w.size() != 2 || w[0] != kMagic)
      fail("not a trocar weights file (no 'trocar-drnn-weights <version>' header)");
    const long version = parse_int(w[1], "version");
    if (version != kWeightsFileVersion) {
      fail("version " + std::to_string(version) + " is not supported (this build reads version " +
           std::to_string(kWeightsFileVersion) + ")");
    }
    const auto j = next_line();
    expect_key(j, "joints");
    if (j.size() != 2) fail("'joints' takes one count");
    joints = parse_int(j[1], "joint count");
  }

  // Reads one joint block into `state`, checking name and shape against `net`.
  void read_network(const Drnn& net, const std::string& name, DrnnState& state) {
    const auto w = next_line();
    expect_key(w, "joint");
    if (w.size() != 6 || w[2] != "hidden" || w[4] != "inputs") {
      fail("expected 'joint <name> hidden <h> inputs <m>'");
    }
    if (w[1] != name) fail("joint '" + w[1] + "' where '" + name + "' was expected");
    const long h = parse_int(w[3], "hidden");
    const long m = parse_int(w[5], "inputs");
    if (h != net.hidden() || m != net.inputs()) {
      fail("joint '" + name + "' has shape (hidden " + std::to_string(h) + ", inputs " +
           std::to_string(m) + ") but the configured network has (hidden " +
           std::to_string(net.hidden()) + ", inputs " + std::to_string(net.inputs()) + ")");
    }
    state = net.state();            // right shapes
    Eigen::MatrixXd w1 = state.w1;  // the file's column-major order (see write_network)
    Eigen::MatrixXd beta = state.beta;
    read_values("w1", w1.data(), w1.size());
    read_values("w2", state.w2.data(), state.w2.size());
    read_values("w3", state.w3.data(), state.w3.size());
    read_values("h_prev", state.h_prev.data(), state.h_prev.size());
    read_values("alpha", state.alpha.data(), state.alpha.size());
    read_values("beta", beta.data(), beta.size());
    state.w1 = w1;
    state.beta = beta;
  }

  void read_end() {
    const auto w = next_line();
    if (w.size() != 1 || w[0] != "end") fail("expected 'end'");
  }

 private:
  std::istream& in_;
  std::string source_;
  int line_no_ = 0;
};

void check_name(const std::string& name) {
  if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos) {
    throw WeightsFileError("joint name '" + name + "' cannot be saved (empty or has white space)");
  }
}

}  // namespace

void save_network(const Drnn& network, const std::string& name, std::ostream& out) {
  check_name(name);
  out << kMagic << ' ' << kWeightsFileVersion << "\njoints 1\n";
  write_network(out, network, name);
  out << "end\n";
}

void load_network(Drnn& network, const std::string& name, std::istream& in,
                  const std::string& source) {
  Reader r(in, source);
  long joints = 0;
  r.read_header(joints);
  if (joints != 1) r.fail("file holds " + std::to_string(joints) + " joints, expected 1");
  DrnnState state;
  r.read_network(network, name, state);
  r.read_end();
  network.set_state(state);
}

void save_arm(const Controller& controller, std::ostream& out) {
  for (const auto& j : controller.config().joints) check_name(j.name);
  out << kMagic << ' ' << kWeightsFileVersion << "\njoints " << controller.joint_count() << '\n';
  for (int i = 0; i < controller.joint_count(); ++i) {
    write_network(out, controller.network(i),
                  controller.config().joints[static_cast<std::size_t>(i)].name);
  }
  out << "end\n";
}

void load_arm(Controller& controller, std::istream& in, const std::string& source) {
  Reader r(in, source);
  long joints = 0;
  r.read_header(joints);
  if (joints != controller.joint_count()) {
    r.fail("file holds " + std::to_string(joints) + " joints, the controller has " +
           std::to_string(controller.joint_count()));
  }
  // Parse everything first: a bad file changes nothing.
  std::vector<DrnnState> states(static_cast<std::size_t>(joints));
  for (int i = 0; i < controller.joint_count(); ++i) {
    r.read_network(controller.network(i),
                   controller.config().joints[static_cast<std::size_t>(i)].name,
                   states[static_cast<std::size_t>(i)]);
  }
  r.read_end();
  for (int i = 0; i < controller.joint_count(); ++i) {
    controller.network(i).set_state(states[static_cast<std::size_t>(i)]);
  }
}

void save_arm_file(const Controller& controller, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) {
      throw WeightsFileError(tmp + ": cannot open for writing: " + std::strerror(errno));
    }
    save_arm(controller, out);
    out.flush();
    if (!out) throw WeightsFileError(tmp + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw WeightsFileError(path + ": cannot replace: " + std::strerror(errno));
  }
}

void load_arm_file(Controller& controller, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw WeightsFileError(path + ": cannot open: " + std::strerror(errno));
  load_arm(controller, in, path);
}

}  // namespace trocar::control

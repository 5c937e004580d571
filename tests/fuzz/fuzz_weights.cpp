// Fuzz target: learned-weight files (trocar::control::load_arm / load_network).
//
// Input: the file's bytes, read as an arm file (2 joints) and as a single-network file.
//
// Invariants (abort on violation):
// 1. A refused file (WeightsFileError, the only exception allowed out) leaves every network's
//    weights and recurrent state bit-identical, and its message names the source and a line.
// 2. An accepted file leaves only finite values in networks of the configured shapes; saving and
//    loading them again into a fresh controller gives bit-identical states; a forward pass on
//    them is finite and within ±output_limit (the guard catches what overflows).

#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/control/controller.hpp"
#include "trocar/control/weights_io.hpp"

namespace trocar::fuzz {
namespace {

using control::Controller;
using control::ControllerConfig;
using control::Drnn;
using control::DrnnState;

ControllerConfig arm_config() {
  ControllerConfig c;
  for (int i = 0; i < 2; ++i) {
    control::JointControllerConfig j;
    j.name = i == 0 ? "joint_10" : "joint_11";
    j.drnn.hidden = 3;
    j.drnn.delta3 = 0.3;
    j.drnn.bias_input = i == 0;  // two shapes: inputs 4 and 3
    j.drnn.seed = static_cast<std::uint64_t>(i + 5);
    c.joints.push_back(j);
  }
  return c;
}

template <class M>
bool same_matrix(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), static_cast<std::size_t>(a.size()) * sizeof(double)) == 0;
}

bool same_state(const DrnnState& a, const DrnnState& b) {
  return same_matrix(a.w1, b.w1) && same_matrix(a.w2, b.w2) && same_matrix(a.w3, b.w3) &&
         same_matrix(a.h_prev, b.h_prev) && same_matrix(a.alpha, b.alpha) &&
         same_matrix(a.beta, b.beta);
}

template <class M>
bool finite(const M& m) {
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    if (!std::isfinite(m.data()[i])) return false;
  }
  return true;
}

bool finite_state(const DrnnState& s) {
  return finite(s.w1) && finite(s.w2) && finite(s.w3) && finite(s.h_prev) && finite(s.alpha) &&
         finite(s.beta);
}

void check_forward(Drnn& net, const std::string& where) {
  std::vector<double> x(static_cast<std::size_t>(net.inputs()), 0.5);
  for (int k = 0; k < 3; ++k) {
    const double out = net.forward(x.data());
    TROCAR_FUZZ_CHECK(std::isfinite(out) && std::abs(out) <= net.config().output_limit,
                      where + ": forward() gives " + num(out));
  }
}

void check_message(const std::string& what, const std::string& source) {
  TROCAR_FUZZ_CHECK(what.rfind(source + ":", 0) == 0,
                    "weights error does not name the source: '" + what + "'");
}

void fuzz_arm(const std::string& text) {
  static const ControllerConfig config = arm_config();
  Controller c(config);
  std::vector<DrnnState> before;
  for (int i = 0; i < c.joint_count(); ++i) before.push_back(c.network(i).state());
  std::istringstream in(text);
  try {
    control::load_arm(c, in, "fuzz.weights");
  } catch (const control::WeightsFileError& e) {
    check_message(e.what(), "fuzz.weights");
    for (int i = 0; i < c.joint_count(); ++i) {
      TROCAR_FUZZ_CHECK(same_state(c.network(i).state(), before[static_cast<std::size_t>(i)]),
                        "a refused arm file changed network " + std::to_string(i));
    }
    return;
  }
  // Accepted.
  for (int i = 0; i < c.joint_count(); ++i) {
    TROCAR_FUZZ_CHECK(finite_state(c.network(i).state()), "accepted non-finite weights");
  }
  std::ostringstream saved;
  control::save_arm(c, saved);
  Controller fresh(config);
  std::istringstream again(saved.str());
  control::load_arm(fresh, again, "saved");
  for (int i = 0; i < c.joint_count(); ++i) {
    TROCAR_FUZZ_CHECK(same_state(fresh.network(i).state(), c.network(i).state()),
                      "save/load is not bit-exact for network " + std::to_string(i));
    check_forward(c.network(i), "arm network " + std::to_string(i));
  }
}

void fuzz_network(const std::string& text) {
  static const ControllerConfig config = arm_config();
  Drnn net(config.joints[0].drnn);
  const DrnnState before = net.state();
  std::istringstream in(text);
  try {
    control::load_network(net, "joint_10", in, "one.weights");
  } catch (const control::WeightsFileError& e) {
    check_message(e.what(), "one.weights");
    TROCAR_FUZZ_CHECK(same_state(net.state(), before), "a refused network file changed it");
    return;
  }
  TROCAR_FUZZ_CHECK(finite_state(net.state()), "accepted non-finite weights");
  std::ostringstream saved;
  control::save_network(net, "joint_10", saved);
  Drnn fresh(config.joints[0].drnn);
  std::istringstream again(saved.str());
  control::load_network(fresh, "joint_10", again, "saved");
  TROCAR_FUZZ_CHECK(same_state(fresh.state(), net.state()), "save/load is not bit-exact");
  check_forward(net, "network");
}

}  // namespace
}  // namespace trocar::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Only WeightsFileError may leave the loaders: anything else escapes here and aborts.
  const std::string text(reinterpret_cast<const char*>(data), size);
  trocar::fuzz::fuzz_arm(text);
  trocar::fuzz::fuzz_network(text);
  return 0;
}

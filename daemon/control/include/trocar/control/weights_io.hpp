#pragma once
/// @file
/// Learned-weight persistence: a versioned text file with the exact (hex-float) weights and
/// recurrent state of each joint's network, so a daemon can warm-start with what it learned.
///
/// Format (version 1):
///   trocar-drnn-weights 1
///   joints <n>
///   joint <name> hidden <h> inputs <m>
///   w1 <m·h hex floats, column-major>
///   w2 <h> / w3 <h> / h_prev <h> / alpha <h> / beta <m·h>
///   end

#include <iosfwd>
#include <stdexcept>
#include <string>

#include "trocar/control/controller.hpp"

namespace trocar::control {

/// A weights file that cannot be used; what() names the file, the line and why.
class WeightsFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kWeightsFileVersion = 1;

/// Writes one network as a single-joint file.
void save_network(const Drnn& network, const std::string& name, std::ostream& out);
/// Reads a single-joint file into network; refuses a version or shape mismatch.
/// network is unchanged on error. @throws WeightsFileError
void load_network(Drnn& network, const std::string& name, std::istream& in,
                  const std::string& source = "<stream>");

/// Writes every joint's network of an arm.
void save_arm(const Controller& controller, std::ostream& out);
/// Reads an arm file: joint count, names (in order) and shapes must match; all-or-nothing.
/// @throws WeightsFileError
void load_arm(Controller& controller, std::istream& in, const std::string& source = "<stream>");

/// File variants: save writes to path.tmp then renames (a crash never leaves half a file).
/// @throws WeightsFileError on I/O errors.
void save_arm_file(const Controller& controller, const std::string& path);
void load_arm_file(Controller& controller, const std::string& path);

}  // namespace trocar::control

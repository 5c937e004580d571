#pragma once
/// @file
/// The sample file of trocar-ros-tap: serialized samples as text, one per line.
///
/// A line is `<stamp_ns> <hex>`: a decimal integer, one space, the sample's bytes in hexadecimal
/// (two digits a byte, either case), the 4-byte encapsulation header included, exactly as they
/// go on the wire. A captured sample's stamp is its source timestamp (ns since the epoch, the
/// writer's clock); a sample to write carries its send time as an offset from the first sample's,
/// so a capture replays with its own spacing. Blank lines and lines starting with '#' are
/// skipped. Non-RT.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace trocar::ros_tap {

/// One serialized sample.
struct RawSample {
  std::int64_t stamp_ns = 0;        ///< source timestamp (capture) or send time (write) [ns]
  std::vector<std::uint8_t> bytes;  ///< the serialized sample, encapsulation header included
};

/// A sample file that cannot be read: what() is "<source>:<line>: <what>: <value> (<why>)".
class SampleFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The largest sample a file may hold [bytes]: far above any ROS message of the profile (a
/// JointState of 32 joints is about 1.5 kB), low enough that a corrupt file cannot exhaust memory.
inline constexpr std::size_t kMaxSampleBytes = 1 << 20;

/// Parses a sample file's text; `source` names it in errors.
/// @throws SampleFileError naming the line, the offending text and why: a missing or non-decimal
/// stamp, a stamp outside int64, no bytes, an odd number of hex digits, a non-hex character (with
/// its column), a sample larger than kMaxSampleBytes.
[[nodiscard]] std::vector<RawSample> parse_sample_file(std::string_view text,
                                                       const std::string& source);

/// Reads and parses a sample file. @throws SampleFileError (also when it cannot be opened).
[[nodiscard]] std::vector<RawSample> read_sample_file(const std::string& path);

/// Checks that the stamps of samples to write are a schedule: non-decreasing.
/// @throws SampleFileError naming both samples' positions and stamps.
void check_write_schedule(const std::vector<RawSample>& samples, const std::string& source);

/// One sample as a line of the file, without the newline.
[[nodiscard]] std::string format_sample(const RawSample& sample);

}  // namespace trocar::ros_tap

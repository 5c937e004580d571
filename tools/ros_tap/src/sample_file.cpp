#include "trocar/ros_tap/sample_file.hpp"

#include <charconv>
#include <fstream>
#include <sstream>

namespace trocar::ros_tap {
namespace {

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Long lines are cut in messages: a corrupt file may hold a megabyte on one line.
std::string excerpt(std::string_view text) {
  constexpr std::size_t kMax = 40;
  if (text.size() <= kMax) return std::string(text);
  return std::string(text.substr(0, kMax)) + "...";
}

[[noreturn]] void fail(const std::string& source, std::size_t line, const std::string& what) {
  throw SampleFileError(source + ":" + std::to_string(line) + ": " + what);
}

RawSample parse_line(std::string_view line, const std::string& source, std::size_t number) {
  const auto space = line.find(' ');
  if (space == std::string_view::npos) {
    fail(source, number,
         "\"" + excerpt(line) + "\" (expected \"<stamp_ns> <hex bytes>\": no space)");
  }
  const std::string_view stamp = line.substr(0, space);
  const std::string_view hex = line.substr(space + 1);
  RawSample s;
  if (stamp.empty() || stamp.find_first_not_of("0123456789") != std::string_view::npos) {
    fail(source, number,
         "stamp_ns: \"" + excerpt(stamp) + "\" (a non-negative decimal integer [ns])");
  }
  const auto [end, ec] = std::from_chars(stamp.data(), stamp.data() + stamp.size(), s.stamp_ns);
  if (ec != std::errc{} || end != stamp.data() + stamp.size()) {
    fail(source, number, "stamp_ns: " + excerpt(stamp) + " (beyond int64)");
  }
  if (hex.empty()) fail(source, number, "bytes: none (a sample has at least one byte)");
  if (hex.size() % 2 != 0) {
    fail(source, number,
         "bytes: " + std::to_string(hex.size()) + " hex digits (two digits a byte: an odd count)");
  }
  if (hex.size() / 2 > kMaxSampleBytes) {
    fail(source, number,
         "bytes: " + std::to_string(hex.size() / 2) + " (at most " +
             std::to_string(kMaxSampleBytes) + ")");
  }
  s.bytes.reserve(hex.size() / 2);
  for (std::size_t i = 0; i < hex.size(); i += 2) {
    const int hi = hex_value(hex[i]);
    const int lo = hex_value(hex[i + 1]);
    if (hi < 0 || lo < 0) {
      const std::size_t bad = hi < 0 ? i : i + 1;
      fail(source, number,
           "bytes: '" + std::string(1, hex[bad]) + "' at column " +
               std::to_string(space + 2 + bad) + " (not a hex digit)");
    }
    s.bytes.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
  }
  return s;
}

}  // namespace

std::vector<RawSample> parse_sample_file(std::string_view text, const std::string& source) {
  std::vector<RawSample> samples;
  std::size_t number = 0;
  while (!text.empty()) {
    ++number;
    const auto nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty() || line.front() == '#') continue;
    samples.push_back(parse_line(line, source, number));
  }
  return samples;
}

std::vector<RawSample> read_sample_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SampleFileError(path + ": cannot be opened");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_sample_file(s.str(), path);
}

void check_write_schedule(const std::vector<RawSample>& samples, const std::string& source) {
  for (std::size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].stamp_ns < samples[i - 1].stamp_ns) {
      throw SampleFileError(source + ": sample " + std::to_string(i + 1) + ": stamp_ns " +
                            std::to_string(samples[i].stamp_ns) + " is before sample " +
                            std::to_string(i) + "'s " + std::to_string(samples[i - 1].stamp_ns) +
                            " (the stamps of samples to write are send times: non-decreasing)");
    }
  }
}

std::string format_sample(const RawSample& sample) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out = std::to_string(sample.stamp_ns);
  out.reserve(out.size() + 1 + 2 * sample.bytes.size());
  out += ' ';
  for (const std::uint8_t b : sample.bytes) {
    out += kDigits[b >> 4];
    out += kDigits[b & 0xf];
  }
  return out;
}

}  // namespace trocar::ros_tap

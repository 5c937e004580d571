#include "trocar/dds/malformed_samples.hpp"

#include <dds/dds.h>
#include <dds/ddsrt/log.h>
#include <spdlog/spdlog.h>

#include <array>
#include <atomic>
#include <bit>
#include <mutex>

#include "trocar/dds/topics.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::dds {
namespace {

constexpr std::array<std::string_view, MalformedSampleMonitor::kSlots - 1> kTopicNames = {
    TopicTraits<JointTrajectorySample>::kName, TopicTraits<CommandSample>::kName,
    TopicTraits<CommandReplySample>::kName,    TopicTraits<TrajectoryStatusSample>::kName,
    TopicTraits<JointSetpointSample>::kName,   TopicTraits<JointTelemetrySample>::kName,
    TopicTraits<ArmStatusSample>::kName,
};

// Process-wide: Cyclone has one log sink per process. Zero-initialised before any thread runs
// and trivially destructible, so a Cyclone thread still logging at exit finds them intact.
std::array<std::atomic<std::uint64_t>, MalformedSampleMonitor::kSlots> g_counts{};

std::mutex g_install_mutex;
int g_installs = 0;  // monitors alive (guarded by g_install_mutex)

std::size_t slot_of(std::string_view topic) noexcept {
  for (std::size_t i = 0; i < kTopicNames.size(); ++i) {
    if (kTopicNames[i] == topic) return i;
  }
  return kTopicNames.size();
}

bool consume(std::string_view& s, std::string_view prefix) noexcept {
  if (!s.starts_with(prefix)) return false;
  s.remove_prefix(prefix.size());
  return true;
}

bool is_hex(char c) noexcept {
  return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

// PGUIDFMT: four hexadecimal words separated by ':'.
bool is_guid(std::string_view g) noexcept {
  int colons = 0;
  bool digit_before = false;
  for (const char c : g) {
    if (c == ':') {
      if (!digit_before) return false;
      ++colons;
      digit_before = false;
    } else if (is_hex(c)) {
      digit_before = true;
    } else {
      return false;
    }
  }
  return colons == 3 && digit_before;
}

spdlog::level::level_enum level_of(std::uint32_t priority) noexcept {
  if ((priority & DDS_LC_FATAL) != 0) return spdlog::level::critical;
  if ((priority & DDS_LC_ERROR) != 0) return spdlog::level::err;
  if ((priority & DDS_LC_WARNING) != 0) return spdlog::level::warn;
  return spdlog::level::info;
}

// Runs on whichever Cyclone thread logs, under Cyclone's log lock: counts, formats and hands the
// line to spdlog (thread-safe); it never calls back into Cyclone.
void sink(void* /*unused*/, const dds_log_data_t* data) {
  const std::string_view message(data->message, data->size);
  if ((data->priority & DDS_LC_WARNING) != 0) {
    if (const auto failure = parse_deserialization_failure(message)) {
      const std::uint64_t n =
          g_counts[slot_of(failure->topic)].fetch_add(1, std::memory_order_relaxed) + 1;
      if (n <= kMalformedLoggedInFull || std::has_single_bit(n)) {
        try {
          spdlog::warn("{}", malformed_sample_line(*failure, n));
        } catch (...) {
          // Out of memory while logging: the count above is what matters.
        }
      }
      return;
    }
  }
  try {
    spdlog::log(level_of(data->priority), "DDS (Cyclone): {}", text::printable(message));
  } catch (...) {
    // Cyclone's sink must not throw; a lost log line is all that can be done here.
  }
}

}  // namespace

std::optional<DeserializationFailure> parse_deserialization_failure(
    std::string_view message) noexcept {
  std::string_view s = message;
  if (!consume(s, "data(application, vendor ")) return std::nullopt;
  const auto vendor_end = s.find("): ");
  if (vendor_end == std::string_view::npos || vendor_end == 0) return std::nullopt;
  for (const char c : s.substr(0, vendor_end)) {
    if (!(c == '.' || (c >= '0' && c <= '9'))) return std::nullopt;
  }
  s.remove_prefix(vendor_end + 3);

  DeserializationFailure f;
  const auto guid_end = s.find(" #");
  if (guid_end == std::string_view::npos) return std::nullopt;
  f.writer_guid = s.substr(0, guid_end);
  if (!is_guid(f.writer_guid)) return std::nullopt;
  s.remove_prefix(guid_end + 2);

  std::size_t digits = 0;
  while (digits < s.size() && s[digits] >= '0' && s[digits] <= '9') {
    const auto d = static_cast<std::uint64_t>(s[digits] - '0');
    if (f.sequence > (UINT64_MAX - d) / 10) return std::nullopt;
    f.sequence = f.sequence * 10 + d;
    ++digits;
  }
  if (digits == 0) return std::nullopt;
  s.remove_prefix(digits);
  if (!consume(s, ": deserialization ")) return std::nullopt;

  // "<topic>/<type> failed (<reason>)": the reason is one of Cyclone's fixed texts and the type
  // an IDL scoped name, so both are found from the right; the topic is what remains.
  if (!s.ends_with(')')) return std::nullopt;
  constexpr std::string_view kFailed = " failed (";
  const auto failed = s.rfind(kFailed);
  if (failed == std::string_view::npos) return std::nullopt;
  f.reason = s.substr(failed + kFailed.size(), s.size() - failed - kFailed.size() - 1);
  const std::string_view names = s.substr(0, failed);
  const auto slash = names.rfind('/');
  if (slash == std::string_view::npos || slash + 1 == names.size()) return std::nullopt;
  f.topic = names.substr(0, slash);
  f.type = names.substr(slash + 1);
  return f;
}

std::string malformed_sample_line(const DeserializationFailure& f, std::uint64_t count_on_topic) {
  std::string line = "DDS: dropped a sample that Cyclone could not deserialize (";
  line += text::printable(f.reason);
  line += "; e.g. an enum value out of range): topic ";
  line += text::printable(f.topic);
  line += ", type ";
  line += text::printable(f.type);
  line += ", writer ";
  line += text::printable(f.writer_guid);
  line += ", sequence #";
  line += std::to_string(f.sequence);
  line += "; the daemon never saw it, so it gets no reply (";
  line += std::to_string(count_on_topic);
  line += " on this topic so far";
  if (count_on_topic == kMalformedLoggedInFull) {
    line += "; from now on logged at power-of-two counts only";
  }
  line += ")";
  return line;
}

MalformedSampleMonitor::MalformedSampleMonitor() {
  const std::lock_guard lock(g_install_mutex);
  for (std::size_t i = 0; i < kSlots; ++i) base_[i] = g_counts[i].load(std::memory_order_relaxed);
  if (g_installs++ == 0) dds_set_log_sink(&sink, nullptr);
}

MalformedSampleMonitor::~MalformedSampleMonitor() {
  const std::lock_guard lock(g_install_mutex);
  // Cyclone swaps sinks under its log lock: once this returns no thread runs ours any more.
  if (--g_installs == 0) dds_set_log_sink(nullptr, nullptr);
}

std::uint64_t MalformedSampleMonitor::count() const noexcept {
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < kSlots; ++i) {
    n += g_counts[i].load(std::memory_order_relaxed) - base_[i];
  }
  return n;
}

std::uint64_t MalformedSampleMonitor::count(std::string_view topic) const noexcept {
  const std::size_t i = slot_of(topic);
  return g_counts[i].load(std::memory_order_relaxed) - base_[i];
}

}  // namespace trocar::dds

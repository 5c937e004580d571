#include "recording.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>

#include "trocar/dds/endpoint.hpp"
#include "trocar/mcap/reader.hpp"

namespace trocar::bench {
namespace {

constexpr const char* kTelemetryTopic = "trocar/v1/joint_telemetry_reliable";
constexpr const char* kStatusTopic = "trocar/v1/trajectory_status";
constexpr const char* kReplyTopic = "trocar/v1/command_reply";
constexpr const char* kStreamStatusTopic = "trocar/v1/stream_status";

std::uint64_t le_u64(const std::uint8_t* b) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[i];
  return v;
}
std::uint32_t le_u32(const std::uint8_t* b) {
  return static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
         (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
}

std::string recover_hint(const std::string& path) {
  return "; `trocar-record --recover " + path +
         " OUT.mcap` rewrites its complete records into a whole file";
}

/// What scan() does not check: DataEnd's data-section CRC, the Footer, the closing magic and the
/// summary CRC. `bytes` is the whole file; `data_end` the offset of the DataEnd record.
void check_closing(const std::string& path, const std::vector<std::uint8_t>& bytes,
                   std::uint64_t data_end) {
  const std::uint64_t size = bytes.size();
  const std::uint32_t data_crc = le_u32(&bytes[data_end + mcap::kRecordPrefixSize]);
  if (data_crc != 0 && mcap::crc32(std::span(bytes).first(data_end)) != data_crc) {
    throw BadRecording(path + ": data section CRC mismatch (DataEnd at offset " +
                       std::to_string(data_end) + " says 0x" +
                       [&] {
                         char b[9];
                         std::snprintf(b, sizeof b, "%08x", data_crc);
                         return std::string(b);
                       }() +
                       "): the file is corrupt");
  }
  // Footer: opcode, length 20, summary_start, summary_offset_start, summary_crc; then the magic.
  constexpr std::uint64_t kFooterRecord = mcap::kRecordPrefixSize + 20;
  const std::uint64_t tail = kFooterRecord + mcap::kMagic.size();
  if (size < data_end + 13 + tail ||
      !std::equal(mcap::kMagic.begin(), mcap::kMagic.end(), bytes.end() - 8) ||
      bytes[size - tail] != static_cast<std::uint8_t>(mcap::Opcode::kFooter) ||
      le_u64(&bytes[size - tail + 1]) != 20) {
    throw BadRecording(path + ": truncated at offset " + std::to_string(size) +
                       ": the summary is cut (no Footer and closing magic after the data, which " +
                       "ends at offset " + std::to_string(data_end + 13) + ")" +
                       recover_hint(path));
  }
  const std::uint64_t footer = size - tail;
  const std::uint64_t summary_start = le_u64(&bytes[footer + 9]);
  const std::uint32_t summary_crc = le_u32(&bytes[footer + 9 + 16]);
  if (summary_start != 0 && (summary_start < data_end || summary_start > footer)) {
    throw BadRecording(path + ": Footer at offset " + std::to_string(footer) + ": summary_start " +
                       std::to_string(summary_start) + " lies outside the summary section");
  }
  if (summary_crc != 0) {
    const std::uint64_t from = summary_start == 0 ? footer : summary_start;
    const auto covered = std::span(bytes).subspan(from, footer + 9 + 16 - from);
    if (mcap::crc32(covered) != summary_crc) {
      throw BadRecording(path + ": summary CRC mismatch (Footer at offset " +
                         std::to_string(footer) + "): the summary is corrupt");
    }
  }
}

std::string text_of(const char* s) { return s == nullptr ? std::string() : std::string(s); }

template <class Seq>
std::vector<double> values(const Seq& seq) {
  return std::vector<double>(seq._buffer, seq._buffer + seq._length);
}

std::string metadata_value(const mcap::StringMap& m, const char* key) {
  const auto it = m.find(key);
  return it == m.end() ? std::string() : it->second;
}

}  // namespace

bool is_command_topic(const std::string& topic) {
  return topic == "trocar/v1/command" || topic == "trocar/v1/joint_trajectory" ||
         topic == "trocar/v1/move_jp" || topic == "trocar/v1/servo_jp" ||
         topic == "trocar/v1/interpolate_jp";
}

bool decode_cdr(std::span<const std::uint8_t> cdr, const dds_topic_descriptor_t* desc,
                void* sample) {
  if (cdr.size() < 4 || cdr.size() - 4 > UINT32_MAX) return false;
  // Encapsulation identifier (big-endian): CDR_LE 0x0001 is XCDR1; CDR2_LE 0x0007, D_CDR2_LE
  // 0x0009 and PL_CDR2_LE 0x000b are XCDR2. Big-endian bodies are not what Cyclone writes on
  // this platform, and a recording of trocar's topics never holds one.
  const unsigned kind = (static_cast<unsigned>(cdr[0]) << 8) | cdr[1];
  std::uint32_t xcdr = 0;
  if (kind == 0x0001) {
    xcdr = CDR_ENC_VERSION_1;
  } else if (kind == 0x0007 || kind == 0x0009 || kind == 0x000b) {
    xcdr = CDR_ENC_VERSION_2;
  } else {
    return false;
  }
  const auto size = static_cast<std::uint32_t>(cdr.size() - 4);
  // The stream reader reads aligned words: the body goes into 8-byte aligned storage.
  std::vector<std::uint64_t> buffer((size + 7) / 8 + 1, 0);
  auto* body = reinterpret_cast<char*>(buffer.data());
  std::memcpy(body, cdr.data() + 4, size);
  std::uint32_t offset = 0;
  // Normalisation checks every length and bound against the type before anything is read.
  if (dds_stream_normalize_data(body, &offset, size, false, xcdr, desc->m_ops) == nullptr) {
    return false;
  }
  dds_istream_t is{};
  dds_istream_init(&is, size, body, xcdr);
  (void)dds_stream_read(&is, static_cast<char*>(sample), desc->m_ops);
  dds_istream_fini(&is);
  return true;
}

TickRow to_row(const dds::JointTelemetrySample& t) {
  TickRow r;
  r.tick = t.tick;
  r.stamp_ns = static_cast<std::int64_t>(t.stamp.sec) * 1'000'000'000 + t.stamp.nanosec;
  for (std::uint32_t i = 0; i < t.name._length; ++i) r.names.push_back(text_of(t.name._buffer[i]));
  r.position = values(t.position);
  r.position_error = values(t.position_error);
  r.nn_torque = values(t.nn_torque);
  return r;
}

OutcomeRow to_row(const dds::TrajectoryStatusSample& s) {
  return {"trajectory",
          text_of(s.trajectory_id),
          static_cast<int>(s.outcome),
          s.reason_code,
          text_of(s.reason_text),
          static_cast<std::int64_t>(s.stamp.sec) * 1'000'000'000 + s.stamp.nanosec};
}

OutcomeRow to_row(const dds::CommandReplySample& r) {
  return {"command",
          text_of(r.request_id),
          static_cast<int>(r.outcome),
          r.reason_code,
          text_of(r.reason_text),
          static_cast<std::int64_t>(r.stamp.sec) * 1'000'000'000 + r.stamp.nanosec};
}

StreamRow to_row(const dds::StreamStatusSample& s) {
  return {s.samples_received, s.samples_accepted, s.samples_refused, s.streams_started};
}

Recording read_recording(const std::string& path) {
  Recording rec;
  rec.path = path;
  std::map<std::uint16_t, std::string> topics;
  std::string undecodable;
  const auto note_outcome = [&](OutcomeRow row) { rec.answers.push_back(std::move(row)); };
  const auto decode = [&]<class T>(std::span<const std::uint8_t> data, const std::string& topic,
                                   std::uint32_t sequence, auto&& use) {
    dds::Sample<T> s;
    if (!decode_cdr(data, dds::TopicTraits<T>::descriptor(), &*s)) {
      if (undecodable.empty()) {
        undecodable = topic + " message " + std::to_string(sequence) + " (" +
                      std::to_string(data.size()) + " bytes)";
      }
      return;
    }
    use(*s);
  };

  mcap::ScanVisitor v;
  v.on_channel = [&](const mcap::Channel& c) { topics[c.id] = c.topic; };
  v.on_metadata = [&](const mcap::Metadata& m) { rec.metadata[m.name] = m.metadata; };
  v.on_message = [&](const mcap::MessageHeader& h, std::span<const std::uint8_t> data) {
    const auto it = topics.find(h.channel_id);
    if (it == topics.end()) return;
    const std::string& topic = it->second;
    if (is_command_topic(topic)) {
      rec.commands.push_back(
          {topic, static_cast<std::int64_t>(h.publish_time), {data.begin(), data.end()}});
    } else if (topic == kTelemetryTopic) {
      decode.operator()<dds::JointTelemetrySample>(
          data, topic, h.sequence,
          [&](const dds::JointTelemetrySample& t) { rec.telemetry.push_back(to_row(t)); });
    } else if (topic == kStatusTopic) {
      decode.operator()<dds::TrajectoryStatusSample>(
          data, topic, h.sequence,
          [&](const dds::TrajectoryStatusSample& s) { note_outcome(to_row(s)); });
    } else if (topic == kReplyTopic) {
      decode.operator()<dds::CommandReplySample>(
          data, topic, h.sequence,
          [&](const dds::CommandReplySample& r) { note_outcome(to_row(r)); });
    } else if (topic == kStreamStatusTopic) {
      decode.operator()<dds::StreamStatusSample>(
          data, topic, h.sequence,
          [&](const dds::StreamStatusSample& s) { rec.stream = to_row(s); });
    }
  };

  mcap::ScanResult r;
  try {
    r = mcap::scan(path, v);
  } catch (const mcap::McapError& e) {
    throw BadRecording(e.what());
  }
  if (!r.corruption.empty()) {
    throw BadRecording(r.corruption + "; everything before offset " + std::to_string(r.good_bytes) +
                       " is intact" + recover_hint(path));
  }
  if (r.truncated || !r.complete) {
    throw BadRecording(path + ": truncated at offset " + std::to_string(r.good_bytes) +
                       " (the last complete record ends there; " +
                       (r.complete ? "" : "no DataEnd, no summary, no Footer: ") +
                       "a killed recorder or a copy cut short)" + recover_hint(path));
  }
  {
    std::ifstream in(path, std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    constexpr std::uint64_t kDataEndRecord = mcap::kRecordPrefixSize + 4;
    check_closing(path, bytes, r.good_bytes - kDataEndRecord);
  }
  if (!undecodable.empty()) {
    throw BadRecording(path + ": " + undecodable + " does not decode as its IDL type");
  }

  std::stable_sort(rec.commands.begin(), rec.commands.end(),
                   [](const CommandMessage& a, const CommandMessage& b) {
                     return a.publish_time_ns < b.publish_time_ns;
                   });
  std::stable_sort(rec.telemetry.begin(), rec.telemetry.end(),
                   [](const TickRow& a, const TickRow& b) { return a.tick < b.tick; });

  const std::string recorder_arm = metadata_value(rec.metadata["trocar.recorder"], "arm_id");
  if (const auto d = rec.metadata.find("trocar.daemon"); d != rec.metadata.end()) {
    RecordedConfig c;
    c.source = "trocar.daemon";
    c.config_path = metadata_value(d->second, "config_source");
    c.config_yaml = metadata_value(d->second, "config_yaml");
    c.overrides = metadata_value(d->second, "overrides");
    c.plant_yaml = metadata_value(d->second, "plant_yaml");
    c.arm_id = metadata_value(d->second, "arm_id");
    c.weights_status = metadata_value(d->second, "weights_status");
    if (c.arm_id.empty()) c.arm_id = recorder_arm;
    rec.config = std::move(c);
  } else if (const auto f = rec.metadata.find("trocar.config"); f != rec.metadata.end()) {
    RecordedConfig c;
    c.source = "trocar.config";
    c.config_path = metadata_value(f->second, "path");
    c.config_yaml = metadata_value(f->second, "yaml");
    if (const auto p = rec.metadata.find("trocar.plant"); p != rec.metadata.end()) {
      c.source += " + trocar.plant";
      c.plant_yaml = metadata_value(p->second, "yaml");
    }
    c.arm_id = recorder_arm;
    rec.config = std::move(c);
  }
  if (rec.config && rec.config->arm_id.empty()) rec.config->arm_id = "arm0";
  return rec;
}

}  // namespace trocar::bench

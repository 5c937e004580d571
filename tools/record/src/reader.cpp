#include "trocar/mcap/reader.hpp"

#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

#include "trocar/mcap/writer.hpp"

namespace trocar::mcap {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

std::uint64_t le64(const std::uint8_t* b) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[i];
  return v;
}

/// Visits the records of one chunk's uncompressed records. @return messages met.
std::uint64_t visit_chunk_records(std::span<const std::uint8_t> records, const ScanVisitor& v,
                                  const std::string& where) {
  std::uint64_t messages = 0;
  std::size_t pos = 0;
  while (pos < records.size()) {
    if (records.size() - pos < kRecordPrefixSize) {
      throw McapError(where + ": a record prefix is cut at chunk offset " + std::to_string(pos));
    }
    const auto op = static_cast<Opcode>(records[pos]);
    const std::uint64_t len = le64(&records[pos + 1]);
    if (len > records.size() - pos - kRecordPrefixSize) {
      throw McapError(where + ": record length " + std::to_string(len) + " at chunk offset " +
                      std::to_string(pos) + " runs past the chunk");
    }
    const auto content = records.subspan(pos + kRecordPrefixSize, len);
    const std::string what = where + " (chunk offset " + std::to_string(pos) + ")";
    switch (op) {
      case Opcode::kSchema:
        if (v.on_schema) v.on_schema(decode_schema(content));
        break;
      case Opcode::kChannel:
        if (v.on_channel) v.on_channel(decode_channel(content));
        break;
      case Opcode::kMessage: {
        std::span<const std::uint8_t> data;
        const MessageHeader h = decode_message(content, data);
        if (v.on_message) v.on_message(h, data);
        ++messages;
        break;
      }
      default:
        break;  // other records are not allowed in a chunk; a reader skips what it does not know
    }
    pos += kRecordPrefixSize + len;
  }
  return messages;
}

}  // namespace

ScanResult scan(const std::string& path, const ScanVisitor& visitor) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) throw McapError("cannot open " + path + ": " + std::strerror(errno));
  std::fseek(f.get(), 0, SEEK_END);
  const long end = std::ftell(f.get());
  std::fseek(f.get(), 0, SEEK_SET);
  const auto size = static_cast<std::uint64_t>(end < 0 ? 0 : end);

  std::uint8_t magic[kMagic.size()];
  if (std::fread(magic, 1, sizeof magic, f.get()) != sizeof magic ||
      std::memcmp(magic, kMagic.data(), kMagic.size()) != 0) {
    throw McapError(path + ": not an MCAP file (the first 8 bytes are not the MCAP magic)");
  }
  ScanResult r;
  std::uint64_t pos = kMagic.size();
  Bytes content;
  Bytes decompressed;
  bool first = true;
  while (true) {
    std::uint8_t prefix[kRecordPrefixSize];
    const std::size_t got = std::fread(prefix, 1, sizeof prefix, f.get());
    if (got < sizeof prefix) {
      r.truncated = got > 0 || !r.complete;
      break;
    }
    const auto op = static_cast<Opcode>(prefix[0]);
    const std::uint64_t len = le64(prefix + 1);
    if (len > size - pos - kRecordPrefixSize) {
      r.truncated = true;
      break;
    }
    content.resize(len);
    if (std::fread(content.data(), 1, len, f.get()) != len) {
      r.truncated = true;
      break;
    }
    const std::string where = path + ": " + (first ? "Header" : "record") + " at offset " +
                              std::to_string(pos) + " (opcode 0x" +
                              [&] {
                                char b[3];
                                std::snprintf(b, sizeof b, "%02x", prefix[0]);
                                return std::string(b);
                              }() +
                              ")";
    try {
      if (first) {
        if (op != Opcode::kHeader) throw McapError(where + ": the first record is not a Header");
        r.header = decode_header(content);
        first = false;
      } else {
        switch (op) {
          case Opcode::kSchema:
            if (visitor.on_schema) visitor.on_schema(decode_schema(content));
            break;
          case Opcode::kChannel:
            if (visitor.on_channel) visitor.on_channel(decode_channel(content));
            break;
          case Opcode::kMetadata:
            if (visitor.on_metadata) visitor.on_metadata(decode_metadata(content));
            break;
          case Opcode::kMessage: {
            std::span<const std::uint8_t> data;
            const MessageHeader h = decode_message(content, data);
            if (visitor.on_message) visitor.on_message(h, data);
            ++r.messages;
            break;
          }
          case Opcode::kChunk: {
            const Chunk c = decode_chunk(content);
            std::span<const std::uint8_t> records = c.records;
            if (c.compression == "zstd") {
              decompressed.resize(c.uncompressed_size);
              const std::size_t n = ZSTD_decompress(decompressed.data(), decompressed.size(),
                                                    c.records.data(), c.records.size());
              if (ZSTD_isError(n) != 0U || n != c.uncompressed_size) {
                throw McapError(where + ": the chunk does not decompress to its " +
                                std::to_string(c.uncompressed_size) + " bytes" +
                                (ZSTD_isError(n) != 0U
                                     ? std::string(" (zstd: ") + ZSTD_getErrorName(n) + ")"
                                     : std::string()));
              }
              records = decompressed;
            } else if (!c.compression.empty()) {
              throw McapError(where + ": chunk compression '" + c.compression +
                              "' is not supported here");
            } else if (c.records.size() != c.uncompressed_size) {
              throw McapError(where + ": uncompressed chunk of " +
                              std::to_string(c.records.size()) + " bytes says " +
                              std::to_string(c.uncompressed_size));
            }
            if (c.uncompressed_crc != 0 && crc32(records) != c.uncompressed_crc) {
              throw McapError(where + ": chunk CRC mismatch (the records are corrupt)");
            }
            r.messages += visit_chunk_records(records, visitor, where);
            ++r.chunks;
            break;
          }
          case Opcode::kDataEnd:
            r.complete = true;
            break;
          default:
            break;  // indexes and attachments: rebuilt or not carried over
        }
      }
    } catch (const McapError& e) {
      r.corruption = e.what();
      break;
    }
    pos += kRecordPrefixSize + len;
    r.good_bytes = pos;
    if (r.complete) break;
  }
  if (first) {
    throw McapError(path + ": no complete Header after the magic (" + std::to_string(size) +
                    " bytes): nothing to recover");
  }
  return r;
}

RecoverReport recover(const std::string& in, const std::string& out) {
  WriterOptions o;
  RecoverReport report;
  // The output is opened only once the input is known to be MCAP.
  std::unique_ptr<Writer> w;
  std::map<std::uint16_t, std::uint16_t> schema_ids;
  std::map<std::uint16_t, std::uint16_t> channel_ids;
  ScanVisitor v;
  v.on_schema = [&](const Schema& s) {
    if (!schema_ids.contains(s.id)) schema_ids[s.id] = w->add_schema(s.name, s.encoding, s.data);
  };
  v.on_channel = [&](const Channel& c) {
    if (channel_ids.contains(c.id)) return;
    const auto it = schema_ids.find(c.schema_id);
    channel_ids[c.id] = w->add_channel(it == schema_ids.end() ? 0 : it->second, c.topic,
                                       c.message_encoding, c.metadata);
  };
  v.on_metadata = [&](const Metadata& m) { w->add_metadata(m.name, m.metadata); };
  v.on_message = [&](const MessageHeader& h, std::span<const std::uint8_t> data) {
    const auto it = channel_ids.find(h.channel_id);
    if (it == channel_ids.end()) return;  // a message before its channel: undecodable anyway
    MessageHeader copy = h;
    copy.channel_id = it->second;
    w->write(copy, data);
    ++report.messages_written;
  };
  {
    // Check the magic and header first, so a non-MCAP input never creates `out`.
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(in.c_str(), "rb"));
    if (!f) throw McapError("cannot open " + in + ": " + std::strerror(errno));
    std::uint8_t magic[kMagic.size()];
    if (std::fread(magic, 1, sizeof magic, f.get()) != sizeof magic ||
        std::memcmp(magic, kMagic.data(), kMagic.size()) != 0) {
      throw McapError(in + ": not an MCAP file (the first 8 bytes are not the MCAP magic)");
    }
  }
  const ScanResult probe_header = [&] {
    // A cheap first pass would double the reading of a large file; the header is read again.
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(in.c_str(), "rb"));
    std::uint8_t b[kMagic.size() + kRecordPrefixSize];
    ScanResult h;
    if (std::fread(b, 1, sizeof b, f.get()) != sizeof b ||
        static_cast<Opcode>(b[kMagic.size()]) != Opcode::kHeader) {
      throw McapError(in + ": no Header record after the magic: nothing to recover");
    }
    const std::uint64_t len = le64(b + kMagic.size() + 1);
    Bytes content(len);
    if (len > (1U << 20) || std::fread(content.data(), 1, len, f.get()) != len) {
      throw McapError(in + ": the Header record is cut or implausible: nothing to recover");
    }
    h.header = decode_header(content);
    return h;
  }();
  o.profile = probe_header.header.profile;
  o.library = probe_header.header.library.empty() ? "trocar-mcap (recovered)"
                                                  : probe_header.header.library + " (recovered)";
  w = std::make_unique<Writer>(out, o);
  report.scan = scan(in, v);
  StringMap note{{"source", in},
                 {"messages", std::to_string(report.messages_written)},
                 {"input_complete", report.scan.complete ? "true" : "false"},
                 {"input_truncated", report.scan.truncated ? "true" : "false"},
                 {"good_bytes", std::to_string(report.scan.good_bytes)}};
  if (!report.scan.corruption.empty()) note["corruption"] = report.scan.corruption;
  w->add_metadata("trocar.recovery", note);
  w->close();
  report.chunks_written = w->chunk_count();
  return report;
}

}  // namespace trocar::mcap

#include "trocar/mcap/records.hpp"

#include <zlib.h>

#include <cstring>

namespace trocar::mcap {
namespace {

void put_u8(Bytes& out, std::uint8_t v) { out.push_back(v); }
void put_u16(Bytes& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u32(Bytes& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u64(Bytes& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_raw(Bytes& out, std::span<const std::uint8_t> b) {
  out.insert(out.end(), b.begin(), b.end());
}
void put_string(Bytes& out, const std::string& s) {
  put_u32(out, static_cast<std::uint32_t>(s.size()));
  out.insert(out.end(), s.begin(), s.end());
}
void put_string_map(Bytes& out, const StringMap& m) {
  std::uint64_t len = 0;
  for (const auto& [k, v] : m) len += 8 + k.size() + v.size();
  put_u32(out, static_cast<std::uint32_t>(len));
  for (const auto& [k, v] : m) {
    put_string(out, k);
    put_string(out, v);
  }
}
void put_u16_u64_map(Bytes& out, const std::map<std::uint16_t, std::uint64_t>& m) {
  put_u32(out, static_cast<std::uint32_t>(m.size() * 10));
  for (const auto& [k, v] : m) {
    put_u16(out, k);
    put_u64(out, v);
  }
}

/// Writes the opcode and a length placeholder; returns where the content starts.
std::size_t begin(Bytes& out, Opcode op) {
  put_u8(out, static_cast<std::uint8_t>(op));
  put_u64(out, 0);
  return out.size();
}
void end(Bytes& out, std::size_t content_start) {
  const std::uint64_t len = out.size() - content_start;
  for (int i = 0; i < 8; ++i)
    out[content_start - 8 + static_cast<std::size_t>(i)] =
        static_cast<std::uint8_t>(len >> (8 * i));
}

}  // namespace

void append(Bytes& out, const Header& r) {
  const auto s = begin(out, Opcode::kHeader);
  put_string(out, r.profile);
  put_string(out, r.library);
  end(out, s);
}

void append(Bytes& out, const Footer& r) {
  const auto s = begin(out, Opcode::kFooter);
  put_u64(out, r.summary_start);
  put_u64(out, r.summary_offset_start);
  put_u32(out, r.summary_crc);
  end(out, s);
}

void append(Bytes& out, const Schema& r) {
  const auto s = begin(out, Opcode::kSchema);
  put_u16(out, r.id);
  put_string(out, r.name);
  put_string(out, r.encoding);
  put_u32(out, static_cast<std::uint32_t>(r.data.size()));
  put_raw(out, r.data);
  end(out, s);
}

void append(Bytes& out, const Channel& r) {
  const auto s = begin(out, Opcode::kChannel);
  put_u16(out, r.id);
  put_u16(out, r.schema_id);
  put_string(out, r.topic);
  put_string(out, r.message_encoding);
  put_string_map(out, r.metadata);
  end(out, s);
}

void append_message(Bytes& out, const MessageHeader& r, std::span<const std::uint8_t> data) {
  const auto s = begin(out, Opcode::kMessage);
  put_u16(out, r.channel_id);
  put_u32(out, r.sequence);
  put_u64(out, r.log_time);
  put_u64(out, r.publish_time);
  put_raw(out, data);
  end(out, s);
}

void append(Bytes& out, const Chunk& r) {
  const auto s = begin(out, Opcode::kChunk);
  put_u64(out, r.message_start_time);
  put_u64(out, r.message_end_time);
  put_u64(out, r.uncompressed_size);
  put_u32(out, r.uncompressed_crc);
  put_string(out, r.compression);
  put_u64(out, r.records.size());
  put_raw(out, r.records);
  end(out, s);
}

void append(Bytes& out, const MessageIndex& r) {
  const auto s = begin(out, Opcode::kMessageIndex);
  put_u16(out, r.channel_id);
  put_u32(out, static_cast<std::uint32_t>(r.records.size() * 16));
  for (const auto& [t, off] : r.records) {
    put_u64(out, t);
    put_u64(out, off);
  }
  end(out, s);
}

void append(Bytes& out, const ChunkIndex& r) {
  const auto s = begin(out, Opcode::kChunkIndex);
  put_u64(out, r.message_start_time);
  put_u64(out, r.message_end_time);
  put_u64(out, r.chunk_start_offset);
  put_u64(out, r.chunk_length);
  put_u16_u64_map(out, r.message_index_offsets);
  put_u64(out, r.message_index_length);
  put_string(out, r.compression);
  put_u64(out, r.compressed_size);
  put_u64(out, r.uncompressed_size);
  end(out, s);
}

void append(Bytes& out, const Statistics& r) {
  const auto s = begin(out, Opcode::kStatistics);
  put_u64(out, r.message_count);
  put_u16(out, r.schema_count);
  put_u32(out, r.channel_count);
  put_u32(out, r.attachment_count);
  put_u32(out, r.metadata_count);
  put_u32(out, r.chunk_count);
  put_u64(out, r.message_start_time);
  put_u64(out, r.message_end_time);
  put_u16_u64_map(out, r.channel_message_counts);
  end(out, s);
}

void append(Bytes& out, const Metadata& r) {
  const auto s = begin(out, Opcode::kMetadata);
  put_string(out, r.name);
  put_string_map(out, r.metadata);
  end(out, s);
}

void append(Bytes& out, const MetadataIndex& r) {
  const auto s = begin(out, Opcode::kMetadataIndex);
  put_u64(out, r.offset);
  put_u64(out, r.length);
  put_string(out, r.name);
  end(out, s);
}

void append(Bytes& out, const SummaryOffset& r) {
  const auto s = begin(out, Opcode::kSummaryOffset);
  put_u8(out, static_cast<std::uint8_t>(r.group_opcode));
  put_u64(out, r.group_start);
  put_u64(out, r.group_length);
  end(out, s);
}

void append(Bytes& out, const DataEnd& r) {
  const auto s = begin(out, Opcode::kDataEnd);
  put_u32(out, r.data_section_crc);
  end(out, s);
}

std::span<const std::uint8_t> FieldReader::take(std::size_t n, const char* field) {
  if (n > data_.size() - pos_) {
    throw McapError(what_ + ": field " + field + " needs " + std::to_string(n) + " bytes, " +
                    std::to_string(data_.size() - pos_) + " left in the record");
  }
  const auto out = data_.subspan(pos_, n);
  pos_ += n;
  return out;
}

std::uint8_t FieldReader::u8() { return take(1, "uint8")[0]; }
std::uint16_t FieldReader::u16() {
  const auto b = take(2, "uint16");
  return static_cast<std::uint16_t>(b[0] | (b[1] << 8));
}
std::uint32_t FieldReader::u32() {
  const auto b = take(4, "uint32");
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | b[static_cast<std::size_t>(i)];
  return v;
}
std::uint64_t FieldReader::u64() {
  const auto b = take(8, "uint64");
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[static_cast<std::size_t>(i)];
  return v;
}
std::string FieldReader::string() {
  const std::uint32_t n = u32();
  const auto b = take(n, "string");
  return {b.begin(), b.end()};
}
Bytes FieldReader::bytes_u32() {
  const std::uint32_t n = u32();
  const auto b = take(n, "bytes");
  return {b.begin(), b.end()};
}
StringMap FieldReader::string_map() {
  const std::uint32_t n = u32();
  FieldReader inner(take(n, "map"), what_ + " (map)");
  StringMap m;
  while (inner.remaining() > 0) {
    std::string k = inner.string();
    m[std::move(k)] = inner.string();
  }
  return m;
}
std::span<const std::uint8_t> FieldReader::rest() { return take(remaining(), "data"); }

Header decode_header(std::span<const std::uint8_t> content) {
  FieldReader f(content, "Header");
  Header h;
  h.profile = f.string();
  h.library = f.string();
  return h;
}

Schema decode_schema(std::span<const std::uint8_t> content) {
  FieldReader f(content, "Schema");
  Schema s;
  s.id = f.u16();
  s.name = f.string();
  s.encoding = f.string();
  s.data = f.bytes_u32();
  return s;
}

Channel decode_channel(std::span<const std::uint8_t> content) {
  FieldReader f(content, "Channel");
  Channel c;
  c.id = f.u16();
  c.schema_id = f.u16();
  c.topic = f.string();
  c.message_encoding = f.string();
  c.metadata = f.string_map();
  return c;
}

MessageHeader decode_message(std::span<const std::uint8_t> content,
                             std::span<const std::uint8_t>& data) {
  FieldReader f(content, "Message");
  MessageHeader m;
  m.channel_id = f.u16();
  m.sequence = f.u32();
  m.log_time = f.u64();
  m.publish_time = f.u64();
  data = f.rest();
  return m;
}

Chunk decode_chunk(std::span<const std::uint8_t> content) {
  FieldReader f(content, "Chunk");
  Chunk c;
  c.message_start_time = f.u64();
  c.message_end_time = f.u64();
  c.uncompressed_size = f.u64();
  c.uncompressed_crc = f.u32();
  c.compression = f.string();
  const std::uint64_t n = f.u64();
  if (n != f.remaining()) {
    throw McapError("Chunk: records length " + std::to_string(n) + " but " +
                    std::to_string(f.remaining()) + " bytes follow in the record");
  }
  const auto b = f.rest();
  c.records.assign(b.begin(), b.end());
  return c;
}

Metadata decode_metadata(std::span<const std::uint8_t> content) {
  FieldReader f(content, "Metadata");
  Metadata m;
  m.name = f.string();
  m.metadata = f.string_map();
  return m;
}

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc) {
  // zlib's CRC-32 is MCAP's (IEEE 802.3, reflected, initial and final XOR 0xFFFFFFFF) and runs
  // several bytes per step: a byte-at-a-time table was 8 % of the recorder's CPU at 1 kHz.
  return static_cast<std::uint32_t>(
      ::crc32_z(crc, reinterpret_cast<const Bytef*>(data.data()), data.size()));
}

}  // namespace trocar::mcap

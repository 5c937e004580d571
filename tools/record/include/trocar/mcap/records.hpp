#pragma once
/// @file
/// The MCAP records (mcap.dev/spec, major version 0) as plain structs, their encodings, and the
/// CRC-32 the format uses. Everything is little-endian; strings are a uint32 byte length and
/// UTF-8 bytes; maps and arrays a uint32 byte length of their entries.

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace trocar::mcap {

using Bytes = std::vector<std::uint8_t>;

/// The 8 bytes at both ends of every MCAP file (0x30 = major version '0').
inline constexpr std::array<std::uint8_t, 8> kMagic{0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

/// Record opcodes.
enum class Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// A malformed file or a failed write; the message names the file, the offset or the field.
class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bytes of an opcode and a record length: every record starts with them.
inline constexpr std::uint64_t kRecordPrefixSize = 9;

struct Header {
  std::string profile;  ///< "ros2" when every channel follows ROS 2 conventions, else ""
  std::string library;
};

struct Footer {
  std::uint64_t summary_start = 0;
  std::uint64_t summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
};

struct Schema {
  std::uint16_t id = 0;  ///< > 0 (0 means "no schema" in a Channel)
  std::string name;
  std::string encoding;  ///< "ros2msg", "omgidl", ...
  Bytes data;
};

using StringMap = std::map<std::string, std::string>;

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  ///< "cdr"
  StringMap metadata;
};

/// A Message record without its data (the data is the rest of the record).
struct MessageHeader {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;      ///< [ns] when recorded
  std::uint64_t publish_time = 0;  ///< [ns] when published (the writer's source timestamp)
};

struct Chunk {
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::uint64_t uncompressed_size = 0;
  std::uint32_t uncompressed_crc = 0;
  std::string compression;  ///< "zstd", "lz4" or "" (none)
  Bytes records;            ///< compressed (as `compression` says) records
};

struct MessageIndex {
  std::uint16_t channel_id = 0;
  /// (log_time, offset of the Message record in the uncompressed chunk records)
  std::vector<std::pair<std::uint64_t, std::uint64_t>> records;
};

struct ChunkIndex {
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::uint64_t chunk_start_offset = 0;  ///< of the Chunk record's opcode, from the file start
  std::uint64_t chunk_length = 0;        ///< the whole Chunk record, prefix included
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;  ///< channel → file offset
  std::uint64_t message_index_length = 0;  ///< every MessageIndex record after the chunk
  std::string compression;
  std::uint64_t compressed_size = 0;
  std::uint64_t uncompressed_size = 0;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

struct Metadata {
  std::string name;
  StringMap metadata;
};

struct MetadataIndex {
  std::uint64_t offset = 0;  ///< of the Metadata record's opcode
  std::uint64_t length = 0;  ///< the whole Metadata record, prefix included
  std::string name;
};

struct SummaryOffset {
  Opcode group_opcode = Opcode::kSchema;
  std::uint64_t group_start = 0;
  std::uint64_t group_length = 0;
};

struct DataEnd {
  std::uint32_t data_section_crc = 0;  ///< 0: not computed
};

/// @name Encoders: each appends one whole record (opcode, length, content) to `out`.
/// @{
void append(Bytes& out, const Header& r);
void append(Bytes& out, const Footer& r);
void append(Bytes& out, const Schema& r);
void append(Bytes& out, const Channel& r);
void append_message(Bytes& out, const MessageHeader& r, std::span<const std::uint8_t> data);
void append(Bytes& out, const Chunk& r);
void append(Bytes& out, const MessageIndex& r);
void append(Bytes& out, const ChunkIndex& r);
void append(Bytes& out, const Statistics& r);
void append(Bytes& out, const Metadata& r);
void append(Bytes& out, const MetadataIndex& r);
void append(Bytes& out, const SummaryOffset& r);
void append(Bytes& out, const DataEnd& r);
/// @}

/// Reads the fields of a record's content in order; every read is bounds-checked.
class FieldReader {
 public:
  /// @param what names the record in errors ("Channel at offset 123").
  FieldReader(std::span<const std::uint8_t> content, std::string what)
      : data_(content), what_(std::move(what)) {}
  std::uint8_t u8();
  std::uint16_t u16();
  std::uint32_t u32();
  std::uint64_t u64();
  std::string string();
  Bytes bytes_u32();  ///< uint32 length-prefixed bytes
  StringMap string_map();
  std::span<const std::uint8_t> rest();
  [[nodiscard]] std::size_t remaining() const noexcept { return data_.size() - pos_; }

 private:
  std::span<const std::uint8_t> take(std::size_t n, const char* field);
  std::span<const std::uint8_t> data_;
  std::size_t pos_ = 0;
  std::string what_;
};

/// @name Decoders of the records a recovery needs (content without opcode and length).
/// @throws McapError naming the record and field when the content is short or malformed.
/// @{
[[nodiscard]] Header decode_header(std::span<const std::uint8_t> content);
[[nodiscard]] Schema decode_schema(std::span<const std::uint8_t> content);
[[nodiscard]] Channel decode_channel(std::span<const std::uint8_t> content);
/// The header of a Message; `data` is set to its payload (a view into `content`).
[[nodiscard]] MessageHeader decode_message(std::span<const std::uint8_t> content,
                                           std::span<const std::uint8_t>& data);
[[nodiscard]] Chunk decode_chunk(std::span<const std::uint8_t> content);
[[nodiscard]] Metadata decode_metadata(std::span<const std::uint8_t> content);
/// @}

/// CRC-32 (IEEE 802.3, the zlib one) of `data`, continuing from `crc` (0 to start).
[[nodiscard]] std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0);

}  // namespace trocar::mcap

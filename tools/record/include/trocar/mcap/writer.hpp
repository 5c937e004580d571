#pragma once
/// @file
/// An MCAP writer: messages go into zstd-compressed Chunks, each written whole with its
/// MessageIndex records in one write, so a process killed at any instant leaves a file that is
/// readable up to its last complete chunk. close() adds DataEnd, the Summary section (Schema,
/// Channel, Statistics, ChunkIndex, MetadataIndex groups), the Summary Offset section and the
/// Footer.

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "trocar/mcap/records.hpp"

struct ZSTD_CCtx_s;

namespace trocar::mcap {

struct WriterOptions {
  /// A chunk is closed once its uncompressed records reach this size [bytes].
  std::uint64_t chunk_size = 1U << 20;
  /// zstd level (1 is fast and, on CDR telemetry, within a few % of level 3's size).
  int zstd_level = 1;
  /// "zstd" or "" (uncompressed chunks).
  std::string compression = "zstd";
  std::string profile;
  std::string library = "trocar-mcap";
  /// Replace an existing file; false: an existing file is an error (a recording is never
  /// overwritten by accident, e.g. by a restarted service).
  bool overwrite = false;
  /// fdatasync after every chunk (survives a power loss, not only a killed process).
  bool sync_chunks = false;
};

/// Writes one MCAP file. Not thread-safe: one thread owns it.
class Writer {
 public:
  /// Creates `path` (replaces it only with options.overwrite) and writes the magic and Header.
  /// @throws McapError naming the path and the system's reason.
  explicit Writer(std::string path, WriterOptions options = {});
  /// Closes the file as close() does; errors there are swallowed (call close() to see them).
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Writes a Schema record. @return its id (1, 2, ...).
  std::uint16_t add_schema(std::string name, std::string encoding, Bytes data);
  /// Writes a Channel record. @return its id (0, 1, ...).
  /// @throws McapError if `schema_id` is neither 0 nor a schema added before.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string topic, std::string encoding,
                            StringMap metadata = {});
  /// Writes a Metadata record (indexed in the summary).
  void add_metadata(std::string name, StringMap entries);
  /// Adds one message to the open chunk; closes the chunk when it is full.
  /// @throws McapError on an unknown channel or a failed write.
  void write(const MessageHeader& header, std::span<const std::uint8_t> data);
  /// Compresses and writes the open chunk (nothing when it is empty).
  void flush_chunk();
  /// Writes the open chunk, DataEnd, the summary and the footer, and closes the file.
  /// @throws McapError on a failed write (the file then ends at its last complete record).
  void close();

  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] std::uint64_t message_count() const noexcept { return stats_.message_count; }
  [[nodiscard]] std::uint64_t chunk_count() const noexcept { return stats_.chunk_count; }
  /// Bytes written to the file so far.
  [[nodiscard]] std::uint64_t bytes_written() const noexcept { return offset_; }
  /// Messages in the open (not yet written) chunk.
  [[nodiscard]] std::uint64_t pending_messages() const noexcept { return pending_messages_; }

 private:
  /// Writes `bytes` at the end of the file; on failure cuts the file back to the last complete
  /// record, closes it and throws.
  void write_out(const Bytes& bytes, bool data_section);
  void check_open() const;

  std::string path_;
  WriterOptions options_;
  int fd_ = -1;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  ZSTD_CCtx_s* cctx_ = nullptr;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;
  Statistics stats_;
  Bytes chunk_records_;
  std::map<std::uint16_t, MessageIndex> chunk_message_index_;
  std::uint64_t chunk_start_time_ = 0;
  std::uint64_t chunk_end_time_ = 0;
  std::uint64_t pending_messages_ = 0;
  Bytes out_;
  Bytes compressed_;
};

}  // namespace trocar::mcap

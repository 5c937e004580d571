#include "trocar/mcap/writer.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

namespace trocar::mcap {

Writer::Writer(std::string path, WriterOptions options)
    : path_(std::move(path)), options_(std::move(options)) {
  if (options_.compression != "zstd" && !options_.compression.empty()) {
    throw McapError("compression '" + options_.compression + "': only 'zstd' or '' are written");
  }
  fd_ = ::open(path_.c_str(),
               O_WRONLY | O_CREAT | O_CLOEXEC | (options_.overwrite ? O_TRUNC : O_EXCL), 0644);
  if (fd_ < 0) {
    throw McapError("cannot open " + path_ + " for writing: " + std::strerror(errno));
  }
  if (options_.compression == "zstd") {
    cctx_ = ZSTD_createCCtx();
    if (cctx_ == nullptr) throw McapError("zstd: cannot create a compression context");
  }
  Bytes b(kMagic.begin(), kMagic.end());
  append(b, Header{options_.profile, options_.library});
  write_out(b, true);
}

Writer::~Writer() {
  try {
    close();
  } catch (const McapError&) {
    // The file ends at its last complete record; the owner saw (or chose not to see) why.
  }
  if (fd_ >= 0) ::close(fd_);
  ZSTD_freeCCtx(cctx_);
}

void Writer::check_open() const {
  if (fd_ < 0) throw McapError(path_ + ": the file is closed (after close() or a failed write)");
}

void Writer::write_out(const Bytes& bytes, bool data_section) {
  check_open();
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      // A partial record would hide every later one from a reader: cut it off.
      (void)::ftruncate(fd_, static_cast<off_t>(offset_));
      ::close(fd_);
      fd_ = -1;
      throw McapError("write to " + path_ + " failed at offset " + std::to_string(offset_) + ": " +
                      std::strerror(err) + " (the file ends at its last complete record)");
    }
    done += static_cast<std::size_t>(n);
  }
  if (data_section) data_crc_ = crc32(bytes, data_crc_);
  offset_ += bytes.size();
}

std::uint16_t Writer::add_schema(std::string name, std::string encoding, Bytes data) {
  check_open();
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), std::move(name), std::move(encoding),
           std::move(data)};
  out_.clear();
  append(out_, s);
  write_out(out_, true);
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string topic, std::string encoding,
                                  StringMap metadata) {
  check_open();
  if (schema_id > schemas_.size()) {
    throw McapError("channel " + topic + ": schema id " + std::to_string(schema_id) +
                    " was never added");
  }
  Channel c{static_cast<std::uint16_t>(channels_.size()), schema_id, std::move(topic),
            std::move(encoding), std::move(metadata)};
  out_.clear();
  append(out_, c);
  write_out(out_, true);
  channels_.push_back(std::move(c));
  return channels_.back().id;
}

void Writer::add_metadata(std::string name, StringMap entries) {
  check_open();
  Metadata m{std::move(name), std::move(entries)};
  out_.clear();
  append(out_, m);
  const MetadataIndex index{offset_, out_.size(), m.name};
  write_out(out_, true);
  metadata_indexes_.push_back(index);
}

void Writer::write(const MessageHeader& header, std::span<const std::uint8_t> data) {
  check_open();
  if (header.channel_id >= channels_.size()) {
    throw McapError("message on channel " + std::to_string(header.channel_id) +
                    ": no such channel");
  }
  if (pending_messages_ == 0) {
    chunk_start_time_ = header.log_time;
    chunk_end_time_ = header.log_time;
  }
  chunk_start_time_ = std::min(chunk_start_time_, header.log_time);
  chunk_end_time_ = std::max(chunk_end_time_, header.log_time);
  MessageIndex& index = chunk_message_index_[header.channel_id];
  index.channel_id = header.channel_id;
  index.records.emplace_back(header.log_time, chunk_records_.size());
  append_message(chunk_records_, header, data);
  ++pending_messages_;
  if (stats_.message_count == 0) {
    stats_.message_start_time = header.log_time;
    stats_.message_end_time = header.log_time;
  }
  ++stats_.message_count;
  stats_.message_start_time = std::min(stats_.message_start_time, header.log_time);
  stats_.message_end_time = std::max(stats_.message_end_time, header.log_time);
  ++stats_.channel_message_counts[header.channel_id];
  if (chunk_records_.size() >= options_.chunk_size) flush_chunk();
}

void Writer::flush_chunk() {
  check_open();
  if (pending_messages_ == 0) return;
  Chunk chunk;
  chunk.message_start_time = chunk_start_time_;
  chunk.message_end_time = chunk_end_time_;
  chunk.uncompressed_size = chunk_records_.size();
  chunk.uncompressed_crc = crc32(chunk_records_);
  chunk.compression = options_.compression;
  if (cctx_ != nullptr) {
    chunk.records.resize(ZSTD_compressBound(chunk_records_.size()));
    const std::size_t n =
        ZSTD_compressCCtx(cctx_, chunk.records.data(), chunk.records.size(), chunk_records_.data(),
                          chunk_records_.size(), options_.zstd_level);
    if (ZSTD_isError(n) != 0U) {
      throw McapError(std::string("zstd: compressing a chunk failed: ") + ZSTD_getErrorName(n));
    }
    chunk.records.resize(n);
  } else {
    chunk.records = chunk_records_;
  }
  out_.clear();
  append(out_, chunk);
  ChunkIndex ci;
  ci.message_start_time = chunk.message_start_time;
  ci.message_end_time = chunk.message_end_time;
  ci.chunk_start_offset = offset_;
  ci.chunk_length = out_.size();
  ci.compression = chunk.compression;
  ci.compressed_size = chunk.records.size();
  ci.uncompressed_size = chunk.uncompressed_size;
  for (const auto& [channel, index] : chunk_message_index_) {
    ci.message_index_offsets[channel] = offset_ + out_.size();
    append(out_, index);
  }
  ci.message_index_length = offset_ + out_.size() - ci.chunk_start_offset - ci.chunk_length;
  write_out(out_, true);
  if (options_.sync_chunks) (void)::fdatasync(fd_);
  chunk_indexes_.push_back(std::move(ci));
  ++stats_.chunk_count;
  chunk_records_.clear();
  chunk_message_index_.clear();
  pending_messages_ = 0;
}

void Writer::close() {
  if (fd_ < 0) return;
  flush_chunk();
  out_.clear();
  append(out_, DataEnd{data_crc_});
  write_out(out_, false);

  const std::uint64_t summary_start = offset_;
  Bytes summary;
  std::vector<SummaryOffset> groups;
  const auto group = [&](Opcode op, auto&& emit) {
    const std::uint64_t start = summary_start + summary.size();
    emit();
    const std::uint64_t length = summary_start + summary.size() - start;
    if (length > 0) groups.push_back(SummaryOffset{op, start, length});
  };
  group(Opcode::kSchema, [&] {
    for (const auto& s : schemas_) append(summary, s);
  });
  group(Opcode::kChannel, [&] {
    for (const auto& c : channels_) append(summary, c);
  });
  stats_.schema_count = static_cast<std::uint16_t>(schemas_.size());
  stats_.channel_count = static_cast<std::uint32_t>(channels_.size());
  stats_.metadata_count = static_cast<std::uint32_t>(metadata_indexes_.size());
  group(Opcode::kStatistics, [&] { append(summary, stats_); });
  group(Opcode::kChunkIndex, [&] {
    for (const auto& ci : chunk_indexes_) append(summary, ci);
  });
  group(Opcode::kMetadataIndex, [&] {
    for (const auto& mi : metadata_indexes_) append(summary, mi);
  });
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& g : groups) append(summary, g);
  Footer footer{summary_start, summary_offset_start, 0};
  Bytes tail;
  append(tail, footer);
  // The CRC covers the summary through the footer's summary_offset_start field.
  footer.summary_crc = crc32(std::span(tail).first(tail.size() - 4), crc32(summary));
  tail.clear();
  append(tail, footer);
  summary.insert(summary.end(), tail.begin(), tail.end());
  summary.insert(summary.end(), kMagic.begin(), kMagic.end());
  write_out(summary, false);
  const int fd = fd_;
  fd_ = -1;
  const bool synced = ::fsync(fd) == 0;
  const int err = errno;
  if (::close(fd) != 0 || !synced) {
    throw McapError("closing " + path_ + " failed: " + std::strerror(err));
  }
}

}  // namespace trocar::mcap

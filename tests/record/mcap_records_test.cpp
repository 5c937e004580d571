// The MCAP record encodings against bytes built by hand from the spec (mcap.dev/spec), the
// writer's file layout, the scanner and the recovery of a cut or corrupt file.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "trocar/mcap/reader.hpp"
#include "trocar/mcap/records.hpp"
#include "trocar/mcap/writer.hpp"

namespace trocar::mcap {
namespace {

Bytes le(std::uint64_t v, int n) {
  Bytes b;
  for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  return b;
}
Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}
Bytes str(const std::string& s) { return cat({le(s.size(), 4), Bytes(s.begin(), s.end())}); }
Bytes record(Opcode op, const Bytes& content) {
  return cat({Bytes{static_cast<std::uint8_t>(op)}, le(content.size(), 8), content});
}

TEST(McapRecords, Crc32IsTheZlibOne) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32(std::span(reinterpret_cast<const std::uint8_t*>(s.data()), s.size())),
            0xCBF43926U);
  // Continuing a CRC over a split input gives the CRC of the whole.
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(crc32(std::span(p + 4, 5), crc32(std::span(p, 4))), 0xCBF43926U);
}

TEST(McapRecords, HeaderIsOpcodeLengthAndTwoStrings) {
  Bytes out;
  append(out, Header{"ros2", "x"});
  EXPECT_EQ(out, cat({Bytes{0x01}, le(13, 8), le(4, 4), {'r', 'o', 's', '2'}, le(1, 4), {'x'}}));
}

TEST(McapRecords, FooterHasTwoOffsetsAndACrc) {
  Bytes out;
  append(out, Footer{0x1122, 0x3344, 0xAABBCCDD});
  EXPECT_EQ(out, cat({Bytes{0x02}, le(20, 8), le(0x1122, 8), le(0x3344, 8), le(0xAABBCCDD, 4)}));
}

TEST(McapRecords, SchemaDataIsUint32LengthPrefixed) {
  Bytes out;
  append(out, Schema{1, "a::B", "omgidl", {'s', 't'}});
  EXPECT_EQ(out, record(Opcode::kSchema,
                        cat({le(1, 2), str("a::B"), str("omgidl"), le(2, 4), {'s', 't'}})));
}

TEST(McapRecords, ChannelMetadataIsAByteLengthPrefixedMap) {
  Bytes out;
  append(out, Channel{3, 1, "t/x", "cdr", {{"k", "vv"}}});
  const Bytes map = cat({str("k"), str("vv")});
  EXPECT_EQ(out, record(Opcode::kChannel,
                        cat({le(3, 2), le(1, 2), str("t/x"), str("cdr"), le(map.size(), 4), map})));
}

TEST(McapRecords, MessageDataIsTheRestOfTheRecord) {
  Bytes out;
  const Bytes data{0, 1, 0, 0, 9};
  append_message(out, MessageHeader{2, 7, 100, 90}, data);
  EXPECT_EQ(out, record(Opcode::kMessage, cat({le(2, 2), le(7, 4), le(100, 8), le(90, 8), data})));
  std::span<const std::uint8_t> payload;
  const MessageHeader h = decode_message(std::span(out).subspan(kRecordPrefixSize), payload);
  EXPECT_EQ(h.channel_id, 2);
  EXPECT_EQ(h.sequence, 7U);
  EXPECT_EQ(h.log_time, 100U);
  EXPECT_EQ(h.publish_time, 90U);
  EXPECT_EQ(Bytes(payload.begin(), payload.end()), data);
}

TEST(McapRecords, ChunkRecordsAreUint64LengthPrefixed) {
  Bytes out;
  append(out, Chunk{10, 20, 3, 0x01020304, "zstd", {7, 8}});
  EXPECT_EQ(
      out,
      record(
          Opcode::kChunk,
          cat({le(10, 8), le(20, 8), le(3, 8), le(0x01020304, 4), str("zstd"), le(2, 8), {7, 8}})));
}

TEST(McapRecords, MessageIndexIsAnArrayOfTimeOffsetPairs) {
  Bytes out;
  append(out, MessageIndex{4, {{100, 0}, {101, 40}}});
  EXPECT_EQ(out, record(Opcode::kMessageIndex,
                        cat({le(4, 2), le(32, 4), le(100, 8), le(0, 8), le(101, 8), le(40, 8)})));
}

TEST(McapRecords, ChunkIndexMapsChannelsToMessageIndexOffsets) {
  Bytes out;
  ChunkIndex ci;
  ci.message_start_time = 1;
  ci.message_end_time = 2;
  ci.chunk_start_offset = 3;
  ci.chunk_length = 4;
  ci.message_index_offsets = {{0, 5}, {2, 6}};
  ci.message_index_length = 7;
  ci.compression = "zstd";
  ci.compressed_size = 8;
  ci.uncompressed_size = 9;
  append(out, ci);
  EXPECT_EQ(out, record(Opcode::kChunkIndex,
                        cat({le(1, 8), le(2, 8), le(3, 8), le(4, 8), le(20, 4), le(0, 2), le(5, 8),
                             le(2, 2), le(6, 8), le(7, 8), str("zstd"), le(8, 8), le(9, 8)})));
}

TEST(McapRecords, StatisticsFieldWidthsFollowTheSpec) {
  Bytes out;
  Statistics s;
  s.message_count = 1;
  s.schema_count = 2;
  s.channel_count = 3;
  s.attachment_count = 4;
  s.metadata_count = 5;
  s.chunk_count = 6;
  s.message_start_time = 7;
  s.message_end_time = 8;
  s.channel_message_counts = {{1, 9}};
  append(out, s);
  EXPECT_EQ(out, record(Opcode::kStatistics,
                        cat({le(1, 8), le(2, 2), le(3, 4), le(4, 4), le(5, 4), le(6, 4), le(7, 8),
                             le(8, 8), le(10, 4), le(1, 2), le(9, 8)})));
}

TEST(McapRecords, MetadataIndexSummaryOffsetAndDataEnd) {
  Bytes out;
  append(out, Metadata{"m", {{"a", "b"}}});
  EXPECT_EQ(out, record(Opcode::kMetadata, cat({str("m"), le(10, 4), str("a"), str("b")})));
  out.clear();
  append(out, MetadataIndex{11, 12, "m"});
  EXPECT_EQ(out, record(Opcode::kMetadataIndex, cat({le(11, 8), le(12, 8), str("m")})));
  out.clear();
  append(out, SummaryOffset{Opcode::kChunkIndex, 13, 14});
  EXPECT_EQ(out, record(Opcode::kSummaryOffset, cat({Bytes{0x08}, le(13, 8), le(14, 8)})));
  out.clear();
  append(out, DataEnd{0xDEADBEEF});
  EXPECT_EQ(out, record(Opcode::kDataEnd, le(0xDEADBEEF, 4)));
}

TEST(McapRecords, ShortContentNamesTheRecordAndField) {
  const Bytes content = cat({le(1, 2), le(50, 4), {'a'}});
  try {
    (void)decode_schema(content);
    FAIL() << "decoded a cut Schema";
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("Schema: field string needs 50 bytes, 1 left"),
              std::string::npos)
        << e.what();
  }
}

class McapFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("mcap_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  /// Writes `n` messages on two channels, chunks of `chunk` bytes; leaves the writer open when
  /// `close` is false.
  std::unique_ptr<Writer> write_file(const std::string& p, int n, std::uint64_t chunk, bool close) {
    WriterOptions o;
    o.chunk_size = chunk;
    auto w = std::make_unique<Writer>(p, o);
    const auto s = w->add_schema("a::B", "omgidl", {'x'});
    const auto c0 = w->add_channel(s, "t/0", "cdr");
    const auto c1 = w->add_channel(s, "t/1", "cdr");
    w->add_metadata("cfg", {{"yaml", "a: 1"}});
    for (int i = 0; i < n; ++i) {
      const Bytes data(100, static_cast<std::uint8_t>(i));
      w->write(MessageHeader{i % 3 == 0 ? c1 : c0, static_cast<std::uint32_t>(i),
                             1000U + static_cast<std::uint64_t>(i), 0},
               data);
    }
    if (close) w->close();
    return w;
  }
  static Bytes read_all(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(in), {});
  }
  /// Offset and content length of the last Chunk record.
  static std::pair<std::uint64_t, std::uint64_t> last_chunk_of(const std::string& p) {
    const Bytes f = read_all(p);
    std::pair<std::uint64_t, std::uint64_t> last{0, 0};
    std::size_t pos = 8;
    while (pos + 9 <= f.size()) {
      FieldReader r{std::span(f).subspan(pos + 1, 8), "len"};
      const std::uint64_t len = r.u64();
      if (f[pos] == static_cast<std::uint8_t>(Opcode::kChunk)) last = {pos, len};
      pos += 9 + len;
    }
    return last;
  }
  static ScanResult count_messages(const std::string& p) { return scan(p, ScanVisitor{}); }
  std::filesystem::path dir_;
};

TEST_F(McapFile, ClosedFileEndsWithFooterAndMagicAndItsSummaryCrcHolds) {
  const std::string p = path("a.mcap");
  (void)write_file(p, 1000, 8192, true);
  const Bytes f = read_all(p);
  ASSERT_GT(f.size(), 8U + 29U + 8U);
  EXPECT_TRUE(std::equal(kMagic.begin(), kMagic.end(), f.begin()));
  EXPECT_TRUE(std::equal(kMagic.begin(), kMagic.end(), f.end() - 8));
  const std::size_t footer = f.size() - 8 - 29;
  ASSERT_EQ(f[footer], 0x02);
  FieldReader r{std::span(f).subspan(footer + 9, 20), "Footer"};
  const std::uint64_t summary_start = r.u64();
  const std::uint64_t summary_offset_start = r.u64();
  const std::uint32_t crc = r.u32();
  ASSERT_LT(summary_start, summary_offset_start);
  EXPECT_EQ(f[summary_start], static_cast<std::uint8_t>(Opcode::kSchema));
  EXPECT_EQ(f[summary_offset_start], static_cast<std::uint8_t>(Opcode::kSummaryOffset));
  EXPECT_EQ(crc, crc32(std::span(f).subspan(summary_start, footer + 9 + 16 - summary_start)));
  // DataEnd just before the summary, with the CRC of everything before it.
  const std::size_t data_end = summary_start - 13;
  ASSERT_EQ(f[data_end], static_cast<std::uint8_t>(Opcode::kDataEnd));
  FieldReader d{std::span(f).subspan(data_end + 9, 4), "DataEnd"};
  EXPECT_EQ(d.u32(), crc32(std::span(f).first(data_end)));
}

TEST_F(McapFile, ScanSeesEveryMessageInOrderWithMetadata) {
  const std::string p = path("a.mcap");
  (void)write_file(p, 1000, 8192, true);
  std::vector<std::uint32_t> seq;
  int metadata = 0;
  ScanVisitor v;
  v.on_message = [&](const MessageHeader& h, std::span<const std::uint8_t> data) {
    seq.push_back(h.sequence);
    EXPECT_EQ(data.size(), 100U);
    EXPECT_EQ(data[0], static_cast<std::uint8_t>(h.sequence));
  };
  v.on_metadata = [&](const Metadata& m) {
    EXPECT_EQ(m.name, "cfg");
    EXPECT_EQ(m.metadata.at("yaml"), "a: 1");
    ++metadata;
  };
  const ScanResult r = scan(p, v);
  EXPECT_TRUE(r.complete);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.corruption, "");
  ASSERT_EQ(seq.size(), 1000U);
  for (std::uint32_t i = 0; i < 1000; ++i) EXPECT_EQ(seq[i], i);
  EXPECT_EQ(metadata, 1);
  EXPECT_GT(r.chunks, 10U);  // 1000 × 131 bytes in chunks of 8 KiB
}

TEST_F(McapFile, AFileCutInsideAChunkIsReadableUpToItsLastCompleteChunk) {
  const std::string p = path("cut.mcap");
  auto w = write_file(p, 1000, 8192, false);  // not closed: no summary, no footer
  const std::uint64_t in_chunks = w->message_count() - w->pending_messages();
  const auto [last_chunk, last_length] = last_chunk_of(p);
  // A cut inside the message indexes after the last chunk loses nothing.
  std::filesystem::resize_file(p, w->bytes_written() - 10);
  EXPECT_EQ(count_messages(p).messages, in_chunks);
  // Cut the last chunk in half, as a kill in the middle of its write would.
  std::filesystem::resize_file(p, last_chunk + 9 + last_length / 2);
  std::uint64_t n = 0;
  ScanVisitor v;
  v.on_message = [&](const MessageHeader&, std::span<const std::uint8_t>) { ++n; };
  const ScanResult r = scan(p, v);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.complete);
  EXPECT_GT(n, 0U);
  EXPECT_LT(n, in_chunks);  // the cut chunk's messages are gone, every earlier one is there

  const std::string out = path("rec.mcap");
  const RecoverReport rep = recover(p, out);
  EXPECT_EQ(rep.messages_written, n);
  std::uint64_t m = 0;
  std::vector<std::string> names;
  ScanVisitor v2;
  v2.on_message = [&](const MessageHeader& h, std::span<const std::uint8_t>) {
    EXPECT_EQ(h.sequence, m);
    ++m;
  };
  v2.on_metadata = [&](const Metadata& md) { names.push_back(md.name); };
  const ScanResult r2 = scan(out, v2);
  EXPECT_TRUE(r2.complete);
  EXPECT_EQ(m, n);
  EXPECT_EQ(names, (std::vector<std::string>{"cfg", "trocar.recovery"}));
  w.reset();
}

TEST_F(McapFile, RecoverReportsACorruptChunkAndKeepsWhatCameBefore) {
  const std::string p = path("bad.mcap");
  (void)write_file(p, 1000, 8192, true);
  Bytes f = read_all(p);
  // Find the third chunk and flip a byte in its compressed records.
  std::size_t pos = 8, chunks = 0, third = 0;
  while (pos + 9 <= f.size()) {
    FieldReader r{std::span(f).subspan(pos + 1, 8), "len"};
    if (f[pos] == static_cast<std::uint8_t>(Opcode::kChunk) && ++chunks == 3) {
      third = pos;
      break;
    }
    pos += 9 + r.u64();
  }
  ASSERT_GT(third, 0U);
  f[third + 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8 + 20] ^= 0xFF;
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
  const RecoverReport rep = recover(p, path("out.mcap"));
  EXPECT_NE(rep.scan.corruption, "");
  EXPECT_TRUE(rep.scan.corruption.find("at offset " + std::to_string(third)) != std::string::npos)
      << rep.scan.corruption;
  EXPECT_EQ(rep.scan.chunks, 2U);
  EXPECT_GT(rep.messages_written, 0U);
}

TEST_F(McapFile, RecoverRefusesAFileThatIsNotMcapAndCreatesNoOutput) {
  const std::string p = path("not.mcap");
  std::ofstream(p) << "time,joint\n1,2\n";
  const std::string out = path("out.mcap");
  try {
    (void)recover(p, out);
    FAIL() << "recovered a CSV";
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("not an MCAP file"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(out));
  // Only the magic: no header to recover.
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(kMagic.data()), kMagic.size());
  EXPECT_THROW((void)recover(p, out), McapError);
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(McapFile, AnUnwritablePathIsAClearError) {
  try {
    Writer w(path("no/such/dir/x.mcap"));
    FAIL() << "opened a file in a missing directory";
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open " + path("no/such/dir/x.mcap") +
                                         " for writing: No such file or directory"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace trocar::mcap

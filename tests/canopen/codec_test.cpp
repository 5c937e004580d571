#include "trocar/canopen/codec.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "trocar/canopen/drive_pdo.hpp"

namespace trocar::canopen {
namespace {

std::vector<std::uint8_t> bytes(const Frame& f) {
  return {f.data.begin(), f.data.begin() + f.length};
}
using B = std::vector<std::uint8_t>;

Frame frame(std::uint32_t id, B data) {
  Frame f;
  f.id = id;
  f.length = static_cast<std::uint8_t>(data.size());
  std::copy(data.begin(), data.end(), f.data.begin());
  return f;
}

TEST(NmtCodecTest, EncodesEveryCommandAsTwoBytesOnCobId0) {
  EXPECT_EQ(encode_nmt(NmtCommand::kStart, 3).id, 0x000U);
  EXPECT_EQ(bytes(encode_nmt(NmtCommand::kStart, 3)), (B{0x01, 0x03}));
  EXPECT_EQ(bytes(encode_nmt(NmtCommand::kStop, 4)), (B{0x02, 0x04}));
  EXPECT_EQ(bytes(encode_nmt(NmtCommand::kEnterPreOperational, 0)), (B{0x80, 0x00}));
  EXPECT_EQ(bytes(encode_nmt(NmtCommand::kResetNode, 127)), (B{0x81, 0x7F}));
  EXPECT_EQ(bytes(encode_nmt(NmtCommand::kResetCommunication, 1)), (B{0x82, 0x01}));
}

TEST(NmtCodecTest, DecodesCommandsAndRejectsUnknownSpecifiers) {
  const auto m = decode_nmt(frame(0x000, {0x81, 0x05}));
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->command, NmtCommand::kResetNode);
  EXPECT_EQ(m->node, 5);
  EXPECT_FALSE(decode_nmt(frame(0x000, {0x03, 0x05})).has_value());
  EXPECT_FALSE(decode_nmt(frame(0x000, {0x01})).has_value());
  EXPECT_FALSE(decode_nmt(frame(0x001, {0x01, 0x05})).has_value());
}

TEST(SyncCodecTest, EncodesEmptyFrameOrCounterOn0x80) {
  const Frame s = encode_sync();
  EXPECT_EQ(s.id, 0x080U);
  EXPECT_EQ(s.length, 0);
  EXPECT_EQ(bytes(encode_sync(7)), (B{0x07}));
  EXPECT_TRUE(is_sync(s));
  EXPECT_TRUE(is_sync(encode_sync(7)));
  EXPECT_FALSE(is_sync(frame(0x081, {})));
  EXPECT_FALSE(is_sync(frame(0x080, {1, 2})));  // 0x080 with 2 bytes is not a SYNC.
}

TEST(HeartbeatCodecTest, EncodesStateByteOn0x700PlusNode) {
  const Frame f = encode_heartbeat(5, NmtState::kOperational);
  EXPECT_EQ(f.id, 0x705U);
  EXPECT_EQ(bytes(f), (B{0x05}));
  EXPECT_EQ(bytes(encode_heartbeat(1, NmtState::kPreOperational)), (B{0x7F}));
  EXPECT_EQ(bytes(encode_heartbeat(1, NmtState::kBootUp)), (B{0x00}));
  EXPECT_EQ(bytes(encode_heartbeat(1, NmtState::kStopped)), (B{0x04}));
}

TEST(HeartbeatCodecTest, DecodesIgnoringToggleBitAndRejectsUnknownStates) {
  const auto hb = decode_heartbeat(frame(0x70A, {0x85}));
  ASSERT_TRUE(hb.has_value());
  EXPECT_EQ(hb->node, 10);
  EXPECT_EQ(hb->state, NmtState::kOperational);
  EXPECT_FALSE(decode_heartbeat(frame(0x70A, {0x06})).has_value());
  EXPECT_FALSE(decode_heartbeat(frame(0x700, {0x05})).has_value());
  EXPECT_FALSE(decode_heartbeat(frame(0x70A, {0x05, 0x00})).has_value());
}

TEST(EmcyCodecTest, EncodesCodeRegisterAndVendorBytesLittleEndian) {
  Emergency e;
  e.error_code = 0x2310;
  e.error_register = 0x03;
  e.vendor = {0xAA, 0xBB, 0xCC, 0xDD, 0xEE};
  const Frame f = encode_emcy(2, e);
  EXPECT_EQ(f.id, 0x082U);
  EXPECT_EQ(bytes(f), (B{0x10, 0x23, 0x03, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE}));
  std::uint8_t node = 0;
  const auto d = decode_emcy(f, &node);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(node, 2);
  EXPECT_EQ(d->error_code, 0x2310);
  EXPECT_EQ(d->error_register, 0x03);
  EXPECT_EQ(d->vendor[4], 0xEE);
}

TEST(EmcyCodecTest, RejectsSyncAndShortFramesAndNamesCodes) {
  EXPECT_FALSE(decode_emcy(encode_sync(), nullptr).has_value());
  EXPECT_FALSE(decode_emcy(frame(0x082, {0x10, 0x23}), nullptr).has_value());
  EXPECT_STREQ(emcy_text(0x8130), "life guard error or heartbeat error");
  EXPECT_STREQ(emcy_text(0x2310), "continuous over-current, device output side");
  EXPECT_STREQ(emcy_text(0x4210), "temperature");  // falls back to the error class.
}

TEST(SdoCodecTest, EncodesExpeditedDownloadsWithSizeIndicated) {
  const Frame m = encode_sdo_download(1, 0x6060, 0x00, 10, 1);
  EXPECT_EQ(m.id, 0x601U);
  EXPECT_EQ(bytes(m), (B{0x2F, 0x60, 0x60, 0x00, 0x0A, 0x00, 0x00, 0x00}));
  EXPECT_EQ(bytes(encode_sdo_download(1, 0x6072, 0x00, 1000, 2)),
            (B{0x2B, 0x72, 0x60, 0x00, 0xE8, 0x03, 0x00, 0x00}));
  EXPECT_EQ(bytes(encode_sdo_download(1, 0x1016, 0x01, 0x007F0032, 4)),
            (B{0x23, 0x16, 0x10, 0x01, 0x32, 0x00, 0x7F, 0x00}));
  EXPECT_EQ(bytes(encode_sdo_download(1, 0x1A00, 0x00, 3, 1)),
            (B{0x2F, 0x00, 0x1A, 0x00, 0x03, 0x00, 0x00, 0x00}));
  // A value wider than its size is truncated, not leaked into unused bytes.
  EXPECT_EQ(bytes(encode_sdo_download(1, 0x605A, 0x00, 0xFFFF0002, 2)),
            (B{0x2B, 0x5A, 0x60, 0x00, 0x02, 0x00, 0x00, 0x00}));
}

TEST(SdoCodecTest, EncodesUploadRequestAndServerResponses) {
  EXPECT_EQ(bytes(encode_sdo_upload_request(3, 0x1000, 0x00)),
            (B{0x40, 0x00, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_EQ(encode_sdo_upload_request(3, 0x1000, 0).id, 0x603U);
  const Frame r = encode_sdo_upload_response(3, 0x1000, 0x00, 0x00020192, 4);
  EXPECT_EQ(r.id, 0x583U);
  EXPECT_EQ(bytes(r), (B{0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));
  EXPECT_EQ(bytes(encode_sdo_upload_response(3, 0x6041, 0x00, 0x0237, 2)),
            (B{0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0x00, 0x00}));
  EXPECT_EQ(bytes(encode_sdo_download_response(3, 0x6060, 0x00)),
            (B{0x60, 0x60, 0x60, 0x00, 0x00, 0x00, 0x00, 0x00}));
}

TEST(SdoCodecTest, DecodesResponsesWithAndWithoutSize) {
  SdoMessage m = decode_sdo(frame(0x583, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0xFF, 0xFF}), false);
  EXPECT_EQ(m.kind, SdoKind::kUploadResponse);
  EXPECT_EQ(m.index, 0x6041);
  EXPECT_EQ(m.subindex, 0);
  EXPECT_EQ(m.size, 2);
  EXPECT_EQ(m.value, 0x0237U);  // bytes beyond the size are ignored.
  m = decode_sdo(frame(0x583, {0x42, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}), false);
  EXPECT_EQ(m.kind, SdoKind::kUploadResponse);
  EXPECT_EQ(m.size, 0);
  EXPECT_EQ(m.value, 0x00020192U);
  m = decode_sdo(frame(0x583, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}), false);
  EXPECT_EQ(m.kind, SdoKind::kDownloadResponse);
  m = decode_sdo(frame(0x583, {0x41, 0x08, 0x10, 0x00, 0x20, 0, 0, 0}), false);
  EXPECT_EQ(m.kind, SdoKind::kUnsupported);  // segmented upload initiate.
}

TEST(SdoCodecTest, DecodesRequestsOnTheServerSide) {
  SdoMessage m = decode_sdo(encode_sdo_download(1, 0x6060, 0, 8, 1), true);
  EXPECT_EQ(m.kind, SdoKind::kDownloadRequest);
  EXPECT_EQ(m.value, 8U);
  EXPECT_EQ(m.size, 1);
  m = decode_sdo(encode_sdo_upload_request(1, 0x6064, 0), true);
  EXPECT_EQ(m.kind, SdoKind::kUploadRequest);
  EXPECT_EQ(m.index, 0x6064);
  m = decode_sdo(frame(0x601, {0x21, 0x00, 0x20, 0x00, 0x10, 0, 0, 0}), true);
  EXPECT_EQ(m.kind, SdoKind::kUnsupported);  // segmented download initiate.
}

TEST(SdoCodecTest, EncodesAndDecodesAbortCodesWithText) {
  const Frame a = encode_sdo_abort(1, 0x6041, 0x00, sdo_abort::kReadOnly, false);
  EXPECT_EQ(a.id, 0x581U);
  EXPECT_EQ(bytes(a), (B{0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06}));
  EXPECT_EQ(encode_sdo_abort(1, 0x6041, 0x00, sdo_abort::kTimeout, true).id, 0x601U);
  const SdoMessage m = decode_sdo(a, false);
  EXPECT_EQ(m.kind, SdoKind::kAbort);
  EXPECT_EQ(m.value, 0x06010002U);
  EXPECT_STREQ(sdo_abort_text(m.value), "attempt to write a read only object");
  EXPECT_STREQ(sdo_abort_text(0x06020000), "object does not exist in the object dictionary");
  EXPECT_STREQ(sdo_abort_text(0x06090011), "sub-index does not exist");
  EXPECT_STREQ(sdo_abort_text(0x06040042),
               "the number and length of the objects to be mapped would exceed PDO length");
  EXPECT_STREQ(sdo_abort_text(0x05040000), "SDO protocol timed out");
  EXPECT_STREQ(sdo_abort_text(0x12345678), "unknown abort code");
}

TEST(PdoCodecTest, EncodesMappingEntriesAsIndexSubindexBits) {
  EXPECT_EQ(encode_mapping_entry({0x6040, 0x00, 16}), 0x60400010U);
  EXPECT_EQ(encode_mapping_entry({0x607A, 0x00, 32}), 0x607A0020U);
  EXPECT_EQ(decode_mapping_entry(0x60610008U), (PdoEntry{0x6061, 0x00, 8}));
}

TEST(PdoCodecTest, RefusesMappingsBeyondFrameLengthOrOddWidths) {
  PdoMapping m;
  EXPECT_TRUE(m.add({0x6064, 0, 32}));
  EXPECT_TRUE(m.add({0x606C, 0, 32}));
  EXPECT_FALSE(m.add({0x6041, 0, 16}));      // 10 bytes > 8 (classic).
  EXPECT_TRUE(m.add({0x6041, 0, 16}, 64));   // fine in an FD frame.
  EXPECT_FALSE(m.add({0x6041, 0, 12}, 64));  // not byte aligned.
  EXPECT_EQ(m.size_bytes(), 10U);
}

TEST(PdoCodecTest, CstRpdo1PacksControlwordAndTargetTorqueLittleEndian) {
  const Frame f = encode_rpdo1(1, OperationMode::kCyclicSynchronousTorque, {0x000F, -250, 77});
  EXPECT_EQ(f.id, 0x201U);
  EXPECT_EQ(bytes(f), (B{0x0F, 0x00, 0x06, 0xFF}));
  const auto d = decode_rpdo1(f, OperationMode::kCyclicSynchronousTorque);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->controlword, 0x000F);
  EXPECT_EQ(d->target_torque, -250);
  EXPECT_EQ(d->target_position, 0);  // not carried in CST.
}

TEST(PdoCodecTest, CspRpdo1PacksControlwordAndTargetPosition) {
  const Frame f =
      encode_rpdo1(1, OperationMode::kCyclicSynchronousPosition, {0x000F, 9, 0x12345678});
  EXPECT_EQ(bytes(f), (B{0x0F, 0x00, 0x78, 0x56, 0x34, 0x12}));
  const auto d = decode_rpdo1(f, OperationMode::kCyclicSynchronousPosition);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->target_position, 0x12345678);
  EXPECT_FALSE(decode_rpdo1(f, OperationMode::kCyclicSynchronousTorque).has_value());
}

TEST(PdoCodecTest, Tpdo1AndTpdo2RoundTripSignedFields) {
  const Frame t1 = encode_tpdo1(2, {0x1237, 500, -4096});
  EXPECT_EQ(t1.id, 0x182U);
  EXPECT_EQ(bytes(t1), (B{0x37, 0x12, 0xF4, 0x01, 0x00, 0xF0, 0xFF, 0xFF}));
  const auto d1 = decode_tpdo1(t1);
  ASSERT_TRUE(d1.has_value());
  EXPECT_EQ(d1->statusword, 0x1237);
  EXPECT_EQ(d1->torque_actual, 500);
  EXPECT_EQ(d1->position_actual, -4096);
  const Frame t2 = encode_tpdo2(2, {-2});
  EXPECT_EQ(t2.id, 0x282U);
  EXPECT_EQ(bytes(t2), (B{0xFE, 0xFF, 0xFF, 0xFF}));
  const auto d2 = decode_tpdo2(t2);
  ASSERT_TRUE(d2.has_value());
  EXPECT_EQ(d2->velocity_actual, -2);
}

TEST(PdoCodecTest, StandardMappingsUseTheCia402Objects) {
  const PdoMapping r = rpdo1_mapping(OperationMode::kCyclicSynchronousTorque);
  ASSERT_EQ(r.count(), 2U);
  EXPECT_EQ(encode_mapping_entry(r[0]), 0x60400010U);
  EXPECT_EQ(encode_mapping_entry(r[1]), 0x60710010U);
  const PdoMapping t = tpdo1_mapping();
  ASSERT_EQ(t.count(), 3U);
  EXPECT_EQ(encode_mapping_entry(t[0]), 0x60410010U);
  EXPECT_EQ(encode_mapping_entry(t[1]), 0x60770010U);
  EXPECT_EQ(encode_mapping_entry(t[2]), 0x60640020U);
  EXPECT_EQ(encode_mapping_entry(tpdo2_mapping()[0]), 0x606C0020U);
}

TEST(PdoCodecTest, RejectsPdosOfTheWrongLength) {
  Frame short_tpdo = encode_tpdo1(2, {});
  short_tpdo.length = 6;
  EXPECT_FALSE(decode_tpdo1(short_tpdo).has_value());
  EXPECT_FALSE(decode_tpdo2(encode_tpdo1(2, {})).has_value());  // wrong COB-ID range.
}

TEST(PdoCodecTest, SignExtendsNarrowFields) {
  EXPECT_EQ(sign_extend(0xFF, 8), -1);
  EXPECT_EQ(sign_extend(0x7F, 8), 127);
  EXPECT_EQ(sign_extend(0x8000, 16), -32768);
  EXPECT_EQ(sign_extend(0xFFFFFFFF, 32), -1);
}

}  // namespace
}  // namespace trocar::canopen

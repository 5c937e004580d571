#include "trocar/socketcan/frame.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>

namespace trocar::socketcan {
namespace {

Frame error_frame(std::uint32_t classes) {
  Frame f;
  f.error = true;
  f.id = classes;
  f.length = 8;
  return f;
}

TEST(FrameTest, ClassicBuilderCopiesAtMostEightBytes) {
  const Frame f = Frame::classic(0x123, {1, 2, 3, 4, 5, 6, 7, 8, 9});
  EXPECT_EQ(f.id, 0x123U);
  EXPECT_EQ(f.length, 8);
  EXPECT_EQ(f.data[7], 8);
  EXPECT_EQ(f.data[8], 0);
  EXPECT_FALSE(f.fd);
}

TEST(FrameTest, RoundsFdLengthsUpToValidDlcSteps) {
  EXPECT_EQ(fd_valid_length(0), 0);
  EXPECT_EQ(fd_valid_length(8), 8);
  EXPECT_EQ(fd_valid_length(9), 12);
  EXPECT_EQ(fd_valid_length(21), 24);
  EXPECT_EQ(fd_valid_length(33), 48);
  EXPECT_EQ(fd_valid_length(64), 64);
  EXPECT_EQ(fd_valid_length(65), 0);
}

TEST(ErrorFrameTest, DecodesBusOff) {
  const ErrorFrameInfo e = decode_error_frame(error_frame(CAN_ERR_BUSOFF));
  EXPECT_TRUE(e.bus_off);
  EXPECT_FALSE(e.error_passive);
  EXPECT_EQ(e.classes, CAN_ERR_BUSOFF);
}

TEST(ErrorFrameTest, DecodesControllerErrorPassiveWarningAndOverflow) {
  Frame f = error_frame(CAN_ERR_CRTL | CAN_ERR_CNT);
  f.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  f.data[6] = 130;
  f.data[7] = 4;
  ErrorFrameInfo e = decode_error_frame(f);
  EXPECT_TRUE(e.error_passive);
  EXPECT_FALSE(e.error_warning);
  EXPECT_EQ(e.tx_error_count, 130);
  EXPECT_EQ(e.rx_error_count, 4);
  f.data[1] = CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_RX_OVERFLOW;
  e = decode_error_frame(f);
  EXPECT_FALSE(e.error_passive);
  EXPECT_TRUE(e.error_warning);
  EXPECT_TRUE(e.controller_overflow);
}

TEST(ErrorFrameTest, DecodesLostArbitrationBitAndOtherClasses) {
  Frame f = error_frame(CAN_ERR_LOSTARB | CAN_ERR_ACK | CAN_ERR_PROT | CAN_ERR_TX_TIMEOUT |
                        CAN_ERR_RESTARTED);
  f.data[0] = 11;
  const ErrorFrameInfo e = decode_error_frame(f);
  EXPECT_TRUE(e.lost_arbitration);
  EXPECT_EQ(e.lost_arbitration_bit, 11);
  EXPECT_TRUE(e.no_ack);
  EXPECT_TRUE(e.protocol_violation);
  EXPECT_TRUE(e.tx_timeout);
  EXPECT_TRUE(e.restarted);
  EXPECT_FALSE(e.bus_off);
}

TEST(ErrorFrameTest, DataFramesDecodeToNoError) {
  Frame f = Frame::classic(CAN_ERR_BUSOFF, {0xFF});
  const ErrorFrameInfo e = decode_error_frame(f);
  EXPECT_FALSE(e.bus_off);
  EXPECT_EQ(e.classes, 0U);
}

}  // namespace
}  // namespace trocar::socketcan

// Channel tests on a real kernel vcan interface. Where the kernel has no CAN (this CI host), the
// vcan tests skip; inside the qemu HIL guest TROCAR_REQUIRE_VCAN=1 turns a skip into a failure.

#include "trocar/socketcan/channel.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>
#include <system_error>

#ifdef TROCAR_HAVE_TEST_ALLOC
#include "trocar/testing/allocation_counter.hpp"
#endif

namespace trocar::socketcan {
namespace {

using ::testing::HasSubstr;

bool vcan_available(const char* name) {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1);
  if (fd < 0) return false;
  ::close(fd);
  return ::if_nametoindex(name) != 0;
}

class ChannelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!vcan_available("vcan0")) {
      if (std::getenv("TROCAR_REQUIRE_VCAN") != nullptr) {
        FAIL() << "TROCAR_REQUIRE_VCAN is set but vcan0 is not usable";
      }
      GTEST_SKIP() << "no vcan0 here (kernel without CAN): run through tests/hil/run-in-qemu.sh";
    }
  }
  static IoStatus receive_within(Channel& c, Frame& f, int ms = 500) {
    IoStatus s = c.receive(f);
    if (s == IoStatus::kEmpty && c.wait_readable(std::chrono::milliseconds(ms))) s = c.receive(f);
    return s;
  }
};

TEST(ChannelOpenTest, RefusesInterfaceNamesTheKernelCannotHold) {
  EXPECT_THROW(Channel(""), std::invalid_argument);
  EXPECT_THROW(Channel("an-interface-name-too-long"), std::invalid_argument);
}

TEST(ChannelOpenTest, OpeningAMissingInterfaceNamesItAndTheErrnoText) {
  // On a kernel without CAN, socket() fails (EAFNOSUPPORT); with CAN, the name does not resolve
  // (ENODEV). Either way the message names the interface and the errno text.
  try {
    Channel c("nosuchcan7");
    FAIL() << "opened a missing interface";
  } catch (const std::system_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("nosuchcan7: "));
    EXPECT_THAT(e.what(), HasSubstr(std::strerror(e.code().value())));
    if (vcan_available("vcan0")) {
      EXPECT_EQ(e.code().value(), ENODEV);
      EXPECT_THAT(e.what(), HasSubstr("No such device"));
    } else {
      EXPECT_EQ(e.code().value(), EAFNOSUPPORT);
    }
  }
}

TEST_F(ChannelTest, SendsAndReceivesClassicFramesWithKernelTimestamps) {
  Channel a("vcan0");
  Channel b("vcan0");
  const auto before = std::chrono::system_clock::now();
  ASSERT_EQ(a.send(Frame::classic(0x123, {0xDE, 0xAD, 0xBE, 0xEF})), IoStatus::kOk);
  Frame f;
  ASSERT_EQ(receive_within(b, f), IoStatus::kOk);
  EXPECT_EQ(f.id, 0x123U);
  EXPECT_EQ(f.length, 4);
  EXPECT_EQ(f.data[0], 0xDE);
  EXPECT_EQ(f.data[3], 0xEF);
  EXPECT_FALSE(f.fd);
  const auto ts = std::chrono::system_clock::time_point(std::chrono::nanoseconds(f.timestamp_ns));
  EXPECT_GE(ts, before - std::chrono::seconds(1));
  EXPECT_LE(ts, std::chrono::system_clock::now() + std::chrono::seconds(1));
  EXPECT_EQ(a.counters().sent, 1U);
  EXPECT_EQ(b.counters().received, 1U);
  EXPECT_EQ(b.receive(f), IoStatus::kEmpty);  // non-blocking when nothing waits.
}

TEST_F(ChannelTest, SendsExtendedAndRemoteFrames) {
  Channel a("vcan0");
  Channel b("vcan0");
  Frame x;
  x.id = 0x1ABCDE0;
  x.extended = true;
  x.length = 1;
  x.data[0] = 7;
  ASSERT_EQ(a.send(x), IoStatus::kOk);
  Frame r = Frame::classic(0x701, {});
  r.remote = true;
  ASSERT_EQ(a.send(r), IoStatus::kOk);
  Frame f;
  ASSERT_EQ(receive_within(b, f), IoStatus::kOk);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x1ABCDE0U);
  ASSERT_EQ(receive_within(b, f), IoStatus::kOk);
  EXPECT_TRUE(f.remote);
  EXPECT_EQ(f.id, 0x701U);
}

TEST_F(ChannelTest, SendsAndReceivesCanFdFramesWithBitRateSwitch) {
  ChannelOptions fd;
  fd.fd = true;
  Channel a("vcan0", fd);
  Channel b("vcan0", fd);
  Frame f;
  f.id = 0x181;
  f.fd = true;
  f.bit_rate_switch = true;
  f.length = 48;
  for (std::size_t i = 0; i < 48; ++i) f.data[i] = static_cast<std::uint8_t>(i);
  ASSERT_EQ(a.send(f), IoStatus::kOk);
  Frame g;
  ASSERT_EQ(receive_within(b, g), IoStatus::kOk);
  EXPECT_TRUE(g.fd);
  EXPECT_TRUE(g.bit_rate_switch);
  EXPECT_EQ(g.length, 48);
  EXPECT_EQ(g.data[47], 47);
  f.length = 13;  // not a valid FD length.
  EXPECT_EQ(a.send(f), IoStatus::kInvalidFrame);
  EXPECT_EQ(a.counters().invalid, 1U);
}

TEST_F(ChannelTest, ClassicChannelRefusesFdFrames) {
  Channel a("vcan0");
  Frame f;
  f.fd = true;
  f.length = 12;
  EXPECT_EQ(a.send(f), IoStatus::kInvalidFrame);
}

TEST_F(ChannelTest, FiltersPassOnlyMatchingIdentifiers) {
  ChannelOptions o;
  o.filters = {{0x180, 0x780, false, false}};  // every TPDO1 (0x180..0x1FF).
  Channel rx("vcan0", o);
  Channel tx("vcan0");
  ASSERT_EQ(tx.send(Frame::classic(0x701, {0x05})), IoStatus::kOk);
  ASSERT_EQ(tx.send(Frame::classic(0x185, {0x01})), IoStatus::kOk);
  Frame x;
  x.id = 0x185;
  x.extended = true;  // the standard filter must not pass an extended 0x185.
  ASSERT_EQ(tx.send(x), IoStatus::kOk);
  Frame f;
  ASSERT_EQ(receive_within(rx, f), IoStatus::kOk);
  EXPECT_EQ(f.id, 0x185U);
  EXPECT_FALSE(f.extended);
  EXPECT_FALSE(rx.wait_readable(std::chrono::milliseconds(50)));
  rx.set_filters({});  // back to everything
  ASSERT_EQ(tx.send(Frame::classic(0x701, {0x05})), IoStatus::kOk);
  ASSERT_EQ(receive_within(rx, f), IoStatus::kOk);
  EXPECT_EQ(f.id, 0x701U);
}

TEST_F(ChannelTest, ErrorFramesAreSurfacedAsStatusAndDecoded) {
  Channel rx("vcan0");
  Channel tx("vcan0");
  Frame e;
  e.error = true;
  e.id = 0x40 | 0x04;  // CAN_ERR_BUSOFF | CAN_ERR_CRTL
  e.length = 8;
  e.data[1] = 0x20;  // CAN_ERR_CRTL_TX_PASSIVE
  ASSERT_EQ(tx.send(e), IoStatus::kOk);
  Frame f;
  ASSERT_EQ(receive_within(rx, f), IoStatus::kErrorFrame);
  EXPECT_TRUE(f.error);
  EXPECT_TRUE(rx.last_error().bus_off);
  EXPECT_TRUE(rx.last_error().error_passive);
  EXPECT_EQ(rx.counters().error_frames, 1U);
  ChannelOptions quiet;
  quiet.error_mask = 0;
  Channel deaf("vcan0", quiet);
  ASSERT_EQ(tx.send(e), IoStatus::kOk);
  EXPECT_FALSE(deaf.wait_readable(std::chrono::milliseconds(50)));
}

// vcan hands every frame straight to the receivers, so it never pushes back on the sender:
// kQueueFull cannot be provoked here (the CanopenBus tests cover it with a full fake transport).
// What vcan does show: a flood never blocks, every outcome is counted, and the overflowing
// receiver learns how many frames the kernel dropped (SO_RXQ_OVFL).
TEST_F(ChannelTest, FloodingNeverBlocksAndEveryOutcomeIsCounted) {
  ChannelOptions small;
  small.send_buffer_bytes = 1;  // the kernel rounds up to its minimum.
  Channel tx("vcan0", small);
  ChannelOptions own;
  Channel rx("vcan0", own);  // never read: its queue overflows too.
  const auto start = std::chrono::steady_clock::now();
  std::uint64_t full = 0;
  std::uint64_t ok = 0;
  for (int i = 0; i < 20000; ++i) {
    const IoStatus s = tx.send(Frame::classic(0x200, {1, 2, 3, 4, 5, 6, 7, 8}));
    ASSERT_TRUE(s == IoStatus::kOk || s == IoStatus::kQueueFull) << to_string(s);
    (s == IoStatus::kOk ? ok : full) += 1;
  }
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_LT(elapsed, std::chrono::seconds(10));  // 20000 calls; a blocking send would hang.
  EXPECT_EQ(tx.counters().queue_full, full);
  EXPECT_EQ(tx.counters().sent, ok);
  EXPECT_GT(ok, 0U);
  std::printf("sent %llu, queue full %llu in %.1f ms\n", static_cast<unsigned long long>(ok),
              static_cast<unsigned long long>(full),
              std::chrono::duration<double, std::milli>(elapsed).count());
  Frame f;
  std::uint64_t received = 0;
  while (rx.receive(f) == IoStatus::kOk) ++received;
  EXPECT_GT(received, 0U);
  EXPECT_LT(received, ok);
  // A frame's SO_RXQ_OVFL count is taken when it is queued: one more frame carries them all.
  ASSERT_EQ(tx.send(Frame::classic(0x201, {})), IoStatus::kOk);
  ASSERT_EQ(receive_within(rx, f), IoStatus::kOk);
  EXPECT_GT(rx.counters().kernel_drops, 0U);
  EXPECT_LE(rx.counters().kernel_drops, ok - received);
}

TEST_F(ChannelTest, SendOnADownInterfaceIsACountedIoError) {
  Channel tx("vcan1");
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  ifreq req{};
  std::strcpy(req.ifr_name, "vcan1");
  ASSERT_EQ(::ioctl(fd, SIOCGIFFLAGS, &req), 0);
  req.ifr_flags = static_cast<short>(req.ifr_flags & ~IFF_UP);
  ASSERT_EQ(::ioctl(fd, SIOCSIFFLAGS, &req), 0) << std::strerror(errno);
  EXPECT_EQ(tx.send(Frame::classic(0x100, {1})), IoStatus::kIoError);
  EXPECT_EQ(tx.counters().io_errors, 1U);
  EXPECT_EQ(tx.counters().last_errno, ENETDOWN);
  req.ifr_flags = static_cast<short>(req.ifr_flags | IFF_UP);
  EXPECT_EQ(::ioctl(fd, SIOCSIFFLAGS, &req), 0);
  ::close(fd);
  EXPECT_EQ(tx.send(Frame::classic(0x100, {1})), IoStatus::kOk);
}

TEST_F(ChannelTest, ClosedOrMovedFromChannelReturnsClosed) {
  Channel a("vcan0");
  Channel b(std::move(a));
  Frame f;
  EXPECT_EQ(a.send(f), IoStatus::kClosed);  // NOLINT(bugprone-use-after-move): the point.
  EXPECT_EQ(b.receive(f), IoStatus::kEmpty);
  b.close();
  b.close();
  EXPECT_EQ(b.receive(f), IoStatus::kClosed);
}

#ifdef TROCAR_HAVE_TEST_ALLOC
TEST_F(ChannelTest, SendAndReceiveAllocateNothing) {
  Channel a("vcan0");
  Channel b("vcan0");
  Frame f = Frame::classic(0x181, {1, 2, 3, 4, 5, 6, 7, 8});
  Frame g;
  std::uint64_t received = 0;
  const trocar::testing::ScopedAllocationCounter counter;
  for (int i = 0; i < 200; ++i) {
    static_cast<void>(a.send(f));
    while (b.receive(g) == IoStatus::kOk) ++received;
  }
  EXPECT_EQ(counter.count(), 0U);
  EXPECT_GT(received, 0U);
}
#endif

}  // namespace
}  // namespace trocar::socketcan

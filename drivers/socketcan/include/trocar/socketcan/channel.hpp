#pragma once
/// @file
/// A non-copyable RAII SocketCAN channel: socket(AF_CAN, SOCK_RAW|SOCK_CLOEXEC, CAN_RAW) bound to
/// one interface by name. Opening and options are lifecycle calls (may throw, naming the interface
/// and the errno text); send()/receive() are RT calls: non-blocking, allocation-free, returning an
/// IoStatus, with every non-Ok outcome counted.

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "trocar/socketcan/frame.hpp"

namespace trocar::socketcan {

/// A receive filter (struct can_filter): a frame passes when (frame_id & mask) == (id & mask).
struct Filter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0x7FF;
  bool extended = false;  ///< match 29-bit identifiers (otherwise standard ones only).
  bool invert = false;    ///< CAN_INV_FILTER: pass frames that do NOT match.
};

/// Every error class (CAN_ERR_MASK) except the flooding bus-error class.
inline constexpr std::uint32_t kDefaultErrorMask = 0x1FFFFFFFU & ~0x00000080U;

/// Options of a channel. Defaults: classic CAN, receive everything, error frames on, timestamps.
struct ChannelOptions {
  bool fd = false;              ///< CAN_RAW_FD_FRAMES: send and receive CAN FD frames.
  std::vector<Filter> filters;  ///< empty: every data frame passes.
  std::uint32_t error_mask = kDefaultErrorMask;  ///< CAN_RAW_ERR_FILTER; 0: no error frames.
  bool loopback = true;       ///< CAN_RAW_LOOPBACK: other local sockets see our frames.
  bool receive_own = false;   ///< CAN_RAW_RECV_OWN_MSGS: this socket sees its own frames.
  bool timestamps = true;     ///< SO_TIMESTAMPNS: kernel receive timestamps.
  int send_buffer_bytes = 0;  ///< SO_SNDBUF (0: kernel default).
};

/// Result of an RT call.
enum class IoStatus : std::uint8_t {
  kOk = 0,
  kEmpty,         ///< receive: no frame waiting.
  kQueueFull,     ///< send: the socket/device queue is full; the frame was NOT sent (counted).
  kErrorFrame,    ///< receive: an error frame was received (frame.error set; see last_error()).
  kInvalidFrame,  ///< send: length/identifier not valid for this channel (e.g. FD on classic).
  kIoError,       ///< any other errno (e.g. ENETDOWN: interface down); counted.
  kClosed,        ///< the channel is closed.
};

[[nodiscard]] const char* to_string(IoStatus status) noexcept;

/// Counters of a channel (read from the owning thread only).
struct ChannelCounters {
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t queue_full = 0;    ///< send() calls that returned kQueueFull.
  std::uint64_t error_frames = 0;  ///< receive() calls that returned kErrorFrame.
  std::uint64_t invalid = 0;       ///< send() calls that returned kInvalidFrame.
  std::uint64_t io_errors = 0;     ///< send()/receive() calls that returned kIoError.
  std::uint32_t kernel_drops = 0;  ///< SO_RXQ_OVFL: frames dropped because our queue was full.
  int last_errno = 0;              ///< errno of the last kIoError.
};

/// One CAN_RAW socket bound to one interface. Not copyable, movable. One thread at a time.
class Channel {
 public:
  /// Opens and binds the socket. Throws std::invalid_argument for a bad interface name and
  /// std::system_error ("<interface>: <what>: <errno text>") when the kernel refuses.
  explicit Channel(std::string_view interface, const ChannelOptions& options = {});
  ~Channel();
  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;
  Channel(Channel&& other) noexcept;
  Channel& operator=(Channel&& other) noexcept;

  /// Sends one frame without blocking. RT-safe.
  IoStatus send(const Frame& frame) noexcept;
  /// Receives one frame without blocking (kEmpty if none), with its kernel timestamp. RT-safe.
  IoStatus receive(Frame& frame) noexcept;
  /// Waits until a frame can be received or the timeout expires (poll). Not RT: lifecycle only.
  [[nodiscard]] bool wait_readable(std::chrono::microseconds timeout) const noexcept;

  /// Replaces the receive filters (lifecycle; throws like the constructor).
  void set_filters(const std::vector<Filter>& filters);
  /// Closes the socket; afterwards every call returns kClosed. Safe to call more than once.
  void close() noexcept;

  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] bool fd_enabled() const noexcept { return fd_frames_; }
  [[nodiscard]] int native_handle() const noexcept { return fd_; }
  [[nodiscard]] const std::string& interface() const noexcept { return interface_; }
  [[nodiscard]] const ChannelCounters& counters() const noexcept { return counters_; }
  /// The last error frame received (all-false before the first one).
  [[nodiscard]] const ErrorFrameInfo& last_error() const noexcept { return last_error_; }

 private:
  [[noreturn]] void fail(const char* what, int error) const;

  int fd_ = -1;
  bool fd_frames_ = false;
  std::string interface_;
  ChannelCounters counters_;
  ErrorFrameInfo last_error_;
};

}  // namespace trocar::socketcan

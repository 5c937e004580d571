#include "trocar/socketcan/channel.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace trocar::socketcan {

namespace {

bool valid_length(const Frame& frame, bool fd_enabled) noexcept {
  if (!frame.fd) return frame.length <= kClassicMaxLength;
  return fd_enabled && frame.length <= kFdMaxLength &&
         fd_valid_length(frame.length) == frame.length;
}

canid_t kernel_id(const Frame& frame) noexcept {
  canid_t id = frame.extended ? (frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG : frame.id & CAN_SFF_MASK;
  if (frame.remote && !frame.fd) id |= CAN_RTR_FLAG;
  if (frame.error) id = (frame.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  return id;
}

std::vector<can_filter> to_kernel(const std::vector<Filter>& filters) {
  std::vector<can_filter> out;
  out.reserve(filters.size());
  for (const Filter& f : filters) {
    can_filter k{};
    if (f.extended) {
      k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
      k.can_mask = (f.mask & CAN_EFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    } else {
      // Matching EFF_FLAG in the mask keeps standard filters from passing extended frames.
      k.can_id = f.id & CAN_SFF_MASK;
      k.can_mask = (f.mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (f.invert) k.can_id |= CAN_INV_FILTER;
    out.push_back(k);
  }
  return out;
}

}  // namespace

const char* to_string(IoStatus status) noexcept {
  switch (status) {
    case IoStatus::kOk:
      return "ok";
    case IoStatus::kEmpty:
      return "empty";
    case IoStatus::kQueueFull:
      return "queue_full";
    case IoStatus::kErrorFrame:
      return "error_frame";
    case IoStatus::kInvalidFrame:
      return "invalid_frame";
    case IoStatus::kIoError:
      return "io_error";
    case IoStatus::kClosed:
      return "closed";
  }
  return "invalid";
}

Channel::Channel(std::string_view interface, const ChannelOptions& options)
    : interface_(interface) {
  if (interface_.empty() || interface_.size() >= IFNAMSIZ) {
    throw std::invalid_argument("socketcan: interface name '" + interface_ + "' must have 1.." +
                                std::to_string(IFNAMSIZ - 1) + " characters");
  }
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, CAN_RAW);
  if (fd_ < 0) fail("socket(PF_CAN, SOCK_RAW, CAN_RAW)", errno);

  const auto set = [this](int level, int name, const void* value, socklen_t size,
                          const char* what) {
    if (::setsockopt(fd_, level, name, value, size) != 0) {
      const int error = errno;
      close();
      fail(what, error);
    }
  };
  const int on = 1;
  const int loopback = options.loopback ? 1 : 0;
  const int own = options.receive_own ? 1 : 0;
  set(SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loopback, sizeof loopback, "setsockopt(CAN_RAW_LOOPBACK)");
  set(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own, "setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  const can_err_mask_t err_mask = options.error_mask & CAN_ERR_MASK;
  set(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask,
      "setsockopt(CAN_RAW_ERR_FILTER)");
  if (options.fd) {
    set(SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on, "setsockopt(CAN_RAW_FD_FRAMES)");
    fd_frames_ = true;
  }
  if (options.timestamps)
    set(SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on, "setsockopt(SO_TIMESTAMPNS)");
  set(SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on, "setsockopt(SO_RXQ_OVFL)");
  if (options.send_buffer_bytes > 0) {
    set(SOL_SOCKET, SO_SNDBUF, &options.send_buffer_bytes, sizeof options.send_buffer_bytes,
        "setsockopt(SO_SNDBUF)");
  }
  if (!options.filters.empty()) set_filters(options.filters);

  const unsigned index = ::if_nametoindex(interface_.c_str());
  if (index == 0) {
    const int error = errno;
    close();
    fail("no such interface", error);
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int error = errno;
    close();
    fail("bind", error);
  }
  // An FD channel on an interface with a classic MTU would fail every FD send: refuse it now.
  if (options.fd) {
    ifreq req{};
    std::memcpy(req.ifr_name, interface_.c_str(), interface_.size() + 1);
    if (::ioctl(fd_, SIOCGIFMTU, &req) == 0 && req.ifr_mtu != static_cast<int>(CANFD_MTU)) {
      close();
      throw std::runtime_error(interface_ + ": CAN FD requested but the interface MTU is " +
                               std::to_string(req.ifr_mtu) + " (need 72: ip link set " +
                               interface_ + " mtu 72)");
    }
  }
}

Channel::~Channel() { close(); }

Channel::Channel(Channel&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      fd_frames_(other.fd_frames_),
      interface_(std::move(other.interface_)),
      counters_(other.counters_),
      last_error_(other.last_error_) {}

Channel& Channel::operator=(Channel&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = std::exchange(other.fd_, -1);
    fd_frames_ = other.fd_frames_;
    interface_ = std::move(other.interface_);
    counters_ = other.counters_;
    last_error_ = other.last_error_;
  }
  return *this;
}

void Channel::close() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

void Channel::fail(const char* what, int error) const {
  throw std::system_error(error, std::generic_category(), interface_ + ": " + what);
}

void Channel::set_filters(const std::vector<Filter>& filters) {
  const std::vector<can_filter> k = to_kernel(filters);
  // An empty list means "receive every data frame": the kernel's default single filter.
  const can_filter all{0, 0};
  const void* data = k.empty() ? static_cast<const void*>(&all) : k.data();
  const auto size = static_cast<socklen_t>(k.empty() ? sizeof all : k.size() * sizeof(can_filter));
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, data, size) != 0) {
    fail("setsockopt(CAN_RAW_FILTER)", errno);
  }
}

IoStatus Channel::send(const Frame& frame) noexcept {
  if (fd_ < 0) return IoStatus::kClosed;
  if (!valid_length(frame, fd_frames_)) {
    ++counters_.invalid;
    return IoStatus::kInvalidFrame;
  }
  canfd_frame k{};
  k.can_id = kernel_id(frame);
  k.len = frame.length;
  if (frame.fd && frame.bit_rate_switch) k.flags = CANFD_BRS;
  std::memcpy(k.data, frame.data.data(), frame.length);
  const std::size_t size = frame.fd ? CANFD_MTU : CAN_MTU;
  const ssize_t n = ::send(fd_, &k, size, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(size)) {
    ++counters_.sent;
    return IoStatus::kOk;
  }
  const int error = n < 0 ? errno : EIO;
  if (error == ENOBUFS || error == EAGAIN) {
    ++counters_.queue_full;
    return IoStatus::kQueueFull;
  }
  ++counters_.io_errors;
  counters_.last_errno = error;
  return IoStatus::kIoError;
}

IoStatus Channel::receive(Frame& frame) noexcept {
  if (fd_ < 0) return IoStatus::kClosed;
  canfd_frame k{};
  iovec iov{&k, sizeof k};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return IoStatus::kEmpty;
    ++counters_.io_errors;
    counters_.last_errno = errno;
    return IoStatus::kIoError;
  }
  if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
    ++counters_.io_errors;
    counters_.last_errno = EPROTO;
    return IoStatus::kIoError;
  }
  frame = Frame{};
  frame.fd = n == static_cast<ssize_t>(CANFD_MTU);
  frame.bit_rate_switch = frame.fd && (k.flags & CANFD_BRS) != 0;
  frame.length = frame.fd ? std::min<std::uint8_t>(k.len, kFdMaxLength)
                          : std::min<std::uint8_t>(k.len, kClassicMaxLength);
  std::memcpy(frame.data.data(), k.data, frame.length);
  frame.error = (k.can_id & CAN_ERR_FLAG) != 0;
  // The kernel marks the echo of a frame this socket sent (receive_own): it is not a frame of
  // another node, even on a COB-ID only this socket should produce.
  frame.own = (msg.msg_flags & MSG_CONFIRM) != 0;
  frame.extended = !frame.error && (k.can_id & CAN_EFF_FLAG) != 0;
  frame.remote = !frame.error && (k.can_id & CAN_RTR_FLAG) != 0;
  frame.id = frame.error      ? k.can_id & CAN_ERR_MASK
             : frame.extended ? k.can_id & CAN_EFF_MASK
                              : k.can_id & CAN_SFF_MASK;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      frame.timestamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      std::memcpy(&counters_.kernel_drops, CMSG_DATA(c), sizeof counters_.kernel_drops);
    }
  }
  if (frame.error) {
    ++counters_.error_frames;
    last_error_ = decode_error_frame(frame);
    return IoStatus::kErrorFrame;
  }
  ++counters_.received;
  return IoStatus::kOk;
}

bool Channel::wait_readable(std::chrono::microseconds timeout) const noexcept {
  if (fd_ < 0) return false;
  pollfd p{fd_, POLLIN, 0};
  const auto ms = std::chrono::ceil<std::chrono::milliseconds>(timeout).count();
  return ::poll(&p, 1, static_cast<int>(ms < 0 ? 0 : ms)) > 0 && (p.revents & POLLIN) != 0;
}

}  // namespace trocar::socketcan

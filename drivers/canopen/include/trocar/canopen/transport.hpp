#pragma once
/// @file
/// The frame transport the CANopen master and the drive emulator run on: a SocketCAN channel in
/// production, an in-memory bus in unit tests (so the whole master can be tested without a kernel).

#include <chrono>
#include <memory>
#include <string_view>

#include "trocar/canopen/codec.hpp"
#include "trocar/socketcan/channel.hpp"

namespace trocar::canopen {

using socketcan::IoStatus;

/// A CAN endpoint. send()/receive() are RT-safe (non-blocking, no allocation).
class Transport {
 public:
  virtual ~Transport() = default;
  Transport() = default;
  Transport(const Transport&) = delete;
  Transport& operator=(const Transport&) = delete;

  /// Sends one frame without blocking. RT-safe.
  virtual IoStatus send(const Frame& frame) noexcept = 0;
  /// Receives one frame without blocking; kEmpty if none, kErrorFrame for an error frame. RT-safe.
  virtual IoStatus receive(Frame& frame) noexcept = 0;
  /// Waits up to `timeout` for a frame to receive. Not RT (lifecycle: SDO, boot).
  virtual bool wait_readable(std::chrono::microseconds timeout) = 0;
};

/// Transport over a socketcan::Channel.
class SocketcanTransport final : public Transport {
 public:
  /// Opens the channel (throws like socketcan::Channel).
  SocketcanTransport(std::string_view interface, const socketcan::ChannelOptions& options)
      : channel_(interface, options) {}
  IoStatus send(const Frame& frame) noexcept override { return channel_.send(frame); }
  IoStatus receive(Frame& frame) noexcept override { return channel_.receive(frame); }
  bool wait_readable(std::chrono::microseconds timeout) override {
    return channel_.wait_readable(timeout);
  }
  [[nodiscard]] socketcan::Channel& channel() noexcept { return channel_; }

 private:
  socketcan::Channel channel_;
};

}  // namespace trocar::canopen

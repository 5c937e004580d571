#pragma once
/// @file
/// trocar-view's DDS side: readers of one arm's telemetry (best-effort and, when trocard publishes
/// it, the reliable twin), arm status, stream status and trajectory status, with the QoS of
/// trocar::dds's table, turned into the channels' JSON.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "trocar/view/channels.hpp"
#include "trocar/view/view_config.hpp"

namespace trocar::view {

/// Where converted messages go (the server's publish()).
using Sink = std::function<void(ChannelId, std::uint64_t timestamp_ns, std::string payload)>;

/// The DDS readers. Construction joins the domain (throws dds::Error); run() takes and converts
/// samples until `stop` is set. Only reads: it creates no writer.
class DdsSource {
 public:
  DdsSource(const ViewConfig& config, Sink sink);
  ~DdsSource();
  DdsSource(const DdsSource&) = delete;
  DdsSource& operator=(const DdsSource&) = delete;

  void run(const std::atomic<bool>& stop);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trocar::view

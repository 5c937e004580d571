#pragma once
/// @file
/// The lossless recorder of one arm: subscribes to trocard's topics, takes every sample raw (the
/// serialized CDR exactly as it came off the wire: nothing is decoded or re-encoded) and writes
/// it to an MCAP file. The DDS side only takes samples and queues them; a writer thread of its
/// own compresses and writes, so a slow disk never slows the reader, let alone the daemon. What
/// the recorder loses (queue full, write error) is counted per channel, logged and written into
/// the file's closing metadata, never silent.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "trocar/mcap/writer.hpp"

struct ddsi_serdata;

namespace trocar::record {

struct RecorderOptions {
  std::string arm = "arm0";
  int domain = 0;
  /// Cyclone config (file, URI or inline XML); empty: the project's loopback config.
  std::string dds_config;
  std::string output;  ///< the MCAP file
  /// Samples the queue between the DDS thread and the writer thread holds (≈ 4 s of every
  /// topic of an 11-joint arm at 1 kHz).
  std::size_t queue_capacity = 16384;
  /// A chunk is written at least this often [s]: what a killed recorder can lose at most.
  double chunk_period_s = 0.5;
  /// ... or once its uncompressed records reach this size [bytes].
  std::uint64_t chunk_bytes = 1U << 20;
  /// Record the daemon's ROS 2 / CRTK profile's topics too (trocard's `ros2.enabled`).
  bool ros2 = true;
  /// Also record the profile's per-tick mirrors of the telemetry (measured_js, setpoint_js,
  /// measured_cp). Off by default: what they carry is in the native telemetry and setpoints of
  /// the same ticks, and each costs the recorder about 0.7 % of a core at 1 kHz (every sample
  /// DDS delivers is a packet to receive; docs/BENCHMARKS.md).
  bool ros2_telemetry = false;
  /// Their ROS 2 namespace (trocard's `ros2.namespace`); empty: trocard's default, "/<arm>"
  /// (trocar::ros2::default_namespace).
  std::string ros2_namespace;
  /// Test only: the writer thread sleeps this long before every batch [ms] (a slow disk).
  int test_write_delay_ms = 0;
};

/// Counts of one channel.
struct ChannelReport {
  std::string topic;
  std::uint64_t taken = 0;       ///< samples taken from DDS
  std::uint64_t written = 0;     ///< messages in complete chunks of the file
  std::uint64_t lost_queue = 0;  ///< dropped: the queue to the writer was full
  std::uint64_t lost_write = 0;  ///< dropped: the file could no longer be written
  std::uint64_t dds_lost = 0;    ///< DDS's sample-lost count (best-effort topics)
  /// Telemetry and setpoints: ticks that never arrived (gaps in the tick numbers). For the
  /// best-effort setpoints this is DDS's loss, reported but not part of RecorderReport::lost.
  /// ROS measured_js / setpoint_js: the reliable telemetry's stamps between two consecutive
  /// samples' header.stamp that never arrived on this topic.
  std::uint64_t ticks_missing = 0;
  /// Best-effort setpoints taken but not recorded: the daemon offered the reliable setpoint
  /// channel, which carries the same samples.
  std::uint64_t superseded = 0;
};

struct RecorderReport {
  std::vector<ChannelReport> channels;
  /// Telemetry ticks that never arrived (gaps in the tick numbers: DDS dropped them because the
  /// recorder fell behind the daemon's writer history).
  std::uint64_t telemetry_ticks_missing = 0;
  /// Reliable setpoint ticks that never arrived (trocar/v1/joint_setpoint_reliable).
  std::uint64_t setpoint_ticks_missing = 0;
  /// ROS measured_js and setpoint_js samples that never arrived (see ChannelReport).
  std::uint64_t ros_ticks_missing = 0;
  /// Every loss: queue + write + telemetry_, setpoint_ and ros_ticks_missing.
  std::uint64_t lost = 0;
  /// DaemonInfo samples taken (each is a "trocar.daemon" metadata record); 0: the daemon never
  /// said what it runs (not running, or too old to publish DaemonInfo).
  std::uint64_t daemon_infos = 0;
  std::uint64_t weights_digests = 0;  ///< WeightsDigest samples taken
  std::string write_error;            ///< the first write error; empty when none
  std::uint64_t chunks = 0;
  std::uint64_t bytes = 0;
};

/// The tick of a serialized JointTelemetry (the CDR as on the wire, XCDR2 or XCDR1 little
/// endian), read without decoding the rest; nullopt if it is not one.
[[nodiscard]] std::optional<std::uint64_t> telemetry_tick(std::span<const std::uint8_t> cdr);

/// The stamp [ns since the epoch] of a serialized JointTelemetry or JointSetpoint (XCDR2 or
/// XCDR1 little endian); nullopt if it is not one.
[[nodiscard]] std::optional<std::uint64_t> telemetry_stamp(std::span<const std::uint8_t> cdr);

/// header.stamp [ns since the epoch] of a serialized ROS 2 message that starts with a
/// std_msgs/Header (XCDR1 little endian, as ROS 2 writes); nullopt if it is not one.
[[nodiscard]] std::optional<std::uint64_t> ros_header_stamp(std::span<const std::uint8_t> cdr);

class Recorder {
 public:
  /// Opens the output (it exists, with its schemas, channels and start metadata, when this
  /// returns) and creates the DDS readers.
  /// @throws mcap::McapError if the output cannot be written, dds::Error on a DDS failure,
  ///   std::runtime_error on an unreadable config file.
  explicit Recorder(RecorderOptions options);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Starts the DDS and writer threads.
  void start();
  /// Stops taking, writes everything queued, the closing metadata and the summary, and closes
  /// the file. Idempotent.
  void stop();
  /// True once a write failed (the file ends at its last complete chunk; later samples are
  /// counted as lost_write).
  [[nodiscard]] bool write_failed() const noexcept { return write_failed_.load(); }
  [[nodiscard]] RecorderReport report() const;
  /// Samples taken so far on the telemetry channel.
  [[nodiscard]] std::uint64_t telemetry_taken() const;

 private:
  struct Item {
    std::uint16_t channel = 0;
    std::uint64_t log_time = 0;
    std::uint64_t publish_time = 0;
    mcap::Bytes data;
    /// channel == kMetadataItem: a metadata record to write instead of a message.
    std::string metadata_name;
    mcap::StringMap metadata;
  };
  static constexpr std::uint16_t kMetadataItem = 0xffff;
  struct Subscription;

  void take_loop();
  /// Deletes the best-effort setpoint reader while the reliable setpoint writer is matched and
  /// creates it again when that writer goes (take thread).
  void follow_setpoint_source(bool reliable_matched);
  /// Reads a reliable stream volatile once a volatile writer (an older trocard) was refused for
  /// the reader's transient-local durability, and says so (take thread).
  void follow_durability(Subscription& sub);
  /// Deletes sub's reader (take thread).
  void close_reader(Subscription& sub) noexcept;
  /// Creates sub's reader from its QoS, in its waitset slot; false (logged) if DDS refused
  /// (take thread).
  bool open_reader(Subscription& sub);
  void write_loop();
  void write_batch(std::deque<Item>& batch);
  void close_file();
  void chunk_written();
  void note_tick(Subscription& sub, std::uint64_t writer, std::span<const std::uint8_t> cdr);
  void note_telemetry_stamp(std::uint64_t writer, std::span<const std::uint8_t> cdr);
  void note_ros_stamp(Subscription& sub, std::uint64_t writer, std::span<const std::uint8_t> cdr);
  void check_ros_gaps();
  /// Decodes a DaemonInfo / WeightsDigest sample into the metadata it gives (take thread).
  void note_daemon_info(ddsi_serdata* d, std::deque<Item>& out);
  void note_weights_digest(ddsi_serdata* d, std::deque<Item>& out);
  void write_failed(const std::string& what);

  RecorderOptions options_;
  std::unique_ptr<mcap::Writer> writer_;
  struct Dds;
  std::unique_ptr<Dds> dds_;
  std::vector<std::unique_ptr<Subscription>> subs_;
  Subscription* telemetry_ = nullptr;
  Subscription* setpoint_ = nullptr;
  Subscription* setpoint_reliable_ = nullptr;
  /// The reliable telemetry's stamps not yet passed by every ROS per-tick topic (take thread).
  std::deque<std::uint64_t> telemetry_stamps_;
  std::uint64_t telemetry_stamps_writer_ = 0;
  std::atomic<std::uint64_t> daemon_infos_{0};
  std::atomic<std::uint64_t> weights_digests_{0};
  mcap::StringMap last_digest_;  ///< the last WeightsDigest's metadata (guarded by mutex_)

  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Item> queue_;
  bool stopping_ = false;
  std::atomic<bool> taking_{false};
  std::atomic<bool> write_failed_{false};
  std::string write_error_;
  std::thread take_thread_;
  std::thread write_thread_;
  bool closed_ = false;
  std::uint64_t chunks_ = 0;
  std::uint64_t bytes_ = 0;
};

}  // namespace trocar::record

#include "trocar/record/recorder.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "schemas.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/dds/topics.hpp"

namespace trocar::record {
namespace {

using std::chrono::milliseconds;

std::uint64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string read_text(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(std::string(what) + " " + path + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A reader lease long enough to match any writer's (a writer's offered lease must not exceed
/// the reader's requested one).
constexpr std::chrono::nanoseconds kAnyLease = std::chrono::hours(24);

/// Samples one dds_takecdr call takes.
constexpr std::uint32_t kTakeBatch = 256;

}  // namespace

std::optional<std::uint64_t> telemetry_tick(std::span<const std::uint8_t> cdr) {
  // Encapsulation (big-endian kind, 2 options bytes), then the body, aligned from its start.
  if (cdr.size() < 4) return std::nullopt;
  const unsigned kind = (static_cast<unsigned>(cdr[0]) << 8) | cdr[1];
  const bool xcdr2 = kind == 0x0009;  // D_CDR2_LE: DHEADER, 8-byte values aligned to 4
  if (!xcdr2 && kind != 0x0001) return std::nullopt;  // CDR_LE: no DHEADER, aligned to 8
  std::size_t pos = 4;
  const auto u32_at = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | cdr[at + static_cast<std::size_t>(i)];
    return v;
  };
  if (xcdr2) pos += 4;
  if (cdr.size() < pos + 4) return std::nullopt;
  const std::uint32_t len = u32_at(pos);
  pos += 4;
  if (len > cdr.size() - pos) return std::nullopt;
  pos += len;
  const std::size_t align = xcdr2 ? 4 : 8;
  pos = 4 + (pos - 4 + align - 1) / align * align;
  if (cdr.size() < pos + 8) return std::nullopt;
  return static_cast<std::uint64_t>(u32_at(pos)) |
         (static_cast<std::uint64_t>(u32_at(pos + 4)) << 32);
}

std::string file_fingerprint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::uint64_t h = 0xcbf29ce484222325ULL;
  std::uint64_t size = 0;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    const auto n = static_cast<std::size_t>(in.gcount());
    for (std::size_t i = 0; i < n; ++i) {
      h ^= static_cast<std::uint8_t>(buf[i]);
      h *= 0x100000001b3ULL;
    }
    size += n;
  }
  char out[64];
  std::snprintf(out, sizeof out, "fnv1a64:%016llx size:%llu", static_cast<unsigned long long>(h),
                static_cast<unsigned long long>(size));
  return out;
}

struct Recorder::Dds {
  explicit Dds(const RecorderOptions& o)
      : participant(dds::ParticipantOptions{
            static_cast<dds_domainid_t>(o.domain),
            o.dds_config.empty() ? dds::loopback_config_xml() : o.dds_config}) {}
  dds::Participant participant;
  dds::Entity waitset;
};

struct Recorder::Subscription {
  std::string topic;
  std::uint16_t channel = 0;
  dds::Entity topic_entity;
  dds::Entity reader;
  std::atomic<std::uint64_t> taken{0};
  std::atomic<std::uint64_t> written{0};
  std::atomic<std::uint64_t> lost_queue{0};
  std::atomic<std::uint64_t> lost_write{0};
  std::atomic<std::uint64_t> ticks_missing{0};
  std::uint64_t tick_writer = 0;  // take thread only
  std::uint64_t last_tick = 0;    // take thread only
  std::uint64_t tick_step = 0;    // take thread only
  std::uint32_t sequence = 0;     // writer thread only
  std::uint64_t in_chunk = 0;     // written to the open chunk (writer thread only)
};

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {
  if (options_.arm.empty() || options_.arm.size() > dds::kMaxArmIdLength) {
    throw std::runtime_error("arm '" + options_.arm + "': must have 1.." +
                             std::to_string(dds::kMaxArmIdLength) + " characters");
  }
  if (options_.domain < 0 || options_.domain > dds::kMaxDomainId) {
    throw std::runtime_error("domain " + std::to_string(options_.domain) + ": must be in [0, " +
                             std::to_string(dds::kMaxDomainId) + "]");
  }
  // Read every file the metadata needs before the output exists: a bad path fails cleanly.
  std::string config_text, plant_text;
  if (!options_.daemon_config_path.empty())
    config_text = read_text(options_.daemon_config_path, "daemon config");
  if (!options_.plant_config_path.empty())
    plant_text = read_text(options_.plant_config_path, "plant config");

  mcap::WriterOptions wo;
  wo.chunk_size = options_.chunk_bytes;
  wo.library = std::string("trocar-record ") + TROCAR_VERSION;
  writer_ = std::make_unique<mcap::Writer>(options_.output, wo);

  mcap::StringMap rec{{"recorder_version", TROCAR_VERSION},
                      {"arm_id", options_.arm},
                      {"domain_id", std::to_string(options_.domain)},
                      {"started_realtime_ns", std::to_string(realtime_ns())},
                      {"queue_capacity", std::to_string(options_.queue_capacity)}};
  writer_->add_metadata("trocar.recorder", rec);
  if (!options_.daemon_config_path.empty()) {
    writer_->add_metadata("trocar.config",
                          {{"path", options_.daemon_config_path}, {"yaml", config_text}});
  }
  if (!options_.plant_config_path.empty()) {
    writer_->add_metadata("trocar.plant",
                          {{"path", options_.plant_config_path}, {"yaml", plant_text}});
  }
  if (!options_.weights_path.empty()) {
    const std::string fp = file_fingerprint(options_.weights_path);
    writer_->add_metadata("trocar.weights.start",
                          {{"path", options_.weights_path},
                           {"fingerprint", fp.empty() ? "absent (no learned weights yet)" : fp}});
  }

  dds_ = std::make_unique<Dds>(options_);
  const auto& p = dds_->participant;
  const std::string& arm = options_.arm;
  struct Spec {
    const dds_topic_descriptor_t* desc;
    std::string topic;
    const char* type;  // the IDL's fully qualified name, as Foxglove's omgidl decoder wants it
    dds::Qos qos;
  };
  std::vector<Spec> specs;
  const auto stream = [&] {
    return std::move(dds::stream_qos(arm, std::chrono::seconds(3600)).keep_last(8192));
  };
  specs.push_back({&trocar_v1_JointTelemetry_desc, "trocar/v1/joint_telemetry_reliable",
                   "trocar::v1::JointTelemetry", std::move(stream().reliable())});
  specs.push_back({&trocar_v1_JointSetpoint_desc, "trocar/v1/joint_setpoint",
                   "trocar::v1::JointSetpoint", stream()});
  specs.push_back({&trocar_v1_ArmStatus_desc, "trocar/v1/arm_status", "trocar::v1::ArmStatus",
                   std::move(dds::arm_status_qos(arm).keep_last(256))});
  specs.push_back({&trocar_v1_CommandReply_desc, "trocar/v1/command_reply",
                   "trocar::v1::CommandReply", dds::reply_qos(arm)});
  specs.push_back({&trocar_v1_TrajectoryStatus_desc, "trocar/v1/trajectory_status",
                   "trocar::v1::TrajectoryStatus", dds::reply_qos(arm)});
  specs.push_back({&trocar_v1_StreamStatus_desc, "trocar/v1/stream_status",
                   "trocar::v1::StreamStatus", std::move(dds::stream_status_qos(arm).keep_all())});
  specs.push_back({&trocar_v1_Command_desc, "trocar/v1/command", "trocar::v1::Command",
                   dds::command_qos(arm, kAnyLease)});
  specs.push_back({&trocar_v1_JointTrajectory_desc, "trocar/v1/joint_trajectory",
                   "trocar::v1::JointTrajectory", dds::trajectory_qos(arm, kAnyLease)});
  specs.push_back({&trocar_v1_JointMove_desc, "trocar/v1/move_jp", "trocar::v1::JointMove",
                   dds::trajectory_qos(arm, kAnyLease)});
  specs.push_back({&trocar_v1_JointServo_desc, "trocar/v1/servo_jp", "trocar::v1::JointServo",
                   std::move(dds::servo_qos(arm, kAnyLease).keep_all())});
  specs.push_back({&trocar_v1_JointServo_desc, dds::kInterpolateTopic, "trocar::v1::JointServo",
                   std::move(dds::servo_qos(arm, kAnyLease).keep_all())});

  const mcap::Bytes idl(trocar_idl_text().begin(), trocar_idl_text().end());
  std::map<std::string, std::uint16_t> schema_ids;
  dds_->waitset = dds::Entity(dds_create_waitset(p.get()), "dds_create_waitset");
  for (auto& s : specs) {
    auto& id = schema_ids[s.type];
    if (id == 0) id = writer_->add_schema(s.type, "omgidl", idl);
    auto sub = std::make_unique<Subscription>();
    sub->topic = s.topic;
    sub->channel = writer_->add_channel(id, s.topic, "cdr", {{"partition", arm}});
    sub->topic_entity =
        dds::Entity(dds_create_topic(p.get(), s.desc, s.topic.c_str(), nullptr, nullptr),
                    "dds_create_topic", s.topic);
    sub->reader =
        dds::Entity(dds_create_reader(p.get(), sub->topic_entity.get(), s.qos.get(), nullptr),
                    "dds_create_reader", s.topic);
    (void)dds_set_status_mask(sub->reader.get(), DDS_DATA_AVAILABLE_STATUS);
    (void)dds_waitset_attach(dds_->waitset.get(), sub->reader.get(),
                             static_cast<dds_attach_t>(subs_.size()));
    subs_.push_back(std::move(sub));
  }
  writer_->flush_chunk();
  bytes_ = writer_->bytes_written();
}

Recorder::~Recorder() {
  try {
    stop();
  } catch (const std::exception& e) {
    spdlog::error("trocar-record: {}", e.what());
  }
}

void Recorder::start() {
  taking_ = true;
  write_thread_ = std::thread([this] { write_loop(); });
  take_thread_ = std::thread([this] { take_loop(); });
}

void Recorder::take_loop() {
  ddsi_serdata* bufs[kTakeBatch];
  dds_sample_info_t infos[kTakeBatch];
  std::deque<Item> local;
  std::uint64_t warned_at = 0;
  while (taking_.load()) {
    dds_attach_t triggered[16];
    (void)dds_waitset_wait(dds_->waitset.get(), triggered, 16, DDS_MSECS(100));
    for (auto& sub : subs_) {
      while (true) {
        const dds_return_t n = dds_takecdr(sub->reader.get(), bufs, kTakeBatch, infos, 0);
        if (n <= 0) break;
        const std::uint64_t now = realtime_ns();
        for (dds_return_t i = 0; i < n; ++i) {
          ddsi_serdata* d = bufs[i];
          if (infos[i].valid_data) {
            Item item;
            item.channel = sub->channel;
            item.log_time = now;
            item.publish_time = infos[i].source_timestamp > 0
                                    ? static_cast<std::uint64_t>(infos[i].source_timestamp)
                                    : now;
            const std::uint32_t size = ddsi_serdata_size(d);
            item.data.resize(size);
            ddsi_serdata_to_ser(d, 0, size, item.data.data());
            if (sub->channel <= 1) note_tick(*sub, infos[i].publication_handle, item.data);
            local.push_back(std::move(item));
            ++sub->taken;
          }
          ddsi_serdata_unref(d);
        }
        if (static_cast<std::uint32_t>(n) < kTakeBatch) break;
      }
    }
    if (local.empty()) continue;
    std::uint64_t dropped = 0;
    {
      std::lock_guard lock(mutex_);
      while (!local.empty()) {
        if (queue_.size() >= options_.queue_capacity) {
          ++subs_[local.front().channel]->lost_queue;
          ++dropped;
        } else {
          queue_.push_back(std::move(local.front()));
        }
        local.pop_front();
      }
    }
    ready_.notify_one();
    if (dropped > 0) {
      std::uint64_t total = 0;
      for (const auto& s : subs_) total += s->lost_queue.load();
      if (total >= warned_at * 2 || warned_at == 0) {
        spdlog::warn("trocar-record: queue full ({} samples): {} samples lost so far",
                     options_.queue_capacity, total);
        warned_at = total;
      }
    }
    // Take in batches of a few ms: one wake-up per telemetry tick would cost far more CPU than
    // the reader's history (8192 samples) needs.
    std::this_thread::sleep_for(milliseconds(5));
  }
}

void Recorder::note_tick(Subscription& sub, std::uint64_t writer,
                         std::span<const std::uint8_t> cdr) {
  // JointTelemetry and JointSetpoint both start with arm_id and tick. Ticks are counted per
  // writer: a restarted daemon is a new writer whose ticks start again.
  const std::optional<std::uint64_t> tick = telemetry_tick(cdr);
  if (!tick) return;
  if (writer != sub.tick_writer) {
    sub.tick_writer = writer;
    sub.last_tick = 0;
    sub.tick_step = 0;
  }
  if (sub.last_tick != 0 && *tick > sub.last_tick) {
    const std::uint64_t d = *tick - sub.last_tick;
    if (sub.tick_step == 0) sub.tick_step = d;  // the daemon's telemetry_decimation
    if (d > sub.tick_step) {
      const std::uint64_t missing = d / sub.tick_step - 1;
      sub.ticks_missing += missing;
      spdlog::warn(
          "trocar-record: {} ticks {}..{} never arrived ({} samples; {} in all): DDS "
          "dropped them{}",
          sub.topic, sub.last_tick + sub.tick_step, *tick - sub.tick_step, missing,
          sub.ticks_missing.load(),
          sub.channel == 0 ? " (the recorder was too slow to take them)"
                           : " (trocard publishes setpoints best-effort)");
    }
  }
  sub.last_tick = *tick;
}

void Recorder::write_batch(std::deque<Item>& batch) {
  if (options_.test_write_delay_ms > 0)
    std::this_thread::sleep_for(milliseconds(options_.test_write_delay_ms));
  for (auto& item : batch) {
    Subscription& sub = *subs_[item.channel];
    if (write_failed_.load()) {
      ++sub.lost_write;
      continue;
    }
    try {
      const std::uint64_t chunks = writer_->chunk_count();
      writer_->write(mcap::MessageHeader{item.channel, static_cast<std::uint32_t>(++sub.sequence),
                                         item.log_time, item.publish_time},
                     item.data);
      if (writer_->chunk_count() != chunks) chunk_written();
      ++sub.in_chunk;
    } catch (const mcap::McapError& e) {
      ++sub.lost_write;
      write_failed(e.what());
    }
  }
  batch.clear();
}

void Recorder::chunk_written() {
  for (auto& s : subs_) {
    s->written += s->in_chunk;
    s->in_chunk = 0;
  }
}

void Recorder::write_failed(const std::string& what) {
  // The messages of the chunk that could not be written are lost with it.
  for (auto& s : subs_) {
    s->lost_write += s->in_chunk;
    s->in_chunk = 0;
  }
  std::lock_guard lock(mutex_);
  write_error_ = what;
  write_failed_ = true;
  spdlog::error("trocar-record: {}; every later sample is counted as lost", what);
}

void Recorder::write_loop() {
  std::deque<Item> batch;
  auto last_chunk = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(options_.chunk_period_s);
  while (true) {
    bool done = false;
    {
      std::unique_lock lock(mutex_);
      ready_.wait_for(lock, milliseconds(50), [&] { return !queue_.empty() || stopping_; });
      batch.swap(queue_);
      done = stopping_ && batch.empty();
    }
    write_batch(batch);
    if (!write_failed_.load() &&
        (done || std::chrono::steady_clock::now() - last_chunk >= period)) {
      try {
        writer_->flush_chunk();
        chunk_written();
      } catch (const mcap::McapError& e) {
        write_failed(e.what());
      }
      last_chunk = std::chrono::steady_clock::now();
    }
    {
      std::lock_guard lock(mutex_);
      chunks_ = writer_->chunk_count();
      bytes_ = writer_->bytes_written();
    }
    if (done) break;
  }
}

void Recorder::stop() {
  if (closed_) return;
  closed_ = true;
  taking_ = false;
  if (take_thread_.joinable()) take_thread_.join();
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_one();
  if (write_thread_.joinable()) write_thread_.join();
  close_file();
}

void Recorder::close_file() {
  if (write_failed_.load()) {
    spdlog::error(
        "trocar-record: {} is incomplete (a write failed: {}); `trocar-record "
        "--recover` rebuilds its summary from the complete chunks",
        options_.output, write_error_);
    return;
  }
  const RecorderReport r = report();
  mcap::StringMap end{{"stopped_realtime_ns", std::to_string(realtime_ns())},
                      {"lost_total", std::to_string(r.lost)},
                      {"telemetry_ticks_missing", std::to_string(r.telemetry_ticks_missing)}};
  for (const auto& c : r.channels) {
    end[c.topic + ".taken"] = std::to_string(c.taken);
    end[c.topic + ".written"] = std::to_string(c.written);
    end[c.topic + ".lost_queue"] = std::to_string(c.lost_queue);
    end[c.topic + ".lost_write"] = std::to_string(c.lost_write);
    end[c.topic + ".ticks_missing"] = std::to_string(c.ticks_missing);
  }
  try {
    writer_->add_metadata("trocar.recorder.end", end);
    if (!options_.weights_path.empty()) {
      const std::string fp = file_fingerprint(options_.weights_path);
      writer_->add_metadata("trocar.weights.end", {{"path", options_.weights_path},
                                                   {"fingerprint", fp.empty() ? "absent" : fp}});
    }
    writer_->close();
    chunk_written();
  } catch (const mcap::McapError& e) {
    write_error_ = e.what();
    write_failed_ = true;
    spdlog::error("trocar-record: closing {}: {}", options_.output, e.what());
  }
  bytes_ = writer_->bytes_written();
  chunks_ = writer_->chunk_count();
  if (r.lost > 0) {
    spdlog::warn("trocar-record: {} samples were lost recorder-side (see trocar.recorder.end)",
                 r.lost);
  }
}

RecorderReport Recorder::report() const {
  RecorderReport r;
  for (const auto& s : subs_) {
    ChannelReport c;
    c.topic = s->topic;
    c.taken = s->taken.load();
    c.written = s->written.load();
    c.lost_queue = s->lost_queue.load();
    c.lost_write = s->lost_write.load();
    c.ticks_missing = s->ticks_missing.load();
    dds_sample_lost_status_t lost{};
    if (dds_get_sample_lost_status(s->reader.get(), &lost) == DDS_RETCODE_OK)
      c.dds_lost = lost.total_count;
    r.lost += c.lost_queue + c.lost_write;
    r.channels.push_back(std::move(c));
  }
  r.telemetry_ticks_missing = subs_.empty() ? 0 : subs_.front()->ticks_missing.load();
  r.lost += r.telemetry_ticks_missing;
  std::lock_guard lock(mutex_);
  r.write_error = write_error_;
  r.chunks = chunks_;
  r.bytes = bytes_;
  return r;
}

std::uint64_t Recorder::telemetry_taken() const {
  return subs_.empty() ? 0 : subs_.front()->taken.load();
}

}  // namespace trocar::record

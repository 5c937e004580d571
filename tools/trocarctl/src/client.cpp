#include "trocar/ctl/client.hpp"

#include <unistd.h>

#include <cmath>
#include <thread>

#include "trocar/base/clock.hpp"
#include "trocar/dds/liveliness_keeper.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/matching.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/text/printable.hpp"

namespace trocar::ctl {
namespace {

using base::clock_ns;

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

std::string no_daemon(const ClientOptions& o, const std::string& what) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", o.timeout_s);
  return "no daemon answered within " + std::string(buf) + " s (arm " + text::quoted(o.arm) +
         ", domain " + std::to_string(o.domain) + "): " + what;
}

// DDS Security refused an endpoint this identity needs (`needs`): say which
// permission is missing instead of Cyclone's bare "Not Allowed By Security" (kept at the end).
[[noreturn]] void rethrow_refused(const dds::Error& e, const ClientOptions& o, const char* needs) {
  if (e.code() != DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) throw;
  throw CtlError(kExitError, "DDS Security does not permit this identity to " + std::string(needs) +
                                 " on partition " + text::quoted(o.arm) +
                                 " (its signed permissions document has no such rule: a monitor "
                                 "identity only reads, commanding needs a console identity of "
                                 "this arm): " +
                                 text::printable(e.what()));
}

// A keep-all request reader that stayed full for kRequestMaxBlocking: the daemon is not taking.
std::string backpressure(const char* what) {
  return std::string("the daemon did not take the ") + what + " within " +
         std::to_string(
             std::chrono::duration_cast<std::chrono::milliseconds>(dds::kRequestMaxBlocking)
                 .count()) +
         " ms (its request queue is full: back-pressure); nothing was sent, retry";
}

dds::ParticipantOptions participant_options(const ClientOptions& o) {
  if (o.domain < 0 || o.domain > dds::kMaxDomainId) {
    throw CtlError(kExitUsage, "--domain: " + std::to_string(o.domain) + " must be in [0, " +
                                   std::to_string(dds::kMaxDomainId) + "]");
  }
  if (o.arm.empty() || o.arm.size() > dds::kMaxArmIdLength) {
    throw CtlError(kExitUsage, "--arm: " + text::quoted(o.arm) + " must have 1.." +
                                   std::to_string(dds::kMaxArmIdLength) + " characters");
  }
  return dds::ParticipantOptions{static_cast<dds_domainid_t>(o.domain),
                                 o.config.empty() ? dds::loopback_config_xml() : o.config};
}

}  // namespace

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::nanoseconds(static_cast<std::int64_t>(std::llround(s * 1e9)));
}
std::int64_t monotonic_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }
std::int64_t realtime_ns() noexcept { return clock_ns(CLOCK_REALTIME); }

const char* mode_name(control::ControlMode mode) noexcept {
  switch (mode) {
    case control::ControlMode::kPd:
      return "pd";
    case control::ControlMode::kAdaptive:
      return "adaptive";
    case control::ControlMode::kComputedTorque:
      return "computed_torque";
  }
  return "?";
}

Client::Client(const ClientOptions& options)
    : options_(options),
      participant_(participant_options(options)),
      arm_topic_(participant_),
      arm_reader_(participant_, arm_topic_, dds::arm_status_qos(options.arm)) {
  char host[64] = {0};
  (void)gethostname(host, sizeof host - 1);
  id_prefix_ = std::string(host).substr(0, 24) + "-" + std::to_string(getpid()) + "-";
}

Client::~Client() = default;

template <class T>
const dds::Topic<T>& Client::topic(std::unique_ptr<dds::Topic<T>>& slot) {
  if (!slot) slot = std::make_unique<dds::Topic<T>>(participant_);
  return *slot;
}

std::string Client::next_id(const char* prefix) {
  return std::string(prefix) + id_prefix_ + std::to_string(++counter_);
}

const std::optional<dds::ArmState>& Client::poll_status() {
  (void)arm_reader_.take([&](const dds::ArmStatusSample& s, const dds_sample_info_t&) {
    auto r = dds::from_sample(s);
    if (r) status_ = std::move(r.value());
  });
  return status_;
}

dds::ArmState Client::wait_status(double timeout_s) {
  auto s = wait_status_until([](const dds::ArmState&) { return true; }, timeout_s);
  if (!s) throw CtlError(kExitNoDaemon, no_daemon(options_, "no ArmStatus"));
  return *s;
}

void Client::wait_for_daemon(dds_entity_t writer, dds_entity_t reader,
                             const std::function<std::string()>& what) {
  // Matched counts are not enough: a recorder's reader matches the request writer too, and a
  // request written before the daemon's own reader is matched reaches only the recorder and is
  // never answered. Wait for one participant that both takes the requests and answers them.
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(options_.timeout_s * 1e9);
  while (!dds::request_peer_matched(writer, reader)) {
    if (monotonic_ns() > end) throw CtlError(kExitNoDaemon, what());
    sleep_ms(2);
  }
}

void Client::wait_matched_commands() {
  if (!command_writer_) {
    if (!keeper_) {
      keeper_ =
          std::make_unique<dds::LivelinessKeeper>(participant_.get(), seconds(options_.lease_s));
    }
    command_writer_ = std::make_unique<dds::Writer<dds::CommandSample>>(
        participant_, command_topic(), dds::command_qos(options_.arm, seconds(options_.lease_s)));
    reply_reader_ = std::make_unique<dds::Reader<dds::CommandReplySample>>(
        participant_, reply_topic(), dds::reply_qos(options_.arm));
  }
  wait_for_daemon(command_writer_->get(), reply_reader_->get(),
                  [&] { return no_daemon(options_, "no Command reader / CommandReply writer"); });
}

void Client::wait_matched_moves() {
  if (!move_writer_) {
    if (!keeper_) {
      keeper_ =
          std::make_unique<dds::LivelinessKeeper>(participant_.get(), seconds(options_.lease_s));
    }
    move_writer_ = std::make_unique<dds::Writer<dds::JointMoveSample>>(
        participant_, topic(move_topic_),
        dds::trajectory_qos(options_.arm, seconds(options_.lease_s)));
    if (!status_reader_) {
      status_reader_ = std::make_unique<dds::Reader<dds::TrajectoryStatusSample>>(
          participant_, status_topic(), dds::reply_qos(options_.arm));
    }
  }
  wait_for_daemon(move_writer_->get(), status_reader_->get(), [&] {
    return no_daemon(options_, "no JointMove reader / TrajectoryStatus writer");
  });
}

void Client::wait_matched_trajectories() {
  if (!trajectory_writer_) {
    if (!keeper_) {
      keeper_ =
          std::make_unique<dds::LivelinessKeeper>(participant_.get(), seconds(options_.lease_s));
    }
    trajectory_writer_ = std::make_unique<dds::Writer<dds::JointTrajectorySample>>(
        participant_, trajectory_topic(),
        dds::trajectory_qos(options_.arm, seconds(options_.lease_s)));
    if (!status_reader_) {
      status_reader_ = std::make_unique<dds::Reader<dds::TrajectoryStatusSample>>(
          participant_, status_topic(), dds::reply_qos(options_.arm));
    }
  }
  wait_for_daemon(trajectory_writer_->get(), status_reader_->get(), [&] {
    return no_daemon(options_, "no JointTrajectory reader / TrajectoryStatus writer");
  });
}

dds::Reply Client::command(dds::CommandKind kind, control::ControlMode mode) {
  try {
    wait_matched_commands();
  } catch (const dds::Error& e) {
    rethrow_refused(e, options_,
                    "publish trocar/v1/command and subscribe to trocar/v1/command_reply");
  }
  dds::CommandRequest req;
  req.request_id = next_id("cmd-");
  req.kind = kind;
  req.mode = mode;
  dds::Sample<dds::CommandSample> sample;
  dds::to_sample(options_.arm, req, *sample);
  const dds_return_t rc = command_writer_->write(*sample);
  if (rc == DDS_RETCODE_TIMEOUT) throw CtlError(kExitNoDaemon, backpressure("command"));
  if (rc < 0)
    throw CtlError(kExitError, std::string("writing the command: ") + dds::retcode_text(rc));
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(options_.timeout_s * 1e9);
  std::optional<dds::Reply> reply;
  while (!reply) {
    (void)reply_reader_->take([&](const dds::CommandReplySample& s, const dds_sample_info_t&) {
      auto r = dds::from_sample(s);
      if (r && r.value().id == req.request_id) reply = std::move(r.value());
    });
    if (reply) break;
    if (monotonic_ns() > end) {
      throw CtlError(kExitNoDaemon,
                     no_daemon(options_, std::string("no reply to ") + dds::to_string(kind)));
    }
    sleep_ms(1);
  }
  return *reply;
}

std::string Client::send(const trajectory::JointTrajectory& trajectory, std::string id) {
  try {
    wait_matched_trajectories();
  } catch (const dds::Error& e) {
    rethrow_refused(e, options_,
                    "publish trocar/v1/joint_trajectory and subscribe to "
                    "trocar/v1/trajectory_status");
  }
  dds::TrajectoryRequest req;
  req.trajectory_id = id.empty() ? next_id("traj-") : std::move(id);
  req.trajectory = trajectory;
  dds::Sample<dds::JointTrajectorySample> sample;
  try {
    dds::to_sample(options_.arm, req, *sample);
  } catch (const std::invalid_argument& e) {
    throw CtlError(kExitUsage, std::string("trajectory: ") + e.what());
  }
  last_write_ns_ = realtime_ns();
  const dds_return_t rc = trajectory_writer_->write(*sample);
  if (rc == DDS_RETCODE_TIMEOUT) throw CtlError(kExitNoDaemon, backpressure("trajectory"));
  if (rc < 0) {
    throw CtlError(kExitError, std::string("writing the trajectory: ") + dds::retcode_text(rc));
  }
  return req.trajectory_id;
}

std::optional<dds::Reply> Client::next_status(const std::string& id, double timeout_s) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    for (auto it = status_backlog_.begin(); it != status_backlog_.end(); ++it) {
      if (it->id == id) {
        dds::Reply r = std::move(*it);
        status_backlog_.erase(it);
        return r;
      }
    }
    (void)status_reader_->take(
        [&](const dds::TrajectoryStatusSample& s, const dds_sample_info_t&) {
          auto r = dds::from_sample(s);
          if (r) status_backlog_.push_back(std::move(r.value()));
        },
        256);
    bool have = false;
    for (const auto& r : status_backlog_) have = have || r.id == id;
    if (have) continue;
    if (monotonic_ns() > end) return std::nullopt;
    sleep_ms(1);
  }
}

std::string Client::send_move(const std::vector<std::string>& names,
                              const std::vector<double>& positions) {
  if (names.size() != positions.size() || names.empty() || names.size() > dds::kMaxJoints) {
    throw CtlError(kExitUsage, "move: " + std::to_string(names.size()) + " joints and " +
                                   std::to_string(positions.size()) + " positions (1.." +
                                   std::to_string(dds::kMaxJoints) + " of each)");
  }
  try {
    wait_matched_moves();
  } catch (const dds::Error& e) {
    rethrow_refused(e, options_,
                    "publish trocar/v1/move_jp and subscribe to trocar/v1/trajectory_status");
  }
  const std::string id = next_id("move-");
  dds::Sample<dds::JointMoveSample> sample;
  if (!dds::set_string(sample->arm_id, options_.arm) || !dds::set_string(sample->move_id, id)) {
    throw CtlError(kExitUsage, "move: arm id or move id too long");
  }
  dds::resize_sequence(sample->name, static_cast<std::uint32_t>(names.size()));
  for (std::size_t j = 0; j < names.size(); ++j) {
    if (names[j].empty() || !dds::set_string(sample->name._buffer[j], names[j])) {
      throw CtlError(kExitUsage, "move: joint name " + text::quoted(names[j]) +
                                     " is empty or longer than " +
                                     std::to_string(dds::kMaxNameLength));
    }
  }
  dds::assign_sequence(sample->position, positions);
  last_write_ns_ = realtime_ns();
  const dds_return_t rc = move_writer_->write(*sample);
  if (rc == DDS_RETCODE_TIMEOUT) throw CtlError(kExitNoDaemon, backpressure("move"));
  if (rc < 0) throw CtlError(kExitError, std::string("writing the move: ") + dds::retcode_text(rc));
  return id;
}

std::optional<SetpointInfo> Client::latest_setpoint(double timeout_s) {
  if (!setpoint_reader_) {
    dds::Qos q = dds::stream_qos(options_.arm, seconds(options_.telemetry_deadline_s));
    q.keep_last(64);
    setpoint_reader_ = std::make_unique<dds::Reader<dds::JointSetpointSample>>(
        participant_, topic(setpoint_topic_), q);
  }
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    std::optional<SetpointInfo> latest;
    (void)setpoint_reader_->take(
        [&](const dds::JointSetpointSample& s, const dds_sample_info_t&) {
          if (latest && s.tick < latest->tick) return;
          if (s.position._length != s.name._length || s.velocity._length != s.name._length) return;
          SetpointInfo p;
          p.tick = s.tick;
          p.stamp_ns = dds::to_ns(s.stamp);
          for (std::uint32_t j = 0; j < s.name._length; ++j) {
            p.names.emplace_back(s.name._buffer[j]);
            p.position.push_back(s.position._buffer[j]);
            p.velocity.push_back(s.velocity._buffer[j]);
          }
          latest = std::move(p);
        },
        64);
    if (latest) return latest;
    if (monotonic_ns() > end) return std::nullopt;
    sleep_ms(1);
  }
}

dds::Writer<dds::JointServoSample>& Client::servo_writer(bool interpolate) {
  if (!servo_writer_ || servo_interpolate_ != interpolate) {
    servo_writer_.reset();
    try {
      servo_topic_ = std::make_unique<dds::Topic<dds::JointServoSample>>(
          participant_, interpolate ? std::string(dds::kInterpolateTopic) : std::string());
      servo_writer_ = std::make_unique<dds::Writer<dds::JointServoSample>>(
          participant_, *servo_topic_, dds::servo_qos(options_.arm, seconds(options_.lease_s)));
    } catch (const dds::Error& e) {
      rethrow_refused(
          e, options_,
          interpolate ? "publish trocar/v1/interpolate_jp" : "publish trocar/v1/servo_jp");
    }
    servo_interpolate_ = interpolate;
    if (!keeper_) {
      keeper_ =
          std::make_unique<dds::LivelinessKeeper>(participant_.get(), seconds(options_.lease_s));
    }
  }
  // The daemon reads the stream and reports on stream_status: the first samples must not go to a
  // recorder's reader alone.
  wait_for_daemon(servo_writer_->get(), stream_status().get(), [&] {
    return no_daemon(options_, std::string("no reader of ") +
                                   (interpolate ? dds::kInterpolateTopic
                                                : dds::TopicTraits<dds::JointServoSample>::kName) +
                                   " that reports on trocar/v1/stream_status (does this trocard "
                                   "take streams?)");
  });
  return *servo_writer_;
}

dds::Reader<dds::StreamStatusSample>& Client::stream_status() {
  if (!stream_status_reader_) {
    stream_status_reader_ = std::make_unique<dds::Reader<dds::StreamStatusSample>>(
        participant_, topic(stream_status_topic_), dds::stream_status_qos(options_.arm));
  }
  return *stream_status_reader_;
}

dds::Reader<dds::JointTelemetrySample>& Client::telemetry(bool reliable) {
  if (!telemetry_reader_ || telemetry_reliable_ != reliable) {
    telemetry_reader_.reset();
    telemetry_topic_ = std::make_unique<dds::Topic<dds::JointTelemetrySample>>(
        participant_, reliable ? "trocar/v1/joint_telemetry_reliable" : "");
    dds::Qos q = dds::stream_qos(options_.arm, seconds(options_.telemetry_deadline_s));
    if (reliable) q.reliable();
    // A deep reader history: the recorder takes every few ms, the daemon writes every 1 ms.
    q.keep_last(8192);
    telemetry_reader_ = std::make_unique<dds::Reader<dds::JointTelemetrySample>>(
        participant_, *telemetry_topic_, q);
    telemetry_reader_->set_status_mask(DDS_REQUESTED_DEADLINE_MISSED_STATUS |
                                       DDS_DATA_AVAILABLE_STATUS);
    telemetry_reliable_ = reliable;
  }
  return *telemetry_reader_;
}

}  // namespace trocar::ctl

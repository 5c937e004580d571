#include "ros2_bench.hpp"

#include <dds/dds.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>

#include "ros2.h"
#include "trocar/ctl/hand.hpp"
#include "trocar/ctl/recorder.hpp"
#include "trocar/ctl/teleop.hpp"
#include "trocar/dds/entity.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"

namespace trocar::ctl {
namespace {

// ROS 2's default QoS as rmw_cyclonedds sets it (reliable, keep-last 10, volatile), XCDR1, in
// the default partition: what a ROS 2 node's endpoints offer and request.
dds_qos_t* ros_default_qos(std::int32_t depth = 10) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(q, 1, &xcdr1);
  return q;
}

struct Endpoint {
  dds::Entity topic, entity;
};

Endpoint ros_endpoint(const dds::Participant& p, const std::string& name, bool writer,
                      std::int32_t depth = 10) {
  dds_qos_t* q = ros_default_qos(depth);
  Endpoint e;
  e.topic = dds::Entity(dds_create_topic(p.get(), &sensor_msgs_msg_dds__JointState__desc,
                                         name.c_str(), nullptr, nullptr),
                        "dds_create_topic", name);
  const dds_entity_t h = writer ? dds_create_writer(p.get(), e.topic.get(), q, nullptr)
                                : dds_create_reader(p.get(), e.topic.get(), q, nullptr);
  dds_delete_qos(q);
  e.entity = dds::Entity(h, writer ? "dds_create_writer" : "dds_create_reader", name);
  return e;
}

bool wait_matched(dds_entity_t e, bool writer, double timeout_s) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (monotonic_ns() < end) {
    std::uint32_t n = 0;
    if (writer) {
      dds_publication_matched_status_t s{};
      (void)dds_get_publication_matched_status(e, &s);
      n = s.current_count;
    } else {
      dds_subscription_matched_status_t s{};
      (void)dds_get_subscription_matched_status(e, &s);
      n = s.current_count;
    }
    if (n > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

struct Latency {
  std::vector<double> us;
  std::size_t written = 0, unused = 0;
};

// The ROS servo stream: the synthetic hand (as --teleop's) from the setpoint, 1 kHz, stamps 0
// ("now" at receipt, as ros2 topic pub sends). The daemon numbers a ROS node's samples 1, 2, …
// in receipt order, so the k-th write is followed by the ticks whose stream_sequence_number is k.
Latency ros_servo(Client& c, const dds::Participant& p, const std::string& ns, double stream_s) {
  Endpoint w = ros_endpoint(p, "rt" + ns + "/servo_jp", true);
  if (!wait_matched(w.entity.get(), true, 20.0)) {
    throw CtlError(kExitNoDaemon, "rt" + ns + "/servo_jp: no reader (is the ros2 profile on?)");
  }
  Recorder rec(c, true);
  for (int i = 0; i < 500 && rec.poll() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (rec.rows().empty()) throw CtlError(kExitNoDaemon, "no reliable telemetry");
  const std::vector<std::string> joints = rec.joints();
  const std::vector<double> origin = rec.rows().back().desired;
  rec.clear();
  SyntheticHand hand(HandConfig{}, origin);
  const std::size_t n = joints.size();
  std::vector<double> pos(n), vel(n);
  std::vector<char*> names(n);
  for (std::size_t j = 0; j < n; ++j) names[j] = const_cast<char*>(joints[j].c_str());
  sensor_msgs_msg_dds__JointState_ s{};
  s.header.frame_id = const_cast<char*>("");
  s.name = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), names.data(), false};
  s.position = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), pos.data(), false};
  s.velocity = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), vel.data(), false};
  std::vector<std::int64_t> written;
  const auto samples = static_cast<std::size_t>(stream_s * 1000.0);
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < samples; ++k) {
    std::this_thread::sleep_until(start + std::chrono::microseconds(1000 * k));
    hand.sample(static_cast<double>(k) * 1e-3, pos, vel);
    if (dds_write(w.entity.get(), &s) != DDS_RETCODE_OK) {
      throw CtlError(kExitError, "rt" + ns + "/servo_jp: write failed");
    }
    written.push_back(realtime_ns());
    if (k % 16 == 0) rec.poll();
  }
  const std::int64_t end = monotonic_ns() + 300'000'000;
  while (monotonic_ns() < end) {
    rec.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::map<std::uint64_t, std::int64_t> first_tick;  // sequence → first tick's stamp
  for (const TelemetryRow& r : rec.rows()) {
    if (r.stream_sequence_number != 0) first_tick.emplace(r.stream_sequence_number, r.stamp_ns);
  }
  Latency l;
  l.written = written.size();
  for (std::size_t k = 0; k < written.size(); ++k) {
    const auto it = first_tick.find(k + 1);
    if (it == first_tick.end()) {
      ++l.unused;
      continue;
    }
    l.us.push_back(static_cast<double>(it->second - written[k]) / 1e3);
  }
  return l;
}

struct Loss {
  std::uint64_t received = 0, expected = 0, lost = 0, duplicates = 0;
  // Against the ticks the daemon ran in the same span (its reliable native telemetry): periods
  // the loop skipped after an overrun were never published, so they are not lost.
  std::uint64_t daemon_ticks = 0, lost_of_daemon_ticks = 0;
};

// The daemon's ticks (their stamps, from the reliable native telemetry) within the span of
// `stamps` that `stamps` lacks.
void against_daemon(Loss& l, const std::vector<std::int64_t>& stamps,
                    const std::vector<TelemetryRow>& native) {
  if (stamps.empty()) return;
  const auto [lo, hi] = std::minmax_element(stamps.begin(), stamps.end());
  std::vector<std::int64_t> sorted(stamps);
  std::sort(sorted.begin(), sorted.end());
  for (const TelemetryRow& r : native) {
    if (r.stamp_ns < *lo || r.stamp_ns > *hi) continue;
    ++l.daemon_ticks;
    if (!std::binary_search(sorted.begin(), sorted.end(), r.stamp_ns)) ++l.lost_of_daemon_ticks;
  }
}

// Takes every JointState the reader holds; appends each header.stamp.
void take_stamps(dds_entity_t reader, std::vector<std::int64_t>& stamps) {
  void* buf[64] = {};
  dds_sample_info_t info[64];
  for (;;) {
    std::fill(std::begin(buf), std::end(buf), nullptr);
    const dds_return_t n = dds_take(reader, buf, info, 64, 64);
    if (n <= 0) return;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      const auto* js = static_cast<const sensor_msgs_msg_dds__JointState_*>(buf[i]);
      stamps.push_back(static_cast<std::int64_t>(js->header.stamp.sec) * 1'000'000'000 +
                       js->header.stamp.nanosec);
    }
    (void)dds_return_loan(reader, buf, n);
    if (n < 64) return;
  }
}

// Each tick's header.stamp is that tick's time, so the ticks between the first and the last
// received say what was expected.
Loss loss_of(std::vector<std::int64_t> stamps, std::int64_t period_ns) {
  Loss l;
  if (stamps.empty()) return l;
  std::sort(stamps.begin(), stamps.end());
  const auto first = stamps.front();
  std::int64_t last_index = -1;
  for (const std::int64_t s : stamps) {
    const auto k = static_cast<std::int64_t>(
        std::llround(static_cast<double>(s - first) / static_cast<double>(period_ns)));
    if (k == last_index) {
      ++l.duplicates;
      continue;
    }
    last_index = k;
    ++l.received;
  }
  l.expected = static_cast<std::uint64_t>(last_index + 1);
  l.lost = l.expected - l.received;
  return l;
}

struct Losses {
  Loss ros_default, deep;
  double seconds = 0;
};

// measured_js on two reliable readers side by side over the window: ROS 2's default (keep-last
// 10: what a ROS node sees, a reader descheduled for 10 ms overwrites its own history) and a
// deep one (keep-last kReliableTelemetryDepth's 2000: what the wire delivered).
Losses measured_js_loss(Client& c, const dds::Participant& p, const std::string& ns,
                        double window_s, std::int64_t period_ns) {
  Recorder native(c, true);  // the daemon's ticks (trocard runs with --dds-reliable-telemetry)
  const std::string name = "rt" + ns + "/measured_js";
  Endpoint r = ros_endpoint(p, name, false);
  Endpoint deep = ros_endpoint(p, name, false, 2000);
  if (!wait_matched(r.entity.get(), false, 20.0) || !wait_matched(deep.entity.get(), false, 20.0)) {
    throw CtlError(kExitNoDaemon, name + ": no writer");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // past discovery's first burst
  std::vector<std::int64_t> a, b;
  take_stamps(r.entity.get(), a);
  take_stamps(deep.entity.get(), b);
  a.clear();
  b.clear();
  (void)native.poll();
  native.clear();
  const std::int64_t t0 = monotonic_ns();
  const std::int64_t end = t0 + static_cast<std::int64_t>(window_s * 1e9);
  while (monotonic_ns() < end) {
    take_stamps(r.entity.get(), a);
    take_stamps(deep.entity.get(), b);
    (void)native.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // The native rows of the window's last samples may still be on their way.
  for (int k = 0; k < 50; ++k) {
    (void)native.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  Losses l;
  l.seconds = static_cast<double>(monotonic_ns() - t0) / 1e9;
  l.ros_default = loss_of(a, period_ns);
  l.deep = loss_of(b, period_ns);
  against_daemon(l.ros_default, a, native.rows());
  against_daemon(l.deep, b, native.rows());
  return l;
}

}  // namespace

void run_ros2_bench(Client& c, const Ros2BenchOptions& o) {
  const dds::ArmState s = c.wait_status(10.0);
  const std::int64_t period_ns = s.period_ns > 0 ? s.period_ns : 1'000'000;
  const std::string ns = "/" + o.arm;  // the default namespace of an arm id of [A-Za-z0-9_]

  // 1. Native servo_jp at 1 kHz (as --teleop's row).
  ServoOptions so;
  so.kind = StreamKind::kServo;
  so.schedule.rate_hz = 1000;
  so.schedule.duration_s = o.stream_s;
  so.console_id = "bench-console";
  const ServoResult native =
      run_servo(c, so, [](const std::vector<std::string>&, const std::vector<double>& origin) {
        return std::make_unique<SyntheticHand>(HandConfig{}, origin);
      });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the hold settles

  // 2. The same hand on the ROS profile's servo_jp.
  dds::ParticipantOptions po;
  po.domain_id = static_cast<dds_domainid_t>(o.domain);
  po.config = o.config.empty() ? dds::loopback_config_xml() : o.config;
  const dds::Participant p(po);
  const Latency ros = ros_servo(c, p, ns, o.stream_s);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  // 3. measured_js over the window.
  const Losses loss = measured_js_loss(c, p, ns, o.window_s, period_ns);

  std::printf(
      "## trocar-dds-bench --ros2 (domain %d, loopback config; synthetic hand, seed 1, 1 kHz, "
      "%.0f s per stream)\n\n"
      "| servo stream | sent | write → first tick median | p99 | max | no tick followed |\n"
      "|---|---|---|---|---|---|\n",
      o.domain, o.stream_s);
  const auto& nl = native.analysis.latency_us;
  std::printf(
      "| native trocar/v1/servo_jp (JointServo) | %zu | %.0f us | %.0f us | %.0f us | %zu |\n",
      native.written, quantile(nl, 0.5), quantile(nl, 0.99), quantile(nl, 1.0),
      native.analysis.unused);
  std::printf(
      "| ROS 2 rt%s/servo_jp (sensor_msgs/JointState) | %zu | %.0f us | %.0f us | %.0f us | %zu "
      "|\n",
      ns.c_str(), ros.written, quantile(ros.us, 0.5), quantile(ros.us, 0.99), quantile(ros.us, 1.0),
      ros.unused);
  std::printf(
      "\n| rt%s/measured_js at 1 kHz, %.1f s | received | rate | periods in span | daemon ticks "
      "in span | lost of the daemon's ticks | duplicates |\n"
      "|---|---|---|---|---|---|---|\n",
      ns.c_str(), loss.seconds);
  for (auto [what, l] :
       {std::pair{"reliable keep-last 10 reader (ROS 2 default)", loss.ros_default},
        std::pair{"reliable keep-last 2000 reader", loss.deep}}) {
    std::printf("| %s | %llu | %.1f Hz | %llu | %llu | %llu | %llu |\n", what,
                static_cast<unsigned long long>(l.received),
                loss.seconds > 0 ? static_cast<double>(l.received) / loss.seconds : 0.0,
                static_cast<unsigned long long>(l.expected),
                static_cast<unsigned long long>(l.daemon_ticks),
                static_cast<unsigned long long>(l.lost_of_daemon_ticks),
                static_cast<unsigned long long>(l.duplicates));
  }
  std::fflush(stdout);
}

}  // namespace trocar::ctl

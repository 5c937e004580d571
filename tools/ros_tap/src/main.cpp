// trocar-ros-tap: raw ROS 2 samples to and from the wire.
//
//   trocar-ros-tap capture --topic rt/arm0/measured_js --type sensor_msgs/msg/JointState --out F
//   trocar-ros-tap write   --topic rt/arm0/servo_jp    --type sensor_msgs/msg/JointState --in F
//   trocar-ros-tap types
//
// capture writes every sample it receives as "<source timestamp ns> <hex>" (the sample file,
// trocar/ros_tap/sample_file.hpp); write sends each sample of a file unchanged, spaced as its
// stamps say, then waits until the readers acknowledged them. ROS 2's default QoS (reliable,
// keep-last 10, volatile) in the default partition; the project's loopback config unless
// --dds-config names another.
//
// Exit codes: 0 success; 1 a DDS error; 2 usage error (options or input files); 3 timeout (no
// reader or writer matched, or fewer samples captured than --count asked for).
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include "trocar/dds/domain.hpp"
#include "trocar/dds/entity.hpp"
#include "trocar/dds/loopback_config.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/ros_tap/raw_endpoints.hpp"
#include "trocar/ros_tap/ros_types.hpp"
#include "trocar/ros_tap/sample_file.hpp"

namespace {

using namespace trocar;
using namespace trocar::ros_tap;
using namespace std::chrono_literals;

constexpr int kExitOk = 0;
constexpr int kExitError = 1;
constexpr int kExitUsage = 2;
constexpr int kExitTimeout = 3;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
class TimeoutError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Common {
  int domain = 0;
  std::string dds_config;
  std::string topic;
  std::string type;
  EndpointQos qos;
};

// "0.3", "10": seconds as the user wrote them.
std::string secs(double s) {
  std::ostringstream o;
  o << s;
  return o.str();
}

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::nanoseconds(static_cast<std::int64_t>(s * 1e9));
}

const RosType& resolve_type(const std::string& name) {
  const RosType* t = find_ros_type(name);
  if (t == nullptr) {
    throw UsageError("--type: \"" + name +
                     "\" is not a type of the tap (one of: " + ros_type_names() + ")");
  }
  return *t;
}

void check_topic(const std::string& topic) {
  if (topic.empty())
    throw UsageError("--topic: empty (a DDS topic name, e.g. rt/arm0/measured_js)");
  for (const char c : topic) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7f) {
      throw UsageError("--topic: \"" + topic + "\" holds a space or non-printable character");
    }
  }
}

dds::Participant join(const Common& c) {
  dds::ParticipantOptions o;
  o.domain_id = static_cast<dds_domainid_t>(c.domain);
  o.config = c.dds_config.empty() ? dds::loopback_config_xml() : c.dds_config;
  return dds::Participant(o);
}

int capture(const Common& c, const std::string& out_path, std::uint64_t count, double duration_s,
            double first_s) {
  const RosType& type = resolve_type(c.type);
  check_topic(c.topic);
  std::ofstream out(out_path, std::ios::trunc);
  if (!out) throw UsageError("--out: \"" + out_path + "\" cannot be written");
  out << "# trocar-ros-tap capture: topic " << c.topic << ", type " << type.ros_name << " ("
      << type.descriptor->m_typename << "), domain " << c.domain << "\n";
  dds::Participant p = join(c);
  RawReader reader(p, c.topic, type, c.qos);
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + seconds(duration_s);
  const auto first_by = start + seconds(first_s);
  std::uint64_t n = 0;
  while (!g_stop && std::chrono::steady_clock::now() < end && (count == 0 || n < count)) {
    for (const RawSample& s : reader.take(20ms)) {
      if (count != 0 && n >= count) break;
      out << format_sample(s) << "\n";
      ++n;
    }
    if (n == 0 && std::chrono::steady_clock::now() > first_by) {
      throw TimeoutError("no sample on " + c.topic + " within --first-s " + secs(first_s) + " s (" +
                         std::to_string(reader.matched()) + " writers matched)");
    }
  }
  out.flush();
  if (!out) throw std::runtime_error("--out: writing \"" + out_path + "\" failed");
  std::printf("captured %llu samples of %s on %s into %s\n", static_cast<unsigned long long>(n),
              std::string(type.ros_name).c_str(), c.topic.c_str(), out_path.c_str());
  if (count != 0 && n < count && !g_stop) {
    throw TimeoutError("captured " + std::to_string(n) + " of --count " + std::to_string(count) +
                       " samples within --duration-s " + secs(duration_s) + " s");
  }
  return kExitOk;
}

std::int64_t realtime_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int write(const Common& c, const std::string& in_path, std::uint32_t readers, double match_s,
          double ack_s, std::int64_t start_realtime_ns) {
  const RosType& type = resolve_type(c.type);
  check_topic(c.topic);
  std::vector<RawSample> samples;
  try {
    samples = read_sample_file(in_path);
    check_write_schedule(samples, in_path);
  } catch (const SampleFileError& e) {
    throw UsageError(std::string("--in: ") + e.what());
  }
  if (samples.empty()) throw UsageError("--in: \"" + in_path + "\" holds no sample");
  dds::Participant p = join(c);
  RawWriter writer(p, c.topic, type, c.qos);
  if (!writer.wait_matched(readers, seconds(match_s))) {
    throw TimeoutError(std::to_string(writer.matched()) + " of --readers " +
                       std::to_string(readers) + " readers of " + c.topic + " matched within " +
                       "--match-s " + secs(match_s) + " s");
  }
  auto start = std::chrono::steady_clock::now();
  if (start_realtime_ns != 0) {
    // Samples whose header stamps were made for a send time (a stream the daemon judges by its
    // stamps) must leave then: a late start would make every one of them stale.
    const std::int64_t wait_ns = start_realtime_ns - realtime_now_ns();
    if (wait_ns < 0) {
      throw TimeoutError("--start-realtime-ns " + std::to_string(start_realtime_ns) + " passed " +
                         std::to_string(-wait_ns / 1'000'000) + " ms before the readers matched");
    }
    start += std::chrono::nanoseconds(wait_ns);
  }
  const std::int64_t t0 = samples.front().stamp_ns;
  std::size_t written = 0;
  for (const RawSample& s : samples) {
    if (g_stop) break;
    std::this_thread::sleep_until(start + std::chrono::nanoseconds(s.stamp_ns - t0));
    writer.write(s.bytes);
    ++written;
  }
  const bool acked = writer.wait_acknowledged(seconds(ack_s));
  std::printf("wrote %zu samples of %s to %s (%u readers matched)\n", written,
              std::string(type.ros_name).c_str(), c.topic.c_str(), writer.matched());
  if (!acked) {
    throw TimeoutError("the readers of " + c.topic + " did not acknowledge every sample within " +
                       "--ack-s " + secs(ack_s) + " s");
  }
  return kExitOk;
}

void add_common(CLI::App* cmd, Common& c) {
  cmd->add_option("--topic", c.topic, "DDS topic name (ROS 2: rt/<namespace>/<name>)")->required();
  cmd->add_option("--type", c.type, "ROS 2 type, e.g. sensor_msgs/msg/JointState (see: types)")
      ->required();
  cmd->add_option("--domain", c.domain, "DDS domain id")
      ->capture_default_str()
      ->check(CLI::Range(0, dds::kMaxDomainId));
  cmd->add_option("--dds-config", c.dds_config,
                  "Cyclone DDS config file or URI (default: the built-in loopback config)");
  cmd->add_flag("--transient-local", c.qos.transient_local,
                "transient-local durability (what ROS 2 calls latched) instead of volatile");
  cmd->add_option("--partition", c.qos.partition,
                  "DDS partition (default: the default partition, where ROS 2 nodes are)");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "trocar-ros-tap: serialized ROS 2 samples to and from the wire (exit 0 ok, 1 DDS error, 2 "
      "usage, 3 timeout)"};
  app.require_subcommand(1);

  Common cap_c;
  std::string out_path;
  std::uint64_t count = 0;
  double duration_s = 10.0, first_s = 10.0;
  auto* cap = app.add_subcommand("capture", "write every sample received to a sample file");
  add_common(cap, cap_c);
  cap_c.qos.depth = 1000;
  cap->add_option("--out", out_path, "sample file to write")->required();
  cap->add_option("--count", count, "stop after this many samples (0: no limit)")
      ->capture_default_str();
  cap->add_option("--duration-s", duration_s, "stop after this long [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 86400.0));
  cap->add_option("--first-s", first_s, "fail when no sample came within this long [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 86400.0));
  cap->add_option("--depth", cap_c.qos.depth,
                  "the reader's keep-last depth (deep: a 1 kHz topic while the tap is descheduled)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));

  Common wr_c;
  std::string in_path;
  std::uint32_t readers = 1;
  double match_s = 10.0, ack_s = 5.0;
  auto* wr = app.add_subcommand("write", "write each sample of a sample file unchanged");
  add_common(wr, wr_c);
  wr->add_option("--in", in_path, "sample file to send")->required();
  wr->add_option("--readers", readers, "readers to wait for before the first write")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  wr->add_option("--match-s", match_s, "how long to wait for them [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 3600.0));
  wr->add_option("--ack-s", ack_s, "how long to wait for the acknowledgements at the end [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  std::int64_t start_realtime_ns = 0;
  wr->add_option("--start-realtime-ns", start_realtime_ns,
                 "send the first sample at this CLOCK_REALTIME instant [ns since the epoch] (0: "
                 "as soon as the readers matched)")
      ->check(CLI::Range(std::int64_t{0}, std::numeric_limits<std::int64_t>::max()));
  wr->add_option("--depth", wr_c.qos.depth, "the writer's keep-last depth")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));

  auto* types = app.add_subcommand("types", "list the ROS 2 types the tap knows");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    if (types->parsed()) {
      for (const RosType& t : ros_types()) {
        std::printf("%s\t%s\n", std::string(t.ros_name).c_str(), t.descriptor->m_typename);
      }
      return kExitOk;
    }
    if (cap->parsed()) return capture(cap_c, out_path, count, duration_s, first_s);
    return write(wr_c, in_path, readers, match_s, ack_s, start_realtime_ns);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "trocar-ros-tap: %s\n", e.what());
    return kExitUsage;
  } catch (const TimeoutError& e) {
    std::fprintf(stderr, "trocar-ros-tap: %s\n", e.what());
    return kExitTimeout;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-ros-tap: %s\n", e.what());
    return kExitError;
  }
}

#pragma once
// Shared fixtures of the stream tests: two joints, ±1 rad, 2 rad/s, 20 rad/s², a 1 ms loop.

#include <string>
#include <vector>

#include "trocar/stream/gate.hpp"
#include "trocar/trajectory/limits.hpp"

namespace trocar::stream::test {

inline constexpr double kPeriod = 0.001;
inline constexpr std::int64_t kPeriodNs = 1'000'000;

inline trajectory::TrajectoryLimits two_joint_limits() {
  trajectory::TrajectoryLimits limits;
  for (const char* name : {"a", "b"}) {
    trajectory::JointLimits j;
    j.name = name;
    j.min_position = -1.0;
    j.max_position = 1.0;
    j.max_velocity = 2.0;
    j.max_acceleration = 20.0;
    limits.joints.push_back(j);
  }
  return limits;
}

/// A sample of console `console` at monotonic `t_ns` (received at once).
inline StreamInput input(const std::string& console, std::uint64_t seq, std::int64_t t_ns,
                         std::vector<double> p, StreamKind kind = StreamKind::kServo) {
  StreamInput in;
  in.console_id = console;
  in.kind = kind;
  in.sequence = seq;
  in.stamp_ns = t_ns;
  in.received_ns = t_ns;
  in.names = {"a", "b"};
  in.position = std::move(p);
  return in;
}

}  // namespace trocar::stream::test

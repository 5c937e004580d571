#include "trocar/scenario/paper_run.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "trocar/base/clock.hpp"

namespace trocar::scenario {
namespace {

using base::monotonic_ns;

// The paper's Table 2 (RMSE, rad) for a reference shape.
double paper_pd(const std::string& shape) { return shape == "square" ? 0.3349 : 0.2458; }
double paper_adaptive(const std::string& shape) { return shape == "square" ? 0.00291 : 0.002101; }

}  // namespace

trajectory::JointTrajectory make_trajectory(const PaperRunSpec& spec, double control_period_s) {
  trajectory::JointTrajectory t;
  t.joint_names = spec.joints;
  const double duration = spec.periods * spec.reference.period;
  const auto decimate = static_cast<long>(std::lround(spec.point_spacing_s / control_period_s));
  const long steps = std::lround(duration / control_period_s);
  std::vector<reference::Reference> refs;
  for (std::size_t i = 0; i < spec.joints.size(); ++i) {
    reference::ReferenceConfig rc = spec.reference;
    rc.duration = duration;
    rc.phase += 0.25 * static_cast<double>(i);  // joint 11 lags by a quarter period
    refs.emplace_back(rc, control_period_s);
  }
  for (long k = 0; k <= steps; ++k) {
    trajectory::TrajectoryPoint p;
    for (auto& r : refs) {
      const reference::ReferenceSample s = r.next();
      p.positions.push_back(s.position);
      p.velocities.push_back(s.velocity);
      p.accelerations.push_back(s.acceleration);
    }
    if (k % decimate != 0) continue;
    p.time_from_start = spec.approach_s + static_cast<double>(k) * control_period_s;
    t.points.push_back(std::move(p));
  }
  return t;
}

PaperRunClient::PaperRunClient(std::vector<PaperRunSpec> runs, double timeout_s)
    : runs_(std::move(runs)), timeout_s_(timeout_s) {}

void PaperRunClient::on_start(runtime::ControlLoop& loop) {
  enable_sequence_ = loop.send_command(safety::Command::kEnable);
  deadline_ns_ = monotonic_ns() + 5'000'000'000;
  if (enable_sequence_ == 0) error_ = "the command ring is full";
}

void PaperRunClient::on_reply(const safety::CommandReply& reply) {
  if (reply.sequence != enable_sequence_ || phase_ != Phase::kEnabling) return;
  if (!reply.result.accepted) {
    error_ = std::string("enable refused: ") + safety::to_string(reply.result.refusal);
    phase_ = Phase::kDone;
    return;
  }
  phase_ = Phase::kSending;
}

void PaperRunClient::start_next(runtime::ControlLoop& loop) {
  const PaperRunSpec& spec = runs_[current_];
  trajectory::JointTrajectory t = make_trajectory(spec, loop.config().period_s);
  start_ns_ = monotonic_ns() + 50'000'000;  // 50 ms ahead: the RT side starts it on time
  t.start_time_ns = start_ns_;
  columns_.clear();
  for (const auto& name : spec.joints) {
    int col = -1;
    for (std::size_t j = 0; j < loop.joint_names().size(); ++j) {
      if (loop.joint_names()[j] == name) col = static_cast<int>(j);
    }
    columns_.push_back(col);
  }
  const trajectory::SubmitResult r = loop.submit(t);
  if (!r.accepted) {
    error_ = "trajectory refused: " + r.text;
    phase_ = Phase::kDone;
    return;
  }
  trajectory_id_ = r.id;
  reference_start_s_ = spec.approach_s;
  reference_end_s_ = spec.approach_s + spec.periods * spec.reference.period;
  steady_from_s_ = reference_end_s_ - 2.0 * spec.reference.period;
  const std::size_t n = spec.joints.size();
  errors_.assign(n, JointErrorAccumulator{});
  acc_.assign(n, JointResult{});
  for (std::size_t i = 0; i < n; ++i) acc_[i].joint = spec.joints[i];
  mode_ = control::to_string(loop.status().mode);
  deadline_ns_ = start_ns_ + static_cast<std::int64_t>((reference_end_s_ + timeout_s_) * 1e9);
  phase_ = Phase::kRunning;
}

bool PaperRunClient::poll(runtime::ControlLoop& loop) {
  if (!error_.empty()) return false;
  switch (phase_) {
    case Phase::kEnabling:
      if (monotonic_ns() > deadline_ns_) error_ = "no reply to enable within 5 s";
      return error_.empty();
    case Phase::kSending: {
      const auto state = loop.status().state;
      if (state == safety::State::kFault || state == safety::State::kEstop) {
        error_ = std::string("the arm is ") + safety::to_string(state) + ": " +
                 loop.describe(loop.status().fault);
        return false;
      }
      if (state != safety::State::kEnabled) return true;  // drives still enabling
      if (current_ >= runs_.size()) {
        phase_ = Phase::kDone;
        return false;
      }
      start_next(loop);
      return error_.empty();
    }
    case Phase::kRunning:
      if (monotonic_ns() > deadline_ns_) {
        finish_run("no outcome within the timeout", false);
        error_ = "trajectory " + std::to_string(trajectory_id_) + " had no outcome in time";
        return false;
      }
      return true;
    case Phase::kDone:
      return false;
  }
  return false;
}

void PaperRunClient::on_telemetry(const runtime::TelemetryRecord& rec) {
  if (phase_ != Phase::kRunning || rec.trajectory_id != trajectory_id_) return;
  const double t = static_cast<double>(rec.time_ns - start_ns_) * 1e-9;
  if (t < reference_start_s_ || t > reference_end_s_) return;
  for (std::size_t i = 0; i < acc_.size(); ++i) {
    if (columns_[i] < 0) continue;
    const tick::JointTick& j = rec.joints[static_cast<std::size_t>(columns_[i])];
    const double e = j.error;
    errors_[i].add(e, j.link_source, j.desired_position - j.link_position, t >= steady_from_s_);
    acc_[i].max_abs_error = std::max(acc_[i].max_abs_error, std::abs(e));
    acc_[i].peak_torque = std::max(acc_[i].peak_torque, std::abs(j.torque));
    acc_[i].peak_nn_torque = std::max(acc_[i].peak_nn_torque, std::abs(j.nn_torque));
    acc_[i].max_abs_w3 = std::max(acc_[i].max_abs_w3, j.max_abs_output_weight);
  }
}

void PaperRunClient::finish_run(const std::string& outcome, bool ok) {
  RunResult r;
  r.reference = reference::to_string(runs_[current_].reference.shape);
  r.variant = reference::to_string(runs_[current_].reference.variant);
  r.mode = mode_;
  r.outcome = outcome;
  r.succeeded = ok;
  for (std::size_t i = 0; i < acc_.size(); ++i) {
    JointResult j = acc_[i];
    errors_[i].finish(j);
    r.joints.push_back(j);
  }
  results_.push_back(r);
  ++current_;
}

void PaperRunClient::on_outcome(runtime::ControlLoop& loop, const trajectory::Outcome& o) {
  if (phase_ != Phase::kRunning || o.id != trajectory_id_) return;
  const bool ok = o.kind == trajectory::OutcomeKind::kSucceeded;
  finish_run(ok ? "succeeded" : loop.describe(o), ok);
  if (!ok) {
    error_ = loop.describe(o);
    phase_ = Phase::kDone;
    return;
  }
  phase_ = Phase::kSending;
}

void JointErrorAccumulator::add(double error, tick::LinkSource source, double link_error,
                                bool steady) noexcept {
  sum_ += error * error;
  ++n_;
  if (steady) {
    sum_steady_ += error * error;
    ++n_steady_;
  }
  if (source == tick::LinkSource::kNone) return;
  if (source_ != tick::LinkSource::kEstimated) source_ = source;
  link_sum_ += link_error * link_error;
  ++link_n_;
  if (steady) {
    link_sum_steady_ += link_error * link_error;
    ++link_n_steady_;
  }
}

void JointErrorAccumulator::finish(JointResult& r) const {
  auto rms = [](double sum, std::uint64_t n) {
    return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  };
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  r.samples = n_;
  r.rmse = rms(sum_, n_);
  r.rmse_steady = rms(sum_steady_, n_steady_);
  r.link_samples = link_n_;
  r.link_source = source_;
  r.link_rmse = link_n_ > 0 ? rms(link_sum_, link_n_) : kNan;
  r.link_rmse_steady = link_n_steady_ > 0 ? rms(link_sum_steady_, link_n_steady_) : kNan;
}

namespace {

// A figure, or "—" where it was not computed (NaN).
std::string figure(double v, const char* format) {
  if (std::isnan(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

std::string format_results(const std::vector<RunResult>& results) {
  std::ostringstream out;
  out << "| reference | variant | mode | joint | motor RMSE [rad] | motor RMSE last 2 periods "
         "[rad] "
         "| link RMSE [rad] | link RMSE last 2 periods [rad] | tip RMS [mm] | tip RMS last 2 "
         "periods [mm] | tip max [mm] | motor max abs e [rad] | peak abs U [N m] | paper Table 2 "
         "(PD / adaptive) [rad] | outcome |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[1024];
  for (const auto& r : results) {
    for (const auto& j : r.joints) {
      const char* est = j.link_source == tick::LinkSource::kEstimated ? " (est.)" : "";
      std::snprintf(
          buf, sizeof buf,
          "| %s | %s | %s | %s | %.6f | %.6f | %s%s | %s%s | %s | %s | %s | %.6f | %.3f | "
          "%.4f / %.6f | %s |\n",
          r.reference.c_str(), r.variant.c_str(), r.mode.c_str(), j.joint.c_str(), j.rmse,
          j.rmse_steady, figure(j.link_rmse, "%.6f").c_str(), est,
          figure(j.link_rmse_steady, "%.6f").c_str(), est, figure(r.tip_rmse_mm, "%.4f").c_str(),
          figure(r.tip_rmse_steady_mm, "%.4f").c_str(), figure(r.tip_max_mm, "%.4f").c_str(),
          j.max_abs_error, j.peak_torque, paper_pd(r.reference), paper_adaptive(r.reference),
          r.outcome.c_str());
      out << buf;
    }
  }
  return out.str();
}

}  // namespace trocar::scenario

#include "trocar/ctl/recorder.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include "trocar/text/printable.hpp"

namespace trocar::ctl {
namespace {

using text::printable;

// A gnuplot single-quoted string: a quote inside is doubled, nothing else is special there, and a
// line break cannot occur (printable() escapes it), so a joint name or title from outside cannot
// end the string and append commands (gnuplot can run shell commands).
std::string gnuplot_string(const std::string& s) {
  std::string out = "'";
  for (const char c : printable(s)) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

// A file name for gnuplot must stay the file's name, so it is refused rather than escaped when it
// holds a byte that printable() would change.
std::string gnuplot_file(const std::string& path) {
  if (printable(path) != path) {
    throw CtlError(kExitUsage, printable(path) +
                                   ": a control byte, backslash or invalid UTF-8 in the file name "
                                   "(not passed to gnuplot)");
  }
  return gnuplot_string(path);
}

template <class Seq>
void copy(const Seq& seq, std::vector<double>& out) {
  out.assign(seq._buffer, seq._buffer + seq._length);
}

}  // namespace

Recorder::Recorder(Client& client, bool reliable) : client_(client), reliable_(reliable) {
  (void)client_.telemetry(reliable_);
}

std::size_t Recorder::poll() {
  std::size_t added = 0;
  const std::int64_t now = realtime_ns();
  auto& reader = client_.telemetry(reliable_);
  for (;;) {
    const dds_return_t n = reader.take(
        [&](const dds::JointTelemetrySample& s, const dds_sample_info_t&) {
          if (joints_.empty()) {
            for (std::uint32_t j = 0; j < s.name._length; ++j)
              joints_.emplace_back(s.name._buffer[j]);
          }
          const std::uint32_t nj = s.position._length;
          if (nj != joints_.size() || s.position_error._length != nj || s.effort._length != nj) {
            return;  // malformed or another layout: skip
          }
          TelemetryRow r;
          r.tick = s.tick;
          r.stamp_ns = dds::to_ns(s.stamp);
          r.monotonic_ns = s.monotonic_ns;
          r.received_ns = now;
          r.stream_sequence_number = s.stream_sequence_number;
          copy(s.position, r.position);
          copy(s.position_error, r.error);
          copy(s.velocity, r.velocity);
          copy(s.effort, r.effort);
          copy(s.pd_torque, r.pd_torque);
          copy(s.nn_torque, r.nn_torque);
          r.desired.resize(nj);
          for (std::uint32_t j = 0; j < nj; ++j) r.desired[j] = r.position[j] + r.error[j];
          // Appended within v1: empty from an older daemon (then unknown for every joint).
          const bool has_link = s.link_position._length == nj && s.link_source._length == nj;
          r.link_position.assign(nj, std::numeric_limits<double>::quiet_NaN());
          r.link_source.assign(nj, 0);
          for (std::uint32_t j = 0; has_link && j < nj; ++j) {
            const std::uint8_t src = s.link_source._buffer[j];
            if (src == 0) continue;
            r.link_source[j] = src;
            r.link_position[j] = s.link_position._buffer[j];
          }
          if (s.max_abs_output_weight._length == nj) {
            copy(s.max_abs_output_weight, r.w3_max);
          } else {
            r.w3_max.assign(nj, std::numeric_limits<double>::quiet_NaN());
          }
          rows_.push_back(std::move(r));
          ++added;
        },
        256);
    if (n < 256) break;
  }
  return added;
}

void Recorder::record_for(double seconds) {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(seconds * 1e9);
  while (monotonic_ns() < end) {
    poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  poll();
}

std::uint64_t Recorder::deadline_missed() {
  deadline_missed_ = client_.telemetry(reliable_).requested_deadline_missed().total_count;
  return deadline_missed_;
}

void Recorder::write_csv(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw CtlError(kExitUsage, printable(path) + ": cannot be written");
  out << "tick,time_s,stamp_ns,monotonic_ns";
  for (const auto& j : joints_) {
    for (const char* f : {"desired", "position", "error", "velocity", "effort", "pd_torque",
                          "nn_torque", "link_position", "link_source", "w3_max"}) {
      out << ',' << printable(j) << '.' << f;
    }
  }
  out << '\n';
  const std::int64_t t0 = rows_.empty() ? 0 : rows_.front().stamp_ns;
  char buf[64];
  for (const auto& r : rows_) {
    std::snprintf(buf, sizeof buf, "%.6f", static_cast<double>(r.stamp_ns - t0) * 1e-9);
    out << r.tick << ',' << buf << ',' << r.stamp_ns << ',' << r.monotonic_ns;
    for (std::size_t j = 0; j < joints_.size(); ++j) {
      for (double v : {r.desired[j], r.position[j], r.error[j], r.velocity[j], r.effort[j],
                       r.pd_torque[j], r.nn_torque[j], r.link_position[j]}) {
        std::snprintf(buf, sizeof buf, "%.9g", v);
        out << ',' << buf;
      }
      std::snprintf(buf, sizeof buf, ",%u,%.9g", static_cast<unsigned>(r.link_source[j]),
                    r.w3_max[j]);
      out << buf;
    }
    out << '\n';
  }
  if (!out) throw CtlError(kExitUsage, printable(path) + ": write failed");
}

LossReport Recorder::loss() const {
  LossReport l;
  l.received = rows_.size();
  if (rows_.size() < 2) {
    l.expected = l.received;
    return l;
  }
  std::vector<std::uint64_t> ticks;
  ticks.reserve(rows_.size());
  for (const auto& r : rows_) ticks.push_back(r.tick);
  std::sort(ticks.begin(), ticks.end());
  ticks.erase(std::unique(ticks.begin(), ticks.end()), ticks.end());
  std::uint64_t step = 0;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    const std::uint64_t d = ticks[i] - ticks[i - 1];
    if (step == 0 || d < step) step = d;
  }
  l.step = step == 0 ? 1 : step;
  l.received = ticks.size();
  l.expected = (ticks.back() - ticks.front()) / l.step + 1;
  l.lost = l.expected - l.received;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    if (ticks[i] - ticks[i - 1] > l.step) {
      l.gaps.emplace_back(ticks[i - 1] + l.step, ticks[i] - l.step);
    }
  }
  return l;
}

std::string format_gaps(const LossReport& loss, std::size_t max_ranges) {
  std::string out;
  for (std::size_t i = 0; i < loss.gaps.size() && i < max_ranges; ++i) {
    if (!out.empty()) out += ", ";
    const auto [first, last] = loss.gaps[i];
    out += std::to_string(first);
    if (last != first) out += "-" + std::to_string(last);
  }
  if (loss.gaps.size() > max_ranges) out += ", ...";
  return out;
}

void plot_csv(const std::string& csv_path, const std::string& png_path, const std::string& title) {
  std::ifstream in(csv_path);
  if (!in) throw CtlError(kExitUsage, printable(csv_path) + ": cannot be read");
  std::string header;
  if (!std::getline(in, header)) throw CtlError(kExitUsage, printable(csv_path) + ": empty file");
  std::vector<std::string> cols;
  {
    std::istringstream h(header);
    std::string c;
    while (std::getline(h, c, ',')) cols.push_back(c);
  }
  if (cols.size() < 4 || cols[0] != "tick" || cols[1] != "time_s") {
    throw CtlError(kExitUsage, printable(csv_path) +
                                   ": not a trocarctl record CSV (header must start with "
                                   "tick,time_s,...)");
  }
  std::string row;
  if (!std::getline(in, row) || row.empty()) {
    throw CtlError(kExitUsage, printable(csv_path) + ": no data rows");
  }
  struct Joint {
    std::string name;
    std::size_t desired = 0, position = 0, error = 0, link_position = 0, link_source = 0;
  };
  std::vector<Joint> joints;
  for (std::size_t c = 0; c < cols.size(); ++c) {
    const auto dot = cols[c].rfind('.');
    if (dot == std::string::npos) continue;
    const std::string name = cols[c].substr(0, dot), field = cols[c].substr(dot + 1);
    auto it =
        std::find_if(joints.begin(), joints.end(), [&](const Joint& j) { return j.name == name; });
    if (it == joints.end()) {
      joints.push_back(Joint{name});
      it = joints.end() - 1;
    }
    if (field == "desired") it->desired = c + 1;
    if (field == "position") it->position = c + 1;
    if (field == "error") it->error = c + 1;
    if (field == "link_position") it->link_position = c + 1;
    if (field == "link_source") it->link_source = c + 1;
  }
  joints.erase(std::remove_if(joints.begin(), joints.end(),
                              [](const Joint& j) { return !j.desired || !j.position || !j.error; }),
               joints.end());
  if (joints.empty()) {
    throw CtlError(kExitUsage,
                   printable(csv_path) + ": no joint with .desired, .position and .error columns");
  }
  const std::string data = gnuplot_file(csv_path);
  std::ostringstream g;
  g << "set terminal pngcairo size 1400," << 360 * joints.size() << " font 'sans,10'\n"
    << "set output " << gnuplot_file(png_path) << "\n"
    << "set termoption noenhanced\nset datafile separator ','\nset key top right\nset grid\n"
    << "set multiplot layout " << joints.size() << ",2 title "
    << gnuplot_string(title.empty() ? csv_path : title) << "\n";
  for (const auto& j : joints) {
    // The link side where the CSV has it: rows whose link_source is 0 are left out (1/0 is
    // gnuplot's undefined value), so a run without a link position draws the motor side only.
    const bool link = j.link_position != 0 && j.link_source != 0;
    const std::string known = "(column(" + std::to_string(j.link_source) + ") > 0 ? ";
    g << "set title " << gnuplot_string(j.name + ": tracking")
      << "\nset xlabel 't [s]'\nset ylabel 'rad'\n"
      << "plot " << data << " every ::1 using 2:" << j.desired
      << " with lines lw 1.5 title 'desired', '' every ::1 using 2:" << j.position
      << " with lines lw 1 title 'motor side'";
    if (link) {
      g << ", '' every ::1 using 2:" << known << "column(" << j.link_position
        << ") : 1/0) with lines lw 1 title 'link side'";
    }
    g << "\nset title "
      << gnuplot_string(j.name + (link ? ": error, motor side θd − θm and link side θd − θl"
                                       : ": error e = θd − θ (motor side)"))
      << "\nset ylabel 'rad'\n"
      << "plot " << data << " every ::1 using 2:" << j.error << " with lines lw 1 title 'motor'";
    if (link) {
      g << ", '' every ::1 using 2:" << known << "column(" << j.desired << ") - column("
        << j.link_position << ") : 1/0) with lines lw 1 title 'link'";
    }
    g << "\n";
  }
  g << "unset multiplot\n";
  const std::string script = g.str();
  FILE* p = popen("gnuplot 2>&1", "w");
  if (p == nullptr) throw CtlError(kExitError, "gnuplot could not be started");
  std::fwrite(script.data(), 1, script.size(), p);
  const int rc = pclose(p);
  if (rc != 0) {
    throw CtlError(kExitError, "gnuplot failed (exit " + std::to_string(WEXITSTATUS(rc)) +
                                   ") plotting " + printable(csv_path));
  }
}

}  // namespace trocar::ctl

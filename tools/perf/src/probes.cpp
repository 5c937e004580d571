#include "probes.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

extern char** environ;

namespace trocar::perf {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

Child spawn(const std::vector<std::string>& argv, const std::string& stderr_path,
            const std::vector<std::string>& env) {
  Child c;
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return c;
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::vector<std::string> envs;
  for (char** e = environ; *e != nullptr; ++e) envs.emplace_back(*e);
  for (const auto& e : env) envs.push_back(e);
  std::vector<char*> envp;
  for (auto& e : envs) envp.push_back(e.data());
  envp.push_back(nullptr);
  const int err = open(stderr_path.empty() ? "/dev/null" : stderr_path.c_str(),
                       O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], STDOUT_FILENO);
    if (err >= 0) dup2(err, STDERR_FILENO);
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, STDIN_FILENO);
    execve(args[0], args.data(), envp.data());
    _exit(127);
  }
  close(fds[1]);
  if (err >= 0) close(err);
  if (pid < 0) {
    close(fds[0]);
    return c;
  }
  c.pid = pid;
  c.out_fd = fds[0];
  return c;
}

Finished finish(const Child& c, double timeout_s) {
  Finished f;
  if (c.pid < 0) {
    f.exit_code = 127;
    return f;
  }
  const auto t0 = Clock::now();
  char buf[65536];
  bool eof = false;
  while (!eof) {
    const double left = timeout_s - since(t0);
    if (left <= 0) {
      kill(c.pid, SIGKILL);  // only the child this tool started
      f.timed_out = true;
      break;
    }
    pollfd p{c.out_fd, POLLIN, 0};
    const int n = poll(&p, 1, static_cast<int>(std::min(left, 0.2) * 1000) + 1);
    if (n > 0) {
      const ssize_t got = read(c.out_fd, buf, sizeof buf);
      if (got > 0)
        f.out.append(buf, static_cast<std::size_t>(got));
      else if (got == 0 || errno != EINTR)
        eof = true;
    }
  }
  close(c.out_fd);
  int status = 0;
  rusage ru{};
  for (;;) {
    const pid_t w = wait4(c.pid, &status, f.timed_out ? 0 : WNOHANG, &ru);
    if (w == c.pid) break;
    if (w < 0 && errno != EINTR) break;
    if (since(t0) > timeout_s + 2.0 && !f.timed_out) {
      kill(c.pid, SIGKILL);
      f.timed_out = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  f.exit_code = WIFEXITED(status)     ? WEXITSTATUS(status)
                : WIFSIGNALED(status) ? 128 + WTERMSIG(status)
                                      : -1;
  f.maxrss_kib = ru.ru_maxrss;
  f.cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
            1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  f.wall_s = since(t0);
  return f;
}

Finished run_process(const std::vector<std::string>& argv, double timeout_s,
                     const std::string& stderr_path, const std::vector<std::string>& env) {
  return finish(spawn(argv, stderr_path, env), timeout_s);
}

Cyclictest parse_cyclictest(const std::string& out) {
  Cyclictest r;
  std::map<long, long> hist;
  std::istringstream in(out);
  std::string line;
  double max_us = -1, avg_us = -1;
  while (std::getline(in, line)) {
    long a = 0, b = 0;
    char tail = 0;
    if (line.rfind("# Max Latencies:", 0) == 0) {
      max_us = std::stod(line.substr(16));
    } else if (line.rfind("# Avg Latencies:", 0) == 0) {
      avg_us = std::stod(line.substr(16));
    } else if (line.rfind("# Histogram Overflows:", 0) == 0) {
      r.overflows = std::stol(line.substr(22));
    } else if (!line.empty() && line[0] != '#' &&
               std::sscanf(line.c_str(), "%ld %ld%c", &a, &b, &tail) == 2) {
      if (b > 0) hist[a] += b;
    }
  }
  long total = r.overflows;
  for (const auto& [k, v] : hist) total += v;
  if (total == 0 || max_us < 0) {
    r.error = "no histogram in cyclictest's output";
    return r;
  }
  r.samples = total;
  auto quantile = [&](double q) {
    const auto need = static_cast<long>(std::ceil(q * static_cast<double>(total)));
    long cum = 0;
    for (const auto& [k, v] : hist) {
      cum += v;
      if (cum >= need) return static_cast<double>(k);
    }
    return max_us;  // in the overflow bucket: the max is the honest bound
  };
  r.p50_us = quantile(0.5);
  r.p99_us = quantile(0.99);
  r.p999_us = quantile(0.999);
  r.max_us = max_us;
  r.avg_us = avg_us;
  r.ok = true;
  return r;
}

Cyclictest run_cyclictest(int interval_us, long loops, int priority, bool fifo) {
  const auto exe = find_executable("cyclictest", {"/usr/bin", "/usr/sbin", "/usr/local/bin"});
  if (!exe) {
    Cyclictest r;
    r.error = "cyclictest not installed (Debian rt-tests)";
    return r;
  }
  std::vector<std::string> argv = {
      *exe, "-m",  "-q", "-t", "1", "-i", std::to_string(interval_us), "-l", std::to_string(loops),
      "-h", "5000"};
  if (fifo) {
    argv.push_back("-p");
    argv.push_back(std::to_string(priority));
  }
  std::string cmd;
  for (std::size_t i = 0; i < argv.size(); ++i) {
    cmd += (i == 0 ? "cyclictest" : " " + argv[i]);
  }
  const double expected = static_cast<double>(loops) * interval_us * 1e-6;
  const Finished f = run_process(argv, expected * 2.0 + 10.0);
  Cyclictest r = parse_cyclictest(f.out);
  r.command = cmd;
  if (f.exit_code != 0) {
    r.ok = false;
    r.error =
        "cyclictest exited " + std::to_string(f.exit_code) + (f.timed_out ? " (timed out)" : "");
  }
  return r;
}

DdsPerf run_ddsperf(const std::string& cyclone_uri, int domain, double seconds) {
  DdsPerf r;
  const auto exe = find_executable("ddsperf", {"/usr/bin", "/usr/local/bin"});
  if (!exe) {
    r.error = "ddsperf not installed (Debian cyclonedds-tools)";
    return r;
  }
  std::vector<std::string> env;
  if (!cyclone_uri.empty()) env.push_back("CYCLONEDDS_URI=" + cyclone_uri);
  const std::string dur = std::to_string(static_cast<int>(std::ceil(seconds)));
  const std::string pong_dur = std::to_string(static_cast<int>(std::ceil(seconds)) + 2);
  const Child pong = spawn({*exe, "-i", std::to_string(domain), "-D", pong_dur, "pong"}, "", env);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const Finished ping =
      run_process({*exe, "-i", std::to_string(domain), "-D", dur, "ping"}, seconds + 10.0, "", env);
  (void)finish(pong, seconds + 12.0);
  // "[pid] 2.000  host:pid size 12 mean 46.3us min 10.4us 50% 11.9us 90% 12.9us 99% 13.5us max
  //  7352.2us cnt 10601": the last such line covers the whole run.
  const std::regex re(
      R"(mean ([0-9.]+)us min ([0-9.]+)us 50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt ([0-9]+))");
  std::smatch m;
  std::istringstream in(ping.out);
  std::string line;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, re)) {
      r.mean_rtt_us = std::stod(m[1]);
      r.median_rtt_us = std::stod(m[3]);
      r.p99_rtt_us = std::stod(m[5]);
      r.samples = std::stol(m[7]);
      r.ok = true;
    }
  }
  if (!r.ok)
    r.error =
        "no latency line in ddsperf ping's output (exit " + std::to_string(ping.exit_code) + ")";
  return r;
}

MemorySplit read_memory_split(const std::string& pid) {
  MemorySplit m;
  std::ifstream in("/proc/" + pid + "/smaps");
  if (!in) return m;
  std::string exe;
  {
    std::error_code ec;
    exe = std::filesystem::read_symlink("/proc/" + pid + "/exe", ec).string();
  }
  struct Vma {
    unsigned long start = 0, end = 0;
    std::string perms, name;
    double rss_kib = 0;
  };
  std::vector<Vma> vmas;
  const std::regex head(R"(^([0-9a-f]+)-([0-9a-f]+) (\S+) \S+ \S+ \S+\s*(.*)$)");
  std::string line;
  std::smatch g;
  while (std::getline(in, line)) {
    if (std::regex_match(line, g, head)) {
      Vma v;
      v.start = std::stoul(g[1], nullptr, 16);
      v.end = std::stoul(g[2], nullptr, 16);
      v.perms = g[3];
      v.name = g[4];
      vmas.push_back(std::move(v));
    } else if (line.rfind("Rss:", 0) == 0 && !vmas.empty()) {
      vmas.back().rss_kib = std::stod(line.substr(4));
    }
  }
  constexpr unsigned long kArenaAlign = 64ul << 20;  // glibc HEAP_MAX_SIZE on 64-bit
  for (std::size_t i = 0; i < vmas.size(); ++i) {
    const Vma& v = vmas[i];
    m.rss_kib += v.rss_kib;
    const bool anon = v.name.empty();
    const bool writable = v.perms.size() > 1 && v.perms[1] == 'w';
    const bool guard_below = i > 0 && vmas[i - 1].end == v.start &&
                             vmas[i - 1].perms.rfind("---", 0) == 0 && vmas[i - 1].name.empty() &&
                             vmas[i - 1].end - vmas[i - 1].start <= 64 * 1024;
    const bool reserve_above = i + 1 < vmas.size() && vmas[i + 1].start == v.end &&
                               vmas[i + 1].perms.rfind("---", 0) == 0 && vmas[i + 1].name.empty();
    if (!v.name.empty() && v.name[0] == '/') {
      (v.name == exe ? m.binary_kib : m.libraries_kib) += v.rss_kib;
    } else if (v.name == "[heap]") {
      m.main_heap_kib += v.rss_kib;
    } else if (v.name == "[stack]") {
      m.main_stack_kib += v.rss_kib;
    } else if (anon && writable && v.start % kArenaAlign == 0 && reserve_above) {
      m.arenas_kib += v.rss_kib;
    } else if (anon && writable && guard_below) {
      m.thread_stacks_kib += v.rss_kib;
      ++m.thread_stacks;
    } else if (anon) {
      m.anonymous_kib += v.rss_kib;
    } else {
      m.other_kib += v.rss_kib;
    }
  }
  m.ok = !vmas.empty();
  return m;
}

double read_rss_kib(const std::string& pid) {
  std::istringstream in(read_file("/proc/" + pid + "/status"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6));
  }
  return 0.0;
}

bool fifo_permitted(int priority, std::string& why) {
  bool ok = false;
  std::thread t([&] {
    sched_param sp{};
    sp.sched_priority = priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    ok = rc == 0;
    if (!ok)
      why = std::string("SCHED_FIFO ") + std::to_string(priority) + " not permitted (" +
            std::strerror(rc) + ")";
  });
  t.join();
  return ok;
}

std::optional<std::string> find_executable(const std::string& name,
                                           const std::vector<std::string>& dirs) {
  for (const auto& d : dirs) {
    const std::string p = d + "/" + name;
    if (access(p.c_str(), X_OK) == 0) return p;
  }
  return std::nullopt;
}

std::string self_dir() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

std::string machine_description() {
  std::string model;
  std::istringstream in(read_file("/proc/cpuinfo"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  utsname u{};
  uname(&u);
  long mem_kib = 0;
  std::istringstream mi(read_file("/proc/meminfo"));
  while (std::getline(mi, line)) {
    if (line.rfind("MemTotal:", 0) == 0) mem_kib = std::stol(line.substr(9));
  }
  std::ostringstream o;
  o << (model.empty() ? "unknown CPU" : model) << ", " << std::thread::hardware_concurrency()
    << " CPUs, " << (mem_kib / 1024) << " MiB RAM, Linux " << u.release << " (" << u.machine << ")";
  const std::string virt = read_file("/sys/class/dmi/id/sys_vendor");
  if (!virt.empty()) o << ", " << virt.substr(0, virt.find('\n'));
  return o.str();
}

std::string load_average() {
  std::string s = read_file("/proc/loadavg");
  std::istringstream in(s);
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

std::string loopback_cyclone_uri() {
  // Beside the sources this binary was built from (TROCAR_SOURCE_DIR), else the shipped copy.
  for (const std::string& p :
       {std::string(TROCAR_PERF_SOURCE_DIR) + "/tools/config/cyclonedds-loopback.xml",
        std::string("/usr/share/trocar/cyclonedds-loopback.xml")}) {
    if (access(p.c_str(), R_OK) == 0) return "file://" + p;
  }
  return "";
}

}  // namespace trocar::perf

#include "trocar/rt/rt_thread.hpp"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <string>
#include <thread>

#include "trocar/base/config_error.hpp"

namespace trocar::rt {
namespace {

// Runs `f` on a fresh thread so scheduling changes never leak into the test runner's thread.
template <class F>
void on_own_thread(F f) {
  std::thread t(f);
  t.join();
}

TEST(RtThreadTest, RefusesOutOfRangeFifoPriorityWithEinval) {
  on_own_thread([] {
    EXPECT_EQ(set_fifo_priority(0).error, EINVAL);
    EXPECT_FALSE(set_fifo_priority(0).permitted);
    EXPECT_EQ(set_fifo_priority(100).error, EINVAL);
    EXPECT_EQ(current_policy(), SCHED_OTHER);
  });
}

TEST(RtThreadTest, FifoAppliesToTheCallingThreadOnlyOrReportsRefusal) {
  const int main_policy = current_policy();
  on_own_thread([] {
    const RtResult r = set_fifo_priority(10);
    if (r.permitted) {
      EXPECT_EQ(current_policy(), SCHED_FIFO);
      EXPECT_EQ(current_priority(), 10);
      EXPECT_TRUE(set_normal_scheduling().permitted);
    } else {
      EXPECT_NE(r.error, 0);  // e.g. EPERM in an unprivileged container
      EXPECT_EQ(current_policy(), SCHED_OTHER);
    }
  });
  EXPECT_EQ(current_policy(), main_policy);  // never process-wide
}

TEST(RtThreadTest, PinsCallingThreadToOneCpu) {
  on_own_thread([] {
    const int cpus[] = {0};
    const RtResult r = set_cpu_affinity(cpus);
    ASSERT_TRUE(r.permitted) << r.error;
    EXPECT_EQ(sched_getcpu(), 0);
  });
}

TEST(RtThreadTest, RefusesEmptyOrInvalidCpuList) {
  on_own_thread([] {
    EXPECT_EQ(set_cpu_affinity({}).error, EINVAL);
    const int bad[] = {-1};
    EXPECT_EQ(set_cpu_affinity(bad).error, EINVAL);
  });
}

TEST(RtThreadTest, PrefaultsStackWithinBoundsAndRefusesMoreThanHalfOfIt) {
  on_own_thread([] {
    EXPECT_TRUE(prefault_stack(256 * 1024).permitted);
    EXPECT_EQ(prefault_stack(std::size_t{1} << 40).error, ERANGE);
  });
}

TEST(RtThreadTest, PrefaultsHeap) { EXPECT_TRUE(prefault_heap(4 * 1024 * 1024).permitted); }

TEST(RtThreadTest, LockMemoryReportsWhetherPermittedWithoutThrowing) {
  const RtResult r = lock_memory();
  if (r.permitted) {
    EXPECT_EQ(r.error, 0);
    munlockall();
  } else {
    EXPECT_NE(r.error, 0);
  }
}

TEST(RtThreadTest, ApplyReportsEachSettingAndDescribesRefusals) {
  on_own_thread([] {
    RtThreadConfig config;
    config.priority = 20;
    config.cpus = {0};
    config.lock_memory = false;
    config.heap_prefault_bytes = 1024 * 1024;
    const RtSetupReport report = apply(config);
    EXPECT_TRUE(report.memory_lock.skipped);
    EXPECT_TRUE(report.affinity.permitted);
    EXPECT_TRUE(report.stack_prefault.permitted);
    EXPECT_TRUE(report.heap_prefault.permitted);
    const std::string text = describe(report, config);
    if (report.fifo.permitted) {
      EXPECT_TRUE(report.all_permitted());
      EXPECT_EQ(text, "all RT settings in effect: SCHED_FIFO 20 on 1 CPU");
      set_normal_scheduling();
    } else {
      EXPECT_FALSE(report.all_permitted());
      EXPECT_NE(text.find("SCHED_FIFO 20 not permitted"), std::string::npos) << text;
      EXPECT_NE(text.find("; in effect: SCHED_OTHER on 1 CPU"), std::string::npos) << text;
    }
    EXPECT_EQ(text.find("(Success)"), std::string::npos) << text;
  });
}

TEST(RtThreadTest, DescribesAReportNotYetAppliedAsNotYetKnownNotAsRefusals) {
  // The control thread slow to start: the report is still the default one.
  RtThreadConfig config;
  EXPECT_EQ(describe(RtSetupReport{}, config),
            "RT settings not yet known (the control thread has not applied them yet)");
}

TEST(RtThreadTest, ReportsTheSchedulingReadBackAndNoAffinityWhenNoneIsConfigured) {
  on_own_thread([] {
    RtThreadConfig config;
    config.fifo = false;
    config.lock_memory = false;
    config.stack_prefault_bytes = 0;
    config.heap_prefault_bytes = 0;
    const RtSetupReport report = apply(config);
    EXPECT_TRUE(report.applied);
    EXPECT_TRUE(report.affinity.skipped);
    EXPECT_EQ(report.policy, SCHED_OTHER);
    EXPECT_GT(report.cpu_count, 0);
    const std::string text = describe(report, config);
    EXPECT_EQ(text.rfind("all RT settings in effect: SCHED_OTHER on ", 0), 0U) << text;
    EXPECT_EQ(text.find("affinity"), std::string::npos) << text;
  });
}

TEST(RtThreadTest, ARefusalWithoutAnErrorNumberSaysNoReasonNotSuccess) {
  RtSetupReport report;
  report.applied = true;
  report.fifo = RtResult{false, 0, false};
  report.affinity.skipped = true;
  report.memory_lock.skipped = true;
  report.stack_prefault.skipped = true;
  report.heap_prefault.skipped = true;
  report.policy = SCHED_OTHER;
  report.cpu_count = 2;
  RtThreadConfig config;
  EXPECT_EQ(describe(report, config),
            "SCHED_FIFO 80 not permitted (no reason reported); in effect: SCHED_OTHER on 2 CPUs");
}

TEST(RtThreadTest, ValidateNamesKeyPathAndValue) {
  RtThreadConfig config;
  EXPECT_NO_THROW(validate(config));
  config.priority = 120;
  try {
    validate(config);
    FAIL() << "expected ConfigError";
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(), "rt.priority: 120 must be in [1, 99]");
  }
  config.priority = 80;
  config.cpus = {0, 0};
  try {
    validate(config, "daemon.rt");
    FAIL() << "expected ConfigError";
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(), "daemon.rt.cpus[1]: 0 is listed twice");
  }
  config.cpus = {100000};
  EXPECT_THROW(validate(config), base::ConfigError);
}

}  // namespace
}  // namespace trocar::rt

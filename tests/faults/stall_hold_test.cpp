// A holding arm across a 1 s stall of the control loop, on the sim backend: the RT thread sleeps
// once for 1 s (runtime::FaultInjector) while the arm holds; the arm must stay within its goal
// tolerance, the stall must count as an overrun and, one stall being no run of overruns, the arm
// rides through enabled. The same case over CAN is in tests/hil (HilDaemonTest.*Stall*).

#include <gtest/gtest.h>

#include <cstdio>

#include "trocar/app/daemon_config.hpp"
#include "trocar/runtime/service.hpp"
#include "trocar/testing/stall_hold_client.hpp"

namespace trocar {
namespace {

TEST(StallHoldTest, AHoldingArmStaysWithinItsToleranceAcrossAOneSecondStallOfTheLoop) {
#ifdef TROCAR_SANITIZED
  GTEST_SKIP() << "the instrumented loop overruns on its own (see the fault matrix); the plain "
                  "build runs this case";
#endif
  app::DaemonConfig c = app::load_daemon_config(TROCAR_FAULTS_SIM_CONFIG);
  c.dds.enabled = false;
  c.rt.heap_prefault_bytes = 1 << 20;
  ASSERT_TRUE(c.sim.real_time) << "the shipped sim config follows the wall clock";
  const double tolerance = c.trajectory.joints[0].goal_tolerance;
  const auto svc = app::make_service(c);
  testing::StallHoldClient client(1000, 500, 500);
  client.install(*svc);
  runtime::ServiceOptions opt;
  opt.duration_s = 40.0;
  EXPECT_EQ(svc->run(opt), 0);
  ASSERT_EQ(client.error, "");
  std::printf("stall hold (sim): %s\n", client.summary(tolerance).c_str());
  EXPECT_GE(client.max_gap_ns, 1'000'000'000) << "the loop did not stall for 1 s";
  EXPECT_GE(client.overruns_after, client.overruns_before + 1);
  EXPECT_LT(client.max_drift, tolerance);
  EXPECT_EQ(client.state_after, safety::State::kEnabled) << client.fault_text;
}

}  // namespace
}  // namespace trocar

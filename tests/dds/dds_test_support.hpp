#pragma once
// Shared set-up of the DDS tests: every participant uses the project's loopback config on a
// test-only domain id, and every test its own arm id (= DDS partition), so suites run in
// parallel (ctest -j) and beside a demo without hearing each other. Waits are time-bounded.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/participant.hpp"

namespace trocar::dds::testing {

using namespace std::chrono_literals;

/// The project's loopback-only Cyclone config (tools/config/cyclonedds-loopback.xml).
inline std::string loopback_config() { return TROCAR_DDS_LOOPBACK_CONFIG; }

/// A domain id of this test process: 10…89 (ports below the ephemeral range, away from the
/// demo's domain 0), picked from the pid so parallel suites use different domains.
/// TROCAR_DDS_TEST_DOMAIN overrides it (e.g. to prove that per-test arm ids, i.e. partitions, keep
/// suites apart even on one domain).
inline dds_domainid_t test_domain_id() {
  if (const char* forced = std::getenv("TROCAR_DDS_TEST_DOMAIN")) {
    return static_cast<dds_domainid_t>(std::atoi(forced));
  }
  return static_cast<dds_domainid_t>(10 + static_cast<unsigned>(getpid()) % 80);
}

inline ParticipantOptions test_participant_options() {
  return ParticipantOptions{test_domain_id(), loopback_config()};
}

/// An arm id unique to the running test (and process): "t<pid>-<test name>", cut to leave room
/// for a suffix ("-b") within the IDL bound.
inline std::string test_arm_id() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string id = "t" + std::to_string(getpid()) + "-" + info->name();
  if (id.size() > kMaxArmIdLength - 8) id.resize(kMaxArmIdLength - 8);
  return id;
}

/// Polls `pred` until it holds or `timeout` passes.
template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

/// Waits until a writer has matched `n` readers.
template <class T>
bool wait_for_readers(const Writer<T>& w, std::uint32_t n = 1, std::chrono::milliseconds t = 5s) {
  return wait_until([&] { return w.publication_matched().current_count >= n; }, t);
}
/// Waits until a reader has matched `n` writers.
template <class T>
bool wait_for_writers(const Reader<T>& r, std::uint32_t n = 1, std::chrono::milliseconds t = 5s) {
  return wait_until([&] { return r.subscription_matched().current_count >= n; }, t);
}

/// Takes samples until fn has seen `count` of them or `timeout` passes. @return samples seen.
template <class T, class Fn>
int take_within(Reader<T>& reader, Fn fn, int count = 1, std::chrono::milliseconds timeout = 5s) {
  int seen = 0;
  wait_until(
      [&] {
        const dds_return_t n = reader.take([&](const T& s, const dds_sample_info_t& i) {
          if (seen < count) fn(s, i);
          ++seen;
        });
        EXPECT_GE(n, 0) << retcode_text(n);
        return seen >= count;
      },
      timeout);
  return seen;
}

}  // namespace trocar::dds::testing

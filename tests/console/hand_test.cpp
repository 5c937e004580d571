#include "trocar/ctl/hand.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include "trocar/ctl/client.hpp"

namespace trocar::ctl {
namespace {

std::vector<double> at(const SyntheticHand& h, double t, std::vector<double>* velocity = nullptr) {
  std::vector<double> p(h.joints()), v(h.joints());
  h.sample(t, p, v);
  if (velocity) *velocity = v;
  return p;
}

TEST(SyntheticHandTest, StartsExactlyAtTheOriginAtRest) {
  const std::vector<double> origin{0.31, -0.2, 0.0};
  SyntheticHand h(HandConfig{}, origin);
  std::vector<double> v;
  const auto p = at(h, 0.0, &v);
  for (std::size_t j = 0; j < origin.size(); ++j) {
    EXPECT_EQ(p[j], origin[j]) << j;
    EXPECT_EQ(v[j], 0.0) << j;
  }
  // Without the fade-in it still starts on the origin (the clutch), moving.
  HandConfig c;
  c.engage_s = 0;
  SyntheticHand moving(c, origin);
  const auto q = at(moving, 0.0, &v);
  for (std::size_t j = 0; j < origin.size(); ++j) EXPECT_NEAR(q[j], origin[j], 1e-15) << j;
  EXPECT_GT(std::fabs(v[0]) + std::fabs(v[1]), 1e-3);
}

TEST(SyntheticHandTest, TheSameSeedGivesTheSameMotionAndAnotherSeedAnother) {
  HandConfig c;
  c.seed = 7;
  SyntheticHand a(c, {0.0, 0.0}), b(c, {0.0, 0.0});
  c.seed = 8;
  SyntheticHand other(c, {0.0, 0.0});
  double max_diff = 0;
  for (double t = 0; t < 10; t += 0.0137) {
    EXPECT_EQ(at(a, t), at(b, t)) << t;
    const auto x = at(a, t), y = at(other, t);
    max_diff = std::max(max_diff, std::fabs(x[0] - y[0]));
  }
  EXPECT_GT(max_diff, 0.01);
  // Two joints of one hand move differently.
  EXPECT_NE(a.tones(0)[0].hz, a.tones(1)[0].hz);
}

TEST(SyntheticHandTest, VelocityIsTheDerivativeOfPosition) {
  SyntheticHand h(HandConfig{}, {0.1, -0.1});
  const double dt = 1e-6;
  for (double t = 0; t < 5; t += 0.01) {  // through the fade-in and after it
    std::vector<double> v;
    const auto p = at(h, t, &v);
    const auto before = at(h, t - dt), after = at(h, t + dt);
    for (std::size_t j = 0; j < 2; ++j) {
      const double numeric = (after[j] - before[j]) / (2 * dt);
      if (t == 0) continue;  // the fade-in is one-sided at the clutch
      EXPECT_NEAR(v[j], numeric, 1e-5 + 1e-6 * std::fabs(v[j])) << "t " << t << " joint " << j;
      (void)p;
    }
  }
}

TEST(SyntheticHandTest, StaysWithinTwiceItsAmplitudeOfTheOriginAndReallyMoves) {
  HandConfig c;
  c.amplitude = 0.15;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    c.seed = seed;
    SyntheticHand h(c, {0.2, -0.3});
    double lo = 1e9, hi = -1e9, max_dev = 0;
    for (double t = 0; t < 60; t += 0.002) {
      const auto p = at(h, t);
      max_dev = std::max(max_dev, std::fabs(p[0] - 0.2));
      lo = std::min(lo, p[0]);
      hi = std::max(hi, p[0]);
    }
    EXPECT_LE(max_dev, 2 * (c.amplitude + c.tremor_amplitude)) << seed;
    EXPECT_GE(hi - lo, 0.5 * c.amplitude) << seed;  // a surgeon's hand, not a standstill
  }
}

// Power of x (mean removed, Hann window) in [f0, f1] Hz, by a DFT over those bins.
double band_power(const std::vector<double>& x, double fs, double f0, double f1) {
  const std::size_t n = x.size();
  double mean = 0;
  for (double v : x) mean += v / static_cast<double>(n);
  double p = 0;
  const double df = fs / static_cast<double>(n);
  for (auto k = static_cast<std::size_t>(std::ceil(f0 / df)); static_cast<double>(k) * df <= f1;
       ++k) {
    std::complex<double> s = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double w = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * static_cast<double>(i) /
                                            static_cast<double>(n));
      s += w * (x[i] - mean) *
           std::polar(1.0,
                      -2 * std::numbers::pi * static_cast<double>(k * i) / static_cast<double>(n));
    }
    p += std::norm(s);
  }
  return p;
}

TEST(SyntheticHandTest, ItsPowerLiesInTheVoluntaryBandAndTheTremorBandOnly) {
  HandConfig c;
  c.engage_s = 0;
  SyntheticHand h(c, {0.0});
  // 205 s: twenty periods of the slowest voluntary tone, so that the window resolves it.
  const double fs = 40.0;
  std::vector<double> x;
  for (int i = 0; i < 8192; ++i) x.push_back(at(h, i / fs)[0]);
  const double voluntary = band_power(x, fs, 0.0, 1.7);
  const double tremor = band_power(x, fs, 7.7, 12.3);
  const double total = band_power(x, fs, 0.0, fs / 2);
  EXPECT_GT((voluntary + tremor) / total, 1 - 1e-4);
  // Tremor against voluntary power: as the tones say (Σ a²/2 each), within the window's error.
  double pv = 0, pt = 0;
  for (const HandTone& t : h.tones(0)) {
    EXPECT_TRUE((t.hz >= 0.1 && t.hz <= 1.5) || (t.hz >= 8 && t.hz <= 12)) << t.hz;
    (t.hz < 5 ? pv : pt) += t.amplitude * t.amplitude / 2;
  }
  EXPECT_NEAR(tremor / voluntary, pt / pv, 0.1 * pt / pv);
  // The default tremor: 2e-4 rad peak, an RMS of 1e-4 rad (two tones of 1e-4).
  EXPECT_NEAR(std::sqrt(pt), 1e-4, 1e-9);
  double sum = 0;
  for (std::size_t k = 0; k < 4; ++k) sum += h.tones(0)[k].amplitude;
  EXPECT_NEAR(sum, c.amplitude, 1e-12);
}

TEST(SyntheticHandTest, RefusesAnInvalidConfigNamingTheField) {
  HandConfig c;
  c.tremor_amplitude = -1;
  try {
    SyntheticHand h(c, {0.0});
    FAIL() << "accepted";
  } catch (const CtlError& e) {
    EXPECT_EQ(e.code(), kExitUsage);
    EXPECT_NE(std::string(e.what()).find("hand.tremor_amplitude: -1"), std::string::npos)
        << e.what();
  }
  c = HandConfig{};
  c.amplitude = std::nan("");
  EXPECT_THROW(SyntheticHand(c, {0.0}), CtlError);
  c = HandConfig{};
  c.max_hz = 0.05;
  EXPECT_THROW(SyntheticHand(c, {0.0}), CtlError);
}

}  // namespace
}  // namespace trocar::ctl

#include "trocar/control/drnn.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "trocar/testing/control_access.hpp"

namespace trocar::control {
namespace {

DrnnConfig test_config(int hidden = 6) {
  DrnnConfig c;
  c.hidden = hidden;
  c.init_output_weight = 0.8;  // non-zero ω3 so ∂O/∂ω1,2 are non-trivial
  c.init_feedback_weight = 0.9;
  c.seed = 42;
  c.output_limit = 1e9;
  return c;
}

std::vector<std::vector<double>> random_inputs(int steps, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<std::vector<double>> xs(static_cast<std::size_t>(steps),
                                      std::vector<double>(static_cast<std::size_t>(m)));
  for (auto& x : xs) {
    for (auto& v : x) v = u(rng);
    x.back() = 1.0;  // bias
  }
  return xs;
}

double run_output(Drnn net, const std::vector<std::vector<double>>& xs) {
  double o = 0.0;
  for (const auto& x : xs) o = net.forward(x.data());
  return o;
}

class DrnnTest : public ::testing::Test {};

TEST_F(DrnnTest, RecursiveSensitivitiesMatchCentralFiniteDifferences) {
  const DrnnConfig cfg = test_config();
  Drnn net(cfg);
  net.set_learning(false);
  const auto xs = random_inputs(200, net.inputs(), 7);
  for (const auto& x : xs) net.forward(x.data());
  const DrnnState base = net.state();
  // Restart from the initial (pre-sequence) state for each perturbed run.
  Drnn fresh(cfg);
  const double step = 1e-5;
  double worst = 0.0;
  for (int j = 0; j < net.hidden(); ++j) {
    // ∂O(200)/∂ω2_j against eqs 29 (ω3_j·α_j).
    Drnn plus = fresh, minus = fresh;
    test_access::DrnnAccess::state(plus).w2[j] += step;
    test_access::DrnnAccess::state(minus).w2[j] -= step;
    const double fd = (run_output(plus, xs) - run_output(minus, xs)) / (2 * step);
    const double an = net.output_gradient_w2(j);
    ASSERT_GT(std::abs(an), 1e-6) << "gradient too small to compare for unit " << j;
    worst = std::max(worst, std::abs(fd - an) / std::abs(an));
    for (int m = 0; m < net.inputs(); ++m) {
      Drnn p1 = fresh, m1 = fresh;
      test_access::DrnnAccess::state(p1).w1(m, j) += step;
      test_access::DrnnAccess::state(m1).w1(m, j) -= step;
      const double fd1 = (run_output(p1, xs) - run_output(m1, xs)) / (2 * step);
      const double an1 = net.output_gradient_w1(m, j);
      ASSERT_GT(std::abs(an1), 1e-7);
      worst = std::max(worst, std::abs(fd1 - an1) / std::abs(an1));
    }
  }
  EXPECT_LT(worst, 1e-6);
  (void)base;
}

TEST_F(DrnnTest, RefusesDelta3AtTwoOverH) {
  DrnnConfig c = test_config(10);
  c.delta3 = 2.0 / 10;
  try {
    Drnn net(c);
    FAIL() << "delta3 = 2/h accepted";
  } catch (const base::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("delta3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0.2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("h = 10"), std::string::npos) << msg;
  }
  c.delta3 = std::nextafter(0.2, 0.0);
  EXPECT_NO_THROW(Drnn{c});
}

TEST_F(DrnnTest, EffectiveRatesNeverExceedLemmaBoundsOverLongRandomRun) {
  DrnnConfig c = test_config(10);
  c.delta1 = 10.0;  // far above any bound: the online cap must bite
  c.delta2 = 10.0;
  c.delta3 = 0.19;
  c.init_output_weight = 0.5;
  Drnn net(c);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<double> x(static_cast<std::size_t>(net.inputs()));
  int capped1 = 0, capped2 = 0;
  for (int k = 0; k < 20000; ++k) {
    double norm2 = 0.0;
    for (auto& v : x) v = u(rng);
    x.back() = 1.0;
    for (double v : x) norm2 += v * v;
    net.forward(x.data());
    double w3max = 0.0;
    for (int j = 0; j < net.hidden(); ++j) w3max = std::max(w3max, std::abs(net.state().w3[j]));
    net.learn(u(rng));
    ASSERT_FALSE(net.tripped());
    const auto& r = net.rates();
    const double b2 = (2.0 / 10) / (w3max * w3max);
    const double b1 = (2.0 / 10) / (w3max * w3max * norm2);
    ASSERT_LE(r.delta2, b2 * (1 + 1e-12)) << "step " << k;
    ASSERT_LE(r.delta1, b1 * (1 + 1e-12)) << "step " << k;
    ASSERT_LE(r.delta2, c.rate_safety * b2 * (1 + 1e-12));
    ASSERT_DOUBLE_EQ(r.delta3, 0.19);
    capped1 += r.delta1 < c.delta1;
    capped2 += r.delta2 < c.delta2;
  }
  EXPECT_EQ(capped1, 20000);
  EXPECT_EQ(capped2, 20000);
}

TEST_F(DrnnTest, NonFiniteInputTripsResetsAndOutputsZero) {
  Drnn net(test_config());
  std::vector<double> x = {0.1, 0.2, 0.3, 1.0};
  const DrnnState initial = net.state();
  for (int k = 0; k < 10; ++k) {
    net.forward(x.data());
    net.learn(0.5);
  }
  ASSERT_FALSE(net.state().w3.isApprox(initial.w3));
  x[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(net.forward(x.data()), 0.0);
  EXPECT_TRUE(net.tripped());
  EXPECT_TRUE(net.state().w3 == initial.w3);
  EXPECT_TRUE(net.state().w1 == initial.w1);
  x[1] = 0.2;
  EXPECT_EQ(net.forward(x.data()), 0.0) << "a tripped network stays silent until cleared";
  net.clear_fault();
  EXPECT_TRUE(std::isfinite(net.forward(x.data())));
  EXPECT_NE(net.raw_output(), 0.0);
}

TEST_F(DrnnTest, NonFiniteTrainingSignalTrips) {
  Drnn net(test_config());
  const std::vector<double> x = {0.1, 0.2, 0.3, 1.0};
  net.forward(x.data());
  net.learn(std::numeric_limits<double>::infinity());
  EXPECT_TRUE(net.tripped());
  EXPECT_TRUE(net.state().w1.allFinite());
  EXPECT_EQ(net.forward(x.data()), 0.0);
}

TEST_F(DrnnTest, PoisonedWeightTripsOnNextForward) {
  Drnn net(test_config());
  const std::vector<double> x = {0.1, 0.2, 0.3, 1.0};
  net.forward(x.data());
  test_access::DrnnAccess::state(net).w1(2, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(net.forward(x.data()), 0.0);
  EXPECT_TRUE(net.tripped());
  EXPECT_TRUE(net.state().w1.allFinite());
}

TEST_F(DrnnTest, OutputIsClampedToLimit) {
  DrnnConfig c = test_config();
  c.output_limit = 0.05;
  c.init_output_weight = 0.9;
  Drnn net(c);
  const std::vector<double> x = {1.0, 1.0, 1.0, 1.0};
  double o = 0.0;
  for (int k = 0; k < 500; ++k) {
    o = net.forward(x.data());
    net.learn(100.0);  // drives ω3 up: the raw output grows far beyond the clamp
  }
  EXPECT_GT(std::abs(net.raw_output()), 0.05);
  EXPECT_DOUBLE_EQ(std::abs(o), 0.05);
}

TEST_F(DrnnTest, OutputWeightLimitKeepsAbsW3WithinTheBoundOnline) {
  // A training signal that winds ω3 up (a saturated drive): without a bound |ω3| runs far past
  // Theorem 1's premise |ω3| < 1; with output_weight_limit it stays on the box.
  for (double limit : {0.0, 0.99}) {
    DrnnConfig c = test_config();
    c.output_weight_limit = limit;
    Drnn net(c);
    const std::vector<double> x = {1.0, -0.5, 0.3, 1.0};
    for (int k = 0; k < 500; ++k) {
      net.forward(x.data());
      net.learn(100.0);
      if (limit > 0.0) {
        ASSERT_LE(net.state().w3.cwiseAbs().maxCoeff(), limit) << "step " << k;
      }
    }
    const double w3max = net.state().w3.cwiseAbs().maxCoeff();
    if (limit > 0.0) {
      EXPECT_DOUBLE_EQ(w3max, 0.99);
    } else {
      EXPECT_GT(w3max, 10.0);
    }
  }
}

// One unit with δ3 > 1: a finite training signal near the largest double makes δ3·ε overflow to ∞,
// and where the unit's H is exactly 0 (u below −745) eq 26's step is ∞·0, a NaN. The ω(3) box
// must not clamp that NaN back to a finite weight: the network trips and resets.
TEST_F(DrnnTest, ANaNStepOfTheOutputWeightTripsTheNetworkEvenInsideTheBox) {
  DrnnConfig c = test_config(1);
  c.delta3 = 1.5;  // < 2/h = 2
  c.init_output_weight = 0.5;
  c.output_weight_limit = 1.0;
  Drnn net(c);
  // x1 large with the sign that drives u far negative: H = F(u) is exactly 0.
  const double w1 = net.state().w1(0, 0);
  ASSERT_NE(w1, 0.0);
  const std::vector<double> x = {w1 > 0.0 ? -1e4 : 1e4, 0.0, 0.0, 1.0};
  net.forward(x.data());
  ASSERT_FALSE(net.tripped());
  ASSERT_EQ(net.raw_output(), 0.0) << "H must be exactly 0 for the step to be ∞·0";
  net.learn(std::numeric_limits<double>::max());
  EXPECT_TRUE(net.tripped());
  EXPECT_TRUE(net.state().w3.allFinite());
  EXPECT_TRUE(net.state().w3 == Drnn(c).state().w3) << "reset to the initial weights";
}

// The supervisor's Theorem 1 check and Lemma 1's rates read max |ω(3)| from the network, which
// keeps it rather than scanning the weights each tick: it must follow every change of ω(3) (learn,
// the box, a trip, reset, set_state, a test's direct write). An odd h covers the last lone unit.
TEST_F(DrnnTest, MaxAbsOutputWeightFollowsEveryChangeOfTheOutputWeights) {
  DrnnConfig c = test_config(7);
  c.delta3 = 0.2;
  c.output_weight_limit = 1.5;
  Drnn net(c);
  const auto scanned = [&net] { return net.state().w3.cwiseAbs().maxCoeff(); };
  ASSERT_GT(scanned(), 0.0);
  EXPECT_EQ(net.max_abs_output_weight(), scanned()) << "initial weights";
  const double initial = scanned();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<double> x(static_cast<std::size_t>(net.inputs()), 1.0);
  bool moved = false;
  for (int k = 0; k < 2000; ++k) {
    for (std::size_t m = 0; m + 1 < x.size(); ++m) x[m] = u(rng);
    net.forward(x.data());
    net.learn(40.0 * u(rng));
    ASSERT_FALSE(net.tripped());
    ASSERT_EQ(net.max_abs_output_weight(), scanned()) << "after learn, step " << k;
    moved = moved || scanned() != initial;
  }
  EXPECT_TRUE(moved) << "learning never changed max |w3|: the test proves nothing";
  EXPECT_EQ(net.max_abs_output_weight(), 1.5) << "a training signal this large reaches the box";

  // The last unit alone (h odd) holds the largest weight.
  DrnnState s = net.state();
  s.w3.setConstant(0.1);
  s.w3[6] = -0.7;
  net.set_state(s);
  EXPECT_EQ(net.max_abs_output_weight(), 0.7) << "after set_state";
  test_access::DrnnAccess::state(net).w3[3] = 1.25;
  EXPECT_EQ(net.max_abs_output_weight(), 1.25) << "after a direct write";
  net.forward(x.data());
  net.learn(0.0);  // ε = 0: the weights stay, the kept maximum is rebuilt from them
  EXPECT_EQ(net.max_abs_output_weight(), 1.25);
  net.reset();
  EXPECT_EQ(net.max_abs_output_weight(), initial) << "after reset";
  test_access::DrnnAccess::state(net).w3[0] = std::numeric_limits<double>::quiet_NaN();
  net.forward(x.data());  // trips and resets
  ASSERT_TRUE(net.tripped());
  EXPECT_EQ(net.max_abs_output_weight(), initial) << "after a trip";
}

TEST_F(DrnnTest, RefusesNegativeOutputWeightLimitOrOneBelowTheInitialWeights) {
  DrnnConfig c = test_config();
  c.output_weight_limit = -1.0;
  EXPECT_THROW(validate(c), base::ConfigError);
  c.output_weight_limit = 0.5;  // init_output_weight is 0.8
  try {
    validate(c, "drnn");
    ADD_FAILURE() << "accepted";
  } catch (const base::ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "drnn.output_weight_limit: 0.5 must be 0 (off) or >= init_output_weight = 0.8");
  }
  c.output_weight_limit = 0.99;
  EXPECT_NO_THROW(validate(c));
}

TEST_F(DrnnTest, InitialWeightsAreDeterministicPerSeedAndDifferAcrossSeeds) {
  DrnnConfig c = test_config();
  Drnn a(c), b(c);
  EXPECT_TRUE(a.state().w1 == b.state().w1);
  c.seed = 43;
  Drnn d(c);
  EXPECT_FALSE(a.state().w1 == d.state().w1);
  EXPECT_LE(a.state().w1.cwiseAbs().maxCoeff(), c.init_input_weight);
}

}  // namespace
}  // namespace trocar::control

#include "trocar/control/weights_digest.hpp"

#include <bit>
#include <cstring>

namespace trocar::control {
namespace {

// ω(1) is hashed in its storage order, which the digest defines as column-major.
static_assert(!Eigen::MatrixXd::IsRowMajor);

// Eight bytes of one double, least significant first (the IEEE-754 little-endian layout on any
// host), so a digest does not depend on the machine that computed it.
std::uint64_t fnv1a_double(std::uint64_t h, double value) noexcept {
  const auto bits = std::bit_cast<std::uint64_t>(value);
  for (int b = 0; b < 8; ++b) {
    h ^= (bits >> (8 * b)) & 0xffU;
    h *= kFnv1a64Prime;
  }
  return h;
}

std::uint64_t fnv1a(std::uint64_t h, const double* v, Eigen::Index n) noexcept {
  for (Eigen::Index i = 0; i < n; ++i) h = fnv1a_double(h, v[i]);
  return h;
}

// ω(1) in column-major order (a unit's inputs together), as weights files store it: the network
// keeps it row-major (InputMatrix), so this walks it by index.
template <class Fn>
void for_each_column_major(const InputMatrix& m, Fn&& fn) noexcept {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) fn(m(i, j));
  }
}

}  // namespace

std::size_t weight_count(const Drnn& network) noexcept {
  const DrnnState& s = network.state();
  return static_cast<std::size_t>(s.w1.size() + s.w2.size() + s.w3.size());
}

std::size_t weight_count(const Controller& controller) noexcept {
  std::size_t n = 0;
  for (int j = 0; j < controller.joint_count(); ++j) n += weight_count(controller.network(j));
  return n;
}

std::size_t copy_weights(const Controller& controller, std::span<double> out) noexcept {
  if (out.size() < weight_count(controller)) return 0;
  double* at = out.data();
  auto put = [&at](const double* v, Eigen::Index n) noexcept {
    std::memcpy(at, v, static_cast<std::size_t>(n) * sizeof(double));
    at += n;
  };
  for (int j = 0; j < controller.joint_count(); ++j) {
    const DrnnState& s = controller.network(j).state();
    for_each_column_major(s.w1, [&at](double v) noexcept { *at++ = v; });
    put(s.w2.data(), s.w2.size());
    put(s.w3.data(), s.w3.size());
  }
  return static_cast<std::size_t>(at - out.data());
}

std::uint64_t weights_digest(std::span<const double> weights) noexcept {
  std::uint64_t h = kFnv1a64Offset;
  for (const double v : weights) h = fnv1a_double(h, v);
  return h;
}

std::uint64_t weights_digest(const Controller& controller) noexcept {
  std::uint64_t h = kFnv1a64Offset;
  for (int j = 0; j < controller.joint_count(); ++j) {
    const DrnnState& s = controller.network(j).state();
    for_each_column_major(s.w1, [&h](double v) noexcept { h = fnv1a_double(h, v); });
    h = fnv1a(h, s.w2.data(), s.w2.size());
    h = fnv1a(h, s.w3.data(), s.w3.size());
  }
  return h;
}

}  // namespace trocar::control

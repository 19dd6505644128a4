#include "holocl/rng.hpp"

#include <cmath>
#include <cstring>

namespace holocl {

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

namespace {
std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

Rng::Rng(std::uint64_t seed) {
  for (auto& w : s_) w = splitmix64(seed);
}

std::uint64_t Rng::next() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9, t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::normal() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  double u1 = uniform();
  while (u1 <= 0) u1 = uniform();
  const double u2 = uniform(), r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * M_PI * u2;
  spare_ = r * std::sin(a);
  have_spare_ = true;
  return r * std::cos(a);
}

std::array<std::uint64_t, 5> Rng::state() const {
  std::uint64_t spare_bits = 0;
  if (have_spare_) std::memcpy(&spare_bits, &spare_, 8);
  // A cached deviate of exactly +0.0 is indistinguishable from none; Box–Muller never yields it (r > 0, and
  // sin(a) = 0 only for u2 = 0 or ½, where the spare is ±0 — restoring it as "none" then draws a fresh pair).
  return {s_[0], s_[1], s_[2], s_[3], spare_bits};
}

void Rng::set_state(const std::array<std::uint64_t, 5>& s) {
  for (int i = 0; i < 4; ++i) s_[i] = s[i];
  have_spare_ = s[4] != 0;
  if (have_spare_) std::memcpy(&spare_, &s[4], 8);
}

}  // namespace holocl

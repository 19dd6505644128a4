#pragma once
// The library's one random-number generator: SplitMix64 (Steele, Lea & Flood 2014) and xoshiro256** (Blackman &
// Vigna 2018) seeded through it. Uniform and normal deviates are computed here, not by <random>'s
// implementation-defined distributions, so a seed gives the same pupils, initial phase, scene and random
// evaluation family on every platform, and a checkpoint restores the stream exactly.
#include <array>
#include <cstdint>

namespace holocl {

/// One SplitMix64 step: advances `state` by the golden-ratio increment and returns the mixed value.
std::uint64_t splitmix64(std::uint64_t& state);
/// The 53 high bits of `bits` as a double in [0, 1).
inline double unit_interval(std::uint64_t bits) { return double(bits >> 11) * 0x1.0p-53; }

/// SplitMix64 as a stream of its own (the random evaluation family draws from it).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() { return splitmix64(state_); }
  double uniform() { return unit_interval(next()); }  ///< [0, 1)

 private:
  std::uint64_t state_;
};

/// xoshiro256**, its four words seeded by four SplitMix64 steps from `seed`.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1);
  std::uint64_t next();
  double uniform() { return unit_interval(next()); }  ///< [0, 1), 53 random bits
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double normal();                             ///< N(0, 1), Box–Muller (both deviates used)
  std::array<std::uint64_t, 5> state() const;  ///< 4 words of state + the cached normal's bits (0 if none)
  void set_state(const std::array<std::uint64_t, 5>& s);

 private:
  std::uint64_t s_[4];
  bool have_spare_ = false;
  double spare_ = 0;
};

}  // namespace holocl

#pragma once
// Random numbers and random pupils. The generator is xoshiro256** seeded through SplitMix64, and uniform and
// normal deviates are computed here (not by <random>'s implementation-defined distributions), so a seed gives
// the same pupils and the same initial phase on every platform, and a checkpoint restores the stream exactly.
#include <array>
#include <cstdint>
#include <vector>

#include "holocl/optics.hpp"
#include "holocl/pupil.hpp"

namespace holocl {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1);
  std::uint64_t next();
  double uniform();                       ///< [0, 1), 53 random bits
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double normal();                        ///< N(0, 1), Box–Muller (both deviates used)
  std::array<std::uint64_t, 5> state() const;  ///< 4 words of state + the cached normal's bits (0 if none)
  void set_state(const std::array<std::uint64_t, 5>& s);

 private:
  std::uint64_t s_[4];
  bool have_spare_ = false;
  double spare_ = 0;
};

/// Pupil distribution of SLFH training (defaults: physics.md §7.2):
///   d ~ U[d_min_frac·E_b, d_max_frac·E_b];  centre (x, y) ~ U over |x|, |y| ≤ E_b/2 − d/2 (the disk stays inside
///   the blue eyebox E_b, the one every colour shares);  z ~ U[z_min_mm, z_max_mm].
/// The same physical pupil serves every colour.
struct SamplerSettings {
  double d_min_frac = 1.0 / 8.0;
  double d_max_frac = 1.0 / 2.0;
  double z_min_mm = 0.0;
  double z_max_mm = 20.0;
  void validate(const std::string& what) const;
  /// Sets d_min_frac and d_max_frac from diameters in mm of the optics' blue eyebox E_b; expects
  /// 0 < lo_mm ≤ hi_mm ≤ E_b (else holocl::Error naming `what`).
  void set_diameters_mm(const Optics& optics, double lo_mm, double hi_mm,
                        const std::string& what = "SamplerSettings.diameters");
};

class PupilSampler {
 public:
  PupilSampler(const Optics& optics, SamplerSettings settings, std::uint64_t seed);
  Pupil next();
  std::vector<Pupil> sample(std::size_t count);
  Rng& rng() noexcept { return rng_; }
  const SamplerSettings& settings() const noexcept { return settings_; }

 private:
  double eyebox_;
  SamplerSettings settings_;
  Rng rng_;
};

}  // namespace holocl

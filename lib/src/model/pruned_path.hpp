#pragma once
// The pupil-band-limited path of CoherentModel (docs/pruning.md). A pupil passes only a box of the Fourier plane,
// so its field, its intensity and the intensity's adjoint live in a band that a small grid holds exactly: the
// pupil's spectrum is cropped into that grid (shifted to the pupil's centre bin), transformed there, compared with
// the target low-passed to the same band, and its adjoint added back into the pupil's box of the full-grid
// accumulator. The gradient is the full path's; the loss adds the target's energy outside the band.
//
// The path owns its plan, its small-grid buffers and kernels (built on the first pruned pupil, so a run that never
// prunes compiles and allocates nothing here). What it shares with the full path comes in per call: the modes'
// spectra and adjoint accumulators, and the residual step, which is the full path's kernels run at the small size.
#include <boost/compute/buffer.hpp>
#include <boost/compute/kernel.hpp>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "holocl/coherent.hpp"

namespace holocl::detail {

class PrunedPath {
 public:
  /// The full path's state a pruned pupil reads (spectra, per-line wavelengths) and adds into (adjoints).
  struct Modes {
    const std::vector<Mode>& modes;
    const std::vector<boost::compute::buffer>& spectrum;   ///< per mode, the full grid's U_km
    std::vector<boost::compute::buffer>& adjoint;          ///< per mode, the accumulated adjoint spectrum
    const std::vector<boost::compute::buffer>& lambda_mm;  ///< per line, the channels' wavelengths
    bool image = false;                                    ///< the residual step needs an image buffer (modes > 1)
  };
  /// The residual step on a rows × cols grid: from the band-limited target and the modes' fields, each field's
  /// adjoint source in place and the residual's partial sums (into the caller's partials buffer).
  using Residual = std::function<void(std::size_t rows, std::size_t cols, const boost::compute::buffer& target,
                                      std::vector<boost::compute::buffer>& fields, boost::compute::buffer& image)>;

  PrunedPath(Device& device, const Optics& optics, Precision precision, FftBackend backend, int vec,
             std::size_t band_run, std::string spectrum_defines);

  /// The small grid `p` would use; pruned only when `enabled` and its pixels are at most `max_fraction` of the
  /// full grid's.
  PrunePlan plan(const Pupil& p, bool enabled, double max_fraction) const;
  /// One pruned pupil against `target` (the full-size target image): fields on the small grid, the residual step,
  /// adjoints into the boxes. Returns the target's energy outside the band (Σ T² over the full grid minus the
  /// band's share); the caller reads the residual's partial sums and scales them by full/small pixels.
  double evaluate(const Pupil& p, const PrunePlan& plan, const Modes& m, const boost::compute::buffer& target,
                  const Residual& residual);

  std::size_t device_bytes() const;
  std::size_t small_fft_count() const noexcept { return small_fft_count_; }
  void set_stage_hook(std::function<void(const char*)> hook) { stage_hook_ = std::move(hook); }

 private:
  void stage(const char* name);
  void reserve(const PrunePlan& plan, const Modes& m);
  void set_band_args(boost::compute::kernel& k, unsigned first, const Pupil& p, const PrunePlan& plan, double gain,
                     std::size_t line, const Modes& m);
  double band_limited_target(const PrunePlan& plan, const boost::compute::buffer& target, FftPlan& small_fft);
  /// Σ x² over a channels × rows × cols image, per-row sums on the device, their sum in double on the host.
  double energy(const boost::compute::buffer& image, std::size_t rows, std::size_t cols);

  Device& device_;
  Optics optics_;
  Precision precision_;
  FftBackend backend_;
  int vec_;
  std::size_t band_run_;
  std::string spectrum_defines_;
  std::function<void(const char*)> stage_hook_;
  std::vector<boost::compute::buffer> small_;   ///< per mode: the pupil's field on the small grid
  std::vector<boost::compute::buffer> centre_;  ///< per line: the small grid's centre bins
  boost::compute::buffer small_t_, small_treal_, small_image_, rowspec_, colspec_;
  boost::compute::buffer energy_;  ///< per-row sums of squares (row_sum_squares)
  boost::compute::kernel k_crop_, k_accbox_, k_bandcols_, k_bandrows_, k_r2c_, k_re_, k_energy_;
  std::size_t small_fft_count_ = 0;
};

}  // namespace holocl::detail

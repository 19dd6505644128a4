#pragma once
// The coherent half of SLFH: what an eye (camera) sees through a pupil, and the hand-written adjoint of the
// L2 loss against target images (physics.md §1, §2, §4; docs/conventions.md).
//
// Forward, per channel c and pupil j:  U = FFT(e^{iφ_c});  v_j = IFFT(P_j·H_j·U) (cropped to the SLM when padded);
// I_j = |v_j|². With unit illumination a constant phase seen through the whole eyebox at z = 0 gives I = 1.
// Loss:  L = (1/B)·Σ_j mean_{c,x} (s_c·I_j − T_j)²  (mean over channels and pixels, as PyTorch's mse_loss on a
// [B, C, H, W] tensor). Gradients by the adjoint chain: the residual spectra of the B pupils are accumulated in
// the Fourier domain and transformed back once: 2B + 2 FFTs per channel per evaluation.
#include <boost/compute/buffer.hpp>
#include <functional>
#include <memory>
#include <vector>

#include "holocl/device.hpp"
#include "holocl/fft.hpp"
#include "holocl/optics.hpp"
#include "holocl/pupil.hpp"

namespace holocl {

struct LossResult {
  double loss = 0;                  ///< L as defined above
  std::vector<double> grad_scale;   ///< ∂L/∂s_c per channel
  std::vector<double> pupil_loss;   ///< each pupil's share of L (sums to loss)
};

/// Fills `target` ([channels][rows][cols] reals of the model's precision) with pupil j's target image.
using TargetFn = std::function<void(std::size_t j, const Pupil& pupil, boost::compute::buffer& target)>;

class CoherentModel {
 public:
  CoherentModel(Device& device, const Optics& optics, Precision precision = Precision::f32,
                FftBackend fft = FftBackend::automatic);

  const Optics& optics() const noexcept { return optics_; }
  Precision precision() const noexcept { return precision_; }
  Device& device() noexcept { return device_; }
  FftBackend fft_backend() const noexcept { return fft_->backend(); }
  /// Vector width (HOLOCL_VEC) the math-heavy kernels were built with for this optics.
  int vector_width() const noexcept { return vec_; }
  /// Reals in one image [channels][rows][cols].
  std::size_t image_size() const { return optics_.channels() * optics_.rows * optics_.cols; }
  /// A new device buffer for an image (phase, intensity, target or gradient) of the model's precision.
  boost::compute::buffer make_image() const;

  /// Computes and keeps the spectrum U = FFT(e^{iφ}) of `phase` for the views that follow (1 FFT per channel).
  void set_phase(const boost::compute::buffer& phase);
  /// I = |IFFT(P·H·U)|² for the phase last given to set_phase; `intensity` gets [channels][rows][cols].
  void view(const Pupil& pupil, boost::compute::buffer& intensity);

  /// L, ∂L/∂s and ∂L/∂φ (into grad_phase, an image) for B pupils. targets(j, pupil, buffer) fills pupil j's
  /// target. Pupils are validated against the optics before any device work.
  LossResult loss_and_gradient(const boost::compute::buffer& phase, const std::vector<double>& scale,
                               const std::vector<Pupil>& pupils, const TargetFn& targets,
                               boost::compute::buffer& grad_phase);
  /// Same, with one target image per pupil.
  LossResult loss_and_gradient(const boost::compute::buffer& phase, const std::vector<double>& scale,
                               const std::vector<Pupil>& pupils, const std::vector<boost::compute::buffer>& targets,
                               boost::compute::buffer& grad_phase);

  /// P·H on the computational grid for every channel (diagnostics and tests): [channels][mrows][mcols] complex.
  void pupil_gain(const Pupil& pupil, boost::compute::buffer& out);
  /// FFTs enqueued by this model so far (each batched transform counts once per channel).
  std::size_t fft_count() const noexcept { return fft_count_; }

 private:
  void check_image(const boost::compute::buffer& b, const char* what) const;
  void set_pupil_args(boost::compute::kernel& k, unsigned first, const Pupil& p);

  Device& device_;
  Optics optics_;
  Precision precision_;
  std::shared_ptr<FftPlan> fft_;
  boost::compute::buffer lambda_, spectrum_, work_, adjoint_, target_, scale_, partials_;
  boost::compute::kernel k_field_, k_grad_, k_apply_, k_accumulate_, k_gain_, k_intensity_, k_residual_;
  std::size_t stride_ = 64;
  int vec_ = 1;
  std::size_t fft_count_ = 0;
  bool have_phase_ = false;
};

}  // namespace holocl

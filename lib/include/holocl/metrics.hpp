#pragma once
// Image-quality metrics on the device (docs/evaluation.md, docs/physics.md §7.3).
//
// Both images are linear intensities [channels][rows][cols] of the Metrics' precision. The compared image is
// s_c·I (one scale per channel); both it and the target T are divided by the target's peak (the maximum of T
// over all channels and pixels) and clipped to [0, 1] before any metric:
//   a = clip(s_c·I / peak, 0, 1),  b = clip(T / peak, 0, 1).
// PSNR = 10·log10(1 / MSE) with MSE = mean over every channel and pixel of (a − b)², capped at psnr_cap_db
// (MSE = 0 gives the cap, never Inf). SSIM is Wang et al. (2004) with an 11×11 Gaussian window of σ = 1.5
// (normalized to sum 1), C1 = (0.01·L)², C2 = (0.03·L)², L = 1, evaluated on the 'valid' window positions only
// (no padding: the map is (rows − 10) × (cols − 10), as in Wang's reference code and tf.image.ssim), averaged
// over the map per channel, then over channels.
// Sums run on the device per row lane (at most cols/64 values each, Kahan-compensated) and are added in double
// on the host, so the result does not lose precision with the pixel count.
#include <boost/compute/buffer.hpp>
#include <boost/compute/kernel.hpp>
#include <cstddef>
#include <vector>

#include "holocl/device.hpp"
#include "holocl/precision.hpp"

namespace holocl {

/// PSNR reported when the normalized images are identical (or closer than this): finite, so means stay finite.
inline constexpr double psnr_cap_db = 100.0;
/// SSIM window: 11 taps per axis, Gaussian σ = 1.5 (Wang et al. 2004).
inline constexpr std::size_t ssim_window = 11;
inline constexpr double ssim_sigma = 1.5;
inline constexpr double ssim_k1 = 0.01, ssim_k2 = 0.03;

struct ImageMetrics {
  double psnr = 0;                   ///< dB, ≤ psnr_cap_db
  double ssim = 0;                   ///< mean over channels of the per-channel mean SSIM
  double mse = 0;                    ///< of the normalized, clipped images, over all channels and pixels
  double peak = 0;                   ///< the target's peak the images were divided by
  std::vector<double> channel_mse;   ///< per channel
  std::vector<double> channel_ssim;  ///< per channel
};

/// PSNR in dB of a mean squared error on peak-1 images, capped at psnr_cap_db.
double psnr_from_mse(double mse);

class Metrics {
 public:
  /// Metrics of [channels][rows][cols] images in `precision`. rows and cols must be at least ssim_window.
  Metrics(Device& device, Precision precision, std::size_t channels, std::size_t rows, std::size_t cols);

  Precision precision() const noexcept { return precision_; }
  std::size_t channels() const noexcept { return channels_; }
  std::size_t rows() const noexcept { return rows_; }
  std::size_t cols() const noexcept { return cols_; }
  /// Reals in one image.
  std::size_t image_size() const noexcept { return channels_ * rows_ * cols_; }

  /// PSNR and SSIM of scale_c·intensity against target (see the header comment). Throws holocl::Error when a
  /// buffer is too small or a scale is not finite (before device work), and when either image holds a
  /// non-finite value or the target's peak is not positive (after the one pass that finds them).
  ImageMetrics compare(const boost::compute::buffer& intensity, const boost::compute::buffer& target,
                       const std::vector<double>& scale);
  /// Per-channel least-squares scale s*_c = Σ I·T / Σ I² (on the raw images). A channel with Σ I² = 0 (a black
  /// image, for which every scale is optimal) gets 0.
  std::vector<double> least_squares_scale(const boost::compute::buffer& intensity,
                                          const boost::compute::buffer& target);

 private:
  void check_image(const boost::compute::buffer& b, const char* what) const;
  double peak(const boost::compute::buffer& intensity, const boost::compute::buffer& target);

  Device& device_;
  Precision precision_;
  std::size_t channels_, rows_, cols_;
  std::size_t stride_ = 64;
  boost::compute::buffer scale_, window_, planes_, partials_;
  boost::compute::kernel k_peak_, k_sq_, k_ls_, k_h_, k_v_;
};

}  // namespace holocl

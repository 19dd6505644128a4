#pragma once
// A small real convolution over a stack of images [images][rows][cols] and its exact adjoint, on the device
// (kernels/convolve.cl): the SLM's fringing (holocl/slm.hpp) and the loss's image blur (OptimizeSettings::loss_blur_px).
#include <boost/compute/buffer.hpp>
#include <boost/compute/kernel.hpp>
#include <cstddef>
#include <vector>

#include "holocl/device.hpp"
#include "holocl/precision.hpp"

namespace holocl::detail {

class Convolution {
 public:
  enum class Edges { circular, replicated };
  /// `taps`: 2R + 1 values of a separable kernel (along columns, then rows), or, with `square`, an n×n kernel
  /// row-major (n odd). Replicated edges continue each border pixel beyond the image.
  Convolution(Device& device, Precision precision, std::size_t rows, std::size_t cols, std::size_t images,
              const std::vector<double>& taps, bool square, Edges edges);

  std::size_t size() const noexcept { return rows_ * cols_ * images_; }
  /// out = K ∗ in and out = Kᵀ in; `in` and `out` are distinct buffers of size() reals.
  void forward(const boost::compute::buffer& in, boost::compute::buffer& out) { apply(in, out, false); }
  void adjoint(const boost::compute::buffer& in, boost::compute::buffer& out) { apply(in, out, true); }
  std::size_t device_bytes() const;

 private:
  void apply(const boost::compute::buffer& in, boost::compute::buffer& out, bool adjoint);

  Device* device_;
  Precision precision_;
  std::size_t rows_, cols_, images_;
  int radius_;
  bool square_;
  int edge_;
  boost::compute::buffer taps_, tmp_;
  boost::compute::kernel k_;
};

}  // namespace holocl::detail

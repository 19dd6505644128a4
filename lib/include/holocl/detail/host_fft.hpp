#pragma once
// Double-precision FFTW on host arrays: the reference every device FFT and model is tested against.
// Same convention as holocl::FftPlan (forward unnormalized e^{−i2πkn/N}, inverse ×1/N).
#include <complex>
#include <cstddef>
#include <vector>

#include "holocl/fft.hpp"

namespace holocl::host {

/// In-place 2-D transform of `batch` row-major rows × cols images, double precision.
void fft2d(std::vector<std::complex<double>>& data, std::size_t rows, std::size_t cols, std::size_t batch,
           FftDirection direction);

/// Relative L2 error ‖a − b‖ / ‖b‖ (b the reference); 0 when both are zero.
double rel_l2(const std::vector<std::complex<double>>& a, const std::vector<std::complex<double>>& b);

}  // namespace holocl::host

#pragma once
// The registration dot pattern (docs/calibration.md, "Registration"), shared by the probes and the tests.
#include <array>
#include <cstddef>
#include <vector>

namespace holocl::detail {

/// The dot centres on a rows × cols SLM (column, row): a grid spaced by a tenth of the shorter side (at least 8
/// pixels), centred, at least half a spacing from every edge.
std::vector<std::array<double, 2>> dot_centres(std::size_t rows, std::size_t cols);
/// The dot spacing dot_centres uses, pixels.
double dot_spacing(std::size_t rows, std::size_t cols);
/// The phase that shows them: 0 inside a disk of a sixth of the spacing around each centre, a 0/π checkerboard
/// elsewhere. The checkerboard's light sits at the Fourier grid's corner, outside a centred pupil no wider than
/// the eyebox, so the camera sees bright dots on the zero order's faint floor.
std::vector<float> dot_phase(std::size_t rows, std::size_t cols, const std::vector<std::array<double, 2>>& dots);

/// h (row-major 3 × 3) applied to (x, y, 1), divided through.
std::array<double, 2> apply_homography(const std::array<double, 9>& h, double x, double y);
/// The inverse of h (its adjugate; a homography is defined up to scale).
std::array<double, 9> invert_homography(const std::array<double, 9>& h);

/// The band-limited image between samples: Lanczos-4, taps floor(x) − 3 … floor(x) + 4. An intensity seen through
/// a pupil holds frequencies up to two thirds of Nyquist and more; a cubic loses a third of the amplitude there at a
/// half-pixel shift, Lanczos-4 a fraction of a percent (docs/calibration.md, "Registration").
constexpr int lanczos_taps = 8;
/// The weights of the taps for a sample at `t` past floor(x), normalized to sum 1.
void lanczos_weights(double t, double w[lanczos_taps]);
/// `src` (rows × cols) at (x, y): `outside` says what a tap beyond the grid reads (nullptr: the sample is refused and
/// false returned).
bool lanczos_sample(const float* src, long rows, long cols, double x, double y, double& out, const double* outside);

}  // namespace holocl::detail

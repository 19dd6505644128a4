// The fit's starting Zernike terms from the captures' local image shifts (tilt_start.hpp).
#include "calibrate/tilt_start.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>

#include "holocl/detail/host_fft.hpp"
#include "holocl/display.hpp"

namespace holocl::detail {
namespace {

struct Shift {
  double x = 0, y = 0;
  bool clear = false;
};

// Where `capture` matches `pred` shifted: the peak of their masked, mean-removed cross-correlation within a quarter
// of the grid, to a fraction of a pixel by a parabola through the peak and its neighbours. capture(r) ≈ pred(r − s).
Shift correlation_shift(const float* capture, const std::uint8_t* mask, const std::vector<double>& pred,
                        std::size_t rows, std::size_t cols) {
  const std::size_t n = rows * cols;
  double mc = 0, mp = 0, kept = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (mask[i]) {
      mc += capture[i];
      mp += pred[i];
      ++kept;
    }
  if (kept < 0.5 * double(n)) return {};
  mc /= kept;
  mp /= kept;
  std::vector<std::complex<double>> ab(2 * n);  // capture, then prediction: one batched transform
  double ea = 0, eb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ab[i] = mask[i] ? capture[i] - mc : 0.0;
    ab[n + i] = mask[i] ? pred[i] - mp : 0.0;
    ea += std::norm(ab[i]);
    eb += std::norm(ab[n + i]);
  }
  if (!(ea > 0 && eb > 0)) return {};
  host::fft2d(ab, rows, cols, 2, FftDirection::forward);
  std::vector<std::complex<double>> a(n);
  for (std::size_t i = 0; i < n; ++i) a[i] = ab[i] * std::conj(ab[n + i]);
  host::fft2d(a, rows, cols, 1, FftDirection::inverse);  // Σ_r capture(r + τ)·pred(r)
  const long R = long(rows), C = long(cols), reach_r = R / 4, reach_c = C / 4;
  auto at = [&](long dy, long dx) { return a[std::size_t(((dy % R + R) % R) * C + (dx % C + C) % C)].real(); };
  long by = 0, bx = 0;
  double best = -1e300;
  for (long dy = -reach_r; dy <= reach_r; ++dy)
    for (long dx = -reach_c; dx <= reach_c; ++dx)
      if (at(dy, dx) > best) {
        best = at(dy, dx);
        by = dy;
        bx = dx;
      }
  Shift s;
  s.clear = best > 0.3 * std::sqrt(ea * eb);  // a clear peak correlates at least 0.3
  auto vertex = [](double m, double z, double p) {
    const double den = m - 2 * z + p;
    return den < 0 ? 0.5 * (m - p) / den : 0.0;
  };
  s.x = double(bx) + vertex(at(by, bx - 1), best, at(by, bx + 1));
  s.y = double(by) + vertex(at(by - 1, bx), best, at(by + 1, bx));
  return s;
}

// The mean of ∂Z_j/∂x and ∂Z_j/∂y (per mm) over the part of a pupil inside the colour's Fourier plane (|x|, |y| ≤
// E/2), on a 9 × 9 grid over the pupil; false when under half the pupil lies inside.
bool mean_slopes(int j, const Pupil& pupil, double e, double radius, double& gx, double& gy) {
  const double h = 1e-4 * radius;
  auto z = [&](double X, double Y) { return zernike(j, std::hypot(X, Y) / radius, std::atan2(Y, X)); };
  std::size_t inside = 0, total = 0;
  gx = gy = 0;
  for (int a = 0; a < 9; ++a)
    for (int b = 0; b < 9; ++b) {
      const double X = pupil.x + (a - 4) / 8.0 * pupil.d, Y = pupil.y + (b - 4) / 8.0 * pupil.d;
      if (std::hypot(X - pupil.x, Y - pupil.y) > pupil.d / 2) continue;
      ++total;
      if (std::fabs(X) > e / 2 || std::fabs(Y) > e / 2) continue;
      ++inside;
      gx += (z(X + h, Y) - z(X - h, Y)) / (2 * h);
      gy += (z(X, Y + h) - z(X, Y - h)) / (2 * h);
    }
  if (2 * inside < total || inside == 0) return false;
  gx /= double(inside);
  gy /= double(inside);
  return true;
}

// Solves the symmetric positive definite n × n system a·x = b in place (Cholesky); false if it is singular.
bool solve_spd(std::vector<double>& a, std::vector<double>& b, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) {
    double d = a[k * n + k];
    for (std::size_t m = 0; m < k; ++m) d -= a[k * n + m] * a[k * n + m];
    if (!(d > 0)) return false;
    a[k * n + k] = std::sqrt(d);
    for (std::size_t i = k + 1; i < n; ++i) {
      double v = a[i * n + k];
      for (std::size_t m = 0; m < k; ++m) v -= a[i * n + m] * a[k * n + m];
      a[i * n + k] = v / a[k * n + k];
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t m = 0; m < i; ++m) b[i] -= a[i * n + m] * b[m];
    b[i] /= a[i * n + i];
  }
  for (std::size_t i = n; i-- > 0;) {
    for (std::size_t m = i + 1; m < n; ++m) b[i] -= a[m * n + i] * b[m];
    b[i] /= a[i * n + i];
  }
  return true;
}

}  // namespace

std::size_t speckle_tilt_start(const ChannelFit& fit, const std::vector<Probe>& probes, ChannelParams& p,
                               const Optics& optics, std::size_t c) {
  std::vector<std::size_t> unknowns;  // indices into p.waves
  for (std::size_t k = 0; k < fit.noll().size(); ++k)
    if (fit.noll()[k] <= 15) unknowns.push_back(k);
  if (unknowns.empty()) return 0;
  std::map<std::size_t, std::vector<double>> preds;
  fit.evaluate(p, probes, false, nullptr, nullptr,
               [&](const Shot& shot, const std::vector<double>& pred) { preds[shot.entry] = pred; });
  const double e = optics.eyebox_mm(c), radius = e / std::sqrt(2.0);
  const std::size_t n = unknowns.size();
  std::vector<double> ata(n * n, 0.0), atb(n, 0.0);
  std::size_t used = 0;
  std::vector<double> gx(n), gy(n);
  for (const Probe& probe : probes)
    for (const Shot& shot : probe.shots) {
      if (shot.held_out || !preds.count(shot.entry)) continue;
      Pupil at = shot.pupil;
      at.x += p.dx;
      at.y += p.dy;
      bool seen = true;
      for (std::size_t u = 0; u < n && seen; ++u)
        seen = mean_slopes(fit.noll()[unknowns[u]], at, e, radius, gx[u], gy[u]);
      if (!seen) continue;
      const Shift s = correlation_shift(shot.image, shot.mask, preds[shot.entry], optics.rows, optics.cols);
      if (!s.clear) continue;
      ++used;
      for (const auto& [g, shift] : {std::make_pair(&gx, s.x), std::make_pair(&gy, s.y)})
        for (std::size_t u = 0; u < n; ++u) {
          atb[u] += -e * (*g)[u] * shift;
          for (std::size_t v = 0; v < n; ++v) ata[u * n + v] += e * e * (*g)[u] * (*g)[v];
        }
    }
  if (2 * used < n) return 0;
  double trace = 0;
  for (std::size_t u = 0; u < n; ++u) trace += ata[u * n + u];
  for (std::size_t u = 0; u < n; ++u) ata[u * n + u] += 1e-3 * trace / double(n);  // terms the shots barely see stay
  if (!solve_spd(ata, atb, n)) return 0;
  for (std::size_t u = 0; u < n; ++u) p.waves[unknowns[u]] += atb[u];
  return used;
}

}  // namespace holocl::detail

// T13 (docs/physics.md §9): the coherent model and the light-field refocus describe the same scene. A textured plane at
// z0 = 5 mm becomes a coherent field with a fresh random diffuser per realization, u0 = ASM(√T·e^{iψ}, −z0); its
// light field is rendered in the same geometry. For pupils on and off axis, in and out of focus, the speckle-averaged
// coherent image through the pupil (divided by the fraction of bins the pupil passes) must match the light-field
// target (divided by Σw). The coherent side uses CoherentModel's own pupil·transfer gains (its sign and pupil
// mapping are what is being tested); the deliberately wrong light-field geometries — views shifted by u − p instead
// of u, and the parallax sign flipped — must do clearly worse.
#define BOOST_TEST_MODULE consistency
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <random>

#include "support/support.hpp"

namespace {

constexpr std::size_t N = 256;

Pupil pupil(double x, double y, double z, double d) {
  Pupil p;
  p.x = x, p.y = y, p.z = z, p.d = d;
  return p;
}

// x (N × N) filtered in place by a periodic Gaussian of σ px, through the host FFT.
void periodic_gaussian(test::cvec& x, double sigma) {
  host::fft2d(x, N, N, 1, FftDirection::forward);
  for (std::size_t r = 0; r < N; ++r)
    for (std::size_t c = 0; c < N; ++c) {
      const double fy = double(r < N / 2 ? long(r) : long(r) - long(N)) / N;
      const double fx = double(c < N / 2 ? long(c) : long(c) - long(N)) / N;
      x[r * N + c] *= std::exp(-2 * M_PI * M_PI * sigma * sigma * (fx * fx + fy * fy));
    }
  host::fft2d(x, N, N, 1, FftDirection::inverse);
}

// Periodic band-limited texture (Gaussian-blurred noise, σ px), in [0.05, 0.95]: periodic because the unpadded
// coherent model convolves circularly, so the light field wraps too.
std::vector<double> periodic_texture(double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  test::cvec x(N * N);
  for (auto& v : x) v = g(rng);
  periodic_gaussian(x, sigma);
  double lo = 1e300, hi = -1e300;
  for (auto& v : x) lo = std::min(lo, v.real()), hi = std::max(hi, v.real());
  std::vector<double> t(N * N);
  for (std::size_t k = 0; k < t.size(); ++k) t[k] = 0.05 + 0.9 * (x[k].real() - lo) / (hi - lo);
  return t;
}

// Periodic Gaussian blur of σ px (the comparison blur of T13).
std::vector<double> blur(const std::vector<double>& img, double sigma) {
  test::cvec x(img.begin(), img.end());
  periodic_gaussian(x, sigma);
  std::vector<double> out(img.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = x[k].real();
  return out;
}

// Host shift-and-add with wrapped borders and a chosen shift per view (for the wrong variants).
std::vector<double> shift_and_add(const LightField& lf, const std::vector<ViewWeight>& ws,
                                  const std::vector<std::pair<double, double>>& shifts) {
  std::vector<double> out(N * N, 0.0);
  for (std::size_t k = 0; k < ws.size(); ++k) {
    const float* p = lf.plane(ws[k].row, ws[k].col, 0);
    const double fx = std::floor(shifts[k].first), fy = std::floor(shifts[k].second);
    const double tx = shifts[k].first - fx, ty = shifts[k].second - fy;
    auto at = [&](long y, long x) {
      return double(
          p[std::size_t(((y % long(N)) + long(N)) % long(N)) * N + std::size_t(((x % long(N)) + long(N)) % long(N))]);
    };
    for (long y = 0; y < long(N); ++y)
      for (long x = 0; x < long(N); ++x) {
        const long x0 = x + long(fx), y0 = y + long(fy);
        out[std::size_t(y) * N + std::size_t(x)] +=
            ws[k].weight * ((1 - ty) * ((1 - tx) * at(y0, x0) + tx * at(y0, x0 + 1)) +
                            ty * ((1 - tx) * at(y0 + 1, x0) + tx * at(y0 + 1, x0 + 1)));
      }
  }
  return out;
}

double rel_rmse_inner(const std::vector<double>& a, const std::vector<double>& b, std::size_t border) {
  double num = 0, den = 0;
  for (std::size_t y = border; y < N - border; ++y)
    for (std::size_t x = border; x < N - border; ++x) {
      const double d = a[y * N + x] - b[y * N + x];
      num += d * d;
      den += b[y * N + x] * b[y * N + x];
    }
  return std::sqrt(num / den);
}

}  // namespace

BOOST_AUTO_TEST_CASE(t13_coherent_and_light_field_agree) {
  const Precision prec = device().supports(Precision::f64) ? Precision::f64 : Precision::f32;
  Optics o;
  o.rows = N, o.cols = N;
  o.wavelengths_nm = {520};
  o.phase_range_pi = {2};
  o.padding = 1;
  o.validate();
  const double z0 = 5.0;
  // σ = 5 px: features that survive the comparison blur and the defocus of a few pixels, so a wrong parallax of
  // 10–20 px shows, while speckle (R realizations) stays the dominant error of the correct geometry.
  const auto tex = periodic_texture(5.0, 3);

  // The light field of the plane: 9×9 views, b = E/8 (E = 26 mm at 520 nm), each view the texture shifted by
  // −z0·u/(f1·dx), periodically (the grid is the texture repeated).
  const auto g = LightFieldGeometry::for_optics(o, 9, 9);
  Scene s;
  s.name = "t13-plane";
  s.rows = N, s.cols = N;
  s.channels = {"Y"};
  SceneLayer L;
  L.name = "plane";
  L.z_mm = z0;
  s.layers = {L};
  s.margin = s.margin_needed(g);
  s.layers[0].rows = s.grid_rows(), s.layers[0].cols = s.grid_cols();
  s.layers[0].alpha.assign(s.grid_rows() * s.grid_cols(), 1.0f);
  s.layers[0].color.resize(s.layers[0].alpha.size());
  for (std::size_t r = 0; r < s.grid_rows(); ++r)
    for (std::size_t c = 0; c < s.grid_cols(); ++c)
      s.layers[0].color[r * s.grid_cols() + c] =
          float(tex[((r + N - s.margin % N) % N) * N + (c + N - s.margin % N) % N]);
  const LightField lf = render_scene(s, g);
  RefocusOptions ro;
  ro.border = Border::wrap;
  Refocuser refocuser(device(), lf, prec, ro);

  // The coherent side: U_r = FFT(√T·e^{iψ_r}); the image through pupil j is IFFT(G_j·H_{−z0}·U_r), G_j = P·H_z from
  // the model, H_{−z0} the model's transfer function through a pupil larger than the eyebox.
  CoherentModel model(device(), o, prec);
  auto gain = [&](const Pupil& p) {
    bc::buffer b(device().context(), N * N * 2 * real_size(prec));
    model.pupil_gain(p, b);
    return test::download(b, N * N, prec);
  };
  const test::cvec back = gain(pupil(0, 0, -z0, 1.5 * o.eyebox_mm(0)));
  // In focus and defocused on axis, then off-axis pupils refocused away from z0 (where wrong geometries show).
  // Diameters ≥ 5 mm: smaller pupils pass fewer bins, and their coarser speckle would dominate the error.
  const std::vector<Pupil> pupils = {pupil(0, 0, z0, 8),  pupil(0, 0, 0, 8),  pupil(6, 0, 10, 6),
                                     pupil(-5, 4, 12, 5), pupil(0, -7, 1, 6), pupil(4, 5, 15, 5)};
  std::vector<test::cvec> gains;
  std::vector<double> fraction;
  for (const auto& p : pupils) {
    test::cvec G = gain(p);
    double f = 0;
    for (auto& v : G) f += std::norm(v);
    fraction.push_back(f / double(N * N));
    for (std::size_t k = 0; k < G.size(); ++k) G[k] *= back[k];
    gains.push_back(std::move(G));
  }
  const int R = 48;
  std::vector<std::vector<double>> coherent(pupils.size(), std::vector<double>(N * N, 0.0));
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  for (int r = 0; r < R; ++r) {
    test::cvec U(N * N);
    for (std::size_t k = 0; k < U.size(); ++k) U[k] = std::polar(std::sqrt(tex[k]), phase(rng));
    host::fft2d(U, N, N, 1, FftDirection::forward);
    for (std::size_t j = 0; j < pupils.size(); ++j) {
      test::cvec V(N * N);
      for (std::size_t k = 0; k < V.size(); ++k) V[k] = gains[j][k] * U[k];
      host::fft2d(V, N, N, 1, FftDirection::inverse);
      for (std::size_t k = 0; k < V.size(); ++k) coherent[j][k] += std::norm(V[k]) / (R * fraction[j]);
    }
  }

  const std::size_t border = 32;
  const double pitch_mm = o.pitch_mm();
  double sum_ok = 0, sum_rel = 0, sum_flip = 0;
  for (std::size_t j = 0; j < pupils.size(); ++j) {
    const Pupil& p = pupils[j];
    const auto ws = refocuser.weights(p);
    double sw = 0;
    for (const auto& w : ws) sw += w.weight;
    bc::buffer t(device().context(), refocuser.target_elements() * real_size(prec));
    refocuser.refocus(p, t);
    auto target = test::download_real(t, refocuser.target_elements(), prec);
    for (auto& v : target) v /= sw;
    // Wrong geometries: views shifted by their position relative to the pupil centre, or with the parallax flipped.
    std::vector<std::pair<double, double>> rel, flip;
    for (const auto& w : ws) {
      rel.emplace_back(-p.z * (g.view_x_mm(w.col) - p.x) / (o.f1_mm * pitch_mm),
                       -p.z * (g.view_y_mm(w.row) - p.y) / (o.f1_mm * pitch_mm));
      flip.emplace_back(-w.shift_x_px, -w.shift_y_px);
    }
    auto wrong_rel = shift_and_add(lf, ws, rel), wrong_flip = shift_and_add(lf, ws, flip);
    for (auto* v : {&wrong_rel, &wrong_flip})
      for (auto& x : *v) x /= sw;
    const auto c = blur(coherent[j], 3.0);
    const double e_ok = rel_rmse_inner(c, blur(target, 3.0), border);
    const double e_rel = rel_rmse_inner(c, blur(wrong_rel, 3.0), border);
    const double e_flip = rel_rmse_inner(c, blur(wrong_flip, 3.0), border);
    BOOST_TEST_MESSAGE("pupil " << p.to_string() << ": rel RMSE correct " << e_ok << ", u − p " << e_rel << ", flipped "
                                << e_flip << " (bin fraction " << fraction[j] << ", Σw " << sw << ")");
    // docs/physics.md §9 T13: tolerance 0.08. Measured here 0.046–0.070 with R = 48, and 0.025–0.044 with R = 192: the
    // error falls as 1/√R, i.e. it is speckle, not geometry. The wrong geometries measured 0.08–0.26.
    BOOST_TEST(e_ok <= 0.08);
    sum_ok += e_ok * e_ok, sum_rel += e_rel * e_rel, sum_flip += e_flip * e_flip;
  }
  // Over all pupils the wrong geometries must do at least twice as badly (on-axis or in-focus pupils cannot tell
  // them apart, so the comparison is over the set).
  const double rms_ok = std::sqrt(sum_ok / pupils.size()), rms_rel = std::sqrt(sum_rel / pupils.size()),
               rms_flip = std::sqrt(sum_flip / pupils.size());
  BOOST_TEST_MESSAGE("RMS over pupils: correct " << rms_ok << ", u − p " << rms_rel << ", flipped " << rms_flip);
  BOOST_TEST(rms_rel >= 2 * rms_ok);
  BOOST_TEST(rms_flip >= 2 * rms_ok);
}

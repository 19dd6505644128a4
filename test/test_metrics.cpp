// Device PSNR / SSIM / least-squares scale against a direct host implementation in double (docs/evaluation.md).
#define BOOST_TEST_MODULE metrics
#include <boost/test/data/test_case.hpp>
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <random>

#include "holocl/metrics.hpp"
#include "support/support.hpp"

namespace bdata = boost::unit_test::data;

namespace {

struct Dims {
  std::size_t C, R, W;
  std::size_t n() const { return C * R * W; }
};

// The definitions of docs/evaluation.md written out literally: 2-D window, 'valid' positions, one channel at a time.
struct HostMetrics {
  double psnr, ssim, mse;
  std::vector<double> channel_ssim;
};

HostMetrics host_metrics(const std::vector<double>& I, const std::vector<double>& T, const std::vector<double>& s,
                         Dims d) {
  double peak = -1e300;
  for (double t : T) peak = std::max(peak, t);
  auto clip = [](double v) { return std::min(1.0, std::max(0.0, v)); };
  std::vector<double> a(d.n()), b(d.n());
  for (std::size_t c = 0; c < d.C; ++c)
    for (std::size_t i = 0; i < d.R * d.W; ++i) {
      const std::size_t k = c * d.R * d.W + i;
      a[k] = clip(s[c] * I[k] / peak);
      b[k] = clip(T[k] / peak);
    }
  HostMetrics h{};
  double se = 0;
  for (std::size_t k = 0; k < d.n(); ++k) se += (a[k] - b[k]) * (a[k] - b[k]);
  h.mse = se / double(d.n());
  h.psnr = h.mse == 0 ? 100.0 : std::min(100.0, 10 * std::log10(1.0 / h.mse));
  double g[11][11], gs = 0;
  for (int i = 0; i < 11; ++i)
    for (int j = 0; j < 11; ++j) gs += g[i][j] = std::exp(-((i - 5) * (i - 5) + (j - 5) * (j - 5)) / (2 * 1.5 * 1.5));
  for (auto& row : g)
    for (double& v : row) v /= gs;
  const double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;
  double mean = 0;
  for (std::size_t c = 0; c < d.C; ++c) {
    const double* A = a.data() + c * d.R * d.W;
    const double* B = b.data() + c * d.R * d.W;
    double sum = 0;
    for (std::size_t y = 0; y + 11 <= d.R; ++y)
      for (std::size_t x = 0; x + 11 <= d.W; ++x) {
        double ma = 0, mb = 0, aa = 0, bb = 0, ab = 0;
        for (int i = 0; i < 11; ++i)
          for (int j = 0; j < 11; ++j) {
            const double va = A[(y + i) * d.W + x + j], vb = B[(y + i) * d.W + x + j], w = g[i][j];
            ma += w * va, mb += w * vb, aa += w * va * va, bb += w * vb * vb, ab += w * va * vb;
          }
        const double sa = aa - ma * ma, sb = bb - mb * mb, sab = ab - ma * mb;
        sum += ((2 * ma * mb + C1) * (2 * sab + C2)) / ((ma * ma + mb * mb + C1) * (sa + sb + C2));
      }
    h.channel_ssim.push_back(sum / double((d.R - 10) * (d.W - 10)));
    mean += h.channel_ssim.back();
  }
  h.ssim = mean / double(d.C);
  return h;
}

// A smooth random scene (structure at several scales, so SSIM is informative) in [0, amplitude].
// f(value, channel) applied to every value of an image of d.
template <class F>
std::vector<double> per_channel(std::vector<double> v, Dims d, F f) {
  for (std::size_t c = 0; c < d.C; ++c)
    for (std::size_t i = 0; i < d.R * d.W; ++i) v[c * d.R * d.W + i] = f(v[c * d.R * d.W + i], c);
  return v;
}

std::vector<double> scene(Dims d, unsigned seed, double amplitude = 1.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> v(d.n());
  const double fx = 0.05 + 0.3 * u(rng), fy = 0.05 + 0.3 * u(rng), ph = 6 * u(rng);
  for (std::size_t c = 0; c < d.C; ++c)
    for (std::size_t y = 0; y < d.R; ++y)
      for (std::size_t x = 0; x < d.W; ++x)
        v[(c * d.R + y) * d.W + x] =
            amplitude * (0.5 + 0.3 * std::sin(fx * x + fy * y + ph + c) + 0.2 * (u(rng) - 0.5));
  return v;
}

std::vector<double> perturb(const std::vector<double>& t, unsigned seed, double noise) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  std::vector<double> v(t);
  for (auto& x : v) x = std::max(0.0, x + n(rng));
  return v;
}

const std::vector<Precision> precisions = {Precision::f32, Precision::f64};
// The float path differs from the double host only by rounding of the normalized pixels, of the 11-tap filter
// sums and of the lane sums: observed |ΔSSIM| ≈ 1e-8, |ΔPSNR| ≈ 6e-7 dB on 3×23×37; the bounds leave ~30× slack
// and are still far below any metric difference worth reporting.
double ssim_tol(Precision p) { return p == Precision::f32 ? 1e-6 : 1e-12; }
double psnr_tol(Precision p) { return p == Precision::f32 ? 2e-5 : 1e-9; }

}  // namespace

BOOST_DATA_TEST_CASE(matches_host_reference, bdata::make(precisions), p) {
  // Odd sizes exercise the kernels' tail guards (launch sizes round up to multiples of 8).
  const Dims d{3, 23, 37};
  const auto T = scene(d, 1), I = perturb(T, 2, 0.08);
  const std::vector<double> s = {1.0, 0.9, 1.1};
  Metrics m(device(), p, d.C, d.R, d.W);
  bc::buffer bi = test::upload_real(I, p), bt = test::upload_real(T, p);
  const ImageMetrics got = m.compare(bi, bt, s);
  const HostMetrics want = host_metrics(I, T, s, d);
  BOOST_TEST_MESSAGE(p << ": psnr " << got.psnr << " (host " << want.psnr << ", Δ " << got.psnr - want.psnr
                       << "), ssim " << got.ssim << " (host " << want.ssim << ", Δ " << got.ssim - want.ssim << ")");
  BOOST_TEST(std::fabs(got.psnr - want.psnr) < psnr_tol(p));
  BOOST_TEST(std::fabs(got.ssim - want.ssim) < ssim_tol(p));
  BOOST_TEST(std::fabs(got.mse - want.mse) < 1e-6 * want.mse);
  for (std::size_t c = 0; c < d.C; ++c) BOOST_TEST(std::fabs(got.channel_ssim[c] - want.channel_ssim[c]) < ssim_tol(p));
  // A meaningful, non-trivial comparison.
  BOOST_TEST(want.ssim < 0.95);
  BOOST_TEST(want.ssim > 0.1);
}

BOOST_AUTO_TEST_CASE(float_agrees_with_double) {
  const Dims d{1, 64, 80};
  const auto T = scene(d, 3), I = perturb(T, 4, 0.05);
  std::vector<ImageMetrics> r;
  for (Precision p : precisions) {
    Metrics m(device(), p, d.C, d.R, d.W);
    bc::buffer bi = test::upload_real(I, p), bt = test::upload_real(T, p);
    r.push_back(m.compare(bi, bt, {1.0}));
  }
  BOOST_TEST(std::fabs(r[0].psnr - r[1].psnr) < psnr_tol(Precision::f32));
  BOOST_TEST(std::fabs(r[0].ssim - r[1].ssim) < ssim_tol(Precision::f32));
}

BOOST_DATA_TEST_CASE(identical_images_give_ssim_one_and_the_psnr_cap, bdata::make(precisions), p) {
  const Dims d{3, 16, 21};
  const auto T = scene(d, 5, 7.5);  // peak ≠ 1: normalization by the target peak
  Metrics m(device(), p, d.C, d.R, d.W);
  bc::buffer bt = test::upload_real(T, p);
  const ImageMetrics r = m.compare(bt, bt, {1.0, 1.0, 1.0});
  BOOST_TEST(r.mse == 0.0);
  BOOST_TEST(r.psnr == psnr_cap_db);
  BOOST_TEST(std::isfinite(r.psnr));
  BOOST_TEST(std::fabs(r.ssim - 1.0) < (p == Precision::f32 ? 1e-5 : 1e-12));
}

BOOST_DATA_TEST_CASE(constant_images_give_the_closed_form_ssim, bdata::make(precisions), p) {
  // Constant a and b: σ = 0 everywhere, so SSIM = (2ab + C1)/(a² + b² + C1) exactly (independent of the window).
  const Dims d{1, 15, 18};
  const double a = 0.3, b = 0.6, C1 = 1e-4;
  Metrics m(device(), p, d.C, d.R, d.W);
  bc::buffer bi = test::upload_real(std::vector<double>(d.n(), a), p);
  bc::buffer bt = test::upload_real(std::vector<double>(d.n(), b), p);
  // The target's peak is b: a/b = 0.5 and b/b = 1 after normalization.
  const ImageMetrics r = m.compare(bi, bt, {1.0});
  const double x = a / b, y = 1.0;
  BOOST_TEST(std::fabs(r.ssim - (2 * x * y + C1) / (x * x + y * y + C1)) < (p == Precision::f32 ? 1e-5 : 1e-12));
  BOOST_TEST(std::fabs(r.psnr - 10 * std::log10(1 / ((x - y) * (x - y)))) < psnr_tol(p));
}

BOOST_DATA_TEST_CASE(known_mse_gives_exact_psnr, bdata::make(precisions), p) {
  // Target in [0.2, 0.8] with a single peak pixel; the image is the target ± δ (checkerboard) except at the
  // peak, so nothing clips and MSE = δ²·(N − 1)/N exactly. Both are scaled by 4: only the ratio to the peak counts.
  const Dims d{2, 12, 15};
  const double delta = 0.05, k = 4.0;
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(0.2, 0.8);
  std::vector<double> T(d.n()), I(d.n());
  for (std::size_t i = 0; i < d.n(); ++i) T[i] = u(rng);
  T[17] = 1.0;
  for (std::size_t i = 0; i < d.n(); ++i) I[i] = i == 17 ? T[i] : T[i] + ((i % 2) ? delta : -delta);
  for (std::size_t i = 0; i < d.n(); ++i) T[i] *= k, I[i] *= k;
  const double N = double(d.n()), mse = delta * delta * (N - 1) / N;
  Metrics m(device(), p, d.C, d.R, d.W);
  bc::buffer bi = test::upload_real(I, p), bt = test::upload_real(T, p);
  const ImageMetrics r = m.compare(bi, bt, {1.0, 1.0});
  BOOST_TEST(std::fabs(r.peak - k) < 1e-6 * k);
  BOOST_TEST(std::fabs(r.mse - mse) < (p == Precision::f32 ? 1e-5 : 1e-12) * mse);
  BOOST_TEST(std::fabs(r.psnr - 10 * std::log10(1 / mse)) < psnr_tol(p));
  BOOST_TEST(psnr_from_mse(0.01) == 20.0);
  BOOST_TEST(psnr_from_mse(0.0) == psnr_cap_db);
  BOOST_TEST(psnr_from_mse(1e-30) == psnr_cap_db);
}

BOOST_DATA_TEST_CASE(scale_is_applied_per_channel_before_clipping, bdata::make(precisions), p) {
  const Dims d{3, 14, 19};
  const auto T = scene(d, 7);
  // I = T / a_c: with scale a_c the image equals the target; with 1 it is off, and with a large scale it clips.
  const std::vector<double> a = {2.0, 0.5, 4.0};
  const auto I = per_channel(T, d, [&](double v, std::size_t c) { return v / a[c]; });
  Metrics m(device(), p, d.C, d.R, d.W);
  bc::buffer bi = test::upload_real(I, p), bt = test::upload_real(T, p);
  const ImageMetrics exact = m.compare(bi, bt, a);
  BOOST_TEST(exact.psnr == psnr_cap_db);  // the scales are powers of two: s·(T/s) is T exactly
  BOOST_TEST(std::fabs(exact.ssim - 1.0) < 1e-5);
  for (const std::vector<double>& s : {std::vector<double>{1, 1, 1}, std::vector<double>{10, 3, 0.2}}) {
    const ImageMetrics got = m.compare(bi, bt, s);
    const HostMetrics want = host_metrics(I, T, s, d);
    BOOST_TEST(std::fabs(got.psnr - want.psnr) < psnr_tol(p));
    BOOST_TEST(std::fabs(got.ssim - want.ssim) < ssim_tol(p));
    BOOST_TEST(got.psnr < 40.0);
  }
}

BOOST_DATA_TEST_CASE(least_squares_scale, bdata::make(precisions), p) {
  const Dims d{3, 13, 17};
  const auto I = scene(d, 8);
  const std::vector<double> a = {3.0, 0.25, 1.5};
  const auto T = per_channel(I, d, [&](double v, std::size_t c) { return v * a[c]; });
  Metrics m(device(), p, d.C, d.R, d.W);
  bc::buffer bi = test::upload_real(I, p), bt = test::upload_real(T, p);
  const auto s = m.least_squares_scale(bi, bt);
  BOOST_REQUIRE_EQUAL(s.size(), d.C);
  for (std::size_t c = 0; c < d.C; ++c)
    BOOST_TEST(std::fabs(s[c] - a[c]) < (p == Precision::f32 ? 1e-5 : 1e-12) * a[c]);

  // Against the formula on unrelated images, with the optimality condition Σ(s*·I − T)·I = 0.
  const auto T2 = scene(d, 9, 3.0);
  bc::buffer bt2 = test::upload_real(T2, p);
  const auto s2 = m.least_squares_scale(bi, bt2);
  for (std::size_t c = 0; c < d.C; ++c) {
    double it = 0, ii = 0;
    for (std::size_t i = 0; i < d.R * d.W; ++i) {
      const std::size_t k = c * d.R * d.W + i;
      it += I[k] * T2[k], ii += I[k] * I[k];
    }
    BOOST_TEST(std::fabs(s2[c] - it / ii) < (p == Precision::f32 ? 1e-5 : 1e-12) * (it / ii));
  }
  // A black image: every scale fits equally; reported as 0.
  bc::buffer zero = test::upload_real(std::vector<double>(d.n(), 0.0), p);
  for (double v : m.least_squares_scale(zero, bt)) BOOST_TEST(v == 0.0);
}

BOOST_AUTO_TEST_CASE(reductions_keep_precision_over_a_megapixel) {
  // 1024×1024 float: a naive float accumulation of the squared errors would lose ~3 digits; lane partials
  // summed in double stay at float rounding of the individual terms.
  const Dims d{1, 1024, 1024};
  std::mt19937 rng(10);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> T(d.n()), I(d.n());
  for (std::size_t i = 0; i < d.n(); ++i) {
    T[i] = float(u(rng));
    I[i] = float(std::min(1.0, std::max(0.0, T[i] + 0.01 * (u(rng) - 0.5))));
  }
  T[0] = 1.0;
  double se = 0, it = 0, ii = 0;
  for (std::size_t i = 0; i < d.n(); ++i) {
    const double e = float(I[i]) - float(T[i]);
    se += e * e, it += I[i] * T[i], ii += I[i] * I[i];
  }
  Metrics m(device(), Precision::f32, d.C, d.R, d.W);
  bc::buffer bi = test::upload_real(I, Precision::f32), bt = test::upload_real(T, Precision::f32);
  const ImageMetrics r = m.compare(bi, bt, {1.0});
  BOOST_TEST(std::fabs(r.mse - se / double(d.n())) < 1e-5 * se / double(d.n()));
  const auto s = m.least_squares_scale(bi, bt);
  BOOST_TEST(std::fabs(s[0] - it / ii) < 1e-6);
}

BOOST_AUTO_TEST_CASE(invalid_inputs_are_refused) {
  const Dims d{2, 12, 12};
  const Precision p = Precision::f32;
  BOOST_CHECK_THROW(Metrics(device(), p, 2, 10, 40), Error);
  BOOST_CHECK_THROW(Metrics(device(), p, 0, 20, 40), Error);
  Metrics m(device(), p, d.C, d.R, d.W);
  const auto T = scene(d, 11);
  bc::buffer bt = test::upload_real(T, p);
  bc::buffer small = test::upload_real(std::vector<double>(d.n() - 1, 0.5), p);
  const auto& where = test::error_where;
  BOOST_TEST(where([&] { m.compare(small, bt, {1, 1}); }) == "Metrics::compare(intensity)");
  BOOST_TEST(where([&] { m.compare(bt, small, {1, 1}); }) == "Metrics::compare(target)");
  BOOST_TEST(where([&] { m.compare(bt, bt, {1}); }) == "Metrics::compare(scale)");
  BOOST_TEST(where([&] { m.compare(bt, bt, {1, NAN}); }) == "Metrics::compare(scale[1])");
  BOOST_TEST(where([&] { m.least_squares_scale(bt, small); }) == "Metrics::least_squares_scale(target)");
  bc::buffer zero = test::upload_real(std::vector<double>(d.n(), 0.0), p);
  BOOST_TEST(where([&] { m.compare(bt, zero, {1, 1}); }) == "Metrics::compare(target)");
  auto bad = T;
  bad[5] = NAN;
  bc::buffer bn = test::upload_real(bad, p);
  BOOST_TEST(where([&] { m.compare(bn, bt, {1, 1}); }) == "Metrics::compare");
  BOOST_TEST(where([&] { m.compare(bt, bn, {1, 1}); }) == "Metrics::compare");
}

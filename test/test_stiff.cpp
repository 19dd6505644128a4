// Stiff and extreme cases of the coherent model (issue: no NaN or Inf anywhere; float held against double).
// Each case prints a "STIFF |" row; docs/stiff-cases.md tabulates those measured figures.
#define BOOST_TEST_MODULE stiff
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <random>

#include "support/support.hpp"

namespace {

Optics optics(std::size_t rows, std::size_t cols, std::vector<double> wl = {660, 520, 440}, double pitch_um = 8.0) {
  return test::make_optics(rows, cols, wl, 1, pitch_um);
}

std::vector<double> phase(std::size_t n, unsigned seed) { return test::random_phase(n, seed); }

std::vector<double> view(const Optics& o, Precision p, const std::vector<double>& ph, const Pupil& pu) {
  CoherentModel m(device(), o, p);
  bc::buffer b = test::upload_real(ph, p), out = m.make_image();
  m.set_phase(b);
  m.view(pu, out);
  return test::download_real(out, m.image_size(), p);
}

bool all_finite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

double sum(const std::vector<double>& v) {
  long double s = 0;
  for (double x : v) s += x;
  return double(s);
}

// Views the same inputs in float and double; returns the float error (rel L2) after checking finiteness.
double float_vs_double(const std::string& name, const Optics& o, const Pupil& pu, const std::string& note,
                       double tol = 1e-4) {
  const auto ph = phase(o.channels() * o.rows * o.cols, 9);
  const auto d = view(o, Precision::f64, ph, pu), f = view(o, Precision::f32, ph, pu);
  BOOST_TEST(all_finite(d), name << ": double has NaN/Inf");
  BOOST_TEST(all_finite(f), name << ": float has NaN/Inf");
  const double e = test::rel_l2(f, d);
  BOOST_TEST_MESSAGE("STIFF | " << name << " | " << e << " | " << note);
  BOOST_TEST(e <= tol, name << ": float vs double " << e);
  return e;
}

}  // namespace

// z spans 0, ±1 µm (H ≈ 1), the focal volume (±20 mm), and ±0.2 m / ±2 m where the band limit cuts the spectrum.
// Tolerance 1e-4 rel L2 of the intensity: float FFT noise is ~3e-7 per transform; the transfer phase adds
// |z|·λ·f²·2^-24 ≤ 2e-3 rad at 2 m, which the band limit caps far below (the pass band shrinks as 1/z).
BOOST_AUTO_TEST_CASE(focus_from_zero_to_two_metres) {
  const Optics o = optics(128, 160);
  for (double z : {0.0, 1e-3, -1e-3, 20.0, -20.0, 200.0, -200.0, 2000.0, -2000.0}) {
    Pupil pu;
    pu.x = 3;
    pu.y = -2;
    pu.z = z;
    pu.d = 8;
    const std::string note = std::fabs(z) >= 200 ? "band limit active: pass band shrinks, energy lost"
                                                 : (z == 0 ? "H ≡ 1 exactly" : "band limit inactive");
    float_vs_double("z = " + std::to_string(z) + " mm", o, pu, note);
  }
}

// Issue bound: float transfer phase error at z = 200 mm ≤ 1e-3 rad (docs/physics.md fact 5: the piston-free form).
BOOST_AUTO_TEST_CASE(float_transfer_phase_error_at_200mm) {
  const Optics o = optics(512, 512, {660, 440});
  for (double z : {20.0, 200.0, 2000.0}) {
    Pupil pu;
    pu.d = 100;  // every bin
    pu.z = z;
    CoherentModel mf(device(), o, Precision::f32), md(device(), o, Precision::f64);
    const std::size_t n = 2 * 512 * 512;
    bc::buffer gf(device().context(), n * 8), gd(device().context(), n * 16);
    mf.pupil_gain(pu, gf);
    md.pupil_gain(pu, gd);
    auto F = test::download(gf, n, Precision::f32), D = test::download(gd, n, Precision::f64);
    double err = 0;
    std::size_t passed = 0;
    for (std::size_t i = 0; i < n; ++i) {
      BOOST_TEST(std::isfinite(F[i].real()));
      if (std::abs(D[i]) > 0.5 && std::abs(F[i]) > 0.5) {
        err = std::max(err, std::fabs(std::arg(F[i] * std::conj(D[i]))));
        ++passed;
      }
    }
    BOOST_TEST_MESSAGE("STIFF | transfer phase z = " << z << " mm (max |Δφ| rad) | " << err << " | " << passed << " of "
                                                     << n << " bins pass the band limit");
    if (z == 200.0) BOOST_TEST(err <= 1e-3);
    BOOST_TEST(err <= 1e-2);
  }
}

BOOST_AUTO_TEST_CASE(pupils_of_one_or_two_bins) {
  const Optics o = optics(96, 128, {520});
  const double bin = o.eyebox_mm(0) / 128;  // column bin in mm
  for (double bins : {1.0, 2.0}) {
    Pupil pu;
    pu.x = 10 * bin;
    pu.d = bins * bin;
    const auto ph = phase(o.rows * o.cols, 2);
    const auto I = view(o, Precision::f64, ph, pu);
    BOOST_TEST(sum(I) > 0);  // a pupil of d > 0 never goes dark
    float_vs_double("pupil of " + std::to_string(int(bins)) + " bin(s)", o, pu, "a plane wave: I is nearly flat");
  }
}

// A pupil crossing a colour's eyebox edge passes only its part inside the grid: there are no bins beyond
// ±E/2, and nothing wraps around. A pupil entirely outside every colour's eyebox is refused.
BOOST_AUTO_TEST_CASE(pupils_touching_or_crossing_the_eyebox_edge) {
  const Optics o = optics(96, 128);
  const double Eb = o.eyebox_min_mm();
  for (double x : {Eb / 2 - 2.0, Eb / 2, Eb / 2 + 2.0}) {
    Pupil pu;
    pu.x = x;
    pu.d = 6;
    float_vs_double("pupil edge at x = " + std::to_string(x) + " mm (E_b/2 = " + std::to_string(Eb / 2) + ")", o, pu,
                    "bins beyond ±E/2 do not exist; no wrap-around");
  }
  Pupil out;
  out.x = o.eyebox_mm(0);  // beyond even red's eyebox
  out.d = 2;
  BOOST_CHECK_THROW(out.validate(o), Error);
}

BOOST_AUTO_TEST_CASE(tiny_odd_and_non_square_grids) {
  struct G {
    std::size_t r, c;
  };
  for (G g : {G{1, 1}, G{1, 64}, G{64, 1}, G{33, 47}, G{17, 96}}) {
    const Optics o = optics(g.r, g.c, {520});
    Pupil pu;
    pu.d = 1.5 * o.eyebox_mm(0);  // whole eyebox: I ≡ 1 at z = 0 whatever the grid
    const auto I = view(o, Precision::f32, phase(g.r * g.c, 4), pu);
    double err = 0;
    for (double v : I) err = std::max(err, std::fabs(v - 1));
    BOOST_TEST(err <= 1e-5);
    Pupil off;
    off.x = 0.2 * o.eyebox_mm(0);
    off.z = 5;
    off.d = 0.5 * o.eyebox_mm(0);
    float_vs_double("grid " + std::to_string(g.r) + "x" + std::to_string(g.c), o, off, "VkFFT for every length");
  }
}

BOOST_AUTO_TEST_CASE(wavelengths_400_to_700nm) {
  const Optics o = optics(96, 128, {400, 500, 600, 700});
  Pupil pu;
  pu.x = 2;
  pu.z = 15;
  pu.d = 7;
  float_vs_double("wavelengths 400/500/600/700 nm", o, pu, "one model, four channels");
}

// Pitch below λ/√2: the grid's corners are evanescent (λ²f² ≥ 1) and must be exactly 0, never NaN.
BOOST_AUTO_TEST_CASE(pitch_below_lambda_over_root_two) {
  const Optics o = optics(64, 64, {700}, 0.4);
  Pupil pu;
  pu.d = 10 * o.eyebox_mm(0);
  pu.z = 0.01;
  CoherentModel m(device(), o, Precision::f32);
  const std::size_t n = 64 * 64;
  bc::buffer g(device().context(), n * 8);
  m.pupil_gain(pu, g);
  auto G = test::download(g, n, Precision::f32);
  std::size_t evanescent = 0;
  for (std::size_t k = 0; k < 64; ++k)
    for (std::size_t l = 0; l < 64; ++l) {
      const double fy = double(k < 32 ? long(k) : long(k) - 64) / (64 * o.pitch_mm());
      const double fx = double(l < 32 ? long(l) : long(l) - 64) / (64 * o.pitch_mm());
      const double q = std::pow(o.wavelength_mm(0), 2) * (fx * fx + fy * fy);
      const auto v = G[k * 64 + l];
      BOOST_TEST((std::isfinite(v.real()) && std::isfinite(v.imag())));
      if (q >= 1) {
        ++evanescent;
        BOOST_TEST(std::abs(v) == 0.0);
      }
    }
  BOOST_TEST(evanescent > 0);
  float_vs_double("pitch 0.4 µm at 700 nm", o, pu,
                  std::to_string(evanescent) + " of " + std::to_string(n) + " bins evanescent, set to 0");
}

// Very bright and very dark targets: the loss and gradients stay finite and float tracks double.
BOOST_AUTO_TEST_CASE(very_large_and_very_small_intensities) {
  const Optics o = optics(32, 48, {520});
  const std::size_t n = 32 * 48;
  for (double level : {1e-6, 1e6}) {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0, level);
    std::vector<double> t(n);
    for (auto& v : t) v = u(rng);
    Pupil pu;
    pu.x = 2;
    pu.z = 3;
    pu.d = 6;
    const auto ph = phase(n, 3);
    std::vector<std::vector<double>> grads;
    std::vector<double> losses;
    for (Precision p : {Precision::f64, Precision::f32}) {
      CoherentModel m(device(), o, p);
      bc::buffer b = test::upload_real(ph, p), gr = m.make_image();
      std::vector<bc::buffer> tb{test::upload_real(t, p)};
      LossResult r = m.loss_and_gradient(b, {level}, {pu}, tb, gr);
      BOOST_TEST(std::isfinite(r.loss));
      BOOST_TEST(std::isfinite(r.grad_scale[0]));
      grads.push_back(test::download_real(gr, n, p));
      BOOST_TEST(all_finite(grads.back()));
      losses.push_back(r.loss);
    }
    const double e = test::rel_l2(grads[1], grads[0]);
    BOOST_TEST_MESSAGE("STIFF | targets and scale at " << level << " (gradient) | " << e << " | loss " << losses[0]);
    BOOST_TEST(e <= 1e-4);
  }
}

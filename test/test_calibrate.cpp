// The display fit (docs/calibration.md): the host model against the device's views, its adjoint against central
// differences, the probes and the manifest, and recovery of a hidden display from simulated captures. Bad inputs are
// rows of the catalogue (docs/bad-inputs.md, test_bad_inputs).
#define BOOST_TEST_MODULE calibrate
#include <boost/test/unit_test.hpp>
#include <array>
#include <cmath>
#include <fstream>

#include "calibrate/channel_fit.hpp"
#include "holocl/calibrate.hpp"
#include "holocl/coherent.hpp"
#include "holocl/outputs.hpp"
#include "support/support.hpp"

using namespace holocl;

namespace {

// One colour at 520 nm on a small SLM (E = 26 mm), every display term given.
Optics small_display(std::size_t rows, std::size_t cols, int padding) {
  Optics o = holocl::test::make_optics(rows, cols, {520.0}, padding);
  o.display.channels.resize(1);
  DisplayChannel& d = o.display.channels[0];
  d.zernike_waves = {{2, 0.15}, {4, -0.3}, {5, 0.2}, {7, 0.1}, {11, -0.05}};
  d.zero_order = {0.08, -0.04};
  d.illumination = Illumination{0.02, -0.03, 0.18};
  d.pupil_dx_mm = 0.3;
  d.pupil_dy_mm = -0.2;
  o.validate();
  return o;
}

std::vector<double> device_view(const Optics& o, const std::vector<float>& phase, const Pupil& pupil) {
  CoherentModel m(holocl::test::device(), o, Precision::f64);
  bc::buffer ph = m.make_phase(phase), img = m.make_image();
  m.set_phase(ph);
  m.view(pupil, img);
  return holocl::test::download_real(img, m.image_size(), Precision::f64);
}

std::vector<float> random_phase_f(std::size_t n, unsigned seed) {
  const std::vector<double> p = holocl::test::random_phase(n, seed);
  return std::vector<float>(p.begin(), p.end());
}

// The host model's image for one pupil: a probe whose one shot has an all-zero capture keeps g·I = 0, so the
// prediction is read back through evaluate's keep callback on a capture equal to a known image instead.
std::vector<double> host_view(const Optics& o, const std::vector<float>& phase, const Pupil& pupil) {
  detail::ChannelFit fit(o, 0, {2, 4, 5, 7, 11});
  const detail::ChannelParams p = fit.from_channel(o.display.channel(0), false);
  std::vector<float> ones(o.rows * o.cols, 1.0f);
  detail::Probe probe{phase.data(), {}};
  detail::Shot shot;
  shot.pupil = pupil;
  shot.image = ones.data();
  probe.shots.push_back(shot);
  std::vector<double> raw;
  // g·I with g fitted against a constant image: the prediction up to one positive factor, enough to compare shapes.
  fit.evaluate(p, {probe}, false, nullptr, nullptr,
               [&](const detail::Shot&, const std::vector<double>& pred) { raw = pred; });
  return raw;
}

double rel_shape(std::vector<double> a, std::vector<double> b) {
  double sa = 0, sb = 0;
  for (double x : a) sa += x;
  for (double x : b) sb += x;
  for (double& x : a) x /= sa;
  for (double& x : b) x /= sb;
  return holocl::test::rel_l2(a, b);
}

// The ideal optics of `truth` (its display taken out) and a manifest of `probes` probes written to `dir` and captured
// through `truth` at 1e5 photons per pixel with a 16-bit ADC (0.3 % shot noise).
std::pair<Optics, CaptureManifest> capture_hidden(const Optics& truth, std::size_t probes, const std::string& dir) {
  Optics nominal = truth;
  nominal.display = DisplayModel{};
  ProbeSettings ps;
  ps.count = probes;
  CaptureManifest m = write_probes(nominal, ps, dir);
  CameraSettings cam;
  cam.photons = 1e5;
  cam.bits = 16;
  simulate_captures(holocl::test::device(), truth, m, cam);
  return {nominal, m};
}

}  // namespace

BOOST_AUTO_TEST_CASE(host_model_matches_the_device_views) {
  // The fit's forward pass and CoherentModel::view in double, every display term, binary and soft pupils, in and out
  // of focus, padding 1 and 2. Same formulas, both in double: the FFTs' rounding leaves ~1e-13 relative; 1e-9.
  for (int padding : {1, 2}) {
    const Optics o = small_display(12, 16, padding);
    const std::vector<float> phase = random_phase_f(o.rows * o.cols, 3);
    const double e = o.eyebox_mm(0);
    for (const Pupil& pupil : {Pupil{1.0, -2.0, 0.0, e / 3}, Pupil{-3.0, 2.0, 15.0, e / 3, PupilKind::disk, 1.0},
                               Pupil{0.0, 0.0, -8.0, e / 2, PupilKind::disk, 2.5}}) {
      BOOST_TEST_CONTEXT("padding " << padding << ", pupil " << pupil.to_string()) {
        BOOST_TEST(rel_shape(host_view(o, phase, pupil), device_view(o, phase, pupil)) < 1e-9);
      }
    }
  }
}

BOOST_AUTO_TEST_CASE(adjoint_gradient_against_central_differences) {
  // Each variable's ∂L/∂θ against (L(θ + h) − L(θ − h))/2h, h = 1e-6, with soft pupils (so the pupil offsets have a
  // gradient) at two foci and a free-form map: truncation h²·L''' and rounding 1e-16·L/h leave ~1e-9 of the largest component; 1e-6.
  const Optics o = small_display(12, 16, 1);
  const double e = o.eyebox_mm(0);
  detail::ChannelFit fit(o, 0, {2, 4, 5, 7, 11}, 3, 4);  // and a 3 × 4 free-form map
  detail::ChannelParams p = fit.from_channel(o.display.channel(0), true);
  p.dz = 0.3;
  const std::vector<double> ma = holocl::test::random_values(12, 30, 0.5, 1.5),
                            mp = holocl::test::random_values(12, 31, -1, 1);
  p.map_amplitude = ma;
  p.map_phase = mp;
  const std::vector<float> phase = random_phase_f(o.rows * o.cols, 4);
  std::vector<std::vector<float>> images;
  for (unsigned k = 0; k < 3; ++k) {
    const std::vector<double> v = holocl::test::random_values(o.rows * o.cols, 20 + k, 0, 1);
    images.emplace_back(v.begin(), v.end());
  }
  std::vector<std::uint8_t> mask(o.rows * o.cols, 1);
  mask[5] = 0;  // a saturated pixel leaves the loss
  detail::Probe probe{phase.data(), {}};
  const Pupil pupils[3] = {{1.0, -2.0, 0.0, e / 3, PupilKind::disk, 1.5},
                           {-3.0, 2.0, 10.0, e / 3, PupilKind::disk, 1.5},
                           {0.0, 0.0, -6.0, e / 2, PupilKind::disk, 2.0}};
  for (std::size_t k = 0; k < 3; ++k) {
    detail::Shot s;
    s.entry = k;
    s.pupil = pupils[k];
    s.image = images[k].data();
    s.mask = mask.data();
    probe.shots.push_back(s);
  }
  const std::vector<detail::Probe> probes{probe};
  detail::ChannelGradient g;
  fit.evaluate(p, probes, false, &g);
  std::vector<std::pair<std::string, double*>> vars;
  std::vector<double> analytic;
  for (std::size_t j = 0; j < p.waves.size(); ++j) {
    vars.emplace_back("Z" + std::to_string(fit.noll()[j]), &p.waves[j]);
    analytic.push_back(g.waves[j]);
  }
  double zr = p.zero.real(), zi = p.zero.imag();
  for (auto [name, ptr, value] : {std::tuple<const char*, double*, double>{"Re c", &zr, g.zero.real()},
                                  {"Im c", &zi, g.zero.imag()},
                                  {"kappa", &p.kappa, g.kappa},
                                  {"beta_x", &p.beta_x, g.beta_x},
                                  {"beta_y", &p.beta_y, g.beta_y},
                                  {"dx", &p.dx, g.dx},
                                  {"dy", &p.dy, g.dy},
                                  {"dz", &p.dz, g.dz}}) {
    vars.emplace_back(name, ptr);
    analytic.push_back(value);
  }
  for (std::size_t k : {0u, 5u, 11u}) {
    vars.emplace_back("map amplitude " + std::to_string(k), &p.map_amplitude[k]);
    analytic.push_back(g.map_amplitude[k]);
    vars.emplace_back("map phase " + std::to_string(k), &p.map_phase[k]);
    analytic.push_back(g.map_phase[k]);
  }
  double largest = 0;
  for (double a : analytic) largest = std::max(largest, std::abs(a));
  BOOST_TEST(largest > 0);
  for (std::size_t i = 0; i < vars.size(); ++i) {
    double* x = vars[i].second;
    const double keep = *x, h = 1e-6;
    auto loss = [&] {
      detail::ChannelParams q = p;
      q.zero = {zr, zi};
      return fit.evaluate(q, probes, false, nullptr);
    };
    *x = keep + h;
    const double up = loss();
    *x = keep - h;
    const double down = loss();
    *x = keep;
    BOOST_TEST_CONTEXT(vars[i].first) { BOOST_TEST(std::abs((up - down) / (2 * h) - analytic[i]) < 1e-6 * largest); }
  }
  BOOST_TEST(std::abs(g.dx) > 1e-3 * largest);  // the soft edge gives the offsets a gradient that can fail
}

BOOST_AUTO_TEST_CASE(beam_parameters_round_trip_through_the_optics_terms) {
  // from_channel then to_channel reproduces the beam and the zero order (the zero order is held in the beam's
  // units inside the fit): exact up to the rounding of exp and sqrt.
  const Optics o = small_display(12, 16, 1);
  detail::ChannelFit fit(o, 0, {2, 4});
  const DisplayChannel& d = o.display.channel(0);
  const DisplayChannel back = fit.to_channel(fit.from_channel(d, true), d);
  BOOST_TEST(std::abs(back.illumination->x_mm - d.illumination->x_mm) < 1e-12);
  BOOST_TEST(std::abs(back.illumination->y_mm - d.illumination->y_mm) < 1e-12);
  BOOST_TEST(std::abs(back.illumination->waist_mm - d.illumination->waist_mm) < 1e-12);
  BOOST_TEST(std::abs(back.zero_order - d.zero_order) < 1e-12);
  BOOST_TEST(back.zernike_waves == d.zernike_waves);
}

BOOST_AUTO_TEST_CASE(probes_tile_the_eyebox_and_the_manifest_round_trips) {
  holocl::test::Scratch dir("calibrate_probes");
  Optics o = holocl::test::make_optics(12, 16, {660.0, 520.0, 440.0});
  ProbeSettings s;
  s.count = 2;
  const CaptureManifest m = write_probes(o, s, dir.path("cal"));
  BOOST_TEST(m.captures.size() == 2u * 9u * 2u);
  const double e = o.eyebox_mm(0);  // 660 nm: the largest eyebox, which the pupils tile
  std::size_t centred = 0;
  for (const CaptureEntry& c : m.captures) {
    BOOST_TEST(std::abs(c.pupil.x) <= e / 2 - c.pupil.d / 2 + 1e-12);
    BOOST_TEST(c.pupil.d == e / 3);
    centred += c.pupil.x == 0 && c.pupil.y == 0;
  }
  BOOST_TEST(centred == 2u * 2u);  // the zero order is seen at every focus of every probe
  const CaptureManifest back = CaptureManifest::load(dir.path("cal/captures.json"));
  BOOST_REQUIRE(back.captures.size() == m.captures.size());
  for (std::size_t i = 0; i < m.captures.size(); ++i) {
    BOOST_TEST(back.captures[i].pupil.to_string() == m.captures[i].pupil.to_string());
    BOOST_TEST(back.captures[i].image == m.captures[i].image);
  }
  const PhaseFile pf = read_phase_exr(back.path_of(back.captures[0].phase), &o);
  for (float v : pf.phase) BOOST_TEST_REQUIRE((v >= 0 && v < 2 * M_PI));
}

BOOST_AUTO_TEST_CASE(recovers_a_hidden_display_from_simulated_captures) {
  // A 24×32 one-colour display with low-order aberrations, a zero order, a beam and pupil offsets, captured at 1e5
  // photons per pixel (0.3 % shot noise). The fit starts from the ideal display. Tolerances: the goals of
  // docs/calibration.md ("Goals"): each Zernike term within 0.02 waves, the zero order within 0.01, offsets within
  // 0.02 mm, the waist within 2 %, held-out prediction at least 10 dB above the nominal model's.
  holocl::test::Scratch dir("calibrate_recover");
  Optics truth = holocl::test::make_optics(24, 32, {520.0});
  truth.display.channels.resize(1);
  DisplayChannel& d = truth.display.channels[0];
  d.zernike_waves = {{2, 0.2}, {3, -0.1}, {4, 0.3}, {5, -0.15}, {6, 0.1}};
  d.zero_order = {0.1, 0.05};
  d.illumination = Illumination{0.02, -0.01, 0.25};
  d.pupil_dx_mm = 0.3;
  d.pupil_dy_mm = -0.2;
  truth.validate();
  const auto [nominal, m] = capture_hidden(truth, 6, dir.path("cal"));
  CalibrateSettings s;
  s.max_noll = 6;
  s.iterations = 300;
  const CalibrationResult r = calibrate(m, nominal, s);
  const DisplayChannel& f = r.fitted.display.channel(0);
  BOOST_TEST_MESSAGE("held-out PSNR nominal " << r.heldout_psnr_nominal[0] << " dB, fitted " << r.heldout_psnr_fitted[0]
                                              << " dB");
  BOOST_TEST(r.heldout_psnr_fitted[0] > r.heldout_psnr_nominal[0] + 10);
  for (const auto& [j, a] : d.zernike_waves) {
    double got = 0;
    for (const auto& t : f.zernike_waves)
      if (t.first == j) got = t.second;
    BOOST_TEST_CONTEXT("Z" << j) { BOOST_TEST(std::abs(got - a) < 0.02); }
  }
  BOOST_TEST(std::abs(f.zero_order - d.zero_order) < 0.01);
  BOOST_TEST(std::abs(f.pupil_dx_mm - d.pupil_dx_mm) < 0.02);
  BOOST_TEST(std::abs(f.pupil_dy_mm - d.pupil_dy_mm) < 0.02);
  BOOST_REQUIRE(f.illumination.has_value());
  BOOST_TEST(std::abs(f.illumination->waist_mm / d.illumination->waist_mm - 1) < 0.02);
}

BOOST_AUTO_TEST_CASE(the_start_from_shifts_reads_the_tilts_and_coma_off_the_captures) {
  // A display with a 2 px tilt and a coma, captured at 1e5 photons: the captures' local image shifts give the
  // Zernike terms before any Adam step. Tolerance 0.03 waves: the pupils' mean slopes are exact for these terms,
  // the correlation peaks land to a few hundredths of a pixel, and 0.01 waves of Z2 is 0.03 px.
  holocl::test::Scratch dir("calibrate_start");
  Optics truth = holocl::test::make_optics(48, 64, {520.0});
  truth.display.channels.resize(1);
  DisplayChannel& d = truth.display.channels[0];
  d.zernike_waves = {{2, 0.7}, {3, -0.3}, {4, 0.2}, {7, 0.25}, {8, -0.3}};
  truth.validate();
  const auto [nominal, m] = capture_hidden(truth, 4, dir.path("cal"));
  CalibrateSettings s;
  s.max_noll = 8;
  s.iterations = 0;  // the start alone
  s.holdout = 0;
  const CalibrationResult r = calibrate(m, nominal, s);
  const DisplayChannel& f = r.fitted.display.channel(0);
  for (const auto& [j, a] : d.zernike_waves) {
    double got = 0;
    for (const auto& t : f.zernike_waves)
      if (t.first == j) got = t.second;
    BOOST_TEST_CONTEXT("Z" << j) { BOOST_TEST(std::abs(got - a) < 0.03); }
  }
  s.start_from_shifts = false;  // and without it the terms stay nominal
  const CalibrationResult r0 = calibrate(m, nominal, s);
  for (const auto& t : r0.fitted.display.channel(0).zernike_waves) BOOST_TEST(t.second == 0.0);
}

BOOST_AUTO_TEST_CASE(the_free_form_map_takes_what_the_parametric_terms_miss) {
  // A display outside the parametric family: a vignetting Fourier map (amplitude down to 0.55 at the corners, a
  // phase bump) and aberrations beyond the fitted Noll range (16 to 18). Captured at 1e5 photons; parametric fit
  // (Noll 2–6) alone, then with a 6 × 6 map. Goal (docs/calibration.md, "Goals"): the map adds at least 3 dB of held-out PSNR.
  holocl::test::Scratch dir("calibrate_map");
  const std::size_t G = 6;
  Image map(G, G, {"Y.amplitude", "Y.phase"});
  for (std::size_t r = 0; r < G; ++r)
    for (std::size_t c = 0; c < G; ++c) {
      const double u = (double(c) + 0.5) / double(G) - 0.5, v = (double(r) + 0.5) / double(G) - 0.5;
      map.channel(0)[r * G + c] = float(1 - 0.9 * (u * u + v * v));
      map.channel(1)[r * G + c] = float(1.2 * std::exp(-((u - 0.2) * (u - 0.2) + v * v) / 0.05));
    }
  write_exr(dir.path("truth_map.exr"), map);
  Optics truth = holocl::test::make_optics(24, 32, {520.0});
  truth.display.channels.resize(1);
  truth.display.channels[0].zernike_waves = {{2, 0.15}, {4, 0.2}, {16, 0.12}, {17, -0.1}, {18, 0.08}};
  truth.display.fourier_map_file = dir.path("truth_map.exr");
  truth.validate();
  const auto [nominal, m] = capture_hidden(truth, 8, dir.path("cal"));
  CalibrateSettings s;
  s.max_noll = 6;
  s.terms = {FitTerm::zernike};
  s.iterations = 200;
  const CalibrationResult parametric = calibrate(m, nominal, s);
  s.terms = {FitTerm::zernike, FitTerm::map};
  s.map_grid = G;
  s.map_path = dir.path("fitted_map.exr");
  const CalibrationResult with_map = calibrate(m, nominal, s);
  BOOST_TEST_MESSAGE("held-out PSNR: nominal " << parametric.heldout_psnr_nominal[0] << " dB, parametric "
                                               << parametric.heldout_psnr_fitted[0] << " dB, with the map "
                                               << with_map.heldout_psnr_fitted[0] << " dB");
  BOOST_TEST(with_map.heldout_psnr_fitted[0] > parametric.heldout_psnr_fitted[0] + 3);
  // The fitted optics name the written map, and reading them back reproduces the fit's own predictions.
  BOOST_TEST(with_map.fitted.display.fourier_map_file == fs::absolute(s.map_path).string());
  BOOST_TEST(fs::exists(s.map_path));
}

BOOST_AUTO_TEST_CASE(png_captures_fit_as_exr_captures_do) {
  // The same simulated captures written as 16-bit PNGs (code values scaled to 65535) and as float EXRs: the fits
  // agree to the PNG's rounding, ≤ 0.5/65535 of full scale per pixel, far below the 1000-photon noise: 0.05 dB.
  holocl::test::Scratch dir("calibrate_png");
  Optics truth = small_display(12, 16, 1);
  Optics nominal = truth;
  nominal.display = DisplayModel{};
  CalibrateSettings s;
  s.max_noll = 5;
  s.iterations = 60;
  std::vector<double> psnr;
  for (bool png : {false, true}) {
    ProbeSettings ps;
    ps.count = 3;
    ps.png = png;
    const CaptureManifest m = write_probes(nominal, ps, dir.path(png ? "png" : "exr"));
    BOOST_TEST(m.captures[0].image.substr(m.captures[0].image.size() - 4) == (png ? ".png" : ".exr"));
    simulate_captures(holocl::test::device(), truth, m, CameraSettings{});
    psnr.push_back(calibrate(m, nominal, s).heldout_psnr_fitted[0]);
  }
  BOOST_TEST(std::abs(psnr[0] - psnr[1]) < 0.05);
}

BOOST_AUTO_TEST_CASE(registration_recovers_a_known_camera_warp) {
  // A camera 1.04× the SLM's scale, turned by 0.6° and shifted by (3.2, −1.7) px, with 1000 photons per pixel. The
  // display's tilt and coma shift every dot alike (the registration takes that as the camera's), so the homography
  // is compared by its shape: every model corner's image relative to the first corner's is the warp's. 0.25 px: shot
  // noise leaves a few hundredths over 108 dots, but a dot at the grid's edge has a neighbour's comatic tail in its
  // centroid window on one side only, which moves the fitted corners by up to ≈ 0.17 px here.
  holocl::test::Scratch dir("calibrate_register");
  Optics truth = holocl::test::make_optics(96, 128, {520.0});
  truth.display.channels.resize(1);
  DisplayChannel& d = truth.display.channels[0];
  d.zernike_waves = {{2, 0.2}, {4, 0.3}, {5, -0.15}, {7, 0.3}, {8, -0.25}};
  d.zero_order = {0.1, 0.05};
  d.illumination = Illumination{0.02, -0.01, 0.8};
  truth.validate();
  Optics nominal = truth;
  nominal.display = DisplayModel{};
  ProbeSettings ps;
  ps.count = 4;
  ps.dots = true;
  const CaptureManifest m = write_probes(nominal, ps, dir.path("cal"));
  BOOST_REQUIRE(m.registration.has_value());
  BOOST_TEST(m.registration->dots.size() >= 24u);
  const CaptureManifest back = CaptureManifest::load(dir.path("cal/captures.json"));
  BOOST_REQUIRE(back.registration.has_value());
  BOOST_TEST(back.registration->dots.size() == m.registration->dots.size());
  const double a = 1.04 * std::cos(0.6 * M_PI / 180), b = 1.04 * std::sin(0.6 * M_PI / 180);
  CameraSettings cam;
  cam.warp = {a, -b, 3.2, b, a, -1.7, 0, 0, 1};
  cam.camera_rows = 108;
  cam.camera_cols = 144;
  simulate_captures(holocl::test::device(), truth, m, cam);
  const Image dots = read_exr(m.path_of(m.registration->shot.image));
  BOOST_TEST(dots.rows == 108u);
  BOOST_TEST(dots.cols == 144u);
  const Registration r = register_dots(dots, *m.registration, truth.rows, truth.cols);
  BOOST_TEST(r.matched >= r.dots * 9 / 10);  // a dot at the camera's edge may be cut
  BOOST_TEST(r.rms_px < 0.2);
  auto image_of = [&](double x, double y) {
    const double w = r.homography[6] * x + r.homography[7] * y + r.homography[8];
    return std::array<double, 2>{(r.homography[0] * x + r.homography[1] * y + r.homography[2]) / w,
                                 (r.homography[3] * x + r.homography[4] * y + r.homography[5]) / w};
  };
  const std::array<double, 2> origin = image_of(0, 0);
  for (double x : {0.0, 127.0})
    for (double y : {0.0, 95.0}) {
      const std::array<double, 2> p = image_of(x, y);
      BOOST_TEST_CONTEXT("corner " << x << ", " << y) {
        BOOST_TEST(std::abs(p[0] - origin[0] - (a * x - b * y)) < 0.25);
        BOOST_TEST(std::abs(p[1] - origin[1] - (b * x + a * y)) < 0.25);
      }
    }
  // The registered captures fit nearly as the SLM-sized ones do: the photon floor is ≈ 42 dB and two Lanczos
  // resamplings and the masked margin cost ≈ 2 dB; without the margin a 96×128 fit stopped at 28 dB
  // (docs/calibration.md, "Registration"). 34 dB.
  CalibrateSettings s;
  s.max_noll = 8;
  s.iterations = 150;
  s.register_captures = true;
  const CalibrationResult fit = calibrate(m, nominal, s);
  BOOST_REQUIRE(fit.registration.has_value());
  BOOST_TEST_MESSAGE("registered: held-out PSNR nominal " << fit.heldout_psnr_nominal[0] << " dB, fitted "
                                                          << fit.heldout_psnr_fitted[0] << " dB");
  BOOST_TEST(fit.heldout_psnr_fitted[0] > 34);
  // Without --register a capture of the camera's size is refused, and naming the remedy.
  s.register_captures = false;
  BOOST_CHECK_EXCEPTION(calibrate(m, nominal, s), Error,
                        [](const Error& e) { return std::string(e.what()).find("--register") != std::string::npos; });
}

BOOST_AUTO_TEST_CASE(registration_refuses_a_capture_without_the_dots) {
  // A uniform capture has no blobs; a manifest without a registration shot cannot be registered. Both are named.
  const Optics o = holocl::test::make_optics(64, 96, {520.0});
  RegistrationShot shot;
  shot.dots = {{10, 10}, {80, 10}, {10, 50}, {80, 50}};
  Image flat(70, 100, {"Y"});
  std::fill(flat.data.begin(), flat.data.end(), 0.5f);
  if (registration_available()) {
    BOOST_CHECK_EXCEPTION(register_dots(flat, shot, o.rows, o.cols), Error, [](const Error& e) {
      return std::string(e.what()).find("registration") != std::string::npos &&
             std::string(e.what()).find("blobs") != std::string::npos;
    });
  }
  CaptureManifest m;
  m.captures.push_back({"probe.exr", Pupil{0, 0, 0, 5}, "capture.exr"});
  CalibrateSettings s;
  s.register_captures = true;
  BOOST_CHECK_THROW(calibrate(m, o, s), Error);
}

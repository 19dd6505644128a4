// The display fit (docs/calibration.md, "The fit"): every capture read and checked, then per colour Adam on the
// display terms with the host model's adjoint, the exposure gains solved in closed form.
#include <algorithm>
#include <array>
#include <chrono>
#include <functional>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>

#include "calibrate/channel_fit.hpp"
#include "calibrate/probe_phases.hpp"
#include "calibrate/tilt_start.hpp"
#include "holocl/calibrate.hpp"
#include "holocl/error.hpp"
#include "holocl/png.hpp"

namespace holocl {
namespace {

using detail::ChannelFit;
using detail::ChannelGradient;
using detail::ChannelParams;

bool has(const std::vector<FitTerm>& terms, FitTerm t) {
  return std::find(terms.begin(), terms.end(), t) != terms.end();
}

// The captures of the manifest, read and checked: per entry one float image per optics channel and its mask.
struct CaptureSet {
  std::map<std::string, std::vector<float>> phases;  ///< [channels][rows][cols] radians
  std::vector<Image> images;                         ///< per entry, the optics' channel order
  std::vector<std::vector<std::uint8_t>> masks;      ///< per entry, [channels][rows][cols]
  std::vector<std::size_t> saturated;                ///< per entry, the capture's saturated samples
  std::vector<bool> held_out;
  std::optional<Registration> registration;
};

// A capture in the optics' channel order, of rows × cols (the SLM's size, or with registration the camera's).
Image read_capture(const std::string& path, const Optics& optics, const std::string& where, std::size_t rows,
                   std::size_t cols, bool registered) {
  Image raw;
  try {
    raw = detail::is_png_path(path) ? read_png(path) : read_exr(path);
  } catch (const Error& e) {  // the reader names the file and the fault; the entry is named here
    throw Error(where, e.what());
  }
  if (rows != 0 && (raw.rows != rows || raw.cols != cols))
    throw Error(where, path + " is " + std::to_string(raw.rows) + "×" + std::to_string(raw.cols) + ": expected " +
                           std::to_string(rows) + "×" + std::to_string(cols) +
                           (registered ? " (the dot capture's size: one camera takes every capture)"
                                       : " (the SLM's size; a camera image needs --register and a registration shot "
                                         "from `holocl probes --pattern dots`)"));
  std::vector<std::string> names;
  for (std::size_t c = 0; c < optics.channels(); ++c) names.push_back(optics.channel_name(c));
  Image out(raw.rows, raw.cols, names);
  for (std::size_t c = 0; c < optics.channels(); ++c) {
    const std::string& name = names[c];
    auto it = std::find(raw.channels.begin(), raw.channels.end(), name);
    if (it == raw.channels.end()) {
      std::string got;
      for (const std::string& ch : raw.channels) got += (got.empty() ? "" : ", ") + ch;
      throw Error(where, path + " has channels " + got + ": expected " + name + " (the optics' channels)");
    }
    const float* src = raw.channel(std::size_t(it - raw.channels.begin()));
    std::copy(src, src + raw.pixels(), out.channel(c));
  }
  return out;
}

// Finite and ≥ 0, and not saturated everywhere in a channel; returns 1 per saturated sample.
std::vector<std::uint8_t> saturated_samples(const Image& img, const Optics& optics, const CalibrateSettings& s,
                                            const std::string& path, const std::string& where) {
  const std::size_t px = img.pixels();
  std::vector<std::uint8_t> sat(img.data.size(), 0);
  for (std::size_t c = 0; c < optics.channels(); ++c) {
    std::size_t sat_c = 0;
    for (std::size_t k = 0; k < px; ++k) {
      const float v = img.channel(c)[k];
      if (!std::isfinite(v) || v < 0)
        throw Error(where, path + " has a " + (std::isfinite(v) ? "negative" : "non-finite") + " value in channel " +
                               optics.channel_name(c) + ": expected intensities ≥ 0");
      if (v >= s.saturation) {
        sat[c * px + k] = 1;
        ++sat_c;
      }
    }
    if (sat_c == px)
      throw Error(where, path + " is saturated everywhere in channel " + optics.channel_name(c) +
                             ": expected a shorter exposure");
  }
  return sat;
}

CaptureSet read_captures(const CaptureManifest& m, const Optics& optics, const CalibrateSettings& s) {
  CaptureSet set;
  set.phases = detail::read_probe_phases(m, optics);
  const std::size_t n = m.captures.size(), px = optics.rows * optics.cols;
  std::size_t rows = optics.rows, cols = optics.cols;
  if (s.register_captures) {
    if (!m.registration)
      throw Error("--register",
                  "the manifest has no registration shot: expected one from `holocl probes --pattern "
                  "dots`, its capture taken by the same camera");
    const std::string path = m.path_of(m.registration->shot.image);
    const Image dots = read_capture(path, optics, "registration.image", 0, 0, true);
    saturated_samples(dots, optics, s, path, "registration.image");
    set.registration = register_dots(dots, *m.registration, optics.rows, optics.cols, "registration: " + path);
    rows = dots.rows;
    cols = dots.cols;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const CaptureEntry& e = m.captures[i];
    const std::string where = "captures[" + std::to_string(i) + "].image", path = m.path_of(e.image);
    Image img = read_capture(path, optics, where, rows, cols, set.registration.has_value());
    const std::vector<std::uint8_t> sat = saturated_samples(img, optics, s, path, where);
    std::vector<std::uint8_t> mask(px * optics.channels(), 1);
    if (set.registration) {  // a model pixel is kept where the camera saw its support and none of it saturated
      std::vector<std::uint8_t> valid;
      Image flags(img.rows, img.cols, img.channels);
      std::copy(sat.begin(), sat.end(), flags.data.begin());
      const Image near_saturated = resample_to_model(flags, *set.registration, optics.rows, optics.cols);
      img = resample_to_model(img, *set.registration, optics.rows, optics.cols, &valid);
      for (std::size_t c = 0; c < optics.channels(); ++c)
        for (std::size_t k = 0; k < px; ++k)
          mask[c * px + k] = valid[k] && std::fabs(near_saturated.channel(c)[k]) < 1e-6f;
    } else {
      for (std::size_t k = 0; k < mask.size(); ++k) mask[k] = !sat[k];
    }
    set.images.push_back(std::move(img));
    set.masks.push_back(std::move(mask));
    set.saturated.push_back(std::size_t(std::count(sat.begin(), sat.end(), std::uint8_t(1))));
    set.held_out.push_back(s.holdout > 0 && std::floor(double(i + 1) * s.holdout) > std::floor(double(i) * s.holdout));
  }
  return set;
}

// The probes of channel c: one per phase file, in the manifest's order of first use.
std::vector<detail::Probe> probes_of(const CaptureManifest& m, const CaptureSet& set, const Optics& optics,
                                     std::size_t c) {
  const std::size_t px = optics.rows * optics.cols;
  std::vector<detail::Probe> probes;
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < m.captures.size(); ++i) {
    const CaptureEntry& e = m.captures[i];
    auto it = index.find(e.phase);
    if (it == index.end()) {
      it = index.emplace(e.phase, probes.size()).first;
      probes.push_back({set.phases.at(e.phase).data() + c * px, {}});
    }
    detail::Shot shot;
    shot.entry = i;
    shot.pupil = e.pupil;
    shot.image = set.images[i].channel(c);
    shot.mask = set.masks[i].data() + c * px;
    shot.held_out = set.held_out[i];
    probes[it->second].shots.push_back(shot);
  }
  return probes;
}

// Adam on the channel's variables, each with its own step (waves, field amplitude, beam shape, mm; the map's
// amplitude and radians), the step decaying on a cosine to 1/20 of its start. `map_only`: the second stage, which
// moves the free-form map alone so that it takes what the parametric terms leave, not what they explain.
class ParamAdam {
 public:
  ParamAdam(const std::vector<FitTerm>& terms, const ChannelParams& p, std::size_t iterations, bool map_only)
      : iterations_(iterations) {
    auto add = [&](bool on, double step) {
      step_.push_back(on ? step : 0.0);
      m_.push_back(0);
      v_.push_back(0);
    };
    const bool par = !map_only;
    for (std::size_t j = 0; j < p.waves.size(); ++j) add(par, 0.02);
    add(par && has(terms, FitTerm::zero_order), 0.01);
    add(par && has(terms, FitTerm::zero_order), 0.01);
    for (int k = 0; k < 3; ++k) add(par && has(terms, FitTerm::illumination), 0.03);
    add(par && has(terms, FitTerm::offset), 0.01);
    add(par && has(terms, FitTerm::offset), 0.01);
    add(par && has(terms, FitTerm::focus), 0.02);
    for (std::size_t k = 0; k < p.map_amplitude.size(); ++k) add(map_only, 0.01);
    for (std::size_t k = 0; k < p.map_phase.size(); ++k) add(map_only, 0.02);
  }
  void step(ChannelParams& p, const ChannelGradient& g, std::size_t t) {
    std::vector<double*> x;
    std::vector<double> d;
    for (std::size_t j = 0; j < p.waves.size(); ++j) {
      x.push_back(&p.waves[j]);
      d.push_back(g.waves[j]);
    }
    double re = p.zero.real(), im = p.zero.imag();
    for (double* v : {&re, &im, &p.kappa, &p.beta_x, &p.beta_y, &p.dx, &p.dy, &p.dz}) x.push_back(v);
    for (double v : {g.zero.real(), g.zero.imag(), g.kappa, g.beta_x, g.beta_y, g.dx, g.dy, g.dz}) d.push_back(v);
    for (std::size_t k = 0; k < p.map_amplitude.size(); ++k) {
      x.push_back(&p.map_amplitude[k]);
      d.push_back(g.map_amplitude.empty() ? 0.0 : g.map_amplitude[k]);
    }
    for (std::size_t k = 0; k < p.map_phase.size(); ++k) {
      x.push_back(&p.map_phase[k]);
      d.push_back(g.map_phase.empty() ? 0.0 : g.map_phase[k]);
    }
    const double decay =
        0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * double(t) / double(std::max<std::size_t>(1, iterations_))));
    const double b1 = 0.9, b2 = 0.999, c1 = 1 - std::pow(b1, double(t + 1)), c2 = 1 - std::pow(b2, double(t + 1));
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (step_[i] == 0) continue;
      m_[i] = b1 * m_[i] + (1 - b1) * d[i];
      v_[i] = b2 * v_[i] + (1 - b2) * d[i] * d[i];
      *x[i] -= step_[i] * decay * (m_[i] / c1) / (std::sqrt(v_[i] / c2) + 1e-30);
    }
    p.zero = {re, im};
    p.kappa = std::max(p.kappa, 1e-3);  // a Gaussian, however wide: the beam's centre stays defined
    for (double& a : p.map_amplitude) a = std::max(a, 0.0);
  }

 private:
  std::size_t iterations_;
  std::vector<double> step_, m_, v_;
};

// The mean of the finite values (a shot without light through the pupil in a colour has no score).
double mean_of(const std::vector<double>& v) {
  double s = 0;
  std::size_t n = 0;
  for (double x : v)
    if (std::isfinite(x)) {
      s += x;
      ++n;
    }
  return n == 0 ? std::nan("") : s / double(n);
}

std::size_t parameter_count(const std::vector<FitTerm>& terms, std::size_t zernikes, std::size_t map_grid) {
  return zernikes + (has(terms, FitTerm::zero_order) ? 2 : 0) + (has(terms, FitTerm::illumination) ? 3 : 0) +
         (has(terms, FitTerm::offset) ? 2 : 0) + (has(terms, FitTerm::focus) ? 1 : 0) +
         (has(terms, FitTerm::map) ? 2 * map_grid * map_grid : 0);
}

// The fitted maps of every colour as one EXR (<colour>.amplitude, <colour>.phase), the layout read_fourier_map
// reads.
void write_map(const std::string& path, const Optics& optics, const std::vector<ChannelParams>& fitted,
               std::size_t grid) {
  std::vector<std::string> names;
  for (std::size_t c = 0; c < optics.channels(); ++c) {
    names.push_back(optics.channel_name(c) + ".amplitude");
    names.push_back(optics.channel_name(c) + ".phase");
  }
  Image img(grid, grid, names);
  for (std::size_t c = 0; c < optics.channels(); ++c)
    for (std::size_t k = 0; k < grid * grid; ++k) {
      img.channel(2 * c)[k] = float(fitted[c].map_amplitude[k]);
      img.channel(2 * c + 1)[k] = float(fitted[c].map_phase[k]);
    }
  write_exr(path, img);
}

void check_settings(const CalibrateSettings& s) {
  if (s.max_noll < DisplayModel::min_noll || s.max_noll > DisplayModel::max_noll)
    throw Error("--max-noll", "expected a Noll index from " + std::to_string(DisplayModel::min_noll) + " to " +
                                  std::to_string(DisplayModel::max_noll) + ", got " + std::to_string(s.max_noll));
  if (!(s.holdout >= 0 && s.holdout <= 0.9)) throw Error("--holdout", "expected a fraction from 0 to 0.9");
  if (s.iterations > 100000) throw Error("--iterations", "expected at most 100000");
  if (has(s.terms, FitTerm::map) && (s.map_grid < 2 || s.map_grid > 64))
    throw Error("--map-grid", "expected 2 to 64 map samples per side, got " + std::to_string(s.map_grid));
  if (has(s.terms, FitTerm::map) && s.map_path.empty())
    throw Error("--fit map", "expected a path for the fitted map (CalibrateSettings.map_path)");
  if (!(s.saturation > 0) || !std::isfinite(s.saturation))
    throw Error("--saturation", "expected the positive value of a full-scale pixel");
}

// The result before any fit: the nominal optics, each capture's facts, and the examples of calibration.png (the
// first three held-out captures).
void init_result(CalibrationResult& result, const CaptureManifest& manifest, const CaptureSet& set,
                 const Optics& nominal) {
  result.fitted = nominal;
  if (result.fitted.display.channels.empty()) result.fitted.display.channels.resize(nominal.channels());
  result.captures.resize(manifest.captures.size());
  for (std::size_t i = 0; i < manifest.captures.size(); ++i) {
    result.captures[i].entry = i;
    result.captures[i].held_out = set.held_out[i];
    result.captures[i].saturated = set.saturated[i];
    result.saturated += set.saturated[i];
  }
  std::vector<std::size_t> shown;
  for (std::size_t i = 0; i < manifest.captures.size() && shown.size() < 3; ++i)
    if (set.held_out[i]) shown.push_back(i);
  for (std::size_t i : shown) {
    CalibrationResult::Example ex;
    ex.entry = i;
    ex.captured = set.images[i];
    ex.nominal = ex.fitted = Image(nominal.rows, nominal.cols, set.images[i].channels);
    result.examples.push_back(std::move(ex));
  }
}

// `settings.iterations` Adam steps of one stage on colour c, with progress.
void run_stage(const ChannelFit& fit, const std::vector<detail::Probe>& probes, ChannelParams& p, ParamAdam& adam,
               const CalibrateSettings& s, std::size_t c) {
  const std::size_t every = std::max<std::size_t>(1, s.iterations / 10);
  for (std::size_t t = 0; t < s.iterations; ++t) {
    ChannelGradient g;
    const double loss = fit.evaluate(p, probes, false, &g);
    if (s.progress && (t % every == 0 || t + 1 == s.iterations)) {
      std::vector<double> psnr;
      if (s.holdout > 0) fit.evaluate(p, probes, true, nullptr, &psnr);
      s.progress(c, t, loss, mean_of(psnr));
    }
    adam.step(p, g, t);
  }
}

}  // namespace

CalibrationResult calibrate(const CaptureManifest& manifest, const Optics& nominal, const CalibrateSettings& s) {
  const auto t0 = std::chrono::steady_clock::now();
  check_settings(s);
  nominal.validate();
  detail::check_calibratable(nominal, "calibrate: --optics");
  CalibrationResult result;
  std::vector<FitTerm> terms = s.terms;
  std::vector<int> noll;
  if (has(terms, FitTerm::zernike))
    for (int j = DisplayModel::min_noll; j <= s.max_noll; ++j) noll.push_back(j);
  if (has(terms, FitTerm::focus) && std::find(noll.begin(), noll.end(), 4) != noll.end()) {
    terms.erase(std::find(terms.begin(), terms.end(), FitTerm::focus));
    result.notes.push_back(
        "focus: a focus offset and Z4 are the same quadratic phase over the Fourier plane (to 1e-3 of a wave), so "
        "it is fitted as Z4 and focus_offset_mm is left at its nominal value");
  }
  const CaptureSet set = read_captures(manifest, nominal, s);
  std::size_t training = 0;
  for (bool h : set.held_out) training += h ? 0 : 1;
  const std::size_t params = parameter_count(terms, noll.size(), s.map_grid);
  if (training < params)
    throw Error("calibrate", std::to_string(training) + " training captures cannot fit " + std::to_string(params) +
                                 " parameters per colour: expected at least as many captures as parameters "
                                 "(more probes, or a smaller --holdout or --fit)");
  if (s.holdout > 0 && training == manifest.captures.size())
    throw Error("--holdout", "keeps no capture out of " + std::to_string(training) + ": expected a larger fraction");

  init_result(result, manifest, set, nominal);
  result.registration = set.registration;
  auto keeper = [&](std::size_t c, bool fitted) {
    return [&result, c, fitted](const detail::Shot& shot, const std::vector<double>& pred) {
      for (CalibrationResult::Example& ex : result.examples)
        if (ex.entry == shot.entry) std::copy(pred.begin(), pred.end(), (fitted ? ex.fitted : ex.nominal).channel(c));
    };
  };

  const std::size_t map_grid = has(terms, FitTerm::map) ? s.map_grid : 0;
  std::vector<ChannelParams> fitted_params;
  for (std::size_t c = 0; c < nominal.channels(); ++c) {
    ChannelFit fit(nominal, c, noll, map_grid, map_grid);
    const std::vector<detail::Probe> probes = probes_of(manifest, set, nominal, c);
    const DisplayChannel& base = nominal.display.channel(c);
    ChannelParams p = fit.from_channel(base, has(terms, FitTerm::illumination));
    if (p.beam && !base.illumination) p.kappa = 1e-3;
    auto score = [&](const ChannelParams& q, bool fitted) {
      for (bool held : {false, true}) {
        std::vector<double> psnr;
        std::function<void(const detail::Shot&, const std::vector<double>&)> keep;
        if (held) keep = keeper(c, fitted);
        fit.evaluate(q, probes, held, nullptr, &psnr, keep);
        std::size_t k = 0;
        for (const detail::Probe& pr : probes)
          for (const detail::Shot& shot : pr.shots)
            if (shot.held_out == held)
              (fitted ? result.captures[shot.entry].psnr_fitted : result.captures[shot.entry].psnr_nominal)
                  .push_back(psnr[k++]);
      }
    };
    score(p, false);
    // A tilt beyond the speckle grain (a strong display's, or the global shift a registration cannot tell from the
    // camera's) puts the nominal start where the loss has other minima: the Zernike terms start from the captures'
    // local shifts instead, each round correlating against the model the last one gave.
    if (s.start_from_shifts && has(terms, FitTerm::zernike)) {
      std::size_t used = 0;
      for (int round = 0; round < 4; ++round) used = detail::speckle_tilt_start(fit, probes, p, nominal, c);
      result.notes.push_back(nominal.channel_name(c) + ": Zernike terms up to Noll 15 started from the local image " +
                             "shifts of " + std::to_string(used) + " training captures (4 rounds)");
    }
    const bool map = has(terms, FitTerm::map);
    for (int stage = 0; stage < (map ? 2 : 1); ++stage) {
      if (stage == 0 && params == (map ? 2 * map_grid * map_grid : 0)) continue;  // nothing parametric to fit
      ParamAdam adam(terms, p, s.iterations, stage == 1);
      run_stage(fit, probes, p, adam, s, c);
    }
    score(p, true);
    result.fitted.display.channels[c] = fit.to_channel(p, base);
    fitted_params.push_back(p);
    std::vector<double> nom, fitted;
    for (const CaptureScore& cs : result.captures)
      if (cs.held_out) {
        nom.push_back(cs.psnr_nominal.at(c));
        fitted.push_back(cs.psnr_fitted.at(c));
      }
    result.heldout_psnr_nominal.push_back(mean_of(nom));
    result.heldout_psnr_fitted.push_back(mean_of(fitted));
  }
  if (map_grid > 0) {
    write_map(s.map_path, nominal, fitted_params, map_grid);
    result.fitted.display.fourier_map_file = std::filesystem::absolute(s.map_path).string();
  }
  result.fitted.display.validate(nominal.channels());
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

std::string calibration_json(const CalibrationResult& r, const CalibrateSettings& s) {
  using json = nlohmann::json;
  json terms = json::array();
  for (FitTerm t : s.terms) terms.push_back(to_string(t));
  json caps = json::array();
  for (const CaptureScore& c : r.captures)
    caps.push_back({{"entry", c.entry},
                    {"held_out", c.held_out},
                    {"psnr_nominal_db", c.psnr_nominal},
                    {"psnr_fitted_db", c.psnr_fitted},
                    {"saturated", c.saturated}});
  json channels = json::array();
  for (std::size_t c = 0; c < r.heldout_psnr_fitted.size(); ++c)
    channels.push_back({{"channel", r.fitted.channel_name(c)},
                        {"heldout_psnr_nominal_db", r.heldout_psnr_nominal[c]},
                        {"heldout_psnr_fitted_db", r.heldout_psnr_fitted[c]}});
  json doc = {{"settings",
               {{"fit", terms},
                {"max_noll", s.max_noll},
                {"holdout", s.holdout},
                {"iterations", s.iterations},
                {"saturation", s.saturation},
                {"register", s.register_captures},
                {"start", s.start_from_shifts ? "shifts" : "nominal"}}},
              {"channels", channels},
              {"display", json::parse(detail::display_json(r.fitted.display))},
              {"saturated_pixels", r.saturated},
              {"registration", r.registration ? json{{"homography", r.registration->homography},
                                                     {"camera_rows", r.registration->camera_rows},
                                                     {"camera_cols", r.registration->camera_cols},
                                                     {"dots", r.registration->dots},
                                                     {"matched", r.registration->matched},
                                                     {"rms_px", r.registration->rms_px}}
                                              : json(nullptr)},
              {"notes", r.notes},
              {"seconds", r.seconds},
              {"captures", caps}};
  return doc.dump(1) + "\n";
}

void write_calibration_png(const std::string& path, const CalibrationResult& r) {
  const Optics& o = r.fitted;
  const std::size_t rows = o.rows, cols = o.cols, gap = 4, nch = o.channels();
  const std::size_t width = std::max(3 * cols + 2 * gap, nch * rows + (nch - 1) * gap);
  const std::size_t height = r.examples.size() * (rows + gap) + rows;
  Raster img{height, width, 3, std::vector<std::uint8_t>(height * width * 3, 255)};
  auto put = [&](std::size_t y, std::size_t x, double rv, double gv, double bv) {
    std::uint8_t* px = &img.pixels[(y * width + x) * 3];
    px[0] = std::uint8_t(std::lround(255 * std::clamp(rv, 0.0, 1.0)));
    px[1] = std::uint8_t(std::lround(255 * std::clamp(gv, 0.0, 1.0)));
    px[2] = std::uint8_t(std::lround(255 * std::clamp(bv, 0.0, 1.0)));
  };
  // Each example row: captured, nominal prediction, fitted prediction, all scaled by the capture's peak and
  // sRGB-encoded for display.
  for (std::size_t e = 0; e < r.examples.size(); ++e) {
    const CalibrationResult::Example& ex = r.examples[e];
    float peak = 0;
    for (float v : ex.captured.data) peak = std::max(peak, v);
    if (peak <= 0) peak = 1;
    const Image* panels[3] = {&ex.captured, &ex.nominal, &ex.fitted};
    for (std::size_t k = 0; k < 3; ++k)
      for (std::size_t y = 0; y < rows; ++y)
        for (std::size_t x = 0; x < cols; ++x) {
          double rgb[3];
          for (std::size_t ch = 0; ch < 3; ++ch) {
            const std::size_t c = nch == 1 ? 0 : ch;
            rgb[ch] = srgb_encode(std::clamp(double(panels[k]->channel(c)[y * cols + x]) / peak, 0.0, 1.0));
          }
          put(e * (rows + gap) + y, k * (cols + gap) + x, rgb[0], rgb[1], rgb[2]);
        }
  }
  // The fitted aberration per colour over its eyebox, blue (−) white (0) red (+), scaled to its largest |W|.
  const std::size_t top = r.examples.size() * (rows + gap);
  for (std::size_t c = 0; c < nch; ++c) {
    const DisplayChannel& d = o.display.channel(c);
    const double e = o.eyebox_mm(c), radius = e / std::sqrt(2.0);
    std::vector<double> w(rows * rows);
    double wmax = 1e-12;
    for (std::size_t y = 0; y < rows; ++y)
      for (std::size_t x = 0; x < rows; ++x) {
        const double X = (double(x) + 0.5) / double(rows) * e - 0.5 * e,
                     Y = (double(y) + 0.5) / double(rows) * e - 0.5 * e;
        w[y * rows + x] = d.aberration_waves(X, Y, radius);
        wmax = std::max(wmax, std::fabs(w[y * rows + x]));
      }
    for (std::size_t y = 0; y < rows; ++y)
      for (std::size_t x = 0; x < rows; ++x) {
        const double t = w[y * rows + x] / wmax;
        put(top + y, c * (rows + gap) + x, t < 0 ? 1 + t : 1, 1 - std::fabs(t), t > 0 ? 1 - t : 1);
      }
  }
  write_png(path, img);
}

}  // namespace holocl

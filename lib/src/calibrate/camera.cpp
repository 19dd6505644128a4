// The simulated camera (docs/calibration.md, "The simulated camera"): what a lab's camera would record of each
// probe through each pupil, rendered by the device model through a display model, with shot noise, read noise and
// an ADC.
#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "calibrate/channel_fit.hpp"
#include "calibrate/probe_phases.hpp"
#include "calibrate/registration.hpp"
#include "holocl/calibrate.hpp"
#include "holocl/coherent.hpp"
#include "holocl/error.hpp"
#include "holocl/png.hpp"
#include "holocl/readback.hpp"

namespace holocl {

namespace {

// The settings checked, then the probe phases the manifest names, each read once and checked against the optics.
std::map<std::string, std::vector<float>> read_probe_phases(const Optics& truth, const CaptureManifest& manifest,
                                                            const CameraSettings& s) {
  truth.validate();
  detail::check_calibratable(truth, "capture: --optics");
  if (!(s.photons > 0 && s.photons <= 1e9)) throw Error("--photons", "expected 0 < photons per pixel ≤ 1e9");
  if (!(s.read_noise >= 0 && s.read_noise <= 1e6)) throw Error("--read-noise", "expected 0 to 1e6 electrons RMS");
  if (s.bits < 8 || s.bits > 16) throw Error("--bits", "expected an ADC of 8 to 16 bits");
  if (!(s.full_well > 0 && s.full_well <= 1e6)) throw Error("--full-well", "expected a positive multiple of photons");
  for (std::size_t i = 0; i < manifest.captures.size(); ++i)
    if (detail::is_png_path(manifest.captures[i].image) && truth.channels() != 1 && truth.channels() != 3)
      throw Error("captures[" + std::to_string(i) + "].image",
                  "a PNG capture holds 1 (Y) or 3 (R, G, B) channels; the optics have " +
                      std::to_string(truth.channels()) + ": name it .exr");
  const std::array<double, 9>& h = s.warp;
  const double det =
      h[0] * (h[4] * h[8] - h[5] * h[7]) - h[1] * (h[3] * h[8] - h[5] * h[6]) + h[2] * (h[3] * h[7] - h[4] * h[6]);
  if (!std::all_of(h.begin(), h.end(), [](double v) { return std::isfinite(v); }) || !(std::fabs(det) > 1e-12))
    throw Error("--warp", "expected an invertible homography of finite numbers (6 affine or 9 values)");
  if ((s.camera_rows == 0) != (s.camera_cols == 0) || s.camera_rows > 16384 || s.camera_cols > 16384)
    throw Error("--camera-size", "expected ROWSxCOLS, each 1 to 16384 (or neither: the SLM's size)");
  return detail::read_probe_phases(manifest, truth);
}

// The camera's view of the model image: each camera pixel samples the band-limited image (Lanczos-4 between the
// model's samples) at its preimage through the warp, dark beyond the model grid. A point sample: the camera's pixel
// area (its MTF) is not modelled.
Image camera_view(const Image& model, const CameraSettings& s) {
  const std::size_t rows = s.camera_rows ? s.camera_rows : model.rows,
                    cols = s.camera_cols ? s.camera_cols : model.cols;
  const std::array<double, 9> identity = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (s.warp == identity && rows == model.rows && cols == model.cols) return model;
  const std::array<double, 9> inv = detail::invert_homography(s.warp);
  Image out(rows, cols, model.channels);
  const double dark = 0;
  for (std::size_t v = 0; v < rows; ++v)
    for (std::size_t u = 0; u < cols; ++u) {
      const std::array<double, 2> p = detail::apply_homography(inv, double(u), double(v));
      for (std::size_t c = 0; c < model.channels.size(); ++c) {
        double value = 0;
        detail::lanczos_sample(model.channel(c), long(model.rows), long(model.cols), p[0], p[1], value, &dark);
        out.channel(c)[v * cols + u] = float(std::max(0.0, value));  // the kernel's ringing is not light
      }
    }
  return out;
}

}  // namespace

void check_capture_inputs(const Optics& truth, const CaptureManifest& manifest, const CameraSettings& settings) {
  read_probe_phases(truth, manifest, settings);
}

void simulate_captures(Device& device, const Optics& truth, const CaptureManifest& manifest, const CameraSettings& s) {
  const std::map<std::string, std::vector<float>> phases = read_probe_phases(truth, manifest, s);
  CoherentModel model(device, truth, Precision::f32);
  boost::compute::buffer image = model.make_image();
  std::mt19937_64 rng(s.seed);
  const double levels = std::ldexp(1.0, s.bits) - 1, full_scale = s.full_well * s.photons;
  std::normal_distribution<double> read(0, s.read_noise);
  std::string shown;
  std::vector<const CaptureEntry*> shots;
  for (const CaptureEntry& e : manifest.captures) shots.push_back(&e);
  if (manifest.registration) shots.push_back(&manifest.registration->shot);
  for (const CaptureEntry* shot : shots) {
    const CaptureEntry& e = *shot;
    if (e.phase != shown) {
      boost::compute::buffer phase = model.make_phase(phases.at(e.phase));
      model.set_phase(phase);
      shown = e.phase;
    }
    model.view(e.pupil, image);
    const Image seen = read_image(device.queue(), model, image);
    Image out = camera_view(seen, s);
    for (std::size_t c = 0; c < truth.channels(); ++c) {
      float* px = out.channel(c);
      double mean = 0;  // the SLM image's: the exposure does not depend on where the camera points
      for (std::size_t i = 0; i < seen.pixels(); ++i) mean += seen.channel(c)[i];
      mean /= double(seen.pixels());
      for (std::size_t i = 0; i < out.pixels(); ++i) {
        const double expected = mean > 0 ? s.photons * double(px[i]) / mean : 0.0;
        double electrons = expected > 0 ? double(std::poisson_distribution<long long>(expected)(rng)) : 0.0;
        if (s.read_noise > 0) electrons += read(rng);
        const double code = std::clamp(std::round(electrons * levels / full_scale), 0.0, levels);
        px[i] = float(code / levels);
      }
    }
    if (detail::is_png_path(e.image)) {  // the code values scaled to 16 bits, interleaved, as a camera's PNG
      std::vector<std::uint16_t> samples(out.data.size());
      const std::size_t C = truth.channels(), n = out.pixels();
      for (std::size_t c = 0; c < C; ++c)
        for (std::size_t i = 0; i < n; ++i)
          samples[i * C + c] = std::uint16_t(std::lround(out.channel(c)[i] * 65535.0));
      write_png16(manifest.path_of(e.image), samples, out.rows, out.cols, C);
      continue;
    }
    ExrAttributes a;
    a.strings["holocl.pupil"] = e.pupil.to_string();
    a.floats["holocl.photons"] = s.photons;
    write_exr(manifest.path_of(e.image), out, a);
  }
}

}  // namespace holocl

// holocl probes, capture, calibrate: fitting the display model to camera captures (holocl/calibrate.hpp,
// docs/calibration.md).
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "cli.hpp"
#include "holocl/detail/atomic_file.hpp"
#include "holocl/holocl.hpp"

namespace holocl::cli {
namespace {

std::vector<double> parse_list(const std::string& text, const std::string& what, const char* unit = " in mm") {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error(what, std::string("expected comma-separated numbers") + unit + ", got '" + item + "'");
    }
  }
  if (out.empty()) throw Error(what, "expected at least one number");
  return out;
}

int probes(int argc, char** argv) {
  Args a("probes", "--optics NOMINAL.json [--count N] [--grid G] [--foci Z1,Z2] --out DIR");
  a.option("optics", "optics JSON of the display (default: the built-in prototype)");
  a.option("count", "random probe phases", default_text(ProbeSettings{}.count));
  a.option("grid", "pupil positions: G × G over the largest colour's eyebox", default_text(ProbeSettings{}.grid));
  a.option("foci", "pupil foci in mm of SLM space, each position at each", "0,10");
  a.option("soft", "pupil edge width over its diameter (0: a binary iris)",
           default_text(ProbeSettings{}.soft_fraction));
  a.option("seed", "random seed", "1");
  a.option("format", "the captures' files the manifest names: exr (float) or png (16-bit)", "exr");
  a.option("pattern", "random: the probes; dots: also dots.exr, the registration shot for calibrate --register",
           "random");
  a.required("out", "folder for probe_NNN.exr and captures.json");
  if (!a.parse(argc, argv)) return 0;
  ProbeSettings s;
  s.count = std::size_t(a.get_int("count", 1, 10000));
  s.grid = std::size_t(a.get_int("grid", 1, 15));
  s.foci_mm = parse_list(a.get("foci"), "--foci");
  s.soft_fraction = a.get_double("soft", 0, 1);
  s.seed = std::uint64_t(a.get_int("seed", 0, 1ll << 62));
  if (a.get("format") != "exr" && a.get("format") != "png")
    throw Error("--format", "expected exr or png, got '" + a.get("format") + "'");
  s.png = a.get("format") == "png";
  if (a.get("pattern") != "random" && a.get("pattern") != "dots")
    throw Error("--pattern", "expected random or dots, got '" + a.get("pattern") + "'");
  s.dots = a.get("pattern") == "dots";
  const Optics optics = a.has("optics") ? Optics::load(a.get("optics")) : Optics{};
  const CaptureManifest m = write_probes(optics, s, a.get("out"));
  std::printf("wrote %zu probe phases%s and %zu captures to take in %s/captures.json\n", s.count,
              s.dots ? " and the registration dots" : "", m.captures.size() + (s.dots ? 1 : 0), a.get("out").c_str());
  return 0;
}
HOLOCL_VERB("probes", "write probe phases and the capture manifest for calibrating a display", probes);

int capture(int argc, char** argv) {
  Args a("capture", "--optics TRUTH.json --manifest DIR/captures.json [--photons N] [--read-noise E] [--bits B]");
  a.required("optics", "optics JSON of the display to simulate, its \"display\" terms included");
  a.required("manifest", "captures.json written by holocl probes: the captures are written where it names them");
  a.option("photons", "mean photo-electrons per pixel", default_text(CameraSettings{}.photons));
  a.option("read-noise", "read noise, electrons RMS", default_text(CameraSettings{}.read_noise));
  a.option("bits", "ADC bits (full scale: --full-well × photons electrons)",
           default_text(std::size_t(CameraSettings{}.bits)));
  a.option("full-well", "ADC full scale in units of --photons", default_text(CameraSettings{}.full_well));
  a.option("seed", "noise seed", "1");
  a.option("camera-size", "the camera's ROWSxCOLS (default: the SLM's)");
  a.option("warp",
           "model pixel -> camera pixel: 6 affine numbers a,b,c,d,e,f (u = a x + b y + c, v = d x + e y + f) "
           "or a homography's 9, row-major");
  a.option("device", "device filter (else $HOLOCL_DEVICE)");
  if (!a.parse(argc, argv)) return 0;
  CameraSettings s;
  if (a.has("warp")) {
    s.warp = homography_from(parse_list(a.get("warp"), "--warp", ""), "--warp");
  }
  if (a.has("camera-size")) {
    const auto [rows, cols] = parse_dims(a.get("camera-size"), "--camera-size", false, 8, 16384);
    s.camera_rows = rows;
    s.camera_cols = cols;
  }
  s.photons = a.get_double("photons", 1e-9, 1e9);
  s.read_noise = a.get_double("read-noise", 0, 1e6);
  s.bits = int(a.get_int("bits", 8, 16));
  s.full_well = a.get_double("full-well", 1e-9, 1e6);
  s.seed = std::uint64_t(a.get_int("seed", 0, 1ll << 62));
  const Optics truth = Optics::load(a.get("optics"));
  const CaptureManifest m = CaptureManifest::load(a.get("manifest"));
  check_capture_inputs(truth, m, s);
  Device dev = Device::select(a.get("device"));
  const double t0 = now_s();
  simulate_captures(dev, truth, m, s);
  std::printf("wrote %zu simulated captures (%.1f s)\n", m.captures.size() + (m.registration ? 1 : 0), now_s() - t0);
  return 0;
}
HOLOCL_VERB("capture", "the simulated camera: render a capture manifest through a display model, with noise", capture);

int calibrate_verb(int argc, char** argv) {
  Args a("calibrate", "--manifest DIR/captures.json --optics NOMINAL.json [--fit TERMS] --out FITTED.json");
  a.required("manifest", "captures.json: probe phases, pupils and the captured images");
  a.required("optics", "the nominal optics JSON: the starting point and the terms not fitted");
  a.option("fit", "terms to fit: zernike, zero-order, illumination, offset, focus, map (comma-separated) or none",
           "zernike,zero-order,illumination,offset");
  a.option("max-noll", "highest Noll index fitted", default_text(std::size_t(CalibrateSettings{}.max_noll)));
  a.option("map-grid", "samples per side of the free-form Fourier map (--fit map; written to fitted_map.exr)",
           default_text(CalibrateSettings{}.map_grid));
  a.option("holdout", "fraction of captures held out and scored", default_text(CalibrateSettings{}.holdout));
  a.option("iterations", "Adam iterations per colour", default_text(CalibrateSettings{}.iterations));
  a.option("saturation", "capture value of a full-scale (saturated) pixel, masked", "1");
  a.flag("register", "register the captures onto the model grid from the manifest's dot capture (needs OpenCV)");
  a.option("start", "the Zernike terms' start: shifts (from the captures' local image shifts) or nominal", "shifts");
  a.required("out", "fitted optics JSON; calibration.json and calibration.png are written beside it");
  if (!a.parse(argc, argv)) return 0;
  CalibrateSettings s;
  s.terms = parse_fit_terms(a.get("fit"), "--fit");
  s.max_noll = int(a.get_int("max-noll", 2, 37));
  s.map_grid = std::size_t(a.get_int("map-grid", 2, 64));
  s.holdout = a.get_double("holdout", 0, 0.9);
  s.iterations = std::size_t(a.get_int("iterations", 0, 100000));
  s.saturation = a.get_double("saturation", 1e-30, 1e30);
  s.register_captures = a.is_set("register");
  if (a.get("start") != "shifts" && a.get("start") != "nominal")
    throw Error("--start", "expected shifts or nominal, got '" + a.get("start") + "'");
  s.start_from_shifts = a.get("start") == "shifts";
  const std::string out = a.get("out");
  check_output_file(out, "--out");
  const std::filesystem::path dir = std::filesystem::path(out).parent_path();
  const std::string json_path = (dir / "calibration.json").string(), png_path = (dir / "calibration.png").string();
  s.map_path = (dir / "fitted_map.exr").string();
  const Optics nominal = Optics::load(a.get("optics"));
  const CaptureManifest m = CaptureManifest::load(a.get("manifest"));
  s.progress = [&](std::size_t c, std::size_t t, double loss, double psnr) {
    std::fprintf(stderr, "calibrate %s: iteration %4zu  loss %.4e  held-out PSNR %.2f dB\n",
                 nominal.channel_name(c).c_str(), t, loss, psnr);
  };
  const CalibrationResult r = calibrate(m, nominal, s);
  write_text_atomically(out, r.fitted.to_json() + "\n");
  write_text_atomically(json_path, calibration_json(r, s));
  write_calibration_png(png_path, r);
  for (const std::string& note : r.notes) std::printf("note: %s\n", note.c_str());
  if (r.registration)
    std::printf("registration: %zu of %zu dots matched, %.3f px RMS, camera %zux%zu\n", r.registration->matched,
                r.registration->dots, r.registration->rms_px, r.registration->camera_rows, r.registration->camera_cols);
  for (std::size_t c = 0; c < nominal.channels(); ++c)
    std::printf("%-2s held-out PSNR: nominal %.2f dB, fitted %.2f dB\n", nominal.channel_name(c).c_str(),
                r.heldout_psnr_nominal[c], r.heldout_psnr_fitted[c]);
  std::printf("%zu captures, %zu saturated pixels masked, %.1f s; wrote %s, %s and %s\n", m.captures.size(),
              r.saturated, r.seconds, out.c_str(), json_path.c_str(), png_path.c_str());
  return 0;
}
HOLOCL_VERB("calibrate", "fit the display model to camera captures: writes fitted optics, calibration.json/png",
            calibrate_verb);

}  // namespace
}  // namespace holocl::cli

// holocl.probes, holocl.capture, holocl.calibrate: the display fit from camera captures (holocl/calibrate.hpp,
// docs/calibration.md). The Python functions of the same names (holocl/__init__.py) add the live-camera form.
#include <nanobind/stl/function.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <mutex>

#include "common.hpp"
#include "holocl/calibrate.hpp"

namespace holocl::py {

namespace {

struct PyCalibration {
  CalibrationResult result;
  CalibrateSettings settings;
};

// The manifest, the scores and the result.
void bind_calibration_types(nb::module_& m) {
  nb::class_<CaptureEntry>(m, "CaptureEntry", "One capture of a manifest: a probe phase through a pupil")
      .def_ro("phase", &CaptureEntry::phase, "probe phase EXR, relative to the manifest's folder")
      .def_ro("pupil", &CaptureEntry::pupil, "the camera's pupil (the eye's coordinates)")
      .def_ro("image", &CaptureEntry::image, "the capture's file, relative to the manifest's folder");
  nb::class_<CaptureManifest>(m, "CaptureManifest", "captures.json: what to show and photograph, and where it is")
      .def_ro("dir", &CaptureManifest::dir)
      .def_ro("captures", &CaptureManifest::captures)
      .def("path_of", &CaptureManifest::path_of, nb::arg("relative"))
      .def_static(
          "load", [](const std::string& path) { return check_args([&] { return CaptureManifest::load(path); }); },
          nb::arg("path"))
      .def(
          "save", [](const CaptureManifest& c, const std::string& path) { check_args([&] { c.save(path); }); },
          nb::arg("path"));
  nb::class_<CaptureScore>(m, "CaptureScore", "One capture's held-out or training PSNR per channel, dB")
      .def_ro("entry", &CaptureScore::entry)
      .def_ro("held_out", &CaptureScore::held_out)
      .def_ro("psnr_nominal", &CaptureScore::psnr_nominal)
      .def_ro("psnr_fitted", &CaptureScore::psnr_fitted)
      .def_ro("saturated", &CaptureScore::saturated);
  nb::class_<PyCalibration>(m, "CalibrationResult", "What holocl.calibrate returns")
      .def_prop_ro(
          "fitted", [](const PyCalibration& c) { return c.result.fitted; }, "the fitted optics (every verb takes them)")
      .def_prop_ro("captures", [](const PyCalibration& c) { return c.result.captures; })
      .def_prop_ro("heldout_psnr_nominal", [](const PyCalibration& c) { return c.result.heldout_psnr_nominal; })
      .def_prop_ro("heldout_psnr_fitted", [](const PyCalibration& c) { return c.result.heldout_psnr_fitted; })
      .def_prop_ro("saturated", [](const PyCalibration& c) { return c.result.saturated; })
      .def_prop_ro("seconds", [](const PyCalibration& c) { return c.result.seconds; })
      .def_prop_ro("notes", [](const PyCalibration& c) { return c.result.notes; })
      .def_prop_ro(
          "registration",
          [](const PyCalibration& c) -> nb::object {
            if (!c.result.registration) return nb::none();
            const Registration& r = *c.result.registration;
            nb::dict d;
            d["homography"] = std::vector<double>(r.homography.begin(), r.homography.end());
            d["camera_rows"] = r.camera_rows;
            d["camera_cols"] = r.camera_cols;
            d["dots"] = r.dots;
            d["matched"] = r.matched;
            d["rms_px"] = r.rms_px;
            return d;
          },
          "with register=True: the camera's homography (model pixel -> camera pixel), dots matched, RMS px")
      .def(
          "json", [](const PyCalibration& c) { return calibration_json(c.result, c.settings); },
          "calibration.json, as `holocl calibrate` writes it")
      .def(
          "write_png",
          [](const PyCalibration& c, const std::string& path) {
            check_args([&] { write_calibration_png(path, c.result); });
          },
          nb::arg("path"), "calibration.png: captured, nominal and fitted predictions, the fitted aberration");
}

}  // namespace

void bind_calibrate(nb::module_& m) {
  bind_calibration_types(m);
  m.def("registration_available", &registration_available,
        "True when this holocl was built with OpenCV: calibrate(register=True) needs it");
  m.def(
      "_write_probes",
      [](const Optics& optics, const std::string& out_dir, std::size_t count, std::size_t grid,
         const std::vector<double>& foci, double soft, std::uint64_t seed, bool png, bool dots) {
        ProbeSettings s;
        s.count = count;
        s.grid = grid;
        s.foci_mm = foci;
        s.soft_fraction = soft;
        s.seed = seed;
        s.png = png;
        s.dots = dots;
        nb::gil_scoped_release r;
        return check_args([&] { return write_probes(optics, s, out_dir); });
      },
      nb::arg("optics"), nb::arg("out_dir"), nb::arg("count"), nb::arg("grid"), nb::arg("foci"), nb::arg("soft"),
      nb::arg("seed"), nb::arg("png"), nb::arg("dots"));
  m.def(
      "_simulate_captures",
      [](DevicePtr d, const Optics& truth, const CaptureManifest& manifest, double photons, double read_noise, int bits,
         double full_well, std::uint64_t seed, const std::vector<double>& warp, std::size_t camera_rows,
         std::size_t camera_cols) {
        CameraSettings s;
        s.photons = photons;
        s.read_noise = read_noise;
        s.bits = bits;
        s.full_well = full_well;
        s.seed = seed;
        s.warp = check_args([&] { return homography_from(warp, "warp"); });
        s.camera_rows = camera_rows;
        s.camera_cols = camera_cols;
        nb::gil_scoped_release r;
        check_args([&] { check_capture_inputs(truth, manifest, s); });
        std::lock_guard<std::recursive_mutex> lock(d->mutex);
        simulate_captures(d->device, truth, manifest, s);
      },
      nb::arg("device"), nb::arg("optics"), nb::arg("manifest"), nb::arg("photons"), nb::arg("read_noise"),
      nb::arg("bits"), nb::arg("full_well"), nb::arg("seed"), nb::arg("warp"), nb::arg("camera_rows"),
      nb::arg("camera_cols"));
  m.def(
      "_calibrate",
      [](const CaptureManifest& manifest, const Optics& nominal, const std::string& fit, int max_noll, double holdout,
         std::size_t iterations, double saturation, std::size_t map_grid, const std::string& map_path,
         bool register_captures, bool start_from_shifts,
         std::function<void(std::size_t, std::size_t, double, double)> progress) {
        PyCalibration out;
        CalibrateSettings& s = out.settings;
        s.terms = check_args([&] { return parse_fit_terms(fit, "fit"); });
        s.max_noll = max_noll;
        s.holdout = holdout;
        s.iterations = iterations;
        s.saturation = saturation;
        s.map_grid = map_grid;
        s.map_path = map_path;
        s.register_captures = register_captures;
        s.start_from_shifts = start_from_shifts;
        if (progress)
          s.progress = [progress](std::size_t c, std::size_t t, double loss, double psnr) {
            nb::gil_scoped_acquire g;
            progress(c, t, loss, psnr);
          };
        {
          nb::gil_scoped_release r;
          out.result = check_args([&] { return calibrate(manifest, nominal, s); });
        }
        s.progress = nullptr;  // it holds a Python callable: dropped here, with the GIL held
        return out;
      },
      nb::arg("manifest"), nb::arg("optics"), nb::arg("fit"), nb::arg("max_noll"), nb::arg("holdout"),
      nb::arg("iterations"), nb::arg("saturation"), nb::arg("map_grid"), nb::arg("map_path"),
      nb::arg("register_captures"), nb::arg("start_from_shifts"), nb::arg("progress").none());
}

}  // namespace holocl::py

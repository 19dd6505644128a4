#pragma once
// Calibration of the display model from camera captures (docs/calibration.md): probe phases and the pupils to
// capture them through, a simulated camera for a bench without one, and the fit of the optics' "display" terms
// (display.hpp) to the captures. A lab shows each probe phase, photographs it through each pupil and lists the
// files in a manifest; `calibrate` returns optics that every verb takes.
//
// The fit runs on the host in double precision (FFTW), one colour at a time, with hand-written adjoints: the
// display model's forward pass for one colour is the device model's (CoherentModel::view, single spectral line),
// which test_calibrate checks, and its parameters are few (tens), so no device work is needed to move them.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "holocl/image.hpp"
#include "holocl/optics.hpp"
#include "holocl/pupil.hpp"

namespace holocl {

class Device;

/// One capture: a probe phase shown on the SLM, photographed through a pupil.
struct CaptureEntry {
  std::string phase;  ///< probe phase EXR (radians per colour), relative to the manifest's folder
  Pupil pupil;        ///< where the camera's pupil sits (the eye's coordinates: the display's offsets not applied)
  std::string image;  ///< the capture: float EXR with the optics' channels, or an 8- or 16-bit PNG
};

/// The registration shot (docs/calibration.md, "Registration"): a dot grid shown once through a centred, focused
/// pupil, from whose capture `calibrate --register` fits the camera's homography onto the model grid.
struct RegistrationShot {
  CaptureEntry shot;                        ///< the dot phase, its pupil, its capture
  std::vector<std::array<double, 2>> dots;  ///< dot centres in model pixels (column, row), pixel centres integers
};

/// captures.json: {"captures": [{"phase": …, "pupil": {"x", "y", "z", "d"}, "image": …}, …]}, paths relative to it;
/// optionally "registration": {"phase", "pupil", "image", "dots": [[column, row], …]}.
struct CaptureManifest {
  std::string dir;  ///< the manifest's folder
  std::vector<CaptureEntry> captures;
  std::optional<RegistrationShot> registration;

  std::string path_of(const std::string& relative) const;
  /// Errors name the file and the entry ("cal/captures.json: captures[3].pupil.d").
  static CaptureManifest load(const std::string& path);
  /// Written atomically; `path`'s folder becomes `dir`.
  void save(const std::string& path) const;
};

struct ProbeSettings {
  std::size_t count = 12;                 ///< random probe phases
  std::size_t grid = 3;                   ///< pupil positions: grid × grid, tiling the largest colour's eyebox
  std::vector<double> foci_mm = {0, 10};  ///< each position at each focus: phase diversity
  /// Raised-cosine edge width over the pupil diameter: an apodized camera aperture. A binary iris moves in whole
  /// Fourier bins, so only a soft edge lets the fit place the pupil to a fraction of a bin (0: binary).
  double soft_fraction = 0.125;
  std::uint64_t seed = 1;
  bool png = false;  ///< name the captures capture_*.png (a 16-bit PNG each) instead of .exr
  /// Also write dots.exr, a dot grid (flat phase in the dots, a π checkerboard around them that the pupil stops),
  /// and the manifest's registration shot (`probes --pattern dots`).
  bool dots = false;
};

/// Writes `count` probe phases (probe_000.exr …, uniform in [0, 2π) per pixel and colour) and captures.json into
/// `out_dir` (created), one entry per probe, pupil position and focus, and returns the manifest. Pupil diameter:
/// the largest eyebox over `grid`, so the disks touch and every colour's eyebox is seen.
CaptureManifest write_probes(const Optics& optics, const ProbeSettings& settings, const std::string& out_dir);

/// The simulated camera: expected photo-electrons photons·I/mean(I) per pixel, Poisson, plus Gaussian read noise,
/// digitized by a `bits`-bit ADC whose full scale is `full_well` × photons electrons; the capture stores code /
/// (2^bits − 1), so 1 is a saturated pixel.
struct CameraSettings {
  double photons = 1000;  ///< mean photo-electrons per pixel
  double read_noise = 2;  ///< electrons RMS
  int bits = 12;          ///< ADC bits, 8 to 16
  double full_well = 4;   ///< full scale in units of `photons`
  std::uint64_t seed = 1;
  /// Where the camera sits: a homography, row-major, from model pixels (column, row, 1) to camera pixels, each
  /// camera pixel the band-limited model image sampled at its preimage (Lanczos-4; dark outside the model grid).
  std::array<double, 9> warp = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::size_t camera_rows = 0, camera_cols = 0;  ///< the camera's size; 0: the SLM's
};

/// Renders every manifest entry through `truth`'s display terms on `device` and writes each capture to its `image`
/// path, atomically: a float EXR with the optics' channels, or for a .png name a 16-bit PNG of the code values
/// scaled to 65535 (gray or RGB). Optics with SLM fringing or several spectral lines are
/// refused: the fit does not model them (docs/calibration.md, "What is left out").
void simulate_captures(Device& device, const Optics& truth, const CaptureManifest& manifest,
                       const CameraSettings& settings);
/// Every check simulate_captures makes before it touches the device (the settings, each pupil, each probe phase
/// file against `truth`): a front end calls it before selecting a device.
void check_capture_inputs(const Optics& truth, const CaptureManifest& manifest, const CameraSettings& settings);

/// The camera's registration onto the model grid, from the dot capture.
struct Registration {
  std::array<double, 9> homography = {1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< model pixel → camera pixel, row-major
  std::size_t camera_rows = 0, camera_cols = 0;
  std::size_t dots = 0, matched = 0;  ///< dots in the pattern, and matched to a detected blob
  double rms_px = 0;                  ///< RMS distance of the matched blobs from the fitted dots, camera pixels
};

/// A homography from 6 affine numbers (u = a x + b y + c, v = d x + e y + f) or 9, row-major; errors name `what`.
std::array<double, 9> homography_from(const std::vector<double>& values, const std::string& what = "--warp");

/// True when this holocl was built with OpenCV (registration needs it; HOLOCL_OPENCV in CMake).
bool registration_available();
/// Finds the dots of `shot` in `capture` (any size; its middle channel, G of R, G, B: each colour's tilt shifts its
/// own dots, and that colour's tilt becomes the camera's), matches them to the pattern and fits the
/// homography by least squares (normalized DLT). The camera must see the whole dot grid, upright to within a few
/// degrees, at any scale and position. Errors name `where` and say how many dots were found and matched.
Registration register_dots(const Image& capture, const RegistrationShot& shot, std::size_t rows, std::size_t cols,
                           const std::string& where = "registration");
/// `capture` (the camera's size) resampled onto the model grid through `r` (Lanczos-4); `valid` (if given) receives
/// per model pixel 1 where the camera saw all of its interpolation support and the pixel is at least 4 pixels from
/// the SLM image's edge (where the periodic model and the bench disagree), else 0.
Image resample_to_model(const Image& capture, const Registration& r, std::size_t rows, std::size_t cols,
                        std::vector<std::uint8_t>* valid = nullptr);

enum class FitTerm { zernike, zero_order, illumination, offset, focus, map };
/// "zernike,zero-order,illumination,offset,focus,map" (any subset, or "none": score only); errors name `what`.
std::vector<FitTerm> parse_fit_terms(const std::string& list, const std::string& what = "--fit");
const char* to_string(FitTerm term);

struct CalibrateSettings {
  std::vector<FitTerm> terms = {FitTerm::zernike, FitTerm::zero_order, FitTerm::illumination, FitTerm::offset};
  int max_noll = 15;      ///< Zernike terms 2 … max_noll are fitted
  double holdout = 0.25;  ///< fraction of captures kept out of the fit and scored
  std::size_t iterations = 300;
  double saturation = 1.0;  ///< capture values at or above this are masked (a full-scale pixel)
  /// Fit the camera's homography from the manifest's registration shot and resample every capture onto the model
  /// grid before the fit (captures of any one size; model pixels the camera does not see are masked).
  bool register_captures = false;
  /// Start the Zernike terms from the captures' local image shifts (a Shack–Hartmann sensor made of speckle,
  /// docs/calibration.md, "The fit") rather than from the nominal optics' values.
  bool start_from_shifts = true;
  /// The free-form Fourier map (FitTerm::map): map_grid × map_grid samples of amplitude and phase per colour,
  /// fitted after the parametric terms, written as an EXR to map_path (which the fitted optics then name).
  std::size_t map_grid = 8;
  std::string map_path;
  /// Called every few iterations with (channel, iteration, training loss, held-out PSNR in dB of the model now).
  std::function<void(std::size_t, std::size_t, double, double)> progress;
};

/// One capture's scores, per channel: PSNR = 10·log10(peak² / MSE) of the model's prediction (its exposure gain
/// fitted in closed form) against the capture, over its unsaturated pixels, peak the capture's largest of them.
struct CaptureScore {
  std::size_t entry = 0;
  bool held_out = false;
  std::vector<double> psnr_nominal, psnr_fitted;
  std::size_t saturated = 0;  ///< masked pixels, all channels
};

struct CalibrationResult {
  Optics fitted;
  std::vector<CaptureScore> captures;
  std::vector<double> heldout_psnr_nominal, heldout_psnr_fitted;  ///< per channel, mean over held-out captures
  std::size_t saturated = 0;
  double seconds = 0;
  std::vector<std::string> notes;            ///< what the fit decided (a term it could not tell apart from another)
  std::optional<Registration> registration;  ///< when settings.register_captures
  /// A few held-out captures, for calibration.png: per example the capture, nominal and fitted predictions.
  struct Example {
    std::size_t entry = 0;
    Image captured, nominal, fitted;
  };
  std::vector<Example> examples;
};

/// Fits `settings.terms` of `nominal`'s display model to the manifest's captures. Every capture is read and
/// checked (size, channels, finite values, not all saturated) before any fit starts.
CalibrationResult calibrate(const CaptureManifest& manifest, const Optics& nominal, const CalibrateSettings& settings);

/// calibration.json: the settings, per capture its scores, per channel the held-out means and the fitted terms.
std::string calibration_json(const CalibrationResult& result, const CalibrateSettings& settings);
/// calibration.png: captured / nominal / fitted for the examples, one row each, and the fitted Fourier-plane
/// aberration per colour (waves, on its eyebox).
void write_calibration_png(const std::string& path, const CalibrationResult& result);

}  // namespace holocl

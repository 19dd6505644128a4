#pragma once
// Fuzz targets for holocl's readers of untrusted input. Shared by the libFuzzer programs (test/fuzz/*.cpp, built by
// test/fuzz/CMakeLists.txt with clang and ASan/UBSan) and by test/test_fuzz_corpus.cpp, which replays every seed
// and every saved finding in the normal build, so a finding stays fixed without clang.
//
// The contract checked: whatever the bytes, a reader returns a valid value or throws holocl::Error. Any other
// exception (std::bad_alloc, std::out_of_range, nlohmann's), a crash, a sanitizer report or an out-of-memory is a
// finding. Readers that take paths get the bytes through a per-process scratch file.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "holocl/error.hpp"
#include "holocl/image.hpp"
#include "holocl/lightfield.hpp"
#include "holocl/optics.hpp"
#include "holocl/outputs.hpp"
#include "holocl/png.hpp"
#include "holocl/pupil.hpp"
#include "holocl/refocus.hpp"

namespace holocl::fuzz {

/// A violated property of an accepted input: not an Error, so the harness reports it.
struct Violation : std::logic_error {
  using std::logic_error::logic_error;
};

inline void require(bool ok, const char* what) {
  if (!ok) throw Violation(what);
}

/// The bytes as a file named with `suffix` (readers dispatch on paths), reused across calls of one process and
/// removed when it exits normally.
inline std::string scratch_file(const std::uint8_t* data, std::size_t size, const char* suffix) {
  struct Cleanup {
    std::vector<std::string> paths;
    ~Cleanup() {
      for (const auto& p : paths) std::remove(p.c_str());
    }
  };
  static Cleanup cleanup;
  const char* dir = std::getenv("TMPDIR");
  const std::string path = std::string(dir && *dir ? dir : "/tmp") + "/holocl-fuzz-" + std::to_string(::getpid()) + suffix;
  if (std::find(cleanup.paths.begin(), cleanup.paths.end(), path) == cleanup.paths.end()) cleanup.paths.push_back(path);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write the fuzz scratch file " + path);
  if (size && std::fwrite(data, 1, size, f) != size) {
    std::fclose(f);
    throw std::runtime_error("cannot write the fuzz scratch file " + path);
  }
  std::fclose(f);
  return path;
}

inline void all_finite(const std::vector<float>& v, const char* what) {
  for (float x : v) require(std::isfinite(x), what);
}

/// Optics JSON: an accepted optics validates, and survives to_json → from_json unchanged.
inline void optics_json(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Optics o = Optics::from_json(text, "fuzz.json");
    o.validate();
    const Optics back = Optics::from_json(o.to_json(), "round trip");
    require(back.rows == o.rows && back.cols == o.cols && back.pitch_um == o.pitch_um && back.f1_mm == o.f1_mm &&
                back.wavelengths_nm == o.wavelengths_nm && back.phase_range_pi == o.phase_range_pi &&
                back.padding == o.padding,
            "optics JSON round trip changed a value");
    for (std::size_t c = 0; c < o.channels(); ++c) require(std::isfinite(o.eyebox_mm(c)) && o.eyebox_mm(c) > 0, "eyebox");
  } catch (const Error&) {
  }
}

/// Pupil strings: an accepted pupil that also validates against the prototype has finite light-field weights.
inline void pupil_text(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Pupil p = parse_pupil(text, "--pupil");
    require(p.d > 0 && std::isfinite(p.d), "accepted pupil with a bad diameter");
    const Optics o;
    p.validate(o, "--pupil");
    (void)p.to_string();
    if (p.kind == PupilKind::disk && p.soft_mm == 0 && p.filter_radius_mm == 0) {
      const LightFieldGeometry g = LightFieldGeometry::for_optics(o, 3, 3);
      for (const ViewWeight& w : view_weights(g, p, "--pupil"))
        require(std::isfinite(w.weight) && w.weight > 0 && std::isfinite(w.shift_x_px) && std::isfinite(w.shift_y_px),
                "non-finite light-field weight or shift");
    }
  } catch (const Error&) {
  }
}

/// Phase (and any float) EXR images: read_exr and read_phase_exr (which also parses the holocl.optics attribute).
inline void exr_image(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch_file(data, size, ".exr");
  try {
    ExrAttributes a;
    const Image img = read_exr(path, &a);
    require(img.rows > 0 && img.cols > 0 && !img.channels.empty(), "empty image accepted");
    require(img.data.size() == img.rows * img.cols * img.channels.size(), "image size mismatch");
    all_finite(img.data, "non-finite pixel accepted");
  } catch (const Error&) {
  }
  try {
    const PhaseFile f = read_phase_exr(path);
    require(f.phase.size() == f.optics.rows * f.optics.cols * f.optics.channels(), "phase size mismatch");
    all_finite(f.phase, "non-finite phase accepted");
    for (double s : f.scale) require(std::isfinite(s), "non-finite scale accepted");
  } catch (const Error&) {
  }
}

/// Multi-part light-field EXR: headers alone, then the pixels; the result validates.
inline void exr_lightfield(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch_file(data, size, ".exr");
  const Optics prototype;
  try {
    (void)read_lightfield_info(path, &prototype);
  } catch (const Error&) {
  }
  try {
    ExrAttributes a;
    const LightField lf = read_lightfield(path, &prototype, &a);
    lf.validate("fuzz light field");
    require(lf.data().size() == lf.views() * lf.view_elements(), "light-field size mismatch");
  } catch (const Error&) {
  }
}

/// PNG files: samples as stored and as floats.
inline void png_file(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch_file(data, size, ".png");
  try {
    const PngSamples s = read_png_samples(path);
    require(s.channels >= 1 && s.channels <= 4, "bad channel count");
    require(s.bit_depth == 8 || s.bit_depth == 16, "bad bit depth");
    require(s.samples.size() == s.rows * s.cols * s.channels, "sample count mismatch");
    const Image img = read_png(path);
    for (float v : img.data) require(v >= 0 && v <= 1, "PNG value outside [0, 1]");
  } catch (const Error&) {
  }
}

/// Every target by name (the harness file names and the corpus folders).
inline const std::map<std::string, std::function<void(const std::uint8_t*, std::size_t)>>& targets() {
  static const std::map<std::string, std::function<void(const std::uint8_t*, std::size_t)>> t = {
      {"optics_json", optics_json},   {"pupil_text", pupil_text}, {"exr_image", exr_image},
      {"exr_lightfield", exr_lightfield}, {"png_file", png_file}};
  return t;
}

}  // namespace holocl::fuzz

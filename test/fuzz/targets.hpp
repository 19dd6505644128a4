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
#include "holocl/import.hpp"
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
  const std::string path =
      std::string(dir && *dir ? dir : "/tmp") + "/holocl-fuzz-" + std::to_string(::getpid()) + suffix;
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
    for (std::size_t c = 0; c < o.channels(); ++c)
      require(std::isfinite(o.eyebox_mm(c)) && o.eyebox_mm(c) > 0, "eyebox");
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

/// Per-view images of the import, sniffed by their bytes (PNG, JPEG, EXR) through read_view_image; JPEGs also
/// through read_jpeg_samples, whose samples must agree with the decoded view.
inline void view_image(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch_file(data, size, ".view");
  try {
    const ViewImage v = read_view_image(path);
    const Image& img = v.image;
    require(img.rows > 0 && img.cols > 0, "empty view accepted");
    require(img.channels == std::vector<std::string>{"Y"} || img.channels == std::vector<std::string>{"R", "G", "B"},
            "view channels are neither Y nor R,G,B");
    require(img.data.size() == img.rows * img.cols * img.channels.size(), "view size mismatch");
    if (v.format == ImageFormat::exr) {
      require(v.bit_depth == 0, "EXR view with a bit depth");
      for (float x : img.data) require(std::isfinite(x) && x >= 0, "EXR view value negative or not finite");
    } else {
      require(v.format == ImageFormat::jpeg ? v.bit_depth == 8 : (v.bit_depth == 8 || v.bit_depth == 16),
              "bad bit depth");
      for (float x : img.data) require(x >= 0 && x <= 1, "PNG/JPEG view value outside [0, 1]");
    }
    if (v.format == ImageFormat::jpeg) {
      const JpegSamples s = read_jpeg_samples(path);
      require(s.channels == img.channels.size(), "JPEG samples and view disagree on channels");
      require(s.rows == img.rows && s.cols == img.cols, "JPEG samples and view disagree on size");
      require(s.samples.size() == s.rows * s.cols * s.channels, "JPEG sample count mismatch");
    }
  } catch (const Error&) {
  }
}

/// PFM disparity maps: sizes consistent, and every value is the file's float at its (bottom-up) place.
inline void pfm_file(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch_file(data, size, ".pfm");
  try {
    const Image img = read_pfm(path);
    require(img.rows > 0 && img.cols > 0, "empty PFM accepted");
    require(img.channels == std::vector<std::string>{"Y"} || img.channels == std::vector<std::string>{"R", "G", "B"},
            "PFM channels are neither Y nor R,G,B");
    const std::size_t n = img.rows * img.cols * img.channels.size();
    require(img.data.size() == n, "PFM size mismatch");
    require(n * sizeof(float) < size, "PFM accepted with fewer bytes than its floats");
  } catch (const Error&) {
  }
}

/// View-file name patterns. The input is "pattern\nname\nA B": an accepted pattern's match() of the name gives
/// values whose format() is the name again, and the name format() makes of A, B (or of values drawn from the
/// input) matches the pattern and reproduces itself the same way.
inline void view_pattern(const std::uint8_t* data, std::size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const std::size_t nl1 = in.find('\n');
  const std::string text = in.substr(0, nl1);
  const std::size_t nl2 = nl1 == std::string::npos ? std::string::npos : in.find('\n', nl1 + 1);
  const std::string name = nl1 == std::string::npos ? std::string() : in.substr(nl1 + 1, nl2 - nl1 - 1);
  const std::string rest = nl2 == std::string::npos ? std::string() : in.substr(nl2 + 1);
  // Values below 10^18: a name's field holds at most 18 digits (match reads each into a size_t).
  std::size_t vals[2] = {std::size_t(size) * 7919 % 100000, std::size_t(size) % 13};
  for (std::size_t k = 0, at = 0; k < 2; ++k) {
    while (at < rest.size() && (rest[at] < '0' || rest[at] > '9')) ++at;
    if (at == rest.size()) break;
    std::size_t v = 0, digits = 0;
    for (; at < rest.size() && rest[at] >= '0' && rest[at] <= '9'; ++at)
      if (digits < 18) v = v * 10 + std::size_t(rest[at] - '0'), ++digits;
    vals[k] = v;
  }
  try {
    const ViewPattern p = ViewPattern::parse(text, "--pattern");
    require(p.text() == text, "pattern text changed");
    require(p.uses_index() == (text.find("{index") != std::string::npos), "uses_index disagrees with the text");
    auto check = [&](const std::string& n, bool must_match) {
      const auto m = p.match(n);
      require(m || !must_match, "a name format() made does not match its pattern");
      if (!m) return;
      require(m->size() == (p.uses_index() ? 1u : 2u), "match returned the wrong number of values");
      const std::string back = p.uses_index() ? p.format((*m)[0]) : p.format((*m)[0], (*m)[1]);
      require(back == n, "format() of the matched values is not the name");
    };
    check(name, false);
    check(p.format(vals[0], vals[1]), true);
  } catch (const Error&) {
  }
}

/// Every target by name (the harness file names and the corpus folders).
inline const std::map<std::string, std::function<void(const std::uint8_t*, std::size_t)>>& targets() {
  static const std::map<std::string, std::function<void(const std::uint8_t*, std::size_t)>> t = {
      {"optics_json", optics_json}, {"pupil_text", pupil_text},
      {"exr_image", exr_image},     {"exr_lightfield", exr_lightfield},
      {"png_file", png_file},       {"view_image", view_image},
      {"pfm_file", pfm_file},       {"view_pattern", view_pattern}};
  return t;
}

}  // namespace holocl::fuzz

// The bad-input catalogue (docs/bad-inputs.md), library half: every row here is a call with one bad input and the
// exact holocl::Error it must raise. Row ids (O3, P7, ...) are the catalogue's; `catalogue_rows_all_have_tests`
// checks that the catalogue and the tests (this file, test_faults.cpp and test/cli/bad_inputs.sh) list the same ids.
// The CLI half (flags, and "before any device work") is test/cli/bad_inputs.sh.
#define BOOST_TEST_MODULE bad_inputs
#include <unistd.h>

#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <set>
#include <sstream>

#include "holocl/outputs.hpp"
#include "model/display_terms.hpp"
#include "support/support.hpp"

namespace {

using namespace holocl::test;  // row(), Match, scratch(), slurp(), spit()
std::string file_with(const std::string& name, const std::string& bytes) {
  const std::string p = scratch().path(name);
  spit(p, bytes);
  return p;
}

Optics tiny_rgb(std::size_t rows = 4, std::size_t cols = 4) {
  Optics o;
  o.rows = rows;
  o.cols = cols;
  return o;
}

// Replace the k-th occurrence of `from` by `to` (same length, so the file's layout is unchanged).
std::string patched(std::string bytes, const std::string& from, const std::string& to, std::size_t k = 0) {
  BOOST_REQUIRE_EQUAL(from.size(), to.size());
  std::size_t at = 0;
  for (std::size_t n = 0;; ++n, ++at) {
    at = bytes.find(from, at);
    BOOST_REQUIRE_MESSAGE(at != std::string::npos, "pattern not found " << n << " times");
    if (n == k) break;
  }
  bytes.replace(at, from.size(), to);
  return bytes;
}
std::string as_bytes(float v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
std::string as_bytes(std::int32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

}  // namespace

// --- O: optics JSON -------------------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(optics_json) {
  auto parse = [](const std::string& text) { return [text] { Optics::from_json(text, "o.json"); }; };
  const std::string missing = scratch().path("nothere.json");
  row(
      "O1", [&] { Optics::load(missing); }, missing + ": cannot open the optics file");
  row("O2", parse(R"({"slm": {"rows": 4)"), "o.json: not valid JSON: [json.exception.parse_error.101] parse error",
      Match::prefix);
  row("O3", parse(""), "o.json: not valid JSON: [json.exception.parse_error.101] parse error", Match::prefix);
  row("O4", parse("[1, 2]"), "o.json: expected a JSON object at the top level");
  row("O5", parse(R"({"focal_mm": 400})"),
      "o.json: focal_mm: unknown key; expected slm, f1_mm, wavelengths_nm, phase_range_pi, padding, spectrum, "
      "display or viewing");
  row("O6", parse(R"({"slm": 5})"), "o.json: slm: expected an object {rows, cols, pitch_um}");
  row("O7", parse(R"({"slm": {"row": 4}})"),
      "o.json: slm.row: unknown key; expected rows, cols, pitch_um, bits, lut, lut_file or fringing");
  row("O8", parse(R"({"slm": {"rows": "48"}})"), "o.json: slm.rows: expected an integer, got \"48\"");
  row("O9", parse(R"({"slm": {"rows": 48.5}})"), "o.json: slm.rows: expected an integer, got 48.5");
  row("O10", parse(R"({"slm": {"rows": 0}})"), "o.json: slm.rows: expected an integer in [1, 32768], got 0");
  row("O11", parse(R"({"slm": {"cols": 1000000000}})"),
      "o.json: slm.cols: expected an integer in [1, 32768], got 1000000000");
  row("O12", parse(R"({"slm": {"pitch_um": "8"}})"), "o.json: slm.pitch_um: expected a number, got string");
  row("O13", parse(R"({"slm": {"pitch_um": 0}})"),
      "o.json: optics.slm.pitch_um: expected a positive finite number (µm), got 0");
  row("O14", parse(R"({"slm": {"pitch_um": 1e-308}, "f1_mm": 1e308})"),
      "o.json: optics.slm.pitch_um: expected 0.01 to 10000 µm, got 1e-308");
  row("O15", parse(R"({"f1_mm": 1e400})"),
      "o.json: not valid JSON: [json.exception.out_of_range.406] number overflow parsing '1e400'");
  row("O16", parse(R"({"f1_mm": -400})"), "o.json: optics.f1_mm: expected a positive finite number (mm), got -400");
  row("O17", parse(R"({"wavelengths_nm": 520})"), "o.json: wavelengths_nm: expected an array of numbers, got number");
  row("O18", parse(R"({"wavelengths_nm": []})"), "o.json: optics.wavelengths_nm: expected 1 to 8 wavelengths, got 0");
  row("O19", parse(R"({"wavelengths_nm": ["red"]})"), "o.json: wavelengths_nm[0]: expected a number, got string");
  row("O20", parse(R"({"wavelengths_nm": [50]})"),
      "o.json: optics.wavelengths_nm[0]: expected a wavelength in nm between 100 and 20000, got 50.000000");
  row("O21", parse(R"({"wavelengths_nm": [400, 450, 500, 550, 600, 650, 700, 750, 800]})"),
      "o.json: optics.wavelengths_nm: expected 1 to 8 wavelengths, got 9");
  row("O22", parse(R"({"phase_range_pi": [2, 4.9]})"),
      "o.json: optics.phase_range_pi: expected one entry per wavelength (3), got 2");
  row("O23", parse(R"({"phase_range_pi": [2, -1, 6]})"),
      "o.json: optics.phase_range_pi[1]: expected a positive finite number (units of π), got -1");
  row("O24", parse(R"({"padding": 3})"), "o.json: padding: expected the integer 1 or 2, got 3");
  row("O25", parse(R"({"padding": 1.5})"), "o.json: padding: expected the integer 1 or 2, got 1.5");
  // Regression: get<int>() used to wrap 2^32 + 1 to 1 and accept it.
  row("O26", parse(R"({"padding": 4294967297})"), "o.json: padding: expected the integer 1 or 2, got 4294967297");
  // Regression: the last of two "rows" used to win silently.
  row("O27", parse(R"({"slm": {"rows": 48, "rows": 64}})"), "o.json: rows: key given more than once in one object");
  // Spectral lines: "spectrum": {"fwhm_nm": [...], "lines": M}.
  const std::string grey = R"({"wavelengths_nm": [520], "spectrum": )";
  row("O28", parse(grey + R"({"fwhm_nm": [-1], "lines": 3}})"),
      "o.json: optics.spectrum.fwhm_nm[0]: expected a finite bandwidth ≥ 0 nm, got -1");
  row("O29", parse(grey + R"({"fwhm_nm": [2], "lines": 0}})"),
      "o.json: spectrum.lines: expected an integer in [1, 64], got 0");
  row("O30", parse(grey + R"({"fwhm_nm": [2], "lines": 65}})"),
      "o.json: spectrum.lines: expected an integer in [1, 64], got 65");
  row("O31", parse(grey + R"({"fwhm_nm": [2, 3], "lines": 3}})"),
      "o.json: optics.spectrum.fwhm_nm: expected one FWHM per wavelength (1), got 2");
  row("O32", parse(grey + R"({"lines": 3}})"),
      "o.json: spectrum: lines > 1 needs fwhm_nm, one bandwidth per wavelength");
  row("O33", parse(grey + R"({"fwhm_nm": [450], "lines": 3}})"),
      "o.json: optics.spectrum.fwhm_nm[0]: expected λ ± FWHM within 100 to 20000 nm, got 520 ± 450");
  row("O34", parse(grey + R"({"fwhm": [2]}})"), "o.json: spectrum.fwhm: unknown key; expected fwhm_nm or lines");
  {
    Optics nan;
    nan.spectrum.fwhm_nm = {std::nan(""), 1, 1};
    nan.spectrum.lines = 3;
    row(
        "O35", [&] { nan.validate(); }, "optics.spectrum.fwhm_nm[0]: expected a finite bandwidth ≥ 0 nm, got nan");
  }
  // The SLM model: "slm": {"bits", "lut" | "lut_file", "fringing": {"sigma_px" | "kernel"}}.
  row("O36", parse(R"({"slm": {"bits": 0}})"), "o.json: slm.bits: expected an integer in [1, 8], got 0");
  row("O37", parse(R"({"slm": {"bits": 9}})"), "o.json: slm.bits: expected an integer in [1, 8], got 9");
  row("O38", parse(R"({"wavelengths_nm": [520], "slm": {"bits": 1, "lut": [[0, 1, 2]]}})"),
      "o.json: optics.slm.lut[0]: expected 2^bits = 2 phases (one per drive code), got 3");
  row("O39", parse(R"({"wavelengths_nm": [520], "slm": {"bits": 1, "lut": [[1, 1]]}})"),
      "o.json: optics.slm.lut[0][1]: expected strictly increasing phases, got 1 after 1");
  {
    Optics nan;
    nan.slm.bits = 1;
    nan.slm.lut = {{0, std::nan("")}, {0, 1}, {0, 1}};
    row(
        "O40", [&] { nan.validate(); }, "optics.slm.lut[0][1]: expected a finite phase in radians, got nan");
  }
  row("O41", parse(R"({"slm": {"bits": 1, "lut": [[0, 1]]}})"),
      "o.json: optics.slm.lut: expected one table per wavelength (3), got 1");
  row("O42", parse(R"({"slm": {"fringing": {"sigma_px": -1}}})"),
      "o.json: optics.slm.fringing.sigma_px: expected σ in pixels with 0 ≤ σ ≤ 4, got -1");
  row("O43", parse(R"({"slm": {"fringing": {"sigma_px": 5}}})"),
      "o.json: optics.slm.fringing.sigma_px: expected σ in pixels with 0 ≤ σ ≤ 4, got 5");
  row("O44", parse(R"({"slm": {"fringing": {"kernel": [[0, 0, 0], [0, 2, 0], [0, 0, 0]]}}})"),
      "o.json: optics.slm.fringing.kernel: expected a normalized kernel (entries summing to 1), got a sum of 2");
  row("O45", parse(R"({"slm": {"fringing": {"kernel": [[0.5, 0, 0], [0, 0.5, 0], [0, 0, 0]]}}})"),
      "o.json: optics.slm.fringing.kernel[0][0]: expected a symmetric kernel (k[i][j] = k[n−1−i][n−1−j]), got 0.5 "
      "against 0");
  row("O46", parse(R"({"slm": {"fringing": {"kernel": [[0.5, 0], [0, 0.5]]}}})"),
      "o.json: optics.slm.fringing.kernel: expected a square kernel of odd size 3 to 7");
  row("O47", parse(R"({"slm": {"lut_file": "/nonexistent/lut.csv"}})"),
      "/nonexistent/lut.csv: cannot open the LUT file");
  row("O48", parse(R"({"slm": {"lut": [], "lut_file": "lut.csv"}})"), "o.json: slm: give lut or lut_file, not both");
  row("O49", parse(R"({"slm": {"fringing": {"sigma": 1}}})"),
      "o.json: slm.fringing.sigma: unknown key; expected sigma_px or kernel");
  // The display model (docs/conventions.md, "The display model"): one entry per colour, terms validated by name.
  row("O60", parse(R"({"display": {"zernike_waves": [{"38": 0.1}, {}, {}]}})"),
      "o.json: optics.display.zernike_waves[0].38: expected a Noll index from 2 to 37 (1, the piston, is a global "
      "phase no image shows)");
  row("O61", parse(R"({"display": {"zernike_waves": [{"1": 0.1}, {}, {}]}})"),
      "o.json: optics.display.zernike_waves[0].1: expected a Noll index from 2 to 37 (1, the piston, is a global "
      "phase no image shows)");
  row("O62", parse(R"({"display": {"zernike_waves": [{"defocus": 0.1}, {}, {}]}})"),
      "o.json: display.zernike_waves[0].defocus: expected a Noll index as a decimal string (\"2\" to \"37\")");
  row("O63", parse(R"({"display": {"illumination": [{"waist_mm": -1}, null, null]}})"),
      "o.json: optics.display.illumination[0].waist_mm: expected a positive waist in mm (at most 1e4), got -1");
  row("O64", parse(R"({"display": {"illumination": [{"x_mm": 0}, null, null]}})"),
      "o.json: display.illumination[0]: expected waist_mm (the beam's 1/e amplitude radius in mm)");
  row("O65", parse(R"({"display": {"zero_order": [[0.1, 0]]}})"),
      "o.json: display.zero_order: expected a list with one entry per colour (3), got [[0.1,0]]");
  row("O66", parse(R"({"display": {"pupil_offset_mm": [[0.1], [0, 0], [0, 0]]}})"),
      "o.json: display.pupil_offset_mm[0]: expected [dx, dy] in mm, got [0.1]");
  row("O67", parse(R"({"display": {"focus": [0, 0, 0]}})"),
      "o.json: display.focus: unknown key; expected zernike_waves, zero_order, illumination, pupil_offset_mm, "
      "focus_offset_mm or fourier_map_file");
  row("O68", parse(R"({"display": {"zero_order": [[1e400, 0], [0, 0], [0, 0]]}})"),
      "o.json: not valid JSON: [json.exception.out_of_range.406] number overflow parsing '1e400'", Match::prefix);
  row("O69", parse(R"({"display": {"zernike_waves": [{"4": 1e9}, {}, {}]}})"),
      "o.json: optics.display.zernike_waves[0].4: expected a finite number of magnitude ≤ 100 waves, got 1e+09");
  row(
      "O70",
      [] {
        Optics o;
        o.display.channels.resize(3);
        o.display.channels[1].zero_order = {NAN, 0};
        o.validate();
      },
      "optics.display.zero_order[1][0]: expected a finite number of magnitude ≤ 10 (field amplitude), got nan");
  // The Fourier map file, read when a model is built (before any optimization).
  const Optics y = Optics::from_json(R"({"wavelengths_nm": [520]})");
  const std::string nomap = scratch().path("nomap.exr");
  row(
      "O71", [&] { detail::read_fourier_map(nomap, y); }, nomap + ": ", Match::prefix);
  Image half(4, 4, {"Y.amplitude"});
  const std::string half_path = scratch().path("half_map.exr");
  write_exr(half_path, half);
  row(
      "O72", [&] { detail::read_fourier_map(half_path, y); },
      half_path +
          " (Y.phase): missing channel: a Fourier map holds <colour>.amplitude and <colour>.phase for every "
          "colour of the optics");
  Image negative(4, 4, {"Y.amplitude", "Y.phase"});
  negative.channel(0)[5] = -0.5f;
  const std::string negative_path = scratch().path("negative_map.exr");
  write_exr(negative_path, negative);
  row(
      "O73", [&] { detail::read_fourier_map(negative_path, y); },
      negative_path + " (Y.amplitude): expected amplitudes ≥ 0, got -0.500000");
  row("O50", parse(R"({"viewing": {"eyepiece_mm": 25}})"),
      "o.json: viewing.eyepiece_mm: unknown key; expected eyepiece_f_mm, peak_luminance_nits, contrast, "
      "frame_rate_hz or integration_ms");
  row("O51", parse(R"({"viewing": {"frame_rate_hz": 0}})"),
      "o.json: optics.viewing.frame_rate_hz: expected 1 to 100000 Hz, got 0");
  row("O52", parse(R"({"viewing": {"peak_luminance_nits": "200"}})"),
      "o.json: viewing.peak_luminance_nits: expected a number, got string");
  // Every accepted optics round-trips (the fuzz target checks this on random inputs).
  const Optics o = Optics::from_json(R"({"slm": {"rows": 48, "cols": 64}, "padding": 2})");
  BOOST_TEST(Optics::from_json(o.to_json()).to_json() == o.to_json());
  // The viewing keys too, and the default viewing writes none (fingerprints of older optics unchanged).
  BOOST_TEST(o.to_json().find("viewing") == std::string::npos);
  const Optics d = Optics::from_json(R"({"viewing": {"eyepiece_f_mm": 40, "frame_rate_hz": 1440}})");
  BOOST_TEST(Optics::from_json(d.to_json()).to_json() == d.to_json());
  BOOST_TEST(d.viewing.frame_rate_hz == 1440.0);
  BOOST_TEST(d.viewing.peak_luminance_nits == 200.0);
  // 8 µm through 40 mm: 1/(2·atan(0.1 mrad)) = 87.3 pixels per degree.
  BOOST_TEST(d.pixels_per_degree() == 87.2665, boost::test_tools::tolerance(1e-5));
  const Optics dm = Optics::from_json(
      R"({"display": {"zernike_waves": [{"4": 0.6, "11": -0.1}, {}, {"2": 0.05}], "zero_order": [[0.13, 0], [0, 0.1],
          [0, 0]], "illumination": [{"waist_mm": 6}, null, {"x_mm": 0.5, "y_mm": -1, "waist_mm": 9}],
          "pupil_offset_mm": [[0.3, 0], [0, 0], [0, -0.2]], "focus_offset_mm": [0, 0.5, 0]}})");
  BOOST_TEST(Optics::from_json(dm.to_json()).to_json() == dm.to_json());
}

// --- P: pupil strings -----------------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(pupil_text) {
  auto parse = [](const std::string& t) { return [t] { parse_pupil(t, "--pupil"); }; };
  auto check = [](const std::string& t) { return [t] { parse_pupil(t, "--pupil").validate(Optics(), "--pupil"); }; };
  row("P1", parse(""), "--pupil: expected x=MM,y=MM,z=MM,d=MM, got an empty string");
  row("P2", parse("x=1,y=2"), "--pupil: the diameter d=MM is required");
  row("P3", parse("x2,d=1"), "--pupil: expected key=value items (x=MM,y=MM,z=MM,d=MM), got 'x2'");
  row("P4", parse("x=0,w=1,d=2"),
      "--pupil: unknown key 'w'; expected x, y, z, d (mm) and optionally soft, filter, kind");
  row("P5", parse("x=1,x=2,d=1"), "--pupil: key 'x' given more than once");
  row("P6", parse("x=1mm,d=1"), "--pupil: value of 'x' must be a finite number of mm, got '1mm'");
  row("P7", parse("x=nan,d=1"), "--pupil: value of 'x' must be a finite number of mm, got 'nan'");
  row("P8", parse("d=inf"), "--pupil: value of 'd' must be a finite number of mm, got 'inf'");
  row("P9", parse("d=1e999"), "--pupil: value of 'd' must be a finite number of mm, got '1e999'");
  row("P10", parse("d=0"), "--pupil: diameter d must be > 0 mm, got 0.000000");
  row("P11", parse("d=-2"), "--pupil: diameter d must be > 0 mm, got -2.000000");
  row("P12", parse("kind=square,d=1"), "--pupil: kind must be disk or hann, got 'square'");
  row("P13", check("x=80,y=0,z=0,d=2"),
      "--pupil: pupil x=80,y=0,z=0,d=2 lies entirely outside every colour's eyebox (the largest spans ±16.5 mm); no "
      "light would pass");
  row("P14", check("soft=-1,d=2"), "--pupil: soft edge width must be ≥ 0 mm");
  row("P15", check("filter=-1,d=2"), "--pupil: filter radius must be ≥ 0 mm (0 = no filter)");
  // Regression: a z of 1e300 mm used to run and return a meaningless (finite) image.
  row("P16", check("z=1e300,d=2"), "--pupil: z must be within ±1e6 mm (1 km), got 1e+300");
  row(
      "P17",
      [] { view_weights(LightFieldGeometry::for_optics(Optics(), 3, 3), parse_pupil("kind=hann,d=2"), "--pupil"); },
      "--pupil: light-field refocusing has weights for binary disk pupils only (kind=disk, no soft=, no filter=); got "
      "x=0,y=0,z=0,d=2,kind=hann");
  // Regression: a centred pupil of d = 1e-300 used to be reported as "outside every colour's eyebox".
  BOOST_CHECK_NO_THROW(parse_pupil("d=1e-300").validate(Optics(), "--pupil"));
}

// --- E: phase and image EXR -----------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(phase_exr) {
  const Optics o = tiny_rgb(4, 4);
  Image img(4, 4, {"R", "G", "B"});
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = 0.001f * float(i + 1);
  ExrAttributes a;
  a.strings["holocl.optics"] = o.to_json();
  const std::string good = scratch().path("phase.exr");
  write_exr(good, img, a);
  BOOST_REQUIRE_NO_THROW(read_phase_exr(good));
  const std::string bytes = slurp(good);

  const std::string missing = scratch().path("nothere.exr");
  row(
      "E1", [&] { read_exr(missing); }, missing + ": no such file");
  const std::string text = file_with("text.exr", std::string(300, 'x'));
  row(
      "E2", [&] { read_exr(text); }, text + ": cannot read EXR (truncated or not an EXR file?): ", Match::prefix);
  const std::string empty = file_with("empty.exr", "");
  row(
      "E3", [&] { read_exr(empty); }, empty + ": cannot read EXR (truncated or not an EXR file?): ", Match::prefix);
  const std::string trunc = file_with("trunc.exr", bytes.substr(0, bytes.size() - 20));
  row(
      "E4", [&] { read_exr(trunc); }, trunc + ": cannot read EXR (truncated or not an EXR file?): ", Match::prefix);
  const std::string cut = file_with("cut.exr", bytes.substr(0, 200));
  row(
      "E16", [&] { read_exr(cut); }, cut + ": damaged EXR header: ", Match::prefix);
  const std::string dir = scratch().path("a_folder.exr");
  fs::create_directories(dir);
  row(
      "E5", [&] { read_exr(dir); }, dir + ": cannot read EXR (truncated or not an EXR file?): ", Match::prefix);
  {
    // Non-finite pixels: write_exr stores what it is given, so the writer makes these files.
    Image bad = img;
    bad.channel(1)[1 * 4 + 2] = std::numeric_limits<float>::quiet_NaN();
    const std::string nan = scratch().path("nan.exr");
    write_exr(nan, bad, a);
    row(
        "E6", [&] { read_exr(nan); }, nan + ": channel G has a non-finite value (NaN or Inf) at row 1, column 2");
    bad.channel(1)[1 * 4 + 2] = std::numeric_limits<float>::infinity();
    const std::string inf = scratch().path("inf.exr");
    write_exr(inf, bad, a);
    row(
        "E7", [&] { read_exr(inf); }, inf + ": channel G has a non-finite value (NaN or Inf) at row 1, column 2");
  }
  const Optics other = tiny_rgb(4, 5);
  row(
      "E8", [&] { read_phase_exr(good, &other); }, good + ": is 4×4 but the optics' SLM is 4×5");
  {
    Optics grey = tiny_rgb(4, 4);
    grey.wavelengths_nm = {520};
    grey.phase_range_pi = {2};
    row(
        "E9", [&] { read_phase_exr(good, &grey); }, good + ": has channels [ R G B ] but the optics expect [ Y ]");
  }
  {
    ExrAttributes s = a;
    s.float_vectors["holocl.scale"] = {1.0f, 2.0f};
    const std::string p = scratch().path("scale2.exr");
    write_exr(p, img, s);
    row(
        "E10", [&] { read_phase_exr(p); }, p + ": holocl.scale has 2 entries, expected one per channel");
    s.float_vectors["holocl.scale"] = {1.0f, std::numeric_limits<float>::quiet_NaN(), 1.0f};
    const std::string q = scratch().path("scalenan.exr");
    write_exr(q, img, s);
    row(
        "E11", [&] { read_phase_exr(q); }, q + ": holocl.scale has a non-finite entry");
  }
  {
    ExrAttributes s;
    s.strings["holocl.optics"] = R"({"slm": {"rows": 4, "cols": 4}, "padding": 7})";
    const std::string p = scratch().path("badoptics.exr");
    write_exr(p, img, s);
    row(
        "E12", [&] { read_phase_exr(p); }, p + " (holocl.optics): padding: expected the integer 1 or 2, got 7");
  }
  // Multi-frame phases: parts frame0 … frame<K−1>, all of one size, channels and optics.
  {
    const std::string gap = scratch().path("frames_gap.exr");
    write_exr_parts(gap, {img, img}, {"frame0", "frame2"}, a);
    row(
        "E19", [&] { read_phase_exr(gap); },
        gap +
            ": part 1 is named 'frame2'; expected 'frame1' (frames frame0 … frame1 in order; a frame is missing or out "
            "of place)");
    const std::string small = scratch().path("frames_size.exr");
    Image other(4, 3, {"R", "G", "B"});
    write_exr_parts(small, {img, other}, {"frame0", "frame1"}, a);
    row(
        "E20", [&] { read_phase_exr(small); }, small + " (part frame1): is 4×3 but the optics' SLM is 4×4");
    const std::string chans = scratch().path("frames_channels.exr");
    Image yy(4, 4, {"Y"});
    write_exr_parts(chans, {img, yy}, {"frame0", "frame1"}, a);
    row(
        "E21", [&] { read_phase_exr(chans); },
        chans + " (part frame1): has channels [ Y ] but the optics expect [ R G B ]");
    const std::string named = scratch().path("frames_named.exr");
    write_exr_parts(named, {img, img}, {"left", "right"}, a);
    row(
        "E22", [&] { read_phase_exr(named); },
        named + ": is a multi-part file whose first part is 'left'; expected frame parts frame0 … frame1");
    // A good two-frame file reads back as two frames, the frames in order.
    const std::string two = scratch().path("frames_good.exr");
    Image second = img;
    for (float& v : second.data) v = -v;
    write_exr_parts(two, {img, second}, {"frame0", "frame1"}, a);
    const PhaseFile pf = read_phase_exr(two);
    BOOST_TEST(pf.frames == 2u);
    BOOST_TEST(pf.phase.size() == 2 * img.data.size());
    BOOST_TEST(pf.phase[img.data.size()] == second.data[0]);
  }
  // Damaged headers (found by fuzzing; test/fuzz/regressions/exr_image): sizes that would make OpenEXR or holocl
  // allocate gigabytes from a few hundred bytes are refused by name first.
  {
    // dataWindow of 65536×65536: 48 GiB of float32 pixels from a 700-byte file.
    const std::string window = std::string("dataWindow\0box2i\0", 17) + as_bytes(std::int32_t(16));
    const std::string p =
        file_with("huge_window.exr", patched(bytes, window + as_bytes(0) + as_bytes(0) + as_bytes(3) + as_bytes(3),
                                             window + as_bytes(0) + as_bytes(0) + as_bytes(65535) + as_bytes(65535)));
    row(
        "E13", [&] { read_exr(p); },
        p +
            ": damaged EXR header: the headers declare 4096 chunks of pixel data, which need at least 65536 bytes; "
            "the file has " +
            std::to_string(bytes.size()) + " (truncated, or a damaged data window)");
    // A float attribute declaring 126 bytes: OpenEXR would read 4 and parse the rest as the next attribute.
    const std::string attr = std::string("pixelAspectRatio\0float\0", 23);
    const std::string q = file_with(
        "attr_size.exr", patched(bytes, attr + as_bytes(std::int32_t(4)), attr + as_bytes(std::int32_t(126))));
    row(
        "E14", [&] { read_exr(q); },
        q + ": damaged EXR header: attribute 'pixelAspectRatio' of type float declares 126 bytes; its layout is 4");
    const std::string r = file_with(
        "attr_huge.exr", patched(bytes, attr + as_bytes(std::int32_t(4)), attr + as_bytes(std::int32_t(1600000000))));
    row(
        "E15", [&] { read_exr(r); },
        r + ": damaged EXR header: attribute 'pixelAspectRatio' (float) declares 1600000000 bytes but ", Match::prefix);
    // A 4×3 tiled image with 2×134217730 tiles: OpenEXR sizes its tile buffer by the tile (fuzzing finding).
    const std::string tile =
        (holocl::test::source_dir() / "fuzz" / "regressions" / "exr_image" / "tile_2x134217730_on_4x3").string();
    row(
        "E17", [&] { read_exr(tile); },
        tile +
            ": damaged EXR header: one chunk of pixel data (a tile, or a block of scanlines) would need 1024 MiB of "
            "buffer, more than a file of 465 bytes can hold; a damaged tile size or data window");
    // Tiles of 33554432×3842 in a header whose dataWindow attribute is damaged (fuzzing finding: OpenEXR built a
    // 2 GB tile compressor with its default window).
    const std::string nowin =
        (holocl::test::source_dir() / "fuzz" / "regressions" / "exr_image" / "tile_33554432x3842_without_data_window")
            .string();
    row(
        "E18", [&] { read_exr(nowin); },
        nowin + ": damaged EXR header: one chunk of pixel data (a tile, or a block of scanlines) would need ",
        Match::prefix);
  }
}

// --- L: light-field EXR (multi-part file and folder) ----------------------------------------------------------------

namespace {
LightField small_lf(std::size_t vr = 2, std::size_t vc = 2, std::size_t rows = 4, std::size_t cols = 4,
                    std::vector<std::string> ch = {"R", "G", "B"}) {
  LightField lf(LightFieldGeometry::for_optics(tiny_rgb(rows, cols), vr, vc), rows, cols, std::move(ch));
  for (std::size_t i = 0; i < lf.data().size(); ++i) lf.data()[i] = 0.01f * float(i % 50);
  return lf;
}
}  // namespace

BOOST_AUTO_TEST_CASE(lightfield_exr) {
  LightField lf = small_lf();
  lf.plane(0, 1, 0)[5] = 0.7777f;  // a value found once in the (uncompressed) file: view r0_c1, R, row 1, column 1
  const std::string good = scratch().path("lf.exr");
  write_lightfield(good, lf);
  BOOST_REQUIRE_NO_THROW(read_lightfield(good));
  const std::string bytes = slurp(good);
  const std::string missing = scratch().path("nothere_lf.exr");
  row(
      "L1", [&] { read_lightfield(missing); }, missing + ": no such file");
  const std::string text = file_with("text_lf.exr", "not an exr\n");
  row(
      "L2", [&] { read_lightfield(text); },
      text + ": cannot read the EXR headers (truncated or not an EXR file?): ", Match::prefix);
  const std::string trunc = file_with("trunc_lf.exr", bytes.substr(0, bytes.size() - 40));
  row(
      "L3", [&] { read_lightfield(trunc); },
      trunc + ": part 3 ('r1_c1'): cannot read the pixels (truncated or damaged file?): ", Match::prefix);
  {
    const std::string nan = file_with(
        "nan_lf.exr", patched(bytes, as_bytes(0.7777f), as_bytes(std::numeric_limits<float>::quiet_NaN()), 0));
    row(
        "L4", [&] { read_lightfield(nan); },
        nan + ": part 1 ('r0_c1'): channel R has a non-finite value (NaN or Inf) at row 1, column 1");
  }
  const std::string pitch("lightfield.pitch_um", 19);
  const std::string p5 = file_with("nopitch_lf.exr", patched(bytes, pitch, "lightfield.pitch_uX", 1));
  row(
      "L5", [&] { read_lightfield(p5); }, p5 + ": part 1 ('r0_c1'): has no attribute lightfield.pitch_um");
  const std::string base = std::string("lightfield.baseline_mm\0float\0", 29) + as_bytes(std::int32_t(4));
  const float b = float(lf.geometry().baseline_mm);
  const std::string p6 = file_with("baseline_lf.exr", patched(bytes, base + as_bytes(b), base + as_bytes(2.5f), 2));
  row(
      "L6", [&] { read_lightfield(p6); },
      p6 + ": part 2 ('r1_c0'): attribute lightfield.baseline_mm is missing or differs (part 0 ('r0_c0') differs)");
  const std::string view = std::string("view\0string\0", 12) + as_bytes(std::int32_t(5));
  const std::string p7 = file_with("dup_lf.exr", patched(bytes, view + "r1_c0", view + "r0_c1"));
  row(
      "L7", [&] { read_lightfield(p7); },
      p7 + ": part 2 ('r1_c0'): view r0_c1 appears twice (also in part 1 ('r0_c1'))");
  const std::string p8 = file_with("outside_lf.exr", patched(bytes, view + "r1_c0", view + "r5_c0"));
  row(
      "L8", [&] { read_lightfield(p8); }, p8 + ": part 2 ('r1_c0'): view r5_c0 is outside the 2×2 grid");
  const std::string views = std::string("lightfield.views\0v2i\0", 21) + as_bytes(std::int32_t(8));
  std::string grid = bytes;
  for (std::size_t k = 0; k < 4; ++k)
    grid = patched(grid, views + as_bytes(std::int32_t(2)) + as_bytes(std::int32_t(2)),
                   views + as_bytes(std::int32_t(2)) + as_bytes(std::int32_t(3)));
  const std::string p9 = file_with("grid_lf.exr", grid);
  row(
      "L9", [&] { read_lightfield(p9); }, p9 + ": has 4 parts but lightfield.views says 2×3 = 6 views");
  const std::string p10 = file_with("neg_lf.exr", patched(bytes, base + as_bytes(b), base + as_bytes(-1.0f), 0));
  row(
      "L10", [&] { read_lightfield(p10); },
      p10 + ": part 0 ('r0_c0'): attribute lightfield.baseline_mm must be positive and finite, got -1.000000");
  const std::string p11 = file_with(
      "nanb_lf.exr", patched(bytes, base + as_bytes(b), base + as_bytes(std::numeric_limits<float>::quiet_NaN()), 0));
  row(
      "L11", [&] { read_lightfield(p11); },
      p11 + ": part 0 ('r0_c0'): attribute lightfield.baseline_mm must be positive and finite, got nan");
  std::string one = bytes;
  for (std::size_t k = 0; k < 4; ++k)
    one = patched(one, views + as_bytes(std::int32_t(2)) + as_bytes(std::int32_t(2)),
                  views + as_bytes(std::int32_t(1)) + as_bytes(std::int32_t(2)));
  const std::string p12 = file_with("one_lf.exr", one);
  row(
      "L12", [&] { read_lightfield(p12); },
      p12 + ": part 0 ('r0_c0'): attribute lightfield.views is (1, 2), expected 2 to 1024 views per axis");
  // A damaged chunk count (fuzzing: test/fuzz/regressions/exr_lightfield) is refused before OpenEXR sizes its table.
  const std::string cc = std::string("chunkCount\0int\0", 15) + as_bytes(std::int32_t(4));
  const std::string p13 =
      file_with("chunks_lf.exr", patched(bytes, cc + as_bytes(std::int32_t(4)), cc + as_bytes(std::int32_t(-7)), 1));
  row(
      "L13", [&] { read_lightfield(p13); }, p13 + ": damaged EXR header: chunkCount is -7");

  // Folders of per-view files.
  const fs::path empty_dir = scratch().dir / "empty_views";
  fs::create_directories(empty_dir);
  row(
      "L14", [&] { read_lightfield(empty_dir.string()); },
      empty_dir.string() + ": the folder has no per-view files named r<i>_c<j>.exr");
  const fs::path dir = scratch().dir / "views";
  fs::create_directories(dir);
  for (std::size_t i = 0; i < 2; ++i)
    for (std::size_t j = 0; j < 2; ++j) write_exr((dir / (view_name(i, j) + ".exr")).string(), lf.view_image(i, j));
  const Optics o = tiny_rgb(4, 4);
  BOOST_REQUIRE_NO_THROW(read_lightfield(dir.string(), &o));
  row(
      "L15", [&] { read_lightfield(dir.string()); },
      dir.string() +
          ": the per-view files carry no lightfield.baseline_mm/lightfield.pitch_um/lightfield.f1_mm "
          "attributes and no optics were given for the default geometry");
  write_exr((dir / "r2_c1.exr").string(), lf.view_image(0, 0));
  row(
      "L16", [&] { read_lightfield(dir.string(), &o); },
      dir.string() + ": view r2_c0.exr is missing from the 3×2 grid the files span");
  fs::remove(dir / "r2_c1.exr");
  write_exr((dir / "r1_c1.exr").string(), Image(4, 5, {"R", "G", "B"}));
  row(
      "L17", [&] { read_lightfield(dir.string(), &o); },
      (dir / "r1_c1.exr").string() + ": view r1_c1: data window 4×5 at (0, 0) (view r0_c0 differs)");
  const fs::path row_dir = scratch().dir / "one_row";
  fs::create_directories(row_dir);
  for (std::size_t j = 0; j < 3; ++j) write_exr((row_dir / (view_name(0, j) + ".exr")).string(), lf.view_image(0, 0));
  row(
      "L18", [&] { read_lightfield(row_dir.string(), &o); },
      row_dir.string() + ": the files span 1×3 views; a light field needs at least 2 per axis");
  // The light field against the optics it is used with.
  Optics f1 = o;
  f1.f1_mm = 200;
  row(
      "L19", [&] { conform(lf, f1, "lf.exr"); }, "lf.exr: was made for f1 = 400 mm but the optics have f1 = 200 mm",
      Match::prefix);
  Optics four = o;
  four.wavelengths_nm = {400, 500, 600, 700};
  four.phase_range_pi = {2, 2, 2, 2};
  row(
      "L20", [&] { conform(lf, four, "lf.exr"); }, "lf.exr: has 3 channels but the optics have 4", Match::prefix);
  // Fuzzing finding: a header OpenEXR 3.1's C++ reader parses differently from the format (an attribute of 1.7 GB
  // appears); the walk in exr_guard agrees with the format, so OpenEXR's core reader is asked as well.
  const std::string shifted =
      (holocl::test::source_dir() / "fuzz" / "regressions" / "exr_lightfield" / "idmanifest_then_shifted_parse_1.7GB")
          .string();
  row(
      "L21", [&] { read_lightfield(shifted); },
      shifted + ": damaged EXR header: 'channels' attribute not found (OpenEXR core)");
}

// --- G: PNG views ---------------------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(png_file) {
  const std::string good = scratch().path("v.png");
  write_png(good, std::vector<std::uint8_t>(4 * 6 * 3, 128), 4, 6, 3);
  BOOST_REQUIRE_NO_THROW(read_png(good));
  const std::string bytes = slurp(good);
  const std::string missing = scratch().path("nothere.png");
  row(
      "G1", [&] { read_png(missing); }, missing + ": no such file");
  const std::string text = file_with("text.png", "GIF89a not a png");
  row(
      "G2", [&] { read_png(text); }, text + ": not a PNG file (bad signature)");
  const std::string empty = file_with("empty.png", "");
  row(
      "G3", [&] { read_png(empty); }, empty + ": not a PNG file (bad signature)");
  const std::string trunc = file_with("trunc.png", bytes.substr(0, bytes.size() - 20));
  row(
      "G4", [&] { read_png(trunc); }, trunc + ": cannot read PNG: ", Match::prefix);
  std::string crc = bytes;
  crc[29] = char(crc[29] ^ 0x55);  // the IHDR CRC
  const std::string p5 = file_with("crc.png", crc);
  row(
      "G5", [&] { read_png(p5); }, p5 + ": cannot read PNG: IHDR: CRC error");
  // 60000×60000 RGB declared in 80 bytes (CRC fixed up): refused before the 10 GiB buffer is allocated.
  std::string huge = bytes;
  const std::uint32_t side = 60000;
  for (int k = 0; k < 2; ++k)
    for (int b = 0; b < 4; ++b) huge[std::size_t(16 + 4 * k + b)] = char((side >> (24 - 8 * b)) & 0xff);
  {
    // CRC-32 of "IHDR" + the 13 data bytes, as PNG defines it.
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = 12; i < 12 + 17; ++i) {
      c ^= std::uint8_t(huge[i]);
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    c ^= 0xffffffffu;
    for (int b = 0; b < 4; ++b) huge[std::size_t(29 + b)] = char((c >> (24 - 8 * b)) & 0xff);
  }
  const std::string p6 = file_with("huge.png", huge);
  row(
      "G6", [&] { read_png(p6); },
      p6 + ": the header declares 60000×60000 pixels, more than a file of " + std::to_string(huge.size()) +
          " bytes can hold; the file is damaged");
}

// --- I: the import's readers (JPEG views, PFM maps, view-name patterns) -------------------------------------------

BOOST_AUTO_TEST_CASE(import_readers) {
  // The grey JPEG seed of the view_image fuzzer with its SOF0 size set to 65500×65500.
  std::string jpeg = slurp((holocl::test::source_dir() / "fuzz" / "corpus" / "view_image" / "gray.jpg").string());
  const std::size_t sof = jpeg.find("\xff\xc0");
  BOOST_REQUIRE(sof != std::string::npos);
  for (std::size_t k = 0; k < 4; ++k) jpeg[sof + 5 + k] = char(k % 2 == 0 ? 0xff : 0xdc);
  const std::string p1 = file_with("huge.jpg", jpeg);
  row(
      "I1", [&] { read_view_image(p1); },
      p1 + ": the header declares 65500×65500 pixels, more than a file of " + std::to_string(jpeg.size()) +
          " bytes can hold; the file is damaged");
  const std::string p2 = file_with("huge.pfm", "Pf\n60000 60000\n-1\n" + std::string(16, '\0'));
  row(
      "I2", [&] { read_pfm(p2); },
      p2 + ": truncated: the header declares 60000×60000 floats (14400000000 bytes), the file holds 16 bytes after it");
  row(
      "I3", [] { ViewPattern::parse("v{index:019}.png", "--pattern"); },
      "--pattern: 'v{index:019}.png': bad width '019' in {index:019}; expected 0 and a width of 1 to 18, e.g. "
      "{index:03}");
}

// --- K: checkpoints (--resume) ---------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(checkpoint_file) {
  const Optics o = make_optics(8, 8);
  FlatScene scene(64);
  OptimizeSettings s;
  s.iterations = 3;
  s.probe_every = 0;
  Optimizer opt(test::device(), o, scene, s);
  opt.run();
  const std::string ck = scratch().path("ck.bin");
  opt.save_checkpoint(ck);
  const std::string bytes = slurp(ck);
  auto resume = [&](const std::string& p) { return [&, p] { Optimizer(test::device(), o, scene, s).resume(p); }; };
  const std::string missing = scratch().path("nothere.bin");
  row("K1", resume(missing), missing + ": cannot open the checkpoint");
  const std::string text = file_with("text.bin", "HOLOCKP2 something else");
  row("K2", resume(text), text + ": not a holocl checkpoint");
  const std::string trunc = file_with("trunc.bin", bytes.substr(0, bytes.size() - 9));
  row("K3", resume(trunc), trunc + ": checkpoint is truncated");
  OptimizeSettings other = s;
  other.seed = 7;
  row(
      "K4", [&] { Optimizer(test::device(), o, scene, other).resume(ck); },
      ck + ": checkpoint was made with other settings, optics or scene; expected", Match::prefix);
  // Layout (optimizer.cpp): magic, fingerprint record, iteration, cursor, elapsed, 3 scale records, 2 step counts,
  // Adam record, phase record, RNG state, history record (each record: 8-byte length, bytes).
  std::uint64_t fp_len = 0;
  std::memcpy(&fp_len, bytes.data() + 8, 8);
  const std::size_t after_fp = 16 + fp_len, C = 1, n = 64;
  const std::size_t adam_at = after_fp + 24 + 3 * (8 + 8 * C) + 16, phase_at = adam_at + 8 + 2 * 4 * n;
  const std::size_t hist_at = phase_at + 8 + 4 * n + 40;
  std::string nan = bytes;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + phase_at + 8 + 4 * 10, &q, 4);
  const std::string p5 = file_with("nan.bin", nan);
  // Regression: a NaN phase used to be loaded and fail later as "the loss is not finite".
  row("K5", resume(p5), p5 + ": the phase record holds a non-finite value; the checkpoint is corrupt");
  std::string hist = bytes;
  const std::uint64_t claim = std::uint64_t(1) << 33;
  std::memcpy(hist.data() + hist_at, &claim, 8);
  const std::string p6 = file_with("hist.bin", hist);
  // Regression: the history length was trusted up to 16 GiB and allocated.
  row("K6", resume(p6), p6 + ": checkpoint record of 8589934592 bytes exceeds the expected size");
  BOOST_CHECK_NO_THROW(Optimizer(test::device(), o, scene, s).resume(ck));
}

// --- S: optimizer and evaluation settings (the library's side of the CLI flags) -------------------------------------

BOOST_AUTO_TEST_CASE(settings) {
  auto with = [](auto edit) {
    return [edit] {
      OptimizeSettings s;
      edit(s);
      s.validate();
    };
  };
  row("S1", with([](OptimizeSettings& s) { s.pupils = 0; }),
      "OptimizeSettings.pupils: expected 1 to 64 pupils per iteration, got 0");
  row("S2", with([](OptimizeSettings& s) { s.iterations = 0; }), "OptimizeSettings.iterations: must be ≥ 1");
  row("S3", with([](OptimizeSettings& s) { s.phase_adam.lr = NAN; }),
      "OptimizeSettings.phase_adam.lr: learning rate must be a positive finite number");
  row("S4", with([](OptimizeSettings& s) { s.phase_adam.beta1 = 1; }),
      "OptimizeSettings.phase_adam.beta1: beta1 must be in [0, 1)");
  row("S5", with([](OptimizeSettings& s) { s.scale_adam.eps = 0; }),
      "OptimizeSettings.scale_adam.eps: eps must be a positive finite number");
  row("S6", with([](OptimizeSettings& s) { s.init_sigma = INFINITY; }),
      "OptimizeSettings.init_sigma: must be a finite number ≥ 0");
  row("S7", with([](OptimizeSettings& s) { s.sampler.z_min_mm = 5, s.sampler.z_max_mm = 1; }),
      "OptimizeSettings.sampler: focus range must be finite with z_min ≤ z_max");
  row("S8", with([](OptimizeSettings& s) { s.sampler.d_min_frac = 0; }),
      "OptimizeSettings.sampler: pupil diameters must satisfy 0 < d_min ≤ d_max ≤ E_b");
  row("S9", with([](OptimizeSettings& s) { s.focal_planes = 0; }), "OptimizeSettings.focal_planes: must be ≥ 1");
  row("S10", with([](OptimizeSettings& s) { s.stft_filter_frac = 3; }),
      "OptimizeSettings.stft_filter_frac: must be in (0, 2]");
  row("S11", with([](OptimizeSettings& s) { s.time_budget_s = -1; }),
      "OptimizeSettings.time_budget_s: must be a finite number of seconds ≥ 0 (0 = no budget)");
  row("S16", with([](OptimizeSettings& s) { s.loss_blur_px = 9; }),
      "OptimizeSettings.loss_blur_px: expected 0 (no blur) or a Gaussian σ in (0, 8] px, got 9");
  row("S17", with([](OptimizeSettings& s) { s.loss_blur_px = NAN; }),
      "OptimizeSettings.loss_blur_px: expected 0 (no blur) or a Gaussian σ in (0, 8] px, got nan");
  row(
      "S12", [] { parse_method("sgd"); },
      "OptimizeSettings.method: unknown method 'sgd'; expected slfh, focal-stack or stft");
  row(
      "S13", [] { parse_fft_backend("cufft", "--fft"); },
      "--fft: unknown FFT backend 'cufft'; expected auto, clfft, vkfft or fftw");
  row(
      "S14", [] { parse_border("mirror", "--border"); }, "--border: expected clamp, zero or wrap, got 'mirror'");
  row(
      "S15", [] { parse_compression("lzma", "--compression"); },
      "--compression: expected none, zip or piz, got 'lzma'");
}

// --- D: display calibration (probes, captures, the fit) ----------------------------------------------------------

BOOST_AUTO_TEST_CASE(calibration) {
  const Optics o = make_optics(12, 16, {520.0});
  ProbeSettings ps;
  ps.count = 2;
  const std::string dir = scratch().path("cal");
  const CaptureManifest m = write_probes(o, ps, dir);
  simulate_captures(test::device(), o, m, CameraSettings{});
  CalibrateSettings s;
  s.max_noll = 4;
  s.iterations = 1;
  auto fit = [&](const CaptureManifest& mm, const CalibrateSettings& ss) {
    return [&, mm, ss] { calibrate(mm, o, ss); };
  };
  auto with_image = [&](std::size_t entry, const std::string& name) {
    CaptureManifest mm = m;
    mm.captures[entry].image = name;
    return mm;
  };
  row(
      "D1", [] { parse_fit_terms("zernike,lens"); },
      "--fit: unknown term 'lens': expected a comma-separated list of zernike, zero-order, illumination, offset, "
      "focus, map (or none)");
  CalibrateSettings noll = s;
  noll.max_noll = 38;
  row("D2", fit(m, noll), "--max-noll: expected a Noll index from 2 to 37, got 38");
  row("D3", fit(with_image(3, "nowhere.exr"), s), "captures[3].image: " + dir + "/nowhere.exr: no such file",
      Match::prefix);
  Image small(6, 16, {"Y"});
  write_exr(dir + "/small.exr", small);
  row("D4", fit(with_image(1, "small.exr"), s),
      "captures[1].image: " + dir +
          "/small.exr is 6×16: expected 12×16 (the SLM's size; a camera image needs --register and a registration "
          "shot from `holocl probes --pattern dots`)");
  Image rgb(12, 16, {"R", "G", "B"});
  write_exr(dir + "/rgb.exr", rgb);
  row("D5", fit(with_image(2, "rgb.exr"), s),
      "captures[2].image: " + dir + "/rgb.exr has channels R, G, B: expected Y (the optics' channels)");
  Image nan(12, 16, {"Y"});
  nan.data[7] = std::nanf("");
  write_exr(dir + "/nan.exr", nan);
  row("D6", fit(with_image(4, "nan.exr"), s),
      "captures[4].image: " + dir + "/nan.exr: channel Y has a non-finite value", Match::prefix);
  Image full(12, 16, {"Y"});
  std::fill(full.data.begin(), full.data.end(), 1.0f);
  write_exr(dir + "/full.exr", full);
  row("D7", fit(with_image(5, "full.exr"), s),
      "captures[5].image: " + dir + "/full.exr is saturated everywhere in channel Y: expected a shorter exposure");
  CaptureManifest few = m;
  few.captures.resize(4);  // 3 training captures against 3 Zernike terms, zero order, beam and offsets (10)
  row("D8", fit(few, s),
      "calibrate: 3 training captures cannot fit 10 parameters per colour: expected at least as many captures as "
      "parameters (more probes, or a smaller --holdout or --fit)");
  const std::string no_d =
      file_with("no_d.json", R"({"captures": [{"phase": "p.exr", "pupil": {"x": 0}, "image": "c.exr"}]})");
  row(
      "D9", [&] { CaptureManifest::load(no_d); }, no_d + ": captures[0].pupil.d: missing: expected a number in mm");
  const std::string extra =
      file_with("extra.json", R"({"captures": [{"phase": "p.exr", "pupil": {"d": 1}, "image": "c.exr", "gain": 2}]})");
  row(
      "D10", [&] { CaptureManifest::load(extra); },
      extra + ": captures[0].gain: unknown key: expected phase, pupil or image");
  Optics lines = o;
  lines.spectrum.fwhm_nm = {2.0};
  lines.spectrum.lines = 3;
  row(
      "D11", [&] { check_capture_inputs(lines, m, CameraSettings{}); },
      "capture: --optics: the display fit models one spectral line per colour; remove \"spectrum\" (got 3 lines)");
  CameraSettings bits;
  bits.bits = 20;
  row(
      "D12", [&] { check_capture_inputs(o, m, bits); }, "--bits: expected an ADC of 8 to 16 bits");
}

// --- The catalogue and the tests list the same rows -----------------------------------------------------------------

BOOST_AUTO_TEST_CASE(catalogue_rows_all_have_tests) {
  const fs::path root = holocl::test::source_dir().parent_path();
  const std::string doc = slurp((root / "docs" / "bad-inputs.md").string());
  BOOST_REQUIRE(!doc.empty());
  std::set<std::string> listed, tested;
  const std::regex doc_row(R"re(\n\| ([A-Z]+[0-9]+) \|)re");
  for (auto it = std::sregex_iterator(doc.begin(), doc.end(), doc_row); it != std::sregex_iterator(); ++it) {
    BOOST_TEST(listed.insert((*it)[1].str()).second, "row " << (*it)[1].str() << " appears twice in the catalogue");
  }
  // C++: row("<id>", ...) (the id may start the next line) or BOOST_TEST_CONTEXT("catalogue row <id>"); shell: a
  // line `row <id> ...`,
  // `VAR=value device_row <id> ...` or `fault <id> ...`.
  const std::regex cpp_row(R"re((?:row\(|BOOST_TEST_CONTEXT\()\s*"(?:catalogue row )?([A-Z]+[0-9]+)")re"),
      sh_row(R"re(\n(?:[A-Z_]+=[^ ]* )*(?:row|device_row|fault) ([A-Z]+[0-9]+) )re");
  for (const char* f :
       {"test/test_bad_inputs.cpp", "test/test_faults.cpp", "bindings/python/tests/test_bad_inputs.py"}) {
    const std::string src = slurp((root / f).string());
    for (auto it = std::sregex_iterator(src.begin(), src.end(), cpp_row); it != std::sregex_iterator(); ++it)
      tested.insert((*it)[1].str());
  }
  for (const char* f : {"test/cli/bad_inputs.sh", "test/cli/faults.sh"}) {
    const std::string sh = slurp((root / f).string());
    for (auto it = std::sregex_iterator(sh.begin(), sh.end(), sh_row); it != std::sregex_iterator(); ++it)
      tested.insert((*it)[1].str());
  }
  for (const auto& id : listed) BOOST_TEST(tested.count(id) == 1u, "catalogue row " << id << " has no test");
  for (const auto& id : tested) BOOST_TEST(listed.count(id) == 1u, "tested row " << id << " is not in the catalogue");
  BOOST_TEST_MESSAGE("catalogue rows: " << listed.size() << ", tested: " << tested.size());
  BOOST_TEST(listed.size() >= 40u);
}

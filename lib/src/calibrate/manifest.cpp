// The capture manifest and the probes (docs/calibration.md, "Probes").
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "calibrate/probe_phases.hpp"
#include "calibrate/registration.hpp"
#include "holocl/calibrate.hpp"
#include "holocl/detail/atomic_file.hpp"
#include "holocl/error.hpp"
#include "holocl/image.hpp"
#include "holocl/outputs.hpp"

namespace holocl {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

double number_at(const json& o, const char* key, const std::string& where, bool required, double fallback) {
  if (!o.contains(key)) {
    if (required) throw Error(where + "." + key, "missing: expected a number in mm");
    return fallback;
  }
  const json& v = o.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw Error(where + "." + key, "expected a finite number in mm, got " + v.dump());
  return v.get<double>();
}

std::string string_at(const json& o, const char* key, const std::string& where) {
  if (!o.contains(key) || !o.at(key).is_string() || o.at(key).get<std::string>().empty())
    throw Error(where + "." + key, "expected a file name (a string, relative to the manifest)");
  return o.at(key).get<std::string>();
}

// One shot: {"phase", "pupil", "image"} (and "dots" for the registration shot, read by the caller).
CaptureEntry parse_entry(const json& e, const std::string& where, bool registration) {
  if (!e.is_object()) throw Error(where, "expected an object with phase, pupil and image");
  for (auto it = e.begin(); it != e.end(); ++it)
    if (it.key() != "phase" && it.key() != "pupil" && it.key() != "image" && !(registration && it.key() == "dots"))
      throw Error(where + "." + it.key(),
                  std::string("unknown key: expected phase, pupil") + (registration ? ", image or dots" : " or image"));
  CaptureEntry c;
  c.phase = string_at(e, "phase", where);
  c.image = string_at(e, "image", where);
  if (!e.contains("pupil") || !e.at("pupil").is_object())
    throw Error(where + ".pupil", "expected an object {\"x\", \"y\", \"z\", \"d\"} in mm");
  const json& p = e.at("pupil");
  for (auto it = p.begin(); it != p.end(); ++it)
    if (it.key() != "x" && it.key() != "y" && it.key() != "z" && it.key() != "d" && it.key() != "soft")
      throw Error(where + ".pupil." + it.key(), "unknown key: expected x, y, z, d or soft");
  c.pupil.x = number_at(p, "x", where + ".pupil", false, 0);
  c.pupil.y = number_at(p, "y", where + ".pupil", false, 0);
  c.pupil.z = number_at(p, "z", where + ".pupil", false, 0);
  c.pupil.d = number_at(p, "d", where + ".pupil", true, 0);
  c.pupil.soft_mm = number_at(p, "soft", where + ".pupil", false, 0);
  if (c.pupil.d <= 0) throw Error(where + ".pupil.d", "expected a positive diameter in mm");
  if (c.pupil.soft_mm < 0) throw Error(where + ".pupil.soft", "expected an edge width ≥ 0 mm");
  return c;
}

json entry_json(const CaptureEntry& c) {
  json p = {{"x", c.pupil.x}, {"y", c.pupil.y}, {"z", c.pupil.z}, {"d", c.pupil.d}};
  if (c.pupil.soft_mm > 0) p["soft"] = c.pupil.soft_mm;
  return {{"phase", c.phase}, {"pupil", p}, {"image", c.image}};
}

std::string three_digits(std::size_t i) {
  std::ostringstream s;
  s << std::setw(3) << std::setfill('0') << i;
  return s.str();
}

}  // namespace

std::string CaptureManifest::path_of(const std::string& relative) const {
  const fs::path p(relative);
  return p.is_absolute() || dir.empty() ? relative : (fs::path(dir) / p).string();
}

CaptureManifest CaptureManifest::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path, "cannot read the capture manifest (expected captures.json as `holocl probes` writes it)");
  std::stringstream text;
  text << in.rdbuf();
  json doc;
  try {
    doc = json::parse(text.str());
  } catch (const json::exception& e) {
    throw Error(path, std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object() || !doc.contains("captures") || !doc.at("captures").is_array())
    throw Error(path, "expected an object with an array \"captures\"");
  const std::set<std::string> top_keys = {"captures", "registration"};
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (!top_keys.count(it.key()))
      throw Error(path + ": " + it.key(), "unknown key: expected captures or registration");
  CaptureManifest m;
  m.dir = fs::path(path).parent_path().string();
  const json& list = doc.at("captures");
  if (list.empty()) throw Error(path + ": captures", "expected at least one capture, got none");
  for (std::size_t i = 0; i < list.size(); ++i)
    m.captures.push_back(parse_entry(list[i], path + ": captures[" + std::to_string(i) + "]", false));
  if (doc.contains("registration")) {
    const std::string where = path + ": registration";
    const json& r = doc.at("registration");
    RegistrationShot shot;
    shot.shot = parse_entry(r, where, true);
    if (!r.contains("dots") || !r.at("dots").is_array() || r.at("dots").size() < 4)
      throw Error(where + ".dots", "expected an array of at least 4 dot centres [column, row] in model pixels");
    for (std::size_t k = 0; k < r.at("dots").size(); ++k) {
      const json& d = r.at("dots")[k];
      if (!d.is_array() || d.size() != 2 || !d[0].is_number() || !d[1].is_number() ||
          !std::isfinite(d[0].get<double>()) || !std::isfinite(d[1].get<double>()))
        throw Error(where + ".dots[" + std::to_string(k) + "]", "expected [column, row], two finite numbers");
      shot.dots.push_back({d[0].get<double>(), d[1].get<double>()});
    }
    m.registration = shot;
  }
  return m;
}

void CaptureManifest::save(const std::string& path) const {
  json list = json::array();
  for (const CaptureEntry& c : captures) list.push_back(entry_json(c));
  json doc = {{"captures", list}};
  if (registration) {
    json r = entry_json(registration->shot), dots = json::array();
    for (const auto& d : registration->dots) dots.push_back({d[0], d[1]});
    r["dots"] = dots;
    doc["registration"] = r;
  }
  write_text_atomically(path, doc.dump(1) + "\n");
}

CaptureManifest write_probes(const Optics& optics, const ProbeSettings& s, const std::string& out_dir) {
  optics.validate();
  if (s.count < 1 || s.count > 10000) throw Error("--count", "expected 1 to 10000 probe phases");
  if (s.grid < 1 || s.grid > 15) throw Error("--grid", "expected 1 to 15 pupil positions across");
  if (!(s.soft_fraction >= 0 && s.soft_fraction <= 1)) throw Error("--soft", "expected an edge fraction in [0, 1]");
  if (s.foci_mm.empty()) throw Error("--foci", "expected at least one focus in mm");
  for (double z : s.foci_mm)
    if (!std::isfinite(z) || std::fabs(z) > 1e4) throw Error("--foci", "expected finite foci within ±1e4 mm");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) throw Error("--out", "cannot create the folder " + out_dir);

  // Disks of diameter E/grid centred on the grid's cells of the largest eyebox E touch and cover the cells'
  // inscribed disks: every colour's whole eyebox is seen by some capture (the Zernike terms live on all of it; a
  // grid over a shorter eyebox leaves a longer colour's outer bins unseen and its high orders confusable), and the
  // centre pupil (odd grids) holds the zero order. A shorter colour sees the outer pupils in part or not at all.
  double e = 0;
  for (std::size_t c = 0; c < optics.channels(); ++c) e = std::max(e, optics.eyebox_mm(c));
  const double d = e / double(s.grid);
  CaptureManifest m;
  m.dir = out_dir;
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> u(0, 2 * M_PI);
  std::vector<std::string> names;
  for (std::size_t c = 0; c < optics.channels(); ++c) names.push_back(optics.channel_name(c));
  ExrAttributes attributes;
  attributes.strings["holocl.optics"] = optics.to_json();
  for (std::size_t k = 0; k < s.count; ++k) {
    Image phase(optics.rows, optics.cols, names);
    for (float& v : phase.data) v = float(u(rng));
    const std::string name = "probe_" + three_digits(k) + ".exr";
    write_exr((fs::path(out_dir) / name).string(), phase, attributes);
    std::size_t shot = 0;
    for (double z : s.foci_mm)
      for (std::size_t i = 0; i < s.grid; ++i)
        for (std::size_t j = 0; j < s.grid; ++j) {
          CaptureEntry c;
          c.phase = name;
          c.pupil.x = (double(j) - 0.5 * double(s.grid - 1)) * d;
          c.pupil.y = (double(i) - 0.5 * double(s.grid - 1)) * d;
          c.pupil.z = z;
          c.pupil.d = d;
          c.pupil.soft_mm = s.soft_fraction * d;
          std::ostringstream image;
          image << "capture_" << three_digits(k) << "_" << std::setw(2) << std::setfill('0') << shot++
                << (s.png ? ".png" : ".exr");
          c.image = image.str();
          m.captures.push_back(c);
        }
  }
  if (s.dots) {
    RegistrationShot r;
    r.dots = detail::dot_centres(optics.rows, optics.cols);
    Image phase(optics.rows, optics.cols, names);
    const std::vector<float> dots = detail::dot_phase(optics.rows, optics.cols, r.dots);
    for (std::size_t c = 0; c < optics.channels(); ++c) std::copy(dots.begin(), dots.end(), phase.channel(c));
    write_exr((fs::path(out_dir) / "dots.exr").string(), phase, attributes);
    // A small pupil, centred and focused: over a third of the eyebox the display's aberrations are a tilt (coma
    // falls as the cube of the aperture), so each dot's blur is symmetric and its centroid is the pixel's image
    // shifted by that tilt, which the fit's Z2/Z3 then take. Within the shortest eyebox, every colour's
    // checkerboard peak (the Fourier grid's corner) stays outside the pupil.
    double shortest = e;
    for (std::size_t c = 0; c < optics.channels(); ++c) shortest = std::min(shortest, optics.eyebox_mm(c));
    r.shot.phase = "dots.exr";
    r.shot.pupil.d = shortest / 3;
    r.shot.pupil.soft_mm = s.soft_fraction * r.shot.pupil.d;
    r.shot.image = s.png ? "dots_capture.png" : "dots_capture.exr";
    m.registration = r;
  }
  m.save((fs::path(out_dir) / "captures.json").string());
  return m;
}

std::map<std::string, std::vector<float>> detail::read_probe_phases(const CaptureManifest& manifest,
                                                                    const Optics& optics) {
  std::map<std::string, std::vector<float>> phases;
  const std::size_t n = manifest.captures.size();
  for (std::size_t i = 0; i < n + (manifest.registration ? 1 : 0); ++i) {
    const CaptureEntry& e = i < n ? manifest.captures[i] : manifest.registration->shot;
    const std::string where = i < n ? "captures[" + std::to_string(i) + "]" : std::string("registration");
    e.pupil.validate(optics, where + ".pupil");
    if (phases.count(e.phase)) continue;
    PhaseFile pf = read_phase_exr(manifest.path_of(e.phase), &optics);
    if (pf.frames != 1)
      throw Error(where + ".phase", manifest.path_of(e.phase) + ": expected a single-frame probe phase, got " +
                                        std::to_string(pf.frames) + " frames");
    phases[e.phase] = std::move(pf.phase);
  }
  return phases;
}

std::vector<FitTerm> parse_fit_terms(const std::string& list, const std::string& what) {
  std::vector<FitTerm> out;
  if (list == "none") return out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    FitTerm t;
    if (item == "zernike")
      t = FitTerm::zernike;
    else if (item == "zero-order")
      t = FitTerm::zero_order;
    else if (item == "illumination")
      t = FitTerm::illumination;
    else if (item == "offset")
      t = FitTerm::offset;
    else if (item == "focus")
      t = FitTerm::focus;
    else if (item == "map")
      t = FitTerm::map;
    else
      throw Error(what, "unknown term '" + item +
                            "': expected a comma-separated list of zernike, zero-order, illumination, offset, focus, "
                            "map (or none)");
    if (std::find(out.begin(), out.end(), t) != out.end()) throw Error(what, "term '" + item + "' given twice");
    out.push_back(t);
  }
  if (out.empty()) throw Error(what, "expected at least one term, or none");
  return out;
}

const char* to_string(FitTerm term) {
  switch (term) {
    case FitTerm::zernike: return "zernike";
    case FitTerm::zero_order: return "zero-order";
    case FitTerm::illumination: return "illumination";
    case FitTerm::offset: return "offset";
    case FitTerm::focus: return "focus";
    case FitTerm::map: return "map";
  }
  return "?";
}

}  // namespace holocl

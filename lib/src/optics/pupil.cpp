#include "holocl/pupil.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "holocl/error.hpp"

namespace holocl {

bool Pupil::overlaps_eyebox(const Optics& optics, std::size_t c) const {
  // The grid of channel c spans [-E/2, E/2) in both axes; the pupil reaches d/2 beyond its centre
  // (a Hann window reaches d/2 along each axis as well).
  const double h = optics.eyebox_mm(c) / 2, r = d / 2 + soft_mm / 2;
  const double dx = std::max(0.0, std::fabs(x) - h), dy = std::max(0.0, std::fabs(y) - h);
  if (kind == PupilKind::hann) return dx < r && dy < r;
  // A centre inside the square overlaps it however small r is (r·r underflows to 0 below d ≈ 1e-154 mm).
  return dx * dx + dy * dy < r * r || (dx == 0 && dy == 0 && r > 0);
}

void Pupil::validate(const Optics& optics, const std::string& what) const {
  for (auto [v, k] :
       {std::pair{x, "x"}, {y, "y"}, {z, "z"}, {d, "d"}, {soft_mm, "soft"}, {filter_radius_mm, "filter"}}) {
    if (!std::isfinite(v)) throw Error(what, std::string(k) + " must be a finite number of mm");
    // Beyond a kilometre the kernels' float arithmetic (z·λ·f², 2π·x·f) has no significant digits left.
    if (std::fabs(v) > 1e6) {
      std::ostringstream s;
      s << k << " must be within ±1e6 mm (1 km), got " << v;
      throw Error(what, s.str());
    }
  }
  if (d <= 0) throw Error(what, "diameter d must be > 0 mm, got " + std::to_string(d));
  if (soft_mm < 0) throw Error(what, "soft edge width must be ≥ 0 mm");
  if (filter_radius_mm < 0) throw Error(what, "filter radius must be ≥ 0 mm (0 = no filter)");
  bool any = false;
  for (std::size_t c = 0; c < optics.channels(); ++c) any = any || overlaps_eyebox(optics, c);
  if (!any) {
    double emax = 0;
    for (std::size_t c = 0; c < optics.channels(); ++c) emax = std::max(emax, optics.eyebox_mm(c));
    std::ostringstream s;
    s << "pupil " << to_string() << " lies entirely outside every colour's eyebox (the largest spans ±" << emax / 2
      << " mm); no light would pass";
    throw Error(what, s.str());
  }
}

std::string Pupil::to_string() const {
  std::ostringstream s;
  s << "x=" << x << ",y=" << y << ",z=" << z << ",d=" << d;
  if (kind == PupilKind::hann) s << ",kind=hann";
  if (soft_mm > 0) s << ",soft=" << soft_mm;
  if (filter_radius_mm > 0) s << ",filter=" << filter_radius_mm;
  return s.str();
}

Pupil parse_pupil(const std::string& text, const std::string& what) {
  Pupil p;
  std::set<std::string> seen;
  std::stringstream ss(text);
  std::string item;
  bool have_d = false;
  if (text.empty()) throw Error(what, "expected x=MM,y=MM,z=MM,d=MM, got an empty string");
  while (std::getline(ss, item, ',')) {
    auto eq = item.find('=');
    if (eq == std::string::npos)
      throw Error(what, "expected key=value items (x=MM,y=MM,z=MM,d=MM), got '" + item + "'");
    std::string key = item.substr(0, eq), val = item.substr(eq + 1);
    if (!seen.insert(key).second) throw Error(what, "key '" + key + "' given more than once");
    if (key == "kind") {
      if (val == "disk")
        p.kind = PupilKind::disk;
      else if (val == "hann")
        p.kind = PupilKind::hann;
      else
        throw Error(what, "kind must be disk or hann, got '" + val + "'");
      continue;
    }
    double v = 0;
    std::size_t pos = 0;
    try {
      v = std::stod(val, &pos);
    } catch (...) {
      pos = 0;
    }
    if (val.empty() || pos != val.size() || !std::isfinite(v))
      throw Error(what, "value of '" + key + "' must be a finite number of mm, got '" + val + "'");
    if (key == "x")
      p.x = v;
    else if (key == "y")
      p.y = v;
    else if (key == "z")
      p.z = v;
    else if (key == "d")
      p.d = v, have_d = true;
    else if (key == "soft")
      p.soft_mm = v;
    else if (key == "filter")
      p.filter_radius_mm = v;
    else
      throw Error(what, "unknown key '" + key + "'; expected x, y, z, d (mm) and optionally soft, filter, kind");
  }
  if (!have_d) throw Error(what, "the diameter d=MM is required");
  if (p.d <= 0) throw Error(what, "diameter d must be > 0 mm, got " + std::to_string(p.d));
  return p;
}

}  // namespace holocl

#include "holocl/slm_response.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "holocl/error.hpp"
#include "holocl/optics.hpp"

namespace holocl {

using nlohmann::json;

namespace {
std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
constexpr double kTwoPi = 6.283185307179586476925286766559;
}  // namespace

std::vector<double> gaussian_taps(double sigma) {
  if (!(sigma > 0)) return {};
  const int R = int(std::ceil(3 * sigma - 1e-12));
  std::vector<double> g(std::size_t(2 * R + 1));
  double total = 0;
  for (int t = -R; t <= R; ++t) total += g[std::size_t(t + R)] = std::exp(-0.5 * double(t * t) / (sigma * sigma));
  for (double& v : g) v /= total;
  return g;
}

int SlmResponse::gaussian_radius() const { return int(holocl::gaussian_taps(sigma_px).size() / 2); }

std::vector<double> SlmResponse::gaussian_taps() const { return holocl::gaussian_taps(sigma_px); }

void SlmResponse::validate(std::size_t channels) const {
  if (bits < 1 || bits > 8)
    throw Error("optics.slm.bits", "expected an integer in [1, 8], got " + std::to_string(bits));
  if (!lut.empty()) {
    if (lut.size() != channels)
      throw Error("optics.slm.lut", "expected one table per wavelength (" + std::to_string(channels) + "), got " +
                                        std::to_string(lut.size()));
    for (std::size_t c = 0; c < lut.size(); ++c) {
      const std::string key = "optics.slm.lut[" + std::to_string(c) + "]";
      if (lut[c].size() != levels())
        throw Error(key, "expected 2^bits = " + std::to_string(levels()) + " phases (one per drive code), got " +
                             std::to_string(lut[c].size()));
      for (std::size_t k = 0; k < lut[c].size(); ++k) {
        if (!std::isfinite(lut[c][k]) || std::fabs(lut[c][k]) > 1e3)
          throw Error(key + "[" + std::to_string(k) + "]", "expected a finite phase in radians, got " + num(lut[c][k]));
        if (k > 0 && !(lut[c][k] > lut[c][k - 1]))
          throw Error(key + "[" + std::to_string(k) + "]",
                      "expected strictly increasing phases, got " + num(lut[c][k]) + " after " + num(lut[c][k - 1]));
      }
    }
  }
  if (!std::isfinite(sigma_px) || sigma_px < 0 || sigma_px > 4)
    throw Error("optics.slm.fringing.sigma_px", "expected σ in pixels with 0 ≤ σ ≤ 4, got " + num(sigma_px));
  if (!kernel.empty()) {
    const std::size_t n = kernel_size;
    if (n < 3 || n > 7 || n % 2 == 0 || kernel.size() != n * n)
      throw Error("optics.slm.fringing.kernel", "expected a square kernel of odd size 3 to 7");
    if (sigma_px > 0) throw Error("optics.slm.fringing", "give sigma_px or kernel, not both");
    double total = 0;
    for (std::size_t i = 0; i < kernel.size(); ++i) {
      if (!std::isfinite(kernel[i]))
        throw Error("optics.slm.fringing.kernel[" + std::to_string(i / n) + "][" + std::to_string(i % n) + "]",
                    "expected a finite number, got " + num(kernel[i]));
      total += kernel[i];
    }
    if (std::fabs(total - 1) > 1e-6)
      throw Error("optics.slm.fringing.kernel",
                  "expected a normalized kernel (entries summing to 1), got a sum of " + num(total));
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j)
        if (std::fabs(kernel[i * n + j] - kernel[(n - 1 - i) * n + (n - 1 - j)]) > 1e-9)
          throw Error("optics.slm.fringing.kernel[" + std::to_string(i) + "][" + std::to_string(j) + "]",
                      "expected a symmetric kernel (k[i][j] = k[n−1−i][n−1−j]), got " + num(kernel[i * n + j]) +
                          " against " + num(kernel[(n - 1 - i) * n + (n - 1 - j)]));
  }
}

std::vector<double> linear_lut(int bits, double range_rad) {
  const std::size_t n = std::size_t(1) << bits;
  std::vector<double> v(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = double(k) * range_rad / double(n);
  return v;
}

std::vector<std::vector<double>> read_lut_csv(const std::string& path, std::size_t channels) {
  std::ifstream in(path);
  if (!in) throw Error(path, "cannot open the LUT file");
  std::vector<std::vector<double>> lut(channels);
  std::string line;
  // (channels 0: the file's own column count, checked against the optics later)
  for (std::size_t ln = 1; std::getline(in, line); ++ln) {
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    std::vector<double> row;
    std::string tok;
    while (s >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end)
        throw Error(path + ":" + std::to_string(ln), "expected a number, got '" + tok + "'");
      row.push_back(v);
    }
    if (channels == 0) channels = row.size(), lut.resize(channels);  // 0: as many columns as the first line
    if (row.size() != channels)
      throw Error(path + ":" + std::to_string(ln), "expected one column per wavelength (" + std::to_string(channels) +
                                                       "), got " + std::to_string(row.size()));
    for (std::size_t c = 0; c < channels; ++c) lut[c].push_back(row[c]);
  }
  return lut;
}

SlmCoder::SlmCoder(const Optics& o) : levels_(o.slm.levels()), plane_(o.rows * o.cols) {
  image_ = plane_ * o.channels();
  for (std::size_t c = 0; c < o.channels(); ++c) {
    lut_.push_back(o.slm.linear() ? linear_lut(o.slm.bits, o.phase_range_pi[c] * M_PI) : o.slm.lut[c]);
    const auto& L = lut_.back();
    std::vector<std::pair<double, int>> t;
    for (std::size_t k = 0; k < L.size() && L[k] < L[0] + kTwoPi; ++k) {
      double w = std::fmod(L[k], kTwoPi);
      if (w < 0) w += kTwoPi;
      if (w >= kTwoPi) w = 0;
      t.emplace_back(w, int(k));
    }
    std::sort(t.begin(), t.end());
    wrapped_.emplace_back();
    wrapped_codes_.emplace_back();
    for (auto& [w, k] : t) wrapped_.back().push_back(w), wrapped_codes_.back().push_back(k);
  }
}

std::size_t SlmCoder::code(std::size_t c, double phi) const {
  const auto& w = wrapped_[c];
  double p = phi - kTwoPi * std::floor(phi / kTwoPi);
  if (p >= kTwoPi) p = 0;
  // j: the last entry ≤ p (−1: none, the circular predecessor is the last entry one period down).
  const long n = long(w.size());
  const long j = long(std::upper_bound(w.begin(), w.end(), p) - w.begin()) - 1;
  const double below = j >= 0 ? w[std::size_t(j)] : w[std::size_t(n - 1)] - kTwoPi;
  const double above = j + 1 < n ? w[std::size_t(j + 1)] : w[0] + kTwoPi;
  const long pick = (p - below <= above - p) ? (j >= 0 ? j : n - 1) : (j + 1 < n ? j + 1 : 0);
  return std::size_t(wrapped_codes_[c][std::size_t(pick)]);
}

std::vector<std::uint8_t> SlmCoder::codes(const std::vector<float>& phase) const {
  std::vector<std::uint8_t> out(phase.size());
  for (std::size_t i = 0; i < phase.size(); ++i) out[i] = std::uint8_t(code((i % image_) / plane_, double(phase[i])));
  return out;
}

std::vector<float> SlmCoder::driven(const std::vector<float>& phase) const {
  std::vector<float> out(phase.size());
  for (std::size_t i = 0; i < phase.size(); ++i) {
    const std::size_t c = (i % image_) / plane_;
    out[i] = float(lut_[c][code(c, double(phase[i]))]);
  }
  return out;
}

namespace detail {

bool parse_slm_response_key(SlmResponse& r, const std::string& key, const std::string& text, const std::string& where,
                            const std::string& base_dir) {
  const json j = json::parse(text);
  auto numbers = [](const json& a, const std::string& w) {
    if (!a.is_array()) throw Error(w, "expected an array of numbers, got " + std::string(a.type_name()));
    std::vector<double> out;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!a[i].is_number()) throw Error(w + "[" + std::to_string(i) + "]", "expected a number, got " + a[i].dump());
      out.push_back(a[i].get<double>());
    }
    return out;
  };
  if (key == "bits") {
    if (!j.is_number_integer() || j.get<double>() < 1 || j.get<double>() > 8)
      throw Error(where, "expected an integer in [1, 8], got " + j.dump());
    r.bits = j.get<int>();
  } else if (key == "lut") {
    if (!j.is_array()) throw Error(where, "expected one array of phases per wavelength");
    r.lut.clear();
    for (std::size_t c = 0; c < j.size(); ++c) r.lut.push_back(numbers(j[c], where + "[" + std::to_string(c) + "]"));
  } else if (key == "lut_file") {
    if (!j.is_string()) throw Error(where, "expected a file name, got " + j.dump());
    std::string path = j.get<std::string>();
    if (!path.empty() && path[0] != '/' && !base_dir.empty()) path = base_dir + "/" + path;
    r.lut = read_lut_csv(path, 0);  // columns checked once the wavelengths are known (see Optics::from_json)
  } else if (key == "fringing") {
    if (!j.is_object()) throw Error(where, "expected an object {sigma_px} or {kernel}");
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string w = where + "." + it.key();
      if (it.key() == "sigma_px") {
        if (!it->is_number()) throw Error(w, "expected a number, got " + it->dump());
        r.sigma_px = it->get<double>();
      } else if (it.key() == "kernel") {
        if (!it->is_array() || it->empty()) throw Error(w, "expected a square array of rows");
        r.kernel.clear();
        r.kernel_size = it->size();
        for (std::size_t i = 0; i < it->size(); ++i) {
          auto row = numbers((*it)[i], w + "[" + std::to_string(i) + "]");
          if (row.size() != r.kernel_size) throw Error(w, "expected a square kernel of odd size 3 to 7");
          r.kernel.insert(r.kernel.end(), row.begin(), row.end());
        }
      } else {
        throw Error(w, "unknown key; expected sigma_px or kernel");
      }
    }
  } else {
    return false;
  }
  return true;
}

std::string slm_response_json(const SlmResponse& r) {
  json j = json::object();
  if (r.bits != 8) j["bits"] = r.bits;
  if (!r.lut.empty()) j["lut"] = r.lut;
  if (r.sigma_px > 0) j["fringing"] = {{"sigma_px", r.sigma_px}};
  if (!r.kernel.empty()) {
    json rows = json::array();
    for (std::size_t i = 0; i < r.kernel_size; ++i)
      rows.push_back(std::vector<double>(r.kernel.begin() + long(i * r.kernel_size),
                                         r.kernel.begin() + long((i + 1) * r.kernel_size)));
    j["fringing"] = {{"kernel", rows}};
  }
  return j.dump();
}

}  // namespace detail
}  // namespace holocl

#include "cli.hpp"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "options.hpp"
#include "holocl/error.hpp"

namespace holocl::cli {

std::map<std::string, Verb>& verbs() {
  static std::map<std::string, Verb> v;
  return v;
}

namespace {
// Library field → flag. Exact names, and prefixes ending in '.' for a struct whose every field one flag sets.
const std::pair<const char*, const char*> kFieldFlags[] = {
    {"OptimizeSettings.method", "--method"},
    {"OptimizeSettings.iterations", "--iterations"},
    {"OptimizeSettings.pupils", "--pupils"},
    {"OptimizeSettings.frames", "--frames"},
    {"OptimizeSettings.split_frames", "--split"},
    {"OptimizeSettings.quantize", "--quantize"},
    {"OptimizeSettings.phase_adam.", "--lr"},
    {"OptimizeSettings.scale_adam.", "--lr-scale"},
    {"OptimizeSettings.init_sigma", "--init-sigma"},
    {"OptimizeSettings.focal_planes", "--focal-planes"},
    {"OptimizeSettings.time_budget_s", "--time-budget"},
    {"OptimizeSettings.plateau_tol", "--plateau-tol"},
    {"pupil", "--pupil"},
    {"evaluate.eyebox_frac", "--eyebox-frac"},
};
}  // namespace

std::string flag_for(const std::string& where) {
  for (const auto& [field, flag] : kFieldFlags) {
    const std::string f = field;
    if (where == f || (f.back() == '.' && where.rfind(f, 0) == 0)) return flag;
  }
  return where;
}

std::string cli_message(const Error& e) {
  return Error(flag_for(e.where()), e.message(), e.code(), e.build_log()).what();
}

std::string default_text(double v) {
  char b[40];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(b, sizeof b, "%.*g", digits, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

std::string default_text(std::size_t v) { return std::to_string(v); }

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

std::pair<std::size_t, std::size_t> parse_dims(const std::string& text, const std::string& what, bool square,
                                               long long lo, long long hi) {
  std::string t = text;
  for (const std::string sep : {"×", "X"})
    for (std::size_t k; (k = t.find(sep)) != std::string::npos;) t.replace(k, sep.size(), "x");
  auto number = [&](const std::string& s) {
    std::size_t pos = 0;
    long long v = 0;
    try {
      v = std::stoll(s, &pos);
    } catch (...) {
      pos = 0;
    }
    if (s.empty() || pos != s.size() || s[0] == '-' || s[0] == '+')
      throw Error(
          what, "expected " + std::string(square ? "N or RxC" : "HxW") + " with positive integers, got '" + text + "'");
    if (v < lo || v > hi)
      throw Error(what,
                  "expected integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
    return std::size_t(v);
  };
  const auto x = t.find('x');
  if (x == std::string::npos) {
    if (!square) throw Error(what, "expected HxW (e.g. 1080x1920), got '" + text + "'");
    const std::size_t n = number(t);
    return {n, n};
  }
  return {number(t.substr(0, x)), number(t.substr(x + 1))};
}

std::pair<double, double> parse_range(const std::string& text, const std::string& what) {
  const auto colon = text.find(':');
  auto num = [&](const std::string& s) {
    std::size_t pos = 0;
    double v = 0;
    try {
      v = std::stod(s, &pos);
    } catch (...) {
      pos = 0;
    }
    if (s.empty() || pos != s.size() || !std::isfinite(v))
      throw Error(what, "expected MIN:MAX with finite numbers, got '" + text + "'");
    return v;
  };
  if (colon == std::string::npos) throw Error(what, "expected MIN:MAX, got '" + text + "'");
  const double a = num(text.substr(0, colon)), b = num(text.substr(colon + 1));
  if (a > b) throw Error(what, "MIN must not exceed MAX, got '" + text + "'");
  return {a, b};
}

Args& Args::option(const std::string& name, const std::string& help, const std::string& fallback) {
  order_.push_back(name);
  opts_[name] = {help, fallback, false, false};
  return *this;
}
Args& Args::flag(const std::string& name, const std::string& help) {
  order_.push_back(name);
  opts_[name] = {help, {}, true, false};
  return *this;
}
Args& Args::required(const std::string& name, const std::string& help) {
  order_.push_back(name);
  opts_[name] = {help, {}, false, true};
  return *this;
}

std::string Args::help() const {
  std::string s = "usage: holocl " + verb_ + " " + usage_ + "\n\noptions:\n";
  for (const auto& n : order_) {
    const Opt& o = opts_.at(n);
    s += "  --" + n + (o.is_flag ? "" : " VALUE") + "\n      " + o.help;
    if (o.is_required) s += " (required)";
    if (!o.fallback.empty()) s += " [default: " + o.fallback + "]";
    s += "\n";
  }
  s += "  --help\n      print this help\n";
  return s;
}

bool Args::parse(int argc, char** argv) {
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << help();
      return false;
    }
    detail::OptionArg o;
    if (!detail::read_option(a, o)) throw Error(verb_, "unexpected argument '" + a + "'; options start with --");
    auto it = opts_.find(o.name);
    if (it == opts_.end()) throw Error("--" + o.name, "unknown option for 'holocl " + verb_ + "' (see --help)");
    if (it->second.is_flag) {
      detail::check_flag(o);
      flags_set_.insert(o.name);
      continue;
    }
    if (!detail::take_value(argc, argv, i, o)) throw Error("--" + o.name, "expects a value");
    if (values_.count(o.name)) throw Error("--" + o.name, "given more than once");
    values_[o.name] = o.value;
    if (it->second.several)
      while (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) more_[o.name].push_back(argv[++i]);
  }
  for (const auto& [n, o] : opts_)
    if (o.is_required && !values_.count(n)) throw Error("--" + n, "is required for 'holocl " + verb_ + "'");
  return true;
}

Args& Args::several(const std::string& name) {
  opts_.at(name).several = true;
  return *this;
}

std::vector<std::string> Args::all(const std::string& name) const {
  std::vector<std::string> out;
  if (auto it = values_.find(name); it != values_.end()) out.push_back(it->second);
  if (auto it = more_.find(name); it != more_.end()) out.insert(out.end(), it->second.begin(), it->second.end());
  return out;
}

bool Args::has(const std::string& name) const {
  return values_.count(name) || (opts_.count(name) && !opts_.at(name).fallback.empty());
}

const std::string& Args::get(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  auto o = opts_.find(name);
  if (o == opts_.end()) throw Error("--" + name, "internal: option not declared");
  return o->second.fallback;
}

long long Args::get_int(const std::string& name, long long min, long long max) const {
  const std::string& v = get(name);
  std::size_t pos = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &pos);
  } catch (...) {
    pos = 0;
  }
  if (v.empty() || pos != v.size()) throw Error("--" + name, "expected an integer, got '" + v + "'");
  if (x < min || x > max)
    throw Error("--" + name,
                "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + v);
  return x;
}

double Args::get_double(const std::string& name, double min, double max) const {
  const std::string& v = get(name);
  std::size_t pos = 0;
  double x = 0;
  try {
    x = std::stod(v, &pos);
  } catch (...) {
    pos = 0;
  }
  if (v.empty() || pos != v.size() || !std::isfinite(x))
    throw Error("--" + name, "expected a finite number, got '" + v + "'");
  if (x < min || x > max) {
    // %g, not std::to_string: a bound of 1e-12 must not read "0.000000".
    std::ostringstream s;
    s << "expected a number in [" << min << ", " << max << "], got " << v;
    throw Error("--" + name, s.str());
  }
  return x;
}

void check_output_file(const std::string& path, const std::string& what) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (path.empty()) throw Error(what, "expected a file name, got an empty string");
  if (!fs::is_directory(dir, ec))
    throw Error(what, "the folder '" + dir.string() + "' of '" + path + "' does not exist");
  const fs::file_status st = fs::status(p, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) throw Error(what, "'" + path + "' exists and is not a regular file");
}

}  // namespace holocl::cli

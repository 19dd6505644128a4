#include "holocl/scenes.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <numeric>
#include <sstream>

#include "holocl/error.hpp"
#include "holocl/rng.hpp"
#include "holocl/detail/host_fft.hpp"
#include "runtime/parallel.hpp"
#include "runtime/format.hpp"

namespace holocl {

namespace {

constexpr double kPi = 3.14159265358979323846;

// A layer's stream: the library's generator (holocl/rng.hpp) from the scene seed mixed with the stream number, so
// layers can be generated in parallel; its normal deviate is one Box–Muller draw with no cached spare.
struct SceneRng : Rng {
  SceneRng(std::uint64_t seed, std::uint64_t stream)
      : Rng(seed * 0xD1B54A32D192ED03ull + stream * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
};

struct Rgb {
  double r, g, b;
};

Rgb hsv(double h, double s, double v) {
  h = h - std::floor(h);
  const double c = v * s, hp = h * 6, x = c * (1 - std::fabs(std::fmod(hp, 2.0) - 1)), m = v - c;
  Rgb o{0, 0, 0};
  if (hp < 1)
    o = {c, x, 0};
  else if (hp < 2)
    o = {x, c, 0};
  else if (hp < 3)
    o = {0, c, x};
  else if (hp < 4)
    o = {0, x, c};
  else if (hp < 5)
    o = {x, 0, c};
  else
    o = {c, 0, x};
  return {o.r + m, o.g + m, o.b + m};
}

// A palette: hues around a base hue, moderate saturation, values spread over most of the range.
struct Palette {
  double hue = 0, hue_spread = 0.15, sat_lo = 0.1, sat_hi = 0.55, val_lo = 0.12, val_hi = 0.9;
  Rgb draw(SceneRng& rng) const {
    return hsv(hue + hue_spread * (rng.uniform() - 0.5) * 2, rng.uniform(sat_lo, sat_hi), rng.uniform(val_lo, val_hi));
  }
};

// The layer under construction: an RGB texture and a coverage over its box. Pixel (r, c) of the box is frame pixel
// (row0 + r − margin, col0 + c − margin); shapes and patterns are written in frame coordinates.
struct Canvas {
  long row0 = 0, col0 = 0, margin = 0;
  std::size_t rows = 0, cols = 0;
  std::vector<float> rgb, alpha;
  std::size_t n() const { return rows * cols; }
  float* ch(std::size_t c) { return rgb.data() + c * n(); }
  double fx(std::size_t c) const { return double(col0 + long(c) - margin); }
  double fy(std::size_t r) const { return double(row0 + long(r) - margin); }
};

// The box around frame rectangle [x0, x1] × [y0, y1], two pixels wider (the transparent ring), cut to the grid.
Canvas make_canvas(const Scene& s, double x0, double y0, double x1, double y1) {
  const long m = long(s.margin);
  const long gr = long(s.grid_rows()), gc = long(s.grid_cols());
  const long r0 = std::clamp(long(std::floor(y0)) - 2 + m, 0L, gr - 1),
             r1 = std::clamp(long(std::ceil(y1)) + 2 + m, 0L, gr - 1);
  const long c0 = std::clamp(long(std::floor(x0)) - 2 + m, 0L, gc - 1),
             c1 = std::clamp(long(std::ceil(x1)) + 2 + m, 0L, gc - 1);
  Canvas cv;
  cv.row0 = r0;
  cv.col0 = c0;
  cv.margin = m;
  cv.rows = std::size_t(r1 - r0 + 1);
  cv.cols = std::size_t(c1 - c0 + 1);
  cv.rgb.assign(3 * cv.n(), 0.0f);
  cv.alpha.assign(cv.n(), 0.0f);
  return cv;
}

Canvas full_canvas(const Scene& s) {
  Canvas cv;
  cv.margin = long(s.margin);
  cv.rows = s.grid_rows();
  cv.cols = s.grid_cols();
  cv.rgb.assign(3 * cv.n(), 0.0f);
  cv.alpha.assign(cv.n(), 1.0f);
  return cv;
}

// Smallest 2-3-5-7-smooth length ≥ n: FFTW is fastest there, and the noise is cropped from it.
std::size_t smooth_length(std::size_t n) {
  for (std::size_t m = std::max<std::size_t>(n, 1);; ++m) {
    std::size_t k = m;
    for (std::size_t p : {2, 3, 5, 7})
      while (k % p == 0) k /= p;
    if (k == 1) return m;
  }
}

// Gaussian noise with a 1/f amplitude spectrum (the average spectrum of natural images), zero mean, unit std.
std::vector<float> pink_noise(std::size_t rows, std::size_t cols, SceneRng& rng) {
  const std::size_t R = smooth_length(rows), C = smooth_length(cols);
  std::vector<std::complex<double>> spec(R * C);
  const double fmin = 1.0 / double(std::max(R, C));
  for (std::size_t k = 0; k < R; ++k) {
    const double fy = double(k < (R + 1) / 2 ? long(k) : long(k) - long(R)) / double(R);
    for (std::size_t l = 0; l < C; ++l) {
      const double fx = double(l < (C + 1) / 2 ? long(l) : long(l) - long(C)) / double(C);
      const double f = std::sqrt(fx * fx + fy * fy);
      const double a = (k == 0 && l == 0) ? 0.0 : 1.0 / std::max(f, fmin);
      const double re = rng.normal(), im = rng.normal();
      spec[k * C + l] = {a * re, a * im};
    }
  }
  host::fft2d(spec, R, C, 1, FftDirection::inverse);
  std::vector<float> out(rows * cols);
  double mean = 0, sq = 0;
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) {
      const double v = spec[r * C + c].real();
      out[r * cols + c] = float(v);
      mean += v;
      sq += v * v;
    }
  mean /= double(out.size());
  const double sd = std::sqrt(std::max(1e-300, sq / double(out.size()) - mean * mean));
  for (auto& v : out) v = float((v - mean) / sd);
  return out;
}

// Every pixel of the canvas in one colour.
void fill(Canvas& cv, const Rgb& c) {
  for (std::size_t i = 0; i < cv.n(); ++i) cv.ch(0)[i] = float(c.r), cv.ch(1)[i] = float(c.g), cv.ch(2)[i] = float(c.b);
}

// Dead leaves: opaque disks with radii ∝ r^−3 on [rmin, rmax] painted back to front — a scale-invariant occlusion
// model whose images have edges at every scale and a ~1/f spectrum. Edges are antialiased over one pixel.
void paint_leaves(Canvas& cv, SceneRng& rng, const Palette& pal, double rmin, double rmax) {
  const double ext = rmax;
  const double area = (double(cv.rows) + 2 * ext) * (double(cv.cols) + 2 * ext);
  const double a2 = 1 / (rmin * rmin), b2 = 1 / (rmax * rmax);
  const double mean_area = kPi * std::log(rmax / rmin) / (0.5 * (a2 - b2));
  const std::size_t count = std::size_t(4.0 * area / mean_area) + 1;
  const Rgb base = pal.draw(rng);
  fill(cv, base);
  float* R = cv.ch(0);
  float* G = cv.ch(1);
  float* B = cv.ch(2);
  for (std::size_t k = 0; k < count; ++k) {
    const double rad = 1 / std::sqrt(a2 - rng.uniform() * (a2 - b2));
    const double cx = rng.uniform(-ext, double(cv.cols) + ext), cy = rng.uniform(-ext, double(cv.rows) + ext);
    const Rgb col = pal.draw(rng);
    const double reach = rad + 0.5;
    const long y0 = std::max(0L, long(std::ceil(cy - reach))),
               y1 = std::min(long(cv.rows) - 1, long(std::floor(cy + reach)));
    for (long y = y0; y <= y1; ++y) {
      const double dy = double(y) - cy;
      const double half = std::sqrt(std::max(0.0, reach * reach - dy * dy));
      const long x0 = std::max(0L, long(std::ceil(cx - half))),
                 x1 = std::min(long(cv.cols) - 1, long(std::floor(cx + half)));
      for (long x = x0; x <= x1; ++x) {
        const double dx = double(x) - cx;
        const float a = float(std::clamp(reach - std::sqrt(dx * dx + dy * dy), 0.0, 1.0));
        const std::size_t i = std::size_t(y) * cv.cols + std::size_t(x);
        R[i] += a * (float(col.r) - R[i]);
        G[i] += a * (float(col.g) - G[i]);
        B[i] += a * (float(col.b) - B[i]);
      }
    }
  }
}

// Multiplicative 1/f shading exp(strength·n): texture inside every leaf, detail down to the pixel.
void shade(Canvas& cv, SceneRng& rng, double strength) {
  const auto n = pink_noise(cv.rows, cv.cols, rng);
  for (std::size_t c = 0; c < 3; ++c) {
    float* p = cv.ch(c);
    for (std::size_t i = 0; i < cv.n(); ++i) p[i] *= float(std::exp(strength * double(n[i])));
  }
}

// Area-averaged (4×4 supersampled) pattern value in [0, 1] at frame pixel (x, y).
template <class F>
double supersample(F f, double x, double y) {
  double s = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) s += f(x + (a + 0.5) / 4 - 0.5, y + (b + 0.5) / 4 - 0.5);
  return s / 16;
}

// Blends colour `ink` into the texture, weighted by the pattern's area coverage (patterns take frame coordinates).
template <class P>
void paint_pattern(Canvas& cv, P pattern, Rgb ink, double strength = 1.0) {
  for (std::size_t r = 0; r < cv.rows; ++r)
    for (std::size_t c = 0; c < cv.cols; ++c) {
      const std::size_t i = r * cv.cols + c;
      if (cv.alpha[i] <= 0) continue;
      const float a = float(strength * supersample(pattern, cv.fx(c), cv.fy(r)));
      cv.ch(0)[i] += a * (float(ink.r) - cv.ch(0)[i]);
      cv.ch(1)[i] += a * (float(ink.g) - cv.ch(1)[i]);
      cv.ch(2)[i] += a * (float(ink.b) - cv.ch(2)[i]);
    }
}

// Coverage of a shape given by its signed distance (pixels, negative inside): a one-pixel antialiased edge.
template <class Sdf>
void set_shape(Canvas& cv, Sdf sdf) {
  for (std::size_t r = 0; r < cv.rows; ++r)
    for (std::size_t c = 0; c < cv.cols; ++c)
      cv.alpha[r * cv.cols + c] = float(std::clamp(0.5 - sdf(cv.fx(c), cv.fy(r)), 0.0, 1.0));
}

auto rounded_rect(double cx, double cy, double hx, double hy, double radius) {
  return [=](double x, double y) {
    const double qx = std::fabs(x - cx) - (hx - radius), qy = std::fabs(y - cy) - (hy - radius);
    const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0);
    return std::sqrt(ox * ox + oy * oy) + std::min(std::max(qx, qy), 0.0) - radius;
  };
}

auto disk(double cx, double cy, double radius) {
  return [=](double x, double y) { return std::hypot(x - cx, y - cy) - radius; };
}

// Siemens star with `spokes` dark sectors; sub-pixel spokes near the centre fade to their mean instead of aliasing.
auto siemens_star(double cx, double cy, int spokes) {
  return [=](double x, double y) {
    const double dx = x - cx, dy = y - cy, rho = std::hypot(dx, dy);
    const double th = std::atan2(dy, dx);
    const double sharp = std::clamp(0.5 + std::sin(spokes * th) * rho / spokes, 0.0, 1.0);
    const double fade = std::clamp(rho * kPi / spokes - 1.0, 0.0, 1.0);
    return fade * sharp + (1 - fade) * 0.5;
  };
}

// Groups of bars whose period steps through 2 … 16 pixels along `along_x` (vertical bars) or y.
auto bar_groups(double x0, double y0, double length, bool along_x) {
  // Bars run across the other axis, so the pattern depends on one coordinate only.
  return [=](double x, double y) {
    const double t = along_x ? x - x0 : y - y0;
    if (t < 0 || t >= length) return 0.0;
    static const double periods[] = {2, 3, 4, 6, 8, 12, 16};
    const int k = std::min(6, int(t / length * 7));
    const double p = periods[k];
    return std::fmod(std::fabs(t), p) < 0.5 * p ? 1.0 : 0.0;
  };
}

auto checker(double period) {
  return [=](double x, double y) {
    const long a = long(std::floor(x / period)), b = long(std::floor(y / period));
    return ((a + b) & 1) ? 1.0 : 0.0;
  };
}

// Scales the texture so its coverage-weighted mean is `target` (natural-image-like exposure), then clips to 1.
void expose(Canvas& cv, double target) {
  double s = 0, w = 0;
  for (std::size_t i = 0; i < cv.n(); ++i) {
    s += double(cv.alpha[i]) * (cv.ch(0)[i] + cv.ch(1)[i] + cv.ch(2)[i]) / 3;
    w += cv.alpha[i];
  }
  const double gain = (w > 0 && s > 0) ? target * w / s : 1.0;
  for (auto& v : cv.rgb) v = float(std::clamp(double(v) * gain, 0.0, 1.0));
}

SceneLayer finish(Canvas&& cv, std::string name, double z, std::size_t channels) {
  SceneLayer L;
  L.name = std::move(name);
  L.z_mm = z;
  L.row0 = std::size_t(cv.row0);
  L.col0 = std::size_t(cv.col0);
  L.rows = cv.rows;
  L.cols = cv.cols;
  L.color.resize(channels * cv.n());
  for (std::size_t i = 0; i < cv.n(); ++i) {
    const float a = cv.alpha[i];
    if (channels == 3) {
      for (std::size_t c = 0; c < 3; ++c) L.color[c * cv.n() + i] = a * cv.ch(c)[i];
    } else {
      L.color[i] = a * (cv.ch(0)[i] + cv.ch(1)[i] + cv.ch(2)[i]) / 3.0f;
    }
  }
  L.alpha = std::move(cv.alpha);
  return L;
}

std::string num(double v) { return detail::format_number(v, 6); }

// A layer to generate: depth (known before the textures, for the margin) and a generator given its own stream.
struct Plan {
  std::string name;
  double z;
  std::function<Canvas(SceneRng&)> make;
};

// What a scene's planner draws on: the scene being built (its size), the layout stream and the shared sizes.
struct Layout {
  const Scene& s;
  const SceneOptions& o;
  SceneRng& rng;
  double W, H, M, rmin, rmax;
  double jitter(double a) { return rng.uniform(-a, a); }
  double hue() { return rng.uniform(); }
  // Full-frame textured ground.
  Plan ground(double z, Palette pal, double shading, double checker_period, double checker_strength) const {
    const Scene& sc = s;
    const double lo = rmin, hi = rmax;
    return Plan{"ground", z, [&sc, pal, shading, checker_period, checker_strength, lo, hi](SceneRng& r) {
                  Canvas cv = full_canvas(sc);
                  paint_leaves(cv, r, pal, lo, hi);
                  shade(cv, r, shading);
                  if (checker_strength > 0)
                    paint_pattern(cv, checker(checker_period), {0.05, 0.05, 0.05}, checker_strength);
                  expose(cv, 0.4);
                  return cv;
                }};
  }
};

// A disk of `light` at (cx, cy) with a Siemens star of `spokes` spokes in `dark` on it, shaded by `shading` and
// exposed to `exposure`.
std::function<Canvas(SceneRng&)> star_disk(const Scene& s, double cx, double cy, double rad, Rgb light, Rgb dark,
                                           int spokes, double shading, double exposure) {
  return [&s, cx, cy, rad, light, dark, spokes, shading, exposure](SceneRng& r) {
    Canvas cv = make_canvas(s, cx - rad, cy - rad, cx + rad, cy + rad);
    set_shape(cv, disk(cx, cy, rad));
    fill(cv, light);
    paint_pattern(cv, siemens_star(cx, cy, spokes), dark);
    shade(cv, r, shading);
    expose(cv, exposure);
    return cv;
  };
}

void plan_layers(Layout& L, std::vector<Plan>& plans) {
  const Scene& s = L.s;
  const double W = L.W, H = L.H, M = L.M, rmin = L.rmin;
  plans.push_back(L.ground(0.0, Palette{L.hue()}, 0.35, 0, 0));
  {  // a card at ~6 mm, left of centre
    const double cx = (0.34 + L.jitter(0.03)) * W, cy = (0.47 + L.jitter(0.03)) * H, hx = 0.22 * W, hy = 0.30 * H;
    const double rr = 0.05 * M;
    const Palette pal{L.hue(), 0.2, 0.2, 0.6, 0.15, 0.9};
    plans.push_back({"card", 6 + L.jitter(0.5), [&s, cx, cy, hx, hy, rr, pal, rmin, M](SceneRng& r) {
                       Canvas cv = make_canvas(s, cx - hx, cy - hy, cx + hx, cy + hy);
                       set_shape(cv, rounded_rect(cx, cy, hx, hy, rr));
                       paint_leaves(cv, r, pal, rmin, std::max(4.0, 0.08 * M));
                       shade(cv, r, 0.3);
                       expose(cv, 0.42);
                       return cv;
                     }});
  }
  {  // a disk with a Siemens star at ~12 mm, overlapping the card
    const double cx = (0.58 + L.jitter(0.03)) * W, cy = (0.55 + L.jitter(0.03)) * H, rad = 0.26 * H;
    const Rgb light = hsv(L.hue(), 0.15, 0.9), dark = hsv(L.hue(), 0.5, 0.12);
    plans.push_back({"star", 12 + L.jitter(0.5), star_disk(s, cx, cy, rad, light, dark, 48, 0.15, 0.42)});
  }
  {  // a tall bar with bar groups at ~18 mm, overlapping the star
    const double cx = (0.75 + L.jitter(0.02)) * W, cy = (0.5 + L.jitter(0.03)) * H, hx = 0.055 * W, hy = 0.4 * H;
    const Rgb paper = hsv(L.hue(), 0.1, 0.85), ink = hsv(L.hue(), 0.6, 0.1);
    plans.push_back({"bars", 18 + L.jitter(0.5), [&s, cx, cy, hx, hy, paper, ink, M](SceneRng& r) {
                       Canvas cv = make_canvas(s, cx - hx, cy - hy, cx + hx, cy + hy);
                       set_shape(cv, rounded_rect(cx, cy, hx, hy, 0.02 * M));
                       fill(cv, paper);
                       paint_pattern(cv, bar_groups(cx - hx, cy - 0.9 * hy, 1.8 * hy, false), ink);
                       shade(cv, r, 0.2);
                       expose(cv, 0.42);
                       return cv;
                     }});
  }
}

void plan_cards(Layout& L, std::vector<Plan>& plans) {
  const Scene& s = L.s;
  const double W = L.W, H = L.H, M = L.M, rmin = L.rmin;
  plans.push_back(L.ground(0.0, Palette{L.hue(), 0.3}, 0.35, 0, 0));
  std::vector<double> zs(10);
  for (auto& z : zs) z = L.rng.uniform(2, 20);
  std::sort(zs.begin(), zs.end());
  for (std::size_t k = 0; k < zs.size(); ++k) {
    const double cx = L.rng.uniform(0.08, 0.92) * W, cy = L.rng.uniform(0.08, 0.92) * H;
    const double hx = L.rng.uniform(0.06, 0.16) * W, hy = L.rng.uniform(0.08, 0.22) * H;
    const double rr = L.rng.uniform(0.01, 0.04) * M;
    const Palette pal{L.hue(), 0.2, 0.15, 0.6, 0.12, 0.9};
    const double period = (k % 3 == 2) ? std::round(L.rng.uniform(4, 16)) : 0;
    plans.push_back({"card" + std::to_string(k), zs[k], [&s, cx, cy, hx, hy, rr, pal, period, rmin, M](SceneRng& r) {
                       Canvas cv = make_canvas(s, cx - hx, cy - hy, cx + hx, cy + hy);
                       set_shape(cv, rounded_rect(cx, cy, hx, hy, std::min({rr, hx, hy})));
                       paint_leaves(cv, r, pal, rmin, std::max(4.0, 0.06 * M));
                       shade(cv, r, 0.3);
                       if (period > 0) paint_pattern(cv, checker(period), {0.9, 0.9, 0.9}, 0.5);
                       expose(cv, 0.42);
                       return cv;
                     }});
  }
}

void plan_targets(Layout& L, std::vector<Plan>& plans) {
  const Scene& s = L.s;
  const double W = L.W, H = L.H, M = L.M;
  plans.push_back(
      L.ground(0.0, Palette{L.hue(), 0.1, 0.0, 0.25, 0.3, 0.8}, 0.25, std::max(4.0, std::round(M / 45)), 0.5));
  for (int k = 0; k < 5; ++k) {  // Siemens stars at 4 … 20 mm
    const double cx = (0.12 + 0.19 * k) * W, cy = 0.3 * H, rad = 0.12 * H;
    const Rgb light = hsv(L.hue(), 0.1, 0.92), dark = hsv(L.hue(), 0.4, 0.08);
    plans.push_back({"star" + std::to_string(k), 4.0 * (k + 1), star_disk(s, cx, cy, rad, light, dark, 36, 0.1, 0.45)});
  }
  const double zb[] = {2, 7, 13, 19};
  for (int k = 0; k < 4; ++k) {  // bar groups, vertical over horizontal, at 2 … 19 mm
    const double cx = (0.17 + 0.22 * k) * W, cy = 0.73 * H, hx = 0.09 * W, hy = 0.16 * H;
    const Rgb paper = hsv(L.hue(), 0.1, 0.88), ink = hsv(L.hue(), 0.5, 0.08);
    plans.push_back({"bars" + std::to_string(k), zb[k], [&s, cx, cy, hx, hy, paper, ink, M](SceneRng& r) {
                       Canvas cv = make_canvas(s, cx - hx, cy - hy, cx + hx, cy + hy);
                       set_shape(cv, rounded_rect(cx, cy, hx, hy, 0.015 * M));
                       fill(cv, paper);
                       auto top = bar_groups(cx - 0.9 * hx, 0, 1.8 * hx, true);
                       auto left = bar_groups(0, cy, 0.85 * hy, false);
                       paint_pattern(
                           cv,
                           [=](double x, double y) {
                             if (y < cy - 0.85 * hy || y > cy + 0.85 * hy) return 0.0;
                             return y < cy - 0.05 * hy ? top(x, y)
                                                       : (x < cx - 0.05 * hx && x > cx - 0.9 * hx ? left(x, y) : 0.0);
                           },
                           ink);
                       shade(cv, r, 0.1);
                       expose(cv, 0.45);
                       return cv;
                     }});
  }
}

void plan_plane(Layout& L, std::vector<Plan>& plans) {
  plans.push_back(L.ground(L.o.plane_z_mm, Palette{L.hue()}, 0.35, 0, 0));
  plans.back().name = "plane";
}

// The catalogue of built-in scenes: each name and the planner that lays out its layers (builtin_scenes() lists it).
struct CatalogueEntry {
  const char* name;
  void (*plan)(Layout&, std::vector<Plan>&);
};
const CatalogueEntry kCatalogue[] = {
    {"layers", plan_layers}, {"cards", plan_cards}, {"targets", plan_targets}, {"plane", plan_plane}};

}  // namespace

std::vector<std::string> builtin_scenes() {
  std::vector<std::string> names;
  for (const CatalogueEntry& e : kCatalogue) names.push_back(e.name);
  return names;
}

std::size_t Scene::margin_needed(const LightFieldGeometry& g) const {
  double zmax = 0;
  for (const auto& L : layers) zmax = std::max(zmax, std::fabs(L.z_mm));
  const double reach = 0.5 * double(std::max(g.view_rows, g.view_cols) - 1) * g.baseline_mm;
  return std::size_t(std::ceil(std::fabs(g.disparity_px(reach, zmax)))) + 2;
}

void Scene::validate() const {
  const std::string where = "scene '" + name + "'";
  if (rows == 0 || cols == 0) throw Error(where, "has an empty frame");
  if (!(channels == std::vector<std::string>{"R", "G", "B"} || channels.size() == 1))
    throw Error(where, "expected channels R, G, B or a single channel");
  if (layers.empty()) throw Error(where, "has no layers");
  for (const auto& L : layers) {
    const std::string lw = where + " layer '" + L.name + "'";
    if (!std::isfinite(L.z_mm)) throw Error(lw, "depth must be finite");
    if (L.rows == 0 || L.cols == 0 || L.row0 + L.rows > grid_rows() || L.col0 + L.cols > grid_cols())
      throw Error(lw,
                  "box lies outside the " + std::to_string(grid_rows()) + "×" + std::to_string(grid_cols()) + " grid");
    if (L.alpha.size() != L.rows * L.cols || L.color.size() != channels.size() * L.rows * L.cols)
      throw Error(lw, "storage does not match its box and the scene's channels");
    for (std::size_t i = 0; i < L.alpha.size(); ++i) {
      const float a = L.alpha[i];
      if (!(a >= 0 && a <= 1)) throw Error(lw, "coverage outside [0, 1] at box pixel " + std::to_string(i));
      for (std::size_t c = 0; c < channels.size(); ++c) {
        const float v = L.color[c * L.alpha.size() + i];
        if (!(v >= 0 && v <= a * (1 + 1e-6f) + 1e-7f))
          throw Error(lw, "premultiplied colour outside [0, coverage] at box pixel " + std::to_string(i));
      }
    }
    // Bilinear taps straddling a box edge inside the grid read one transparent pixel, never garbage.
    auto ring_clear = [&](bool on, std::size_t r0, std::size_t r1, std::size_t c0, std::size_t c1) {
      if (!on) return;
      for (std::size_t r = r0; r <= r1; ++r)
        for (std::size_t c = c0; c <= c1; ++c)
          if (L.alpha[r * L.cols + c] != 0)
            throw Error(lw, "its box edge inside the grid must be a transparent 1-pixel ring");
    };
    ring_clear(L.row0 > 0, 0, 0, 0, L.cols - 1);
    ring_clear(L.row0 + L.rows < grid_rows(), L.rows - 1, L.rows - 1, 0, L.cols - 1);
    ring_clear(L.col0 > 0, 0, L.rows - 1, 0, 0);
    ring_clear(L.col0 + L.cols < grid_cols(), 0, L.rows - 1, L.cols - 1, L.cols - 1);
  }
}

Scene make_scene(const std::string& name, const SceneOptions& o, const LightFieldGeometry& geometry) {
  const CatalogueEntry* entry = nullptr;
  for (const CatalogueEntry& e : kCatalogue)
    if (name == e.name) entry = &e;
  if (!entry) {
    std::string list;
    for (const auto& n : builtin_scenes()) list += (list.empty() ? "" : ", ") + n;
    throw Error("scene", "unknown built-in scene '" + name + "'; expected one of " + list);
  }
  if (o.rows < 16 || o.cols < 16 || o.rows > 16384 || o.cols > 16384)
    throw Error("scene size",
                "expected 16 to 16384 pixels per axis, got " + std::to_string(o.rows) + "×" + std::to_string(o.cols));
  if (o.channels != 1 && o.channels != 3)
    throw Error("scene channels", "expected 1 (grey) or 3 (R, G, B), got " + std::to_string(o.channels));
  if (!std::isfinite(o.plane_z_mm) || std::fabs(o.plane_z_mm) > 50)
    throw Error("plane depth", "expected a depth within ±50 mm, got " + num(o.plane_z_mm));
  geometry.validate("scene geometry");

  Scene s;
  s.name = name;
  s.rows = o.rows;
  s.cols = o.cols;
  s.channels = o.channels == 3 ? std::vector<std::string>{"R", "G", "B"} : std::vector<std::string>{"Y"};
  const double W = double(o.cols), H = double(o.rows), M = std::min(W, H);
  SceneRng rng(o.seed, 0);  // scene layout; each layer's texture has its own stream
  Layout layout{s, o, rng, W, H, M, 1.5, std::max(4.0, 0.2 * M)};
  std::vector<Plan> plans;
  entry->plan(layout, plans);

  {  // the margin every view needs, from the planned depths
    Scene probe;
    for (const auto& p : plans) probe.layers.push_back(SceneLayer{p.name, p.z, 0, 0, 0, 0, {}, {}});
    s.margin = probe.margin_needed(geometry);
  }
  const double grid_bytes = double(s.grid_rows()) * double(s.grid_cols()) * 16.0;
  if (grid_bytes > 4e9)
    throw Error("scene", "a " + std::to_string(s.grid_rows()) + "×" + std::to_string(s.grid_cols()) +
                             " texture grid is too large; reduce the size, views or depth");
  s.layers.resize(plans.size());
  detail::parallel_for(plans.size(), [&](std::size_t k) {
    SceneRng r(o.seed, k + 1);
    s.layers[k] = finish(plans[k].make(r), plans[k].name, plans[k].z, o.channels);
  });
  s.validate();
  return s;
}

LightField render_scene(const Scene& s, const LightFieldGeometry& g) {
  s.validate();
  g.validate("scene geometry");
  if (s.margin < s.margin_needed(g))
    throw Error("scene '" + s.name + "'", "its margin of " + std::to_string(s.margin) + " pixels is smaller than the " +
                                              std::to_string(s.margin_needed(g)) + " the views' parallax needs");
  LightField lf(g, s.rows, s.cols, s.channels);
  std::vector<std::size_t> order(s.layers.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return s.layers[a].z_mm < s.layers[b].z_mm; });
  const std::size_t nc = s.channels.size(), W = s.cols, block = 16;
  const std::size_t blocks = (s.rows + block - 1) / block;
  detail::parallel_for(g.views() * blocks, [&](std::size_t item) {
    const std::size_t v = item / blocks, b = item % blocks;
    const std::size_t vi = v / g.view_cols, vj = v % g.view_cols;
    // Per layer: box-relative position of frame pixel (0, 0) in this view, split into integer and fraction.
    struct Sampler {
      long ix, iy;
      float tx, ty;
    };
    std::vector<Sampler> sm(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      const SceneLayer& L = s.layers[order[k]];
      const double gx = double(s.margin) + g.disparity_px(g.view_x_mm(vj), L.z_mm) - double(L.col0);
      const double gy = double(s.margin) + g.disparity_px(g.view_y_mm(vi), L.z_mm) - double(L.row0);
      const double fx = std::floor(gx), fy = std::floor(gy);
      sm[k] = {long(fx), long(fy), float(gx - fx), float(gy - fy)};
    }
    std::vector<float> acc(nc * W), a(W);
    for (std::size_t y = b * block; y < std::min(s.rows, (b + 1) * block); ++y) {
      std::fill(acc.begin(), acc.end(), 0.0f);
      for (std::size_t k = 0; k < order.size(); ++k) {
        const SceneLayer& L = s.layers[order[k]];
        const long by = long(y) + sm[k].iy;
        // Rows outside the box (or on its transparent ring's outer side) contribute nothing.
        if (by < 0 || by + 1 >= long(L.rows)) continue;
        const long lo = std::max(0L, -sm[k].ix), hi = std::min(long(W) - 1, long(L.cols) - 2 - sm[k].ix);
        if (lo > hi) continue;
        const float tx = sm[k].tx, ty = sm[k].ty;
        const float w00 = (1 - tx) * (1 - ty), w01 = tx * (1 - ty), w10 = (1 - tx) * ty, w11 = tx * ty;
        const std::size_t n = L.rows * L.cols;
        // Taps of frame column x are box columns x + ix and x + ix + 1, both inside [0, cols) for x in [lo, hi].
        // __restrict: the rows never alias, and saying so lets the compiler vectorize these loops.
        const float* __restrict A0 = L.alpha.data() + std::size_t(by) * L.cols + std::size_t(lo + sm[k].ix);
        const float* __restrict A1 = A0 + L.cols;
        const std::size_t len = std::size_t(hi - lo + 1);
        float* __restrict al = a.data() + lo;
        for (std::size_t x = 0; x < len; ++x) al[x] = w00 * A0[x] + w01 * A0[x + 1] + w10 * A1[x] + w11 * A1[x + 1];
        for (std::size_t c = 0; c < nc; ++c) {
          const float* __restrict C0 = L.color.data() + c * n + std::size_t(by) * L.cols + std::size_t(lo + sm[k].ix);
          const float* __restrict C1 = C0 + L.cols;
          float* __restrict o = acc.data() + c * W + lo;
          for (std::size_t x = 0; x < len; ++x)
            o[x] = o[x] * (1 - al[x]) + (w00 * C0[x] + w01 * C0[x + 1] + w10 * C1[x] + w11 * C1[x + 1]);
        }
      }
      // Over-compositing values in [0, 1] stays in [0, 1]; only float rounding can step an ulp past 1.
      for (std::size_t c = 0; c < nc; ++c) {
        float* dst = lf.plane(vi, vj, c) + y * W;
        for (std::size_t x = 0; x < W; ++x) dst[x] = std::min(1.0f, std::max(0.0f, acc[c * W + x]));
      }
    }
  });
  return lf;
}

}  // namespace holocl

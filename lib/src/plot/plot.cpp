// The line-plot renderer and the tile-grid composer of png.hpp: a minimal RGB canvas with lines, rectangles and
// bitmap-font text. Everything is validated before the first pixel is drawn.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "plot/font.hpp"
#include "holocl/error.hpp"
#include "holocl/plot.hpp"

namespace holocl {

namespace {

using Rgb = std::array<std::uint8_t, 3>;

const Rgb white{255, 255, 255}, black{0, 0, 0}, grid_gray{225, 225, 225}, axis_gray{90, 90, 90};
// Left series take cool colours, right series warm ones, so the axis a curve belongs to is visible at a glance.
const Rgb left_palette[] = {{31, 119, 180}, {44, 160, 44}, {148, 103, 189}, {23, 190, 207}, {127, 127, 127}};
const Rgb right_palette[] = {{214, 39, 40}, {255, 127, 14}, {227, 119, 194}, {188, 189, 34}, {140, 86, 75}};

struct Canvas {
  int rows, cols;
  std::vector<std::uint8_t> px;
  // Drawing is clipped to this rectangle (inclusive-exclusive).
  int cx0 = 0, cy0 = 0, cx1, cy1;

  Canvas(int r, int c, Rgb bg) : rows(r), cols(c), px(std::size_t(r) * std::size_t(c) * 3), cx1(c), cy1(r) {
    for (std::size_t i = 0; i < px.size(); i += 3) std::copy(bg.begin(), bg.end(), px.begin() + std::ptrdiff_t(i));
  }
  void clip(int x0, int y0, int x1, int y1) {
    cx0 = std::max(0, x0), cy0 = std::max(0, y0), cx1 = std::min(cols, x1), cy1 = std::min(rows, y1);
  }
  void unclip() { cx0 = 0, cy0 = 0, cx1 = cols, cy1 = rows; }
  void set(int x, int y, Rgb c) {
    if (x < cx0 || y < cy0 || x >= cx1 || y >= cy1) return;
    std::uint8_t* p = px.data() + (std::size_t(y) * std::size_t(cols) + std::size_t(x)) * 3;
    p[0] = c[0], p[1] = c[1], p[2] = c[2];
  }
  void fill(int x0, int y0, int x1, int y1, Rgb c) {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) set(x, y, c);
  }
  void hline(int x0, int x1, int y, Rgb c) { fill(std::min(x0, x1), y, std::max(x0, x1) + 1, y + 1, c); }
  void vline(int x, int y0, int y1, Rgb c) { fill(x, std::min(y0, y1), x + 1, std::max(y0, y1) + 1, c); }
  // Bresenham with a square brush of `thick` pixels.
  void line(int x0, int y0, int x1, int y1, Rgb c, int thick) {
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    const int lo = -(thick - 1) / 2, hi = thick / 2;
    for (;;) {
      fill(x0 + lo, y0 + lo, x0 + hi + 1, y0 + hi + 1, c);
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) err += dy, x0 += sx;
      if (e2 <= dx) err += dx, y0 += sy;
    }
  }
  // Text with its top-left cell corner at (x, y); `up`: rotated 90° counter-clockwise, reading bottom to top,
  // with (x, y) the bottom-left corner of the rotated run.
  void text(int x, int y, const std::string& s, int scale, Rgb c, bool up = false) {
    text(x, y, font::decode_utf8(s), scale, c, up);
  }
  void text(int x, int y, const std::u32string& s, int scale, Rgb c, bool up = false) {
    int pen = 0;
    for (char32_t cp : s) {
      const font::Glyph* g = font::find(cp);
      const font::Glyph& glyph = g ? *g : font::missing();
      for (int r = 0; r < font::glyph_rows; ++r)
        for (int k = 0; k < font::glyph_cols; ++k) {
          if (!(glyph[std::size_t(r)] & (1u << (font::glyph_cols - 1 - k)))) continue;
          const int u = pen + k * scale, v = r * scale;
          if (up)
            fill(x + v, y - u - scale, x + v + scale, y - u, c);
          else
            fill(x + u, y + v, x + u + scale, y + v + scale, c);
        }
      pen += font::advance * scale;
    }
  }

  Raster raster() && {
    Raster r;
    r.rows = std::size_t(rows), r.cols = std::size_t(cols), r.channels = 3;
    r.pixels = std::move(px);
    return r;
  }
};

constexpr int text_scale = 2;
constexpr int text_h = font::glyph_rows * text_scale;  // including descenders
constexpr int cap_h = 7 * text_scale;

// --- axes ----------------------------------------------------------------------------------------------------

struct Tick {
  double value;
  std::string label;  // empty: minor tick
};

struct Axis {
  double lo, hi;
  bool log;
  std::vector<Tick> ticks;
  // Position in [0, 1] along the axis.
  double frac(double v) const {
    if (log) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    return (v - lo) / (hi - lo);
  }
};

std::string format_number(double v, double step) {
  if (v == 0 || std::fabs(v) < step * 1e-9) return "0";
  char buf[64];
  const double a = std::fabs(v);
  if (a >= 1e6 || a < 1e-4) {
    std::snprintf(buf, sizeof buf, "%.3g", v);
    // "1e-05" → "1e-5": shorter labels, same value.
    std::string s(buf);
    auto e = s.find('e');
    if (e != std::string::npos) {
      std::string mant = s.substr(0, e), ex = s.substr(e + 1);
      const bool neg = !ex.empty() && ex[0] == '-';
      if (!ex.empty() && (ex[0] == '-' || ex[0] == '+')) ex = ex.substr(1);
      while (ex.size() > 1 && ex[0] == '0') ex = ex.substr(1);
      s = mant + "e" + (neg ? "-" : "") + ex;
    }
    return s;
  }
  const int decimals = std::max(0, int(std::ceil(-std::log10(step) - 1e-9)));
  std::snprintf(buf, sizeof buf, "%.*f", std::min(decimals, 10), v);
  return buf;
}

double nice_step(double range, int target) {
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
}

// `expand`: widen the range to whole tick steps (y axes); otherwise keep the data range (x axis).
Axis linear_axis(double lo, double hi, bool expand) {
  if (!(hi > lo)) {
    const double span = lo != 0 ? std::fabs(lo) * 0.1 : 1.0;
    lo -= span, hi += span;
  }
  double step = nice_step(hi - lo, 5);
  if (expand) {
    lo = std::floor(lo / step + 1e-9) * step;
    hi = std::ceil(hi / step - 1e-9) * step;
  }
  Axis a{lo, hi, false, {}};
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int i = 0;; ++i) {
    const double v = first + i * step;
    if (v > hi + step * 1e-9 || i > 100) break;
    a.ticks.push_back({v, format_number(v, step)});
  }
  return a;
}

Axis log_axis(double lo, double hi) {
  int e0 = int(std::floor(std::log10(lo) + 1e-12)), e1 = int(std::ceil(std::log10(hi) - 1e-12));
  if (e1 <= e0) e1 = e0 + 1;
  Axis a{std::pow(10.0, e0), std::pow(10.0, e1), true, {}};
  const int every = std::max(1, (e1 - e0 + 7) / 8);  // at most ~8 labelled decades
  for (int e = e0; e <= e1; ++e) {
    const double v = std::pow(10.0, e);
    std::string label;
    if ((e - e0) % every == 0) {
      if (e >= -3 && e <= 4) {
        label = format_number(v, std::pow(10.0, std::min(e, 0)));
      } else {
        label = "1e" + std::to_string(e);
      }
    }
    a.ticks.push_back({v, label});
    if (e < e1 && e1 - e0 <= 6)
      for (int m = 2; m <= 9; ++m) a.ticks.push_back({m * v, ""});
  }
  return a;
}

struct Range {
  double lo = INFINITY, hi = -INFINITY;
  void add(double v) { lo = std::min(lo, v), hi = std::max(hi, v); }
  bool empty() const { return lo > hi; }
};

void check_series(const std::vector<Series>& group, const char* side, bool log, const std::string& what, Range& x,
                  Range& y) {
  for (std::size_t s = 0; s < group.size(); ++s) {
    const Series& ser = group[s];
    const std::string name = std::string(side) + " series " + std::to_string(s) + " ('" + ser.name + "')";
    if (ser.x.size() != ser.y.size())
      throw Error(what, name + " has " + std::to_string(ser.x.size()) + " x values but " +
                            std::to_string(ser.y.size()) + " y values");
    for (std::size_t i = 0; i < ser.x.size(); ++i) {
      if (!std::isfinite(ser.x[i]) || !std::isfinite(ser.y[i])) {
        std::ostringstream o;
        o << name << ": point " << i << " (" << ser.x[i] << ", " << ser.y[i] << ") is not finite";
        throw Error(what, o.str());
      }
      if (log && ser.y[i] <= 0) {
        std::ostringstream o;
        o << name << ": point " << i << " has y = " << ser.y[i] << ", but the " << side << " axis is logarithmic";
        throw Error(what, o.str());
      }
      x.add(ser.x[i]);
      y.add(ser.y[i]);
    }
  }
}

int tick_label_width(const Axis& a) {
  int w = 0;
  for (const auto& t : a.ticks) w = std::max(w, font::text_width(t.label, text_scale));
  return w;
}

// The legend line at height y: a colour swatch and the name of every series, centred.
void draw_legend(Canvas& cv, const LinePlot& plot, bool have_left, int y, int W, int pad) {
  struct Entry {
    std::string name;
    Rgb colour;
  };
  std::vector<Entry> entries;
  for (std::size_t s = 0; s < plot.left.size(); ++s) entries.push_back({plot.left[s].name, left_palette[s % 5]});
  for (std::size_t s = 0; s < plot.right.size(); ++s)
    entries.push_back({plot.right[s].name + (have_left ? " (right)" : ""), right_palette[s % 5]});
  const int swatch = 24, gap = 24;
  int total = 0;
  for (const auto& e : entries) total += swatch + 6 + font::text_width(e.name, text_scale) + gap;
  int x = std::max(pad, (W - (total - gap)) / 2);
  for (const auto& e : entries) {
    cv.fill(x, y + cap_h / 2 - 1, x + swatch, y + cap_h / 2 + 2, e.colour);
    cv.text(x + swatch + 6, y, e.name, text_scale, black);
    x += swatch + 6 + font::text_width(e.name, text_scale) + gap;
  }
}
}  // namespace

namespace {
// Every check before drawing: the size, each series' values, something to plot. Fills the data ranges.
void check_line_plot(const LinePlot& plot, const std::string& what, Range& xr, Range& lr, Range& rr) {
  if (plot.width < 320 || plot.height < 200 || plot.width > 8192 || plot.height > 8192)
    throw Error(what, "plot size must be between 320×200 and 8192×8192 pixels, got " + std::to_string(plot.width) +
                          "×" + std::to_string(plot.height));
  check_series(plot.left, "left", plot.log_left, what, xr, lr);
  check_series(plot.right, "right", plot.log_right, what, xr, rr);
  if (xr.empty()) throw Error(what, "nothing to plot: every series is empty");
}
}  // namespace

Raster render_line_plot(const LinePlot& plot, const std::string& what) {
  Range xr, lr, rr;
  check_line_plot(plot, what, xr, lr, rr);

  const Axis xa = linear_axis(xr.lo, xr.hi, false);
  const bool have_left = !lr.empty(), have_right = !rr.empty();
  const Axis la = !have_left      ? linear_axis(0, 1, true)
                  : plot.log_left ? log_axis(lr.lo, lr.hi)
                                  : linear_axis(lr.lo, lr.hi, true);
  const Axis ra = rr.empty()       ? linear_axis(0, 1, true)
                  : plot.log_right ? log_axis(rr.lo, rr.hi)
                                   : linear_axis(rr.lo, rr.hi, true);

  const int W = int(plot.width), H = int(plot.height), pad = 10;
  const int title_h = plot.title.empty() ? 0 : text_h + pad;
  const int legend_h = text_h + pad;
  const int top = pad + title_h + legend_h + cap_h / 2;
  const int bottom = H - (pad + (plot.x_label.empty() ? 0 : text_h + pad) + text_h + 8);
  const int left = pad + (plot.left_label.empty() ? 0 : text_h + pad) + (have_left ? tick_label_width(la) : 0) + 10;
  const int right =
      have_right ? W - (pad + (plot.right_label.empty() ? 0 : text_h + pad) + tick_label_width(ra) + 10) : W - 3 * pad;
  if (right - left < 60 || bottom - top < 40)
    throw Error(what, "plot of " + std::to_string(W) + "×" + std::to_string(H) +
                          " pixels leaves no room for the axes and labels");

  Canvas cv(H, W, white);
  auto px = [&](double v) { return left + int(std::lround(xa.frac(v) * (right - left))); };
  auto py = [&](const Axis& a, double v) { return bottom - int(std::lround(a.frac(v) * (bottom - top))); };

  // Grid and ticks.
  for (const auto& t : xa.ticks) {
    const int x = px(t.value);
    cv.vline(x, top, bottom, grid_gray);
    cv.vline(x, bottom, bottom + 5, axis_gray);
    const int w = font::text_width(t.label, text_scale);
    cv.text(std::clamp(x - w / 2, 0, W - w), bottom + 8, t.label, text_scale, black);
  }
  // Horizontal grid lines follow the left axis, or the right one when only right series exist.
  const Axis& grid_axis = have_left ? la : ra;
  for (const auto& t : grid_axis.ticks)
    if (!t.label.empty()) cv.hline(left, right, py(grid_axis, t.value), grid_gray);
  if (have_left)
    for (const auto& t : la.ticks) {
      const int y = py(la, t.value);
      cv.hline(left - (t.label.empty() ? 3 : 5), left, y, axis_gray);
      if (!t.label.empty())
        cv.text(left - 8 - font::text_width(t.label, text_scale), y - cap_h / 2, t.label, text_scale, black);
    }
  if (have_right)
    for (const auto& t : ra.ticks) {
      const int y = py(ra, t.value);
      cv.hline(right, right + (t.label.empty() ? 3 : 5), y, axis_gray);
      if (!t.label.empty()) cv.text(right + 8, y - cap_h / 2, t.label, text_scale, black);
    }
  // Frame.
  cv.hline(left, right, top, axis_gray);
  cv.hline(left, right, bottom, axis_gray);
  cv.vline(left, top, bottom, axis_gray);
  cv.vline(right, top, bottom, axis_gray);

  // Series, clipped to the frame.
  cv.clip(left, top, right + 1, bottom + 1);
  auto draw = [&](const std::vector<Series>& group, const Axis& a, const Rgb* palette) {
    for (std::size_t s = 0; s < group.size(); ++s) {
      const Rgb c = palette[s % 5];
      const Series& ser = group[s];
      if (ser.x.size() == 1) cv.fill(px(ser.x[0]) - 2, py(a, ser.y[0]) - 2, px(ser.x[0]) + 3, py(a, ser.y[0]) + 3, c);
      for (std::size_t i = 1; i < ser.x.size(); ++i)
        cv.line(px(ser.x[i - 1]), py(a, ser.y[i - 1]), px(ser.x[i]), py(a, ser.y[i]), c, 2);
    }
  };
  draw(plot.left, la, left_palette);
  draw(plot.right, ra, right_palette);
  cv.unclip();

  // Title, legend, axis labels.
  int y = pad;
  if (!plot.title.empty()) {
    const int w = font::text_width(plot.title, text_scale);
    cv.text(std::max(0, (W - w) / 2), y, plot.title, text_scale, black);
    y += title_h;
  }
  draw_legend(cv, plot, have_left, y, W, pad);
  if (!plot.x_label.empty()) {
    const int w = font::text_width(plot.x_label, text_scale);
    cv.text(std::max(0, (left + right - w) / 2), H - pad - text_h, plot.x_label, text_scale, black);
  }
  if (!plot.left_label.empty()) {
    const int w = font::text_width(plot.left_label, text_scale);
    cv.text(pad, std::min(H, (top + bottom + w) / 2), plot.left_label, text_scale,
            plot.left.size() == 1 ? left_palette[0] : black, true);
  }
  if (have_right && !plot.right_label.empty()) {
    const int w = font::text_width(plot.right_label, text_scale);
    cv.text(W - pad - text_h, std::min(H, (top + bottom + w) / 2), plot.right_label, text_scale,
            plot.right.size() == 1 ? right_palette[0] : black, true);
  }
  return std::move(cv).raster();
}

void write_line_plot(const std::string& path, const LinePlot& plot) { write_png(path, render_line_plot(plot, path)); }

void write_line_plot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::vector<Series>& left, const std::vector<Series>& right, bool log_left) {
  write_line_plot(path, LinePlot{title, x_label, "", "", left, right, log_left});
}

// --- tile grids ----------------------------------------------------------------------------------------------

namespace {

struct Prepared {
  std::size_t rows, cols;  // after downsampling
  std::vector<std::uint8_t> rgb;
};

Prepared prepare(const Tile& t, const TileGridStyle& style, const std::string& name, const std::string& what) {
  const Image& im = t.image;
  const std::size_t C = im.channels.size();
  if (im.rows == 0 || im.cols == 0) throw Error(what, name + " is an empty image");
  if (C != 1 && C != 3)
    throw Error(what, name + " has " + std::to_string(C) + " channels; expected 1 (gray) or 3 (RGB)");
  if (im.data.size() != im.pixels() * C)
    throw Error(what, name + ": data holds " + std::to_string(im.data.size()) +
                          " values, expected rows × cols × channels = " + std::to_string(im.pixels() * C));
  double own = 0;
  for (std::size_t i = 0; i < im.data.size(); ++i) {
    if (!std::isfinite(im.data[i])) {
      std::ostringstream o;
      o << name << ": pixel " << (i % im.pixels()) << " of channel " << im.channels[i / im.pixels()] << " is "
        << im.data[i] << "; display tiles must be finite";
      throw Error(what, o.str());
    }
    own = std::max(own, double(im.data[i]));
  }
  if (!std::isfinite(t.peak) || t.peak < 0)
    throw Error(
        what, name + ": peak must be a finite number ≥ 0 (0 = the tile's own maximum), got " + std::to_string(t.peak));
  const double peak = t.peak > 0 ? t.peak : own > 0 ? own : 1.0;
  auto ceil_div = [](std::size_t a, std::size_t b) { return b == 0 ? std::size_t(1) : (a + b - 1) / b; };
  const std::size_t f = std::max<std::size_t>({1, style.max_tile_rows ? ceil_div(im.rows, style.max_tile_rows) : 1,
                                               style.max_tile_cols ? ceil_div(im.cols, style.max_tile_cols) : 1});
  Prepared p{ceil_div(im.rows, f), ceil_div(im.cols, f), {}};
  p.rgb.resize(p.rows * p.cols * 3);
  for (std::size_t y = 0; y < p.rows; ++y)
    for (std::size_t x = 0; x < p.cols; ++x) {
      const std::size_t y0 = y * f, y1 = std::min(im.rows, y0 + f), x0 = x * f, x1 = std::min(im.cols, x0 + f);
      for (std::size_t k = 0; k < 3; ++k) {
        const float* ch = im.channel(C == 1 ? 0 : k);
        double sum = 0;
        for (std::size_t yy = y0; yy < y1; ++yy)
          for (std::size_t xx = x0; xx < x1; ++xx) sum += ch[yy * im.cols + xx];
        const double linear = sum / double((y1 - y0) * (x1 - x0)) / peak;
        p.rgb[(y * p.cols + x) * 3 + k] = std::uint8_t(std::lround(255.0 * srgb_encode(linear)));
      }
    }
  return p;
}

}  // namespace

Raster render_tile_grid(const std::vector<std::vector<Tile>>& rows, const TileGridStyle& style,
                        const std::string& what) {
  if (rows.empty()) throw Error(what, "no rows of tiles to compose");
  std::vector<std::vector<Prepared>> prep(rows.size());
  std::size_t ncols = 0;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (rows[r].empty()) throw Error(what, "row " + std::to_string(r) + " has no tiles");
    ncols = std::max(ncols, rows[r].size());
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const std::string name = "tile (" + std::to_string(r) + ", " + std::to_string(c) + ") '" + rows[r][c].label + "'";
      prep[r].push_back(prepare(rows[r][c], style, name, what));
    }
  }
  const int gap = int(style.gap), label_h = text_h + 6;
  std::vector<int> col_w(ncols, 0), row_h(rows.size(), 0);
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < prep[r].size(); ++c) {
      col_w[c] = std::max(col_w[c], int(prep[r][c].cols));
      row_h[r] = std::max(row_h[r], int(prep[r][c].rows) + label_h);
    }
  long long W = gap, H = gap;
  for (int w : col_w) W += w + gap;
  for (int h : row_h) H += h + gap;
  if (W * H > (1LL << 28))
    throw Error(what, "the grid would be " + std::to_string(W) + "×" + std::to_string(H) +
                          " pixels; reduce TileGridStyle::max_tile_rows/cols");
  Canvas cv(int(H), int(W), Rgb{32, 32, 32});
  int y = gap;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    int x = gap;
    for (std::size_t c = 0; c < prep[r].size(); ++c) {
      const Prepared& p = prep[r][c];
      // Cut the label to the cell width so neighbouring labels never overlap.
      std::u32string label = font::decode_utf8(rows[r][c].label);
      const int per_char = font::advance * text_scale;
      if (int(label.size()) * per_char - text_scale > col_w[c]) {
        const std::size_t fit = std::size_t(std::max(0, (col_w[c] + text_scale) / per_char - 3));
        label = label.substr(0, fit) + U"...";
      }
      cv.clip(x, y, x + col_w[c], y + label_h);
      cv.text(x, y + 2, label, text_scale, white);
      cv.unclip();
      for (std::size_t yy = 0; yy < p.rows; ++yy)
        for (std::size_t xx = 0; xx < p.cols; ++xx) {
          const std::uint8_t* s = p.rgb.data() + (yy * p.cols + xx) * 3;
          cv.set(x + int(xx), y + label_h + int(yy), Rgb{s[0], s[1], s[2]});
        }
      x += col_w[c] + gap;
    }
    y += row_h[r] + gap;
  }
  return std::move(cv).raster();
}

void write_tile_grid(const std::string& path, const std::vector<std::vector<Tile>>& rows, const TileGridStyle& style) {
  write_png(path, render_tile_grid(rows, style, path));
}

}  // namespace holocl

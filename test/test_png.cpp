// PNG I/O (libpng), the bitmap font, the line-plot renderer and the tile-grid composer.
#define BOOST_TEST_MODULE png
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <unistd.h>

#include "plot/font.hpp"
#include "holocl/error.hpp"
#include "holocl/plot.hpp"
#include "holocl/png.hpp"
#include "support/support.hpp"

namespace {

// One scratch directory per test process, removed when the program ends.
struct ScratchDir {
  fs::path dir = fs::temp_directory_path() / ("holocl_test_png_" + std::to_string(::getpid()));
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

fs::path scratch(const std::string& name) {
  static ScratchDir s;
  fs::create_directories(s.dir);
  return s.dir / name;
}

std::size_t files_in(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

using test::error_where;

// --- a hand-made PNG encoder (stored deflate blocks): checks the reader independently of libpng's writer ---

std::uint32_t crc32(const std::vector<std::uint8_t>& d, std::size_t from) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = from; i < d.size(); ++i) {
    c ^= d[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

void put32(std::vector<std::uint8_t>& d, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) d.push_back(std::uint8_t(v >> s));
}

void chunk(std::vector<std::uint8_t>& out, const char* type, const std::vector<std::uint8_t>& body) {
  put32(out, std::uint32_t(body.size()));
  std::vector<std::uint8_t> tb(type, type + 4);
  tb.insert(tb.end(), body.begin(), body.end());
  out.insert(out.end(), tb.begin(), tb.end());
  put32(out, crc32(tb, 0));
}

// rows of raw scanline bytes (without filter bytes) → a complete PNG file.
std::vector<std::uint8_t> make_png(std::uint32_t w, std::uint32_t h, int depth, int color,
                                   const std::vector<std::vector<std::uint8_t>>& rows,
                                   const std::vector<std::pair<const char*, std::vector<std::uint8_t>>>& extra = {}) {
  std::vector<std::uint8_t> raw;
  for (const auto& r : rows) {
    raw.push_back(0);  // filter: none
    raw.insert(raw.end(), r.begin(), r.end());
  }
  std::vector<std::uint8_t> z = {0x78, 0x01};
  for (std::size_t i = 0; i < raw.size() || i == 0; i += 65535) {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - i);
    z.push_back(i + n >= raw.size() ? 1 : 0);
    z.push_back(std::uint8_t(n)), z.push_back(std::uint8_t(n >> 8));
    z.push_back(std::uint8_t(~n)), z.push_back(std::uint8_t(~n >> 8));
    z.insert(z.end(), raw.begin() + std::ptrdiff_t(i), raw.begin() + std::ptrdiff_t(i + n));
  }
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t v : raw) a = (a + v) % 65521, b = (b + a) % 65521;
  put32(z, (b << 16) | a);
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> ihdr;
  put32(ihdr, w), put32(ihdr, h);
  ihdr.insert(ihdr.end(), {std::uint8_t(depth), std::uint8_t(color), 0, 0, 0});
  chunk(out, "IHDR", ihdr);
  for (const auto& [type, body] : extra) chunk(out, type, body);
  chunk(out, "IDAT", z);
  chunk(out, "IEND", {});
  return out;
}

void save(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

std::array<std::uint8_t, 3> rgb_at(const Raster& r, std::size_t y, std::size_t x) {
  const std::uint8_t* p = r.pixels.data() + (y * r.cols + x) * r.channels;
  return {p[0], p[1], p[2]};
}

std::size_t count_colour(const Raster& r, std::array<std::uint8_t, 3> c) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < r.rows * r.cols; ++i)
    n += r.pixels[3 * i] == c[0] && r.pixels[3 * i + 1] == c[1] && r.pixels[3 * i + 2] == c[2];
  return n;
}

}  // namespace

BOOST_AUTO_TEST_CASE(write_then_read_back_every_channel_count) {
  std::mt19937 rng(1);
  for (std::size_t ch = 1; ch <= 4; ++ch) {
    const std::size_t rows = 7 + ch, cols = 13;
    std::vector<std::uint8_t> px(rows * cols * ch);
    for (auto& v : px) v = std::uint8_t(rng());
    const fs::path p = scratch("rt" + std::to_string(ch) + ".png");
    write_png(p.string(), px, rows, cols, ch);
    const PngSamples s = read_png_samples(p.string());
    BOOST_TEST(s.rows == rows);
    BOOST_TEST(s.cols == cols);
    BOOST_TEST(s.channels == ch);
    BOOST_TEST(s.bit_depth == 8);
    BOOST_REQUIRE_EQUAL(s.samples.size(), px.size());
    bool same = true;
    for (std::size_t i = 0; i < px.size(); ++i) same = same && s.samples[i] == px[i];
    BOOST_TEST(same);
    const Image img = read_png(p.string());
    BOOST_TEST(img.channels.size() == ch);
    BOOST_TEST(img.channel(ch - 1)[5] == float(px[5 * ch + ch - 1] / 255.0));
  }
  const Image rgb = read_png(scratch("rt3.png").string());
  BOOST_TEST((rgb.channels == std::vector<std::string>{"R", "G", "B"}));
}

BOOST_AUTO_TEST_CASE(reads_16_bit_palette_and_transparency) {
  // 16-bit gray 3×2: values chosen to exercise both bytes.
  const std::vector<std::uint16_t> g = {0, 1, 65535, 256, 32768, 4660};
  std::vector<std::vector<std::uint8_t>> rows(2);
  for (std::size_t i = 0; i < g.size(); ++i)
    rows[i / 3].insert(rows[i / 3].end(), {std::uint8_t(g[i] >> 8), std::uint8_t(g[i])});
  const fs::path pg = scratch("g16.png");
  save(pg, make_png(3, 2, 16, 0, rows));
  const PngSamples s = read_png_samples(pg.string());
  BOOST_TEST(s.bit_depth == 16);
  BOOST_TEST(s.channels == 1u);
  BOOST_TEST((s.samples == g));
  const Image img = read_png(pg.string());
  BOOST_TEST((img.channels == std::vector<std::string>{"Y"}));
  for (std::size_t i = 0; i < g.size(); ++i) BOOST_TEST(img.data[i] == float(g[i] / 65535.0));

  // 16-bit RGB 2×1 → planar floats.
  const std::vector<std::uint16_t> c = {1000, 2000, 3000, 65535, 0, 12345};
  std::vector<std::vector<std::uint8_t>> rrow(1);
  for (auto v : c) rrow[0].insert(rrow[0].end(), {std::uint8_t(v >> 8), std::uint8_t(v)});
  const fs::path pc = scratch("rgb16.png");
  save(pc, make_png(2, 1, 16, 2, rrow));
  const Image rgb = read_png(pc.string());
  BOOST_TEST(rgb.channels.size() == 3u);
  BOOST_TEST(rgb.channel(0)[1] == float(65535 / 65535.0));
  BOOST_TEST(rgb.channel(2)[0] == float(3000 / 65535.0));
  BOOST_TEST(rgb.channel(2)[1] == float(12345 / 65535.0));

  // 8-bit palette with a tRNS entry → RGBA.
  const fs::path pp = scratch("pal.png");
  save(pp, make_png(2, 1, 8, 3, std::vector<std::vector<std::uint8_t>>{{1, 0}},
                    {{"PLTE", {10, 20, 30, 40, 50, 60}}, {"tRNS", {128}}}));
  const PngSamples ps = read_png_samples(pp.string());
  BOOST_TEST(ps.channels == 4u);
  BOOST_TEST((ps.samples == std::vector<std::uint16_t>{40, 50, 60, 255, 10, 20, 30, 128}));
}

BOOST_AUTO_TEST_CASE(errors_name_the_path_and_leave_no_partial_file) {
  const fs::path dir = scratch("x").parent_path() / "errors";
  fs::create_directories(dir);
  const std::string p = (dir / "a.png").string();
  BOOST_TEST(error_where([&] { write_png(p, std::vector<std::uint8_t>(5), 2, 3, 1); }) == p);
  BOOST_TEST(error_where([&] { write_png(p, std::vector<std::uint8_t>(30), 2, 3, 5); }) == p);
  BOOST_TEST(error_where([&] { write_png(p, {}, 0, 3, 1); }) == p);
  const std::string missing_dir = (dir / "no" / "b.png").string();
  BOOST_TEST(error_where([&] { write_png(missing_dir, std::vector<std::uint8_t>(6), 2, 3, 1); }) == missing_dir);
  BOOST_TEST(files_in(dir) == 0u);

  BOOST_TEST(error_where([&] { read_png_samples((dir / "none.png").string()); }) == (dir / "none.png").string());
  const fs::path text = dir / "text.png";
  save(text, {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'});
  BOOST_TEST(error_where([&] { read_png(text.string()); }) == text.string());
  // Truncated inside the image data: libpng's error comes back as holocl::Error, not a crash.
  std::vector<std::uint8_t> big(64 * 64 * 3);
  std::mt19937 rng(2);
  for (auto& v : big) v = std::uint8_t(rng());
  const fs::path full = dir / "full.png";
  write_png(full.string(), big, 64, 64, 3);
  std::ifstream in(full, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  const fs::path cut = dir / "cut.png";
  {
    std::ofstream out(cut, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size() / 2));
  }
  BOOST_TEST(error_where([&] { read_png(cut.string()); }) == cut.string());
}

BOOST_AUTO_TEST_CASE(srgb_transfer_function) {
  BOOST_TEST(srgb_encode(0) == 0.0);
  BOOST_TEST(srgb_encode(1) == 1.0);
  BOOST_TEST(std::fabs(srgb_encode(0.5) - 0.735356983) < 1e-8);
  BOOST_TEST(srgb_encode(-1) == 0.0);
  BOOST_TEST(srgb_encode(7) == 1.0);
  for (double v : {0.001, 0.002, 0.01, 0.2, 0.9}) BOOST_TEST(std::fabs(srgb_decode(srgb_encode(v)) - v) < 1e-12);
}

BOOST_AUTO_TEST_CASE(font_covers_printable_ascii_with_distinct_glyphs) {
  std::set<font::Glyph> seen;
  for (char32_t c = 0x20; c < 0x7F; ++c) {
    const font::Glyph* g = font::find(c);
    BOOST_TEST_CONTEXT("character '" << char(c) << "'") {
      BOOST_REQUIRE(g != nullptr);
      bool ink = false;
      for (auto row : *g) ink = ink || row != 0;
      BOOST_TEST(ink == (c != U' '));
      // Every character must be distinguishable from every other.
      BOOST_TEST(seen.insert(*g).second);
    }
  }
  for (char32_t c : {U'\u00b5', U'\u00b2', U'\u00b0'}) BOOST_TEST(font::find(c) != nullptr);
  BOOST_TEST(font::find(U'\u4e00') == nullptr);
  BOOST_TEST(font::decode_utf8("µm²").size() == 3u);
  BOOST_TEST((font::decode_utf8("a\xffz") == std::u32string{U'a', U'\uFFFD', U'z'}));
  BOOST_TEST(font::text_width("abc", 2) == 3 * font::advance * 2 - 2);
  BOOST_TEST(font::text_width("", 2) == 0);
}

BOOST_AUTO_TEST_CASE(line_plot_renders_axes_series_and_labels) {
  Series loss{"loss", {}, {}}, psnr{"probe PSNR", {}, {}};
  for (int i = 0; i <= 50; ++i) {
    loss.x.push_back(0.5 * i);
    loss.y.push_back(0.2 * std::exp(-0.15 * i) + 1e-4);
    psnr.x.push_back(0.5 * i);
    psnr.y.push_back(12 + 20 * (1 - std::exp(-0.1 * i)));
  }
  LinePlot plot;
  plot.title = "SLFH convergence: 1080x1920, B = 4";
  plot.x_label = "wall time [s]";
  plot.left_label = "loss";
  plot.right_label = "PSNR [dB]";
  plot.left = {loss};
  plot.right = {psnr};
  plot.log_left = true;
  const Raster r = render_line_plot(plot);
  BOOST_TEST(r.rows == 540u);
  BOOST_TEST(r.cols == 960u);
  BOOST_TEST(r.channels == 3u);
  BOOST_TEST((rgb_at(r, 0, 0) == std::array<std::uint8_t, 3>{255, 255, 255}));
  // Both curves and black text are drawn (2-px lines over ~700 px each).
  BOOST_TEST(count_colour(r, {31, 119, 180}) > 1000u);
  BOOST_TEST(count_colour(r, {214, 39, 40}) > 1000u);
  BOOST_TEST(count_colour(r, {0, 0, 0}) > 2000u);

  const fs::path p = scratch("convergence.png");
  write_line_plot(p.string(), "loss", "iteration", {loss}, {psnr}, true);
  const PngSamples s = read_png_samples(p.string());
  BOOST_TEST(s.rows == 540u);
  BOOST_TEST(s.cols == 960u);
  BOOST_TEST(s.channels == 3u);

  // Degenerate inputs still render: a single point, a constant series, a linear left axis only.
  LinePlot one;
  one.left = {{"one", {3.0}, {5.0}}, {"flat", {1.0, 2.0, 4.0}, {2.0, 2.0, 2.0}}};
  one.width = 400, one.height = 300;
  const Raster r1 = render_line_plot(one);
  BOOST_TEST(r1.cols == 400u);
  BOOST_TEST(count_colour(r1, {31, 119, 180}) >= 25u);
  LinePlot right_only;
  right_only.right = {psnr};
  right_only.right_label = "PSNR [dB]";
  const Raster r2 = render_line_plot(right_only);
  BOOST_TEST(count_colour(r2, {214, 39, 40}) > 1000u);
}

BOOST_AUTO_TEST_CASE(line_plot_refuses_bad_data_naming_the_path) {
  const fs::path dir = scratch("x").parent_path() / "plot_errors";
  fs::create_directories(dir);
  const std::string p = (dir / "c.png").string();
  const Series nan{"loss", {0, 1, 2}, {1, NAN, 3}};
  const Series inf{"t", {0, INFINITY}, {1, 2}};
  const Series zero{"loss", {0, 1}, {1, 0}};
  const Series mismatch{"m", {0, 1, 2}, {1, 2}};
  BOOST_TEST(error_where([&] { write_line_plot(p, "t", "x", {nan}); }) == p);
  BOOST_TEST(error_where([&] { write_line_plot(p, "t", "x", {{"ok", {0, 1}, {1, 2}}}, {inf}); }) == p);
  BOOST_TEST(error_where([&] { write_line_plot(p, "t", "x", {zero}, {}, true); }) == p);
  BOOST_TEST(error_where([&] { write_line_plot(p, "t", "x", {mismatch}); }) == p);
  BOOST_TEST(error_where([&] { write_line_plot(p, "t", "x", {{"empty", {}, {}}}); }) == p);
  LinePlot tiny;
  tiny.left = {{"a", {0, 1}, {0, 1}}};
  tiny.width = 100;
  BOOST_TEST(error_where([&] { write_line_plot(p, tiny); }) == p);
  try {
    write_line_plot(p, "t", "x", {nan});
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("not finite") != std::string::npos);
    BOOST_TEST(std::string(e.what()).find("'loss'") != std::string::npos);
  }
  BOOST_TEST(files_in(dir) == 0u);
  // A zero on a linear axis is fine.
  write_line_plot(p, "t", "x", {zero}, {}, false);
  BOOST_TEST(fs::exists(p));
}

BOOST_AUTO_TEST_CASE(tile_grid_layout_and_tone_mapping) {
  // Layout constants of render_tile_grid: gap 6 (default) and a label strip of 9·2 + 6 = 24 pixels per row.
  const std::size_t gap = 6, label = 24;
  Image target(20, 30, {"R", "G", "B"}), sim(20, 30, {"R", "G", "B"}), gray(12, 16, {"Y"});
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < target.pixels(); ++i) {
      target.channel(c)[i] = c == 0 ? 4.0f : c == 1 ? 2.0f : 0.0f;  // peak 4: R = 1, G = 0.5, B = 0 after normalizing
      sim.channel(c)[i] = 8.0f;                                     // clips to 1 everywhere
    }
  for (std::size_t i = 0; i < gray.pixels(); ++i) gray.data[i] = 1.0f;
  std::vector<std::vector<Tile>> rows = {{{target, "target z=10 mm", 4.0}, {sim, "SLFH (simulated), pupil 3", 4.0}},
                                         {{gray, "gray", 4.0}}};
  const Raster r = render_tile_grid(rows);
  BOOST_TEST(r.cols == gap + 30 + gap + 30 + gap);
  BOOST_TEST(r.rows == gap + 20 + label + gap + 12 + label + gap);
  const auto t = rgb_at(r, gap + label + 10, gap + 15);
  const auto half = std::uint8_t(std::lround(255 * srgb_encode(0.5)));
  BOOST_TEST(int(t[0]) == 255);
  BOOST_TEST(int(t[1]) == int(half));
  BOOST_TEST(int(t[2]) == 0);
  BOOST_TEST((rgb_at(r, gap + label + 10, gap + 30 + gap + 15) == std::array<std::uint8_t, 3>{255, 255, 255}));
  const auto g = rgb_at(r, gap + 20 + label + gap + label + 5, gap + 5);
  const auto q = std::uint8_t(std::lround(255 * srgb_encode(0.25)));
  BOOST_TEST((g == std::array<std::uint8_t, 3>{q, q, q}));
  // Labels are drawn (white text on the dark background) in the strip above the tiles.
  std::size_t white_in_strip = 0;
  for (std::size_t y = gap; y < gap + label; ++y)
    for (std::size_t x = gap; x < gap + 30; ++x)
      white_in_strip += rgb_at(r, y, x)[0] == 255 && rgb_at(r, y, x)[2] == 255;
  BOOST_TEST(white_in_strip > 20u);

  // peak 0: the tile's own maximum.
  const Raster own = render_tile_grid({{{gray, "", 0.0}}});
  BOOST_TEST((rgb_at(own, gap + label, gap) == std::array<std::uint8_t, 3>{255, 255, 255}));

  // Downsampling: 100×200 with at most 50 columns → factor 4 → 25×50, in linear light (box mean).
  Image big(100, 200, {"Y"});
  for (std::size_t y = 0; y < 100; ++y)
    for (std::size_t x = 0; x < 200; ++x) big.data[y * 200 + x] = (x % 2) ? 1.0f : 0.0f;
  TileGridStyle style;
  style.max_tile_cols = 50;
  const Raster d = render_tile_grid({{{big, "big", 1.0}}}, style);
  BOOST_TEST(d.cols == gap + 50 + gap);
  BOOST_TEST(d.rows == gap + 25 + label + gap);
  BOOST_TEST(int(rgb_at(d, gap + label + 3, gap + 3)[0]) == int(half));

  const fs::path p = scratch("views.png");
  write_tile_grid(p.string(), rows);
  const PngSamples s = read_png_samples(p.string());
  BOOST_TEST(s.rows == r.rows);
  BOOST_TEST(s.cols == r.cols);
  BOOST_TEST(s.channels == 3u);
  bool same = true;
  for (std::size_t i = 0; i < r.pixels.size(); ++i) same = same && s.samples[i] == r.pixels[i];
  BOOST_TEST(same);
}

BOOST_AUTO_TEST_CASE(tile_grid_refuses_bad_tiles_naming_the_path) {
  const fs::path dir = scratch("x").parent_path() / "grid_errors";
  fs::create_directories(dir);
  const std::string p = (dir / "views.png").string();
  Image ok(4, 4, {"Y"}), bad(4, 4, {"Y"}), two(4, 4, {"Y", "A"});
  bad.data[7] = NAN;
  Image short_data(4, 4, {"Y"});
  short_data.data.pop_back();
  BOOST_TEST(error_where([&] { write_tile_grid(p, {{{ok, "a"}, {bad, "b"}}}); }) == p);
  BOOST_TEST(error_where([&] { write_tile_grid(p, {{{two, "a"}}}); }) == p);
  BOOST_TEST(error_where([&] { write_tile_grid(p, {{{short_data, "a"}}}); }) == p);
  BOOST_TEST(error_where([&] { write_tile_grid(p, {{{ok, "a", -1.0}}}); }) == p);
  BOOST_TEST(error_where([&] { write_tile_grid(p, {}); }) == p);
  BOOST_TEST(error_where([&] { write_tile_grid(p, {{{ok, "a"}}, {}}); }) == p);
  try {
    write_tile_grid(p, {{{ok, "a"}, {bad, "b"}}});
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("tile (0, 1) 'b'") != std::string::npos);
  }
  BOOST_TEST(files_in(dir) == 0u);
}

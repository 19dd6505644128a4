// holocl import: a folder of per-view images → a LightField in holocl's geometry (import.hpp, docs/import.md).
#include "holocl/import.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "holocl/detail/enum_names.hpp"
#include "holocl/error.hpp"
#include "runtime/parallel.hpp"
#include "runtime/format.hpp"

namespace fs = std::filesystem;

namespace holocl {

namespace {

std::string num(double v) { return detail::format_number(v, 6); }

std::string dims(std::size_t r, std::size_t c) { return std::to_string(r) + "×" + std::to_string(c); }

}  // namespace

// --- ViewPattern --------------------------------------------------------------------------------------------------

ViewPattern ViewPattern::parse(const std::string& text, const std::string& what) {
  ViewPattern p;
  p.text_ = text;
  if (text.empty())
    throw Error(what, "empty pattern; expected e.g. 'input_Cam{index:03}.png' or '{row:02}_{col:02}.png'");
  if (text.find('/') != std::string::npos)
    throw Error(what, "'" + text + "' contains '/'; the pattern names files inside the folder");
  bool seen[3] = {false, false, false};
  std::string literal;
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char ch = text[k];
    if (ch == '}') throw Error(what, "'" + text + "': unmatched '}'");
    if (ch != '{') {
      literal.push_back(ch);
      continue;
    }
    const std::size_t close = text.find('}', k);
    if (close == std::string::npos) throw Error(what, "'" + text + "': unmatched '{'");
    const std::string body = text.substr(k + 1, close - k - 1);
    const std::size_t colon = body.find(':');
    const std::string name = body.substr(0, colon);
    Piece f;
    if (name == "row")
      f.field = 0;
    else if (name == "col")
      f.field = 1;
    else if (name == "index")
      f.field = 2;
    else
      throw Error(what, "'" + text + "': unknown field {" + body +
                            "}; expected {row}, {col} or {index}, each "
                            "optionally with a zero-padded width such as {index:03}");
    if (colon != std::string::npos) {
      const std::string spec = body.substr(colon + 1);
      // match() reads at most 18 digits per field (the most a size_t always holds), so a wider field could be
      // formatted but never matched: no file would ever be found.
      if (spec.size() < 2 || spec[0] != '0' || spec.size() > 3 ||
          !std::all_of(spec.begin() + 1, spec.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
          std::stoi(spec.substr(1)) < 1 || std::stoi(spec.substr(1)) > 18)
        throw Error(what, "'" + text + "': bad width '" + spec + "' in {" + body +
                              "}; expected 0 and a width of 1 to 18, e.g. {" + name + ":03}");
      f.width = std::stoi(spec.substr(1));
    }
    if (seen[f.field]) throw Error(what, "'" + text + "': {" + name + "} appears twice");
    seen[f.field] = true;
    if (!literal.empty()) p.pieces_.push_back({literal, -1, 0});
    literal.clear();
    if (!p.pieces_.empty() && p.pieces_.back().field >= 0)
      throw Error(what, "'" + text + "': two fields without text between them cannot be told apart");
    p.pieces_.push_back(f);
    k = close;
  }
  if (!literal.empty()) p.pieces_.push_back({literal, -1, 0});
  if (seen[2] && (seen[0] || seen[1]))
    throw Error(what, "'" + text + "': use either {index} or {row} and {col}, not both");
  if (!seen[2] && !(seen[0] && seen[1])) throw Error(what, "'" + text + "': expected {row} and {col}, or {index}");
  p.uses_index_ = seen[2];
  return p;
}

std::string ViewPattern::format(std::size_t a, std::size_t b) const {
  std::string out;
  for (const Piece& p : pieces_) {
    if (p.field < 0) {
      out += p.literal;
      continue;
    }
    std::string digits = std::to_string(p.field == 1 ? b : a);
    if (int(digits.size()) < p.width) digits.insert(0, std::size_t(p.width) - digits.size(), '0');
    out += digits;
  }
  return out;
}

bool ViewPattern::match_from(const std::string& s, std::size_t pos, std::size_t piece,
                             std::vector<std::size_t>& v) const {
  if (piece == pieces_.size()) return pos == s.size();
  const Piece& p = pieces_[piece];
  if (p.field < 0) {
    if (s.compare(pos, p.literal.size(), p.literal) != 0) return false;
    return match_from(s, pos + p.literal.size(), piece + 1, v);
  }
  std::size_t end = pos;
  while (end < s.size() && s[end] >= '0' && s[end] <= '9') ++end;
  // Shortest run first: a literal after the field may itself start with digits.
  for (std::size_t len = 1; pos + len <= end && len <= 18; ++len) {
    const bool leading_zero = s[pos] == '0' && len > 1;
    if (p.width > 0 ? (int(len) < p.width || (int(len) > p.width && leading_zero)) : leading_zero) continue;
    const std::size_t value = std::stoull(s.substr(pos, len));
    const std::size_t slot = p.field == 2 ? 0 : std::size_t(p.field);
    const std::size_t keep = v[slot];
    v[slot] = value;
    if (match_from(s, pos + len, piece + 1, v)) return true;
    v[slot] = keep;
  }
  return false;
}

std::optional<std::vector<std::size_t>> ViewPattern::match(const std::string& name) const {
  std::vector<std::size_t> v(uses_index_ ? 1 : 2, 0);
  if (!match_from(name, 0, 0, v)) return std::nullopt;
  return v;
}

// --- settings -------------------------------------------------------------------------------------------------------

namespace {
constexpr EnumName<SpatialFit> kSpatialFits[] = {
    {SpatialFit::none, "none"}, {SpatialFit::crop, "crop"}, {SpatialFit::resample, "resample"}};
}  // namespace

const char* to_string(SpatialFit f) { return enum_to_string(kSpatialFits, f); }

SpatialFit parse_spatial_fit(const std::string& text, const std::string& what) {
  return parse_enum(kSpatialFits, text, what);
}

void ImportSettings::validate() const {
  if (folder.empty()) throw Error("import.folder", "no folder given");
  ViewPattern::parse(pattern, "import.pattern");
  if ((grid_rows == 0) != (grid_cols == 0)) throw Error("import.grid", "give both rows and columns, or neither");
  if (grid_rows != 0 && (grid_rows < 2 || grid_cols < 2 || grid_rows > 1024 || grid_cols > 1024))
    throw Error("import.grid", "expected 2 to 1024 views per axis, got " + dims(grid_rows, grid_cols));
  if (index_base != 0 && index_base != 1)
    throw Error("import.index_base", "expected 0 or 1, got " + std::to_string(index_base));
  if (bit_depth != 0 && bit_depth != 8 && bit_depth != 16)
    throw Error("import.bit_depth", "expected 8 or 16 (or 0 for either), got " + std::to_string(bit_depth));
  optics.validate();
  if (!std::isfinite(baseline_mm)) throw Error("import.baseline_mm", "must be finite (≤ 0: from the eyebox)");
  if (!std::isfinite(zero_disparity_px)) throw Error("import.zero_disparity_px", "must be finite");
  if (disparity_range && (!std::isfinite(disparity_range->first) || !std::isfinite(disparity_range->second) ||
                          disparity_range->first > disparity_range->second))
    throw Error("import.disparity_range",
                "expected finite MIN ≤ MAX, got " + num(disparity_range->first) + ":" + num(disparity_range->second));
  if (disparity_range && !disparity_map.empty())
    throw Error("import.disparity_range", "give a disparity range or a disparity map, not both");
  if (view_step < 1 || view_step > 1024)
    throw Error("import.view_step", "expected 1 to 1024, got " + std::to_string(view_step));
  if ((block_rows == 0) != (block_cols == 0)) throw Error("import.block", "give both rows and columns, or neither");
  if (block_rows != 0 && (block_rows < 2 || block_cols < 2))
    throw Error("import.block", "expected at least 2 views per axis, got " + dims(block_rows, block_cols));
}

ExrAttributes ImportResult::attributes(const ImportSettings& s) const {
  ExrAttributes a;
  a.strings["holocl.optics"] = optics.to_json();
  std::ostringstream d;
  d << "folder=" << s.folder << " pattern=" << s.pattern << " grid=" << grid_rows << "x" << grid_cols
    << " base=" << s.index_base << (s.transpose ? " transpose" : "") << (s.flip_rows ? " flip-rows" : "")
    << (s.flip_cols ? " flip-cols" : "") << " format=" << to_string(format)
    << (bit_depth ? "/" + std::to_string(bit_depth) : "") << " transfer=" << to_string(transfer)
    << " view-step=" << s.view_step;
  if (s.block_rows) d << " view-block=" << s.block_rows << "x" << s.block_cols;
  d << " fit=" << to_string(s.fit) << " source=" << source_rows << "x" << source_cols
    << " zero-disparity=" << num(zero_disparity_px);
  if (!s.disparity_map.empty()) d << " disparity-map=" << s.disparity_map;
  a.strings["holocl.import"] = d.str();
  a.floats["holocl.import.zero_disparity_px"] = zero_disparity_px;
  a.floats["holocl.import.mm_per_disparity_px"] = mm_per_disparity_px;
  if (disparity_range)
    a.float_vectors["holocl.import.disparity_range_px"] = {float(disparity_range->first),
                                                           float(disparity_range->second)};
  return a;
}

// --- the import -----------------------------------------------------------------------------------------------------

namespace {

// The kept indices of an axis of n views: every k-th about the centre, then the central `block` of those. Both keep
// the grid's centre where it was, so the kept views stay at their physical Fourier-plane positions.
std::vector<std::size_t> centred_selection(std::size_t n, std::size_t k, std::size_t block, const std::string& axis) {
  std::size_t m = 0;
  for (std::size_t c = n; c >= 1; --c)
    if (k * (c - 1) <= n - 1 && (n - 1 - k * (c - 1)) % 2 == 0) {
      m = c;
      break;
    }
  if (m < 2)
    throw Error("import.view_step",
                "every " + std::to_string(k) + "-th of the " + std::to_string(n) + " " + axis +
                    " about the centre leaves fewer than 2 views" +
                    (n % 2 == 0 && k % 2 == 0 ? " (an even step cannot be centred on an even count)" : ""));
  std::vector<std::size_t> idx;
  const std::size_t start = (n - 1 - k * (m - 1)) / 2;
  for (std::size_t c = 0; c < m; ++c) idx.push_back(start + k * c);
  if (block == 0 || block == m) return idx;
  if (block > m)
    throw Error("import.block", "a central block of " + std::to_string(block) + " " + axis + " from " +
                                    std::to_string(m) + " available");
  if ((m - block) % 2 != 0)
    throw Error("import.block",
                "a block of " + std::to_string(block) + " of " + std::to_string(m) + " " + axis +
                    " cannot be centred (counts must have the same parity): the pupil centres would move "
                    "by half a view");
  return std::vector<std::size_t>(idx.begin() + long((m - block) / 2), idx.begin() + long((m + block) / 2));
}

// out(x, y) = in(x + ox, y + oy), bilinear, clamped at the edges of `in`.
void shifted_window(const float* in, std::size_t rows, std::size_t cols, float* out, std::size_t out_rows,
                    std::size_t out_cols, double ox, double oy) {
  auto taps = [](std::size_t n_out, std::size_t n_in, double off, std::vector<std::size_t>& i0,
                 std::vector<std::size_t>& i1, std::vector<float>& t) {
    i0.resize(n_out), i1.resize(n_out), t.resize(n_out);
    for (std::size_t k = 0; k < n_out; ++k) {
      const double a = std::clamp(double(k) + off, 0.0, double(n_in - 1));
      const double f = std::floor(a);
      i0[k] = std::size_t(f);
      i1[k] = std::min(i0[k] + 1, n_in - 1);
      t[k] = float(a - f);
    }
  };
  std::vector<std::size_t> y0, y1, x0, x1;
  std::vector<float> ty, tx;
  taps(out_rows, rows, oy, y0, y1, ty);
  taps(out_cols, cols, ox, x0, x1, tx);
  for (std::size_t r = 0; r < out_rows; ++r) {
    const float* a = in + y0[r] * cols;
    const float* b = in + y1[r] * cols;
    for (std::size_t c = 0; c < out_cols; ++c) {
      const float top = a[x0[c]] + tx[c] * (a[x1[c]] - a[x0[c]]);
      const float bot = b[x0[c]] + tx[c] * (b[x1[c]] - b[x0[c]]);
      out[r * out_cols + c] = top + ty[r] * (bot - top);
    }
  }
}

LightField box_filter(const LightField& lf, std::size_t m) {
  LightFieldGeometry g = lf.geometry();
  g.pitch_um *= double(m);
  const std::size_t rows = lf.rows() / m, cols = lf.cols() / m;
  LightField out(g, rows, cols, lf.channels());
  const float inv = 1.0f / float(m * m);
  detail::parallel_for(lf.views() * lf.channel_count(), [&](std::size_t p) {
    const float* s = lf.data().data() + p * lf.pixels();
    float* d = out.data().data() + p * out.pixels();
    for (std::size_t r = 0; r < rows; ++r)
      for (std::size_t c = 0; c < cols; ++c) {
        float acc = 0;
        for (std::size_t i = 0; i < m; ++i)
          for (std::size_t j = 0; j < m; ++j) acc += s[(r * m + i) * lf.cols() + c * m + j];
        d[r * cols + c] = acc * inv;
      }
  });
  return out;
}

}  // namespace

// Step 1 of import_lightfield: which file is which view of the R × C grid (row-major names); every check here
// precedes the decoding of any pixel.
std::vector<std::string> view_files(const ImportSettings& s, const ViewPattern& pattern, std::size_t& R,
                                    std::size_t& C) {
  const std::size_t base = std::size_t(s.index_base);
  const fs::path folder(s.folder);
  std::error_code ec;
  struct Found {
    std::string name;
    std::vector<std::size_t> v;
  };
  std::vector<Found> found;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const std::string name = e.path().filename().string();
    if (auto v = pattern.match(name)) found.push_back({name, *v});
  }
  if (ec) throw Error(s.folder, "cannot list the folder: " + ec.message());
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) { return a.name < b.name; });
  const std::string first_name = pattern.uses_index() ? pattern.format(base) : pattern.format(base, base);
  if (found.empty())
    throw Error(s.folder,
                "no file matches the pattern '" + s.pattern + "' (its first view would be '" + first_name + "')");
  auto path_of = [&](const std::string& name) { return (folder / name).string(); };
  for (const Found& f : found)
    for (std::size_t v : f.v)
      if (v < base)
        throw Error(path_of(f.name), "field value " + std::to_string(v) + " is below the base " + std::to_string(base) +
                                         " (0- or 1-based numbering)");
  R = s.grid_rows, C = s.grid_cols;
  if (R == 0) {
    for (const Found& f : found) R = std::max(R, f.v[0] - base + 1), C = std::max(C, f.v[1] - base + 1);
    if (R < 2 || C < 2)
      throw Error(s.folder, "the files matching '" + s.pattern + "' span a " + dims(R, C) +
                                " grid; expected at least 2 views per axis");
  }
  std::vector<std::string> file_of(R * C);
  for (const Found& f : found) {
    std::size_t r, c;
    if (pattern.uses_index()) {
      const std::size_t idx = f.v[0] - base;
      if (idx >= R * C)
        throw Error(path_of(f.name), "index " + std::to_string(f.v[0]) + " is outside the " + dims(R, C) + " grid (" +
                                         std::to_string(base) + " to " + std::to_string(base + R * C - 1) + "): '" +
                                         s.pattern + "' matches " + std::to_string(found.size()) +
                                         " files where the grid has " + std::to_string(R * C) + " views");
      r = idx / C, c = idx % C;
    } else {
      r = f.v[0] - base, c = f.v[1] - base;
      if (r >= R || c >= C)
        throw Error(path_of(f.name), "row " + std::to_string(f.v[0]) + ", column " + std::to_string(f.v[1]) +
                                         " is outside the " + dims(R, C) + " grid: '" + s.pattern + "' matches " +
                                         std::to_string(found.size()) + " files where the grid has " +
                                         std::to_string(R * C) + " views");
    }
    std::string& slot = file_of[r * C + c];
    if (!slot.empty()) throw Error(path_of(f.name), "names the same view as " + slot);
    slot = f.name;
  }
  for (std::size_t k = 0; k < R * C; ++k)
    if (file_of[k].empty()) {
      const std::size_t r = k / C, c = k % C;
      const std::string name = pattern.uses_index() ? pattern.format(base + k) : pattern.format(base + r, base + c);
      throw Error(path_of(name), "missing: view (row " + std::to_string(r) + ", column " + std::to_string(c) +
                                     ") of the " + dims(R, C) + " grid; the pattern '" + s.pattern + "' matched " +
                                     std::to_string(found.size()) + " of " + std::to_string(R * C) + " files");
    }

  return file_of;
}

// Step 5 of import_lightfield: the window of each H × W source view that becomes a view, the box factor that
// reduces it first (resample only) and the source pixel's size on the SLM.
struct SpatialWindow {
  std::size_t rows = 0, cols = 0, box = 1;
  double pitch_src_um = 0;
};
SpatialWindow spatial_window(const ImportSettings& s, const Optics& optics, std::size_t H, std::size_t W) {
  const std::size_t Ny = optics.rows, Nx = optics.cols;
  SpatialWindow w;
  std::size_t &win_r = w.rows, &win_c = w.cols, &box = w.box;
  win_r = H, win_c = W, w.pitch_src_um = s.optics.pitch_um;
  if (s.fit == SpatialFit::none) {
    if (H != Ny || W != Nx)
      throw Error("import.fit", "the views are " + dims(H, W) + " but the SLM is " + dims(Ny, Nx) +
                                    ": choose a centre crop or a resample");
  } else if (s.fit == SpatialFit::crop) {
    if (H < Ny || W < Nx)
      throw Error("import.fit", "cannot crop " + dims(H, W) + " views to the " + dims(Ny, Nx) +
                                    " SLM (the views are smaller): resample instead");
    win_r = Ny, win_c = Nx;
  } else {
    // The largest centred window of the SLM's aspect ratio.
    if (double(W) * double(Ny) > double(H) * double(Nx))
      win_c = std::size_t(std::llround(double(H) * double(Nx) / double(Ny)));
    else
      win_r = std::size_t(std::llround(double(W) * double(Ny) / double(Nx)));
    // resample_pixels is bilinear without a prefilter: reduce by the integer part of a ≥ 2× factor with a box first.
    const double factor = std::min(double(win_r) / double(Ny), double(win_c) / double(Nx));
    if (factor >= 2) {
      box = std::size_t(std::floor(factor));
      win_r -= win_r % box, win_c -= win_c % box;
    }
    w.pitch_src_um = s.optics.pitch_um * std::sqrt(double(Ny) * double(Nx) / (double(win_r) * double(win_c)));
  }
  return w;
}

// Step 6 of import_lightfield: every view decoded, checked against the centre view `first`, re-centred (read at
// p − d0·Δ, Δ its offset in source view steps) and cropped in one bilinear pass over the full source, so the
// window uses real pixels where the shift brings them in.
void decode_views(const ImportSettings& s, const std::vector<std::string>& files, std::size_t centre,
                  const ViewImage& first, const std::vector<std::size_t>& rows_kept,
                  const std::vector<std::size_t>& cols_kept, std::size_t Ro, std::size_t Co, double ox, double oy,
                  LightField& lf) {
  const std::size_t H = first.image.rows, W = first.image.cols, VC = cols_kept.size(), VR = rows_kept.size();
  const std::size_t win_r = lf.rows(), win_c = lf.cols();
  const double rc = 0.5 * double(Ro - 1), cc = 0.5 * double(Co - 1);
  detail::parallel_for(VR * VC, [&](std::size_t k) {
    const std::size_t i = k / VC, j = k % VC;
    ViewImage other;
    const ViewImage* v = &first;
    if (k != centre) {
      other = read_view_image(files[k], s.bit_depth, s.transfer);
      v = &other;
      if (other.image.rows != H || other.image.cols != W || other.image.channels != first.image.channels)
        throw Error(files[k], "is " + dims(other.image.rows, other.image.cols) + " with " +
                                  std::to_string(other.image.channels.size()) + " channel(s); the centre view " +
                                  files[centre] + " is " + dims(H, W) + " with " +
                                  std::to_string(first.image.channels.size()) + ": every view must match");
      if (other.format != first.format || other.bit_depth != first.bit_depth)
        throw Error(files[k], std::string("is ") + to_string(other.format) +
                                  (other.bit_depth ? " " + std::to_string(other.bit_depth) + "-bit" : "") +
                                  "; the centre view " + files[centre] + " is " + to_string(first.format) +
                                  (first.bit_depth ? " " + std::to_string(first.bit_depth) + "-bit" : ""));
    }
    const double dy = -s.zero_disparity_px * (double(rows_kept[i]) - rc);
    const double dx = -s.zero_disparity_px * (double(cols_kept[j]) - cc);
    for (std::size_t c = 0; c < lf.channel_count(); ++c)
      shifted_window(v->image.channel(c), H, W, lf.plane(i, j, c), win_r, win_c, ox + dx, oy + dy);
  });
}

ImportResult import_lightfield(const ImportSettings& s) {
  s.validate();
  const ViewPattern pattern = ViewPattern::parse(s.pattern, "import.pattern");
  if (pattern.uses_index() && s.grid_rows == 0)
    throw Error("import.grid", "the pattern '" + s.pattern + "' numbers views by {index}: give the grid (rows × cols)");
  std::error_code ec;
  if (!fs::is_directory(s.folder, ec)) throw Error(s.folder, "no such folder");
  const fs::path folder(s.folder);

  // 1. Which file is which view.
  std::size_t R = 0, C = 0;
  const std::vector<std::string> file_of = view_files(s, pattern, R, C);
  auto path_of = [&](const std::string& name) { return (folder / name).string(); };

  // 2. Orientation, then the angular selection on holocl's grid.
  const std::size_t Ro = s.transpose ? C : R, Co = s.transpose ? R : C;
  auto file_at = [&](std::size_t i, std::size_t j) {
    if (s.flip_rows) i = Ro - 1 - i;
    if (s.flip_cols) j = Co - 1 - j;
    return s.transpose ? file_of[j * C + i] : file_of[i * C + j];
  };
  const auto rows_kept = centred_selection(Ro, s.view_step, s.block_rows, "view rows");
  const auto cols_kept = centred_selection(Co, s.view_step, s.block_cols, "view columns");
  const double b_src = s.baseline_mm > 0 ? s.baseline_mm : s.optics.eyebox_min_mm() / double(std::max(Ro, Co) - 1);

  // 3. The disparity map is small: read it before the views so that its errors come first.
  ImportResult res;
  res.grid_rows = Ro, res.grid_cols = Co;
  res.zero_disparity_px = s.zero_disparity_px;
  if (s.disparity_range) res.disparity_range = s.disparity_range;
  if (!s.disparity_map.empty()) {
    const Image map = read_pfm(s.disparity_map);
    double lo = INFINITY, hi = -INFINITY;
    for (float v : map.data)
      if (std::isfinite(v)) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
    if (!(lo <= hi)) throw Error(s.disparity_map, "holds no finite disparity");
    res.disparity_range = std::pair<double, double>{lo, hi};
  }

  // 4. Decode: the centre view first fixes size, channels, format and depth; the others must agree.
  const std::size_t VR = rows_kept.size(), VC = cols_kept.size();
  for (std::size_t i = 0; i < VR; ++i)
    for (std::size_t j = 0; j < VC; ++j) res.files.push_back(path_of(file_at(rows_kept[i], cols_kept[j])));
  const std::size_t centre = (VR / 2) * VC + VC / 2;
  const ViewImage first = read_view_image(res.files[centre], s.bit_depth, s.transfer);
  const std::size_t H = first.image.rows, W = first.image.cols;
  res.source_rows = H, res.source_cols = W;
  res.format = first.format;
  res.bit_depth = first.bit_depth;
  res.transfer = s.transfer != Transfer::automatic
                     ? s.transfer
                     : (first.format == ImageFormat::exr ? Transfer::linear : Transfer::srgb);

  // 5. The spatial fit: the window of the source each view becomes, and the source pixel's size on the SLM.
  res.optics = s.optics;
  if (s.slm_from_views) {
    res.optics.rows = H, res.optics.cols = W;
    res.optics.validate();
  }
  const std::size_t Ny = res.optics.rows, Nx = res.optics.cols;
  const SpatialWindow fit = spatial_window(s, res.optics, H, W);
  const std::size_t win_r = fit.rows, win_c = fit.cols, box = fit.box;
  const double pitch_src_um = fit.pitch_src_um;
  if (win_r < 1 || win_c < 1) throw Error("import.fit", "the views leave no pixels for the SLM's aspect ratio");
  const double oy = 0.5 * double(H - win_r), ox = 0.5 * double(W - win_c);
  res.mm_per_disparity_px = s.optics.f1_mm * pitch_src_um * 1e-3 / b_src;
  if (res.disparity_range)
    res.depth_range_mm =
        std::pair<double, double>{res.depth_mm(res.disparity_range->first), res.depth_mm(res.disparity_range->second)};

  LightFieldGeometry g;
  g.view_rows = VR, g.view_cols = VC;
  g.baseline_mm = b_src * double(s.view_step);
  g.pitch_um = pitch_src_um;
  g.f1_mm = s.optics.f1_mm;
  LightField lf(g, win_r, win_c, first.image.channels);

  // 6. Every view: decode, check, re-centre and crop.
  decode_views(s, res.files, centre, first, rows_kept, cols_kept, Ro, Co, ox, oy, lf);

  // 7. Resample to the SLM; its pitch is then the SLM's (the window was cut to the SLM's aspect ratio).
  if (s.fit == SpatialFit::resample) {
    if (box > 1) lf = box_filter(lf, box);
    if (lf.rows() != Ny || lf.cols() != Nx) lf = resample_pixels(lf, Ny, Nx);
    LightFieldGeometry og = lf.geometry();
    og.pitch_um = s.optics.pitch_um;
    lf.set_geometry(og);
  }
  lf.validate("import of " + s.folder);
  res.lightfield = std::move(lf);
  return res;
}

}  // namespace holocl

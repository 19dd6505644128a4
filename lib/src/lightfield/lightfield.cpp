#include "holocl/lightfield.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "holocl/device.hpp"
#include "holocl/error.hpp"
#include "runtime/parallel.hpp"
#include "runtime/format.hpp"

namespace bc = boost::compute;

namespace holocl {

namespace {

std::string num(double v) { return detail::format_number(v, 7); }

}  // namespace

std::string view_name(std::size_t i, std::size_t j) { return "r" + std::to_string(i) + "_c" + std::to_string(j); }

LightFieldGeometry LightFieldGeometry::for_optics(const Optics& optics, std::size_t view_rows, std::size_t view_cols) {
  optics.validate();
  LightFieldGeometry g;
  g.view_rows = view_rows;
  g.view_cols = view_cols;
  if (view_rows < 2 || view_cols < 2)
    throw Error("light-field views", "expected at least 2 views per axis, got " + std::to_string(view_rows) + "×" +
                                         std::to_string(view_cols));
  g.baseline_mm = optics.eyebox_min_mm() / double(std::max(view_rows, view_cols) - 1);
  g.pitch_um = optics.pitch_um;
  g.f1_mm = optics.f1_mm;
  return g;
}

void LightFieldGeometry::validate(const std::string& where) const {
  if (view_rows < 2 || view_cols < 2 || view_rows > 1024 || view_cols > 1024)
    throw Error(
        where, "expected 2 to 1024 views per axis, got " + std::to_string(view_rows) + "×" + std::to_string(view_cols));
  auto positive = [&](double v, const char* what, const char* unit) {
    if (!std::isfinite(v) || v <= 0)
      throw Error(where, std::string(what) + " must be a positive number of " + unit + ", got " + num(v));
  };
  positive(baseline_mm, "the baseline", "mm");
  positive(pitch_um, "the pixel pitch", "µm");
  positive(f1_mm, "f1", "mm");
}

LightField::LightField(LightFieldGeometry geometry, std::size_t rows, std::size_t cols,
                       std::vector<std::string> channels)
    : geometry_(geometry), rows_(rows), cols_(cols), channels_(std::move(channels)) {
  validate("light field", false);
  data_.assign(geometry_.views() * view_elements(), 0.0f);
}

void LightField::set_geometry(const LightFieldGeometry& g) {
  if (g.view_rows != geometry_.view_rows || g.view_cols != geometry_.view_cols)
    throw Error("LightField::set_geometry", "the view counts of a light field cannot change");
  g.validate("light field");
  geometry_ = g;
}

void LightField::validate(const std::string& where, bool check_pixels) const {
  geometry_.validate(where);
  if (rows_ == 0 || cols_ == 0 || rows_ > 65536 || cols_ > 65536)
    throw Error(where,
                "expected 1 to 65536 pixels per axis, got " + std::to_string(rows_) + "×" + std::to_string(cols_));
  const bool rgb = channels_ == std::vector<std::string>{"R", "G", "B"};
  if (!rgb && channels_.size() != 1) {
    std::string list;
    for (const auto& c : channels_) list += (list.empty() ? "" : ",") + c;
    throw Error(where, "expected channels R,G,B or a single channel, got {" + list + "}");
  }
  if (channels_.size() == 1 && channels_[0].empty()) throw Error(where, "the channel has an empty name");
  if (!data_.empty() && data_.size() != views() * view_elements())
    throw Error(where, "pixel storage does not match views × channels × rows × cols");
  if (!check_pixels) return;
  for (std::size_t i = 0; i < view_rows(); ++i)
    for (std::size_t j = 0; j < view_cols(); ++j)
      for (std::size_t c = 0; c < channel_count(); ++c) {
        const float* p = plane(i, j, c);
        for (std::size_t k = 0; k < pixels(); ++k)
          if (!std::isfinite(p[k]))
            throw Error(where, "view " + view_name(i, j) + " channel " + channels_[c] +
                                   " has a non-finite value at row " + std::to_string(k / cols_) + ", column " +
                                   std::to_string(k % cols_));
      }
}

bc::buffer LightField::upload(Device& device) const {
  const std::size_t bytes = data_.size() * sizeof(float);
  if (bytes == 0) throw Error("light field", "no pixels to upload");
  if (bytes > device.info().max_alloc_bytes)
    throw Error("light field", "needs " + std::to_string(bytes >> 20) +
                                   " MiB on the device, more than its largest "
                                   "allocation of " +
                                   std::to_string(device.info().max_alloc_bytes >> 20) + " MiB");
  bc::buffer b(device.context(), bytes, bc::buffer::read_only);
  device.queue().enqueue_write_buffer(b, 0, bytes, data_.data());
  return b;
}

Image LightField::view_image(std::size_t i, std::size_t j) const {
  if (i >= view_rows() || j >= view_cols()) throw Error("light field", "no view " + view_name(i, j));
  Image img(rows_, cols_, channels_);
  std::copy(view(i, j), view(i, j) + view_elements(), img.data.begin());
  return img;
}

// --- Resampling ----------------------------------------------------------------------------------------------------

LightField resample_views(const LightField& lf, std::size_t view_rows, std::size_t view_cols, double baseline_mm) {
  const LightFieldGeometry& src = lf.geometry();
  if (view_rows < 2 || view_cols < 2)
    throw Error("resample_views", "expected at least 2 views per axis, got " + std::to_string(view_rows) + "×" +
                                      std::to_string(view_cols));
  LightFieldGeometry g = src;
  g.view_rows = view_rows;
  g.view_cols = view_cols;
  g.baseline_mm = baseline_mm > 0 ? baseline_mm
                                  : src.baseline_mm * double(std::max(src.view_rows, src.view_cols) - 1) /
                                        double(std::max(view_rows, view_cols) - 1);
  LightField out(g, lf.rows(), lf.cols(), lf.channels());
  // Fractional source index of a new view; a position a hair outside the hull (rounding of b) snaps onto it.
  auto locate = [&](double pos_mm, std::size_t n_src, const char* axis) {
    double a = pos_mm / src.baseline_mm + 0.5 * double(n_src - 1);
    const double eps = 1e-9;
    if (a < -eps || a > double(n_src - 1) + eps)
      throw Error("resample_views", std::string("a new view at ") + axis + " = " + num(pos_mm) +
                                        " mm lies outside the source views, which span ±" +
                                        num(0.5 * double(n_src - 1) * src.baseline_mm) + " mm");
    a = std::clamp(a, 0.0, double(n_src - 1));
    std::size_t k = std::min<std::size_t>(std::size_t(std::floor(a)), n_src - 2);
    double t = a - double(k);
    if (t < eps) t = 0;  // exactly on a source view: copy it bit for bit
    if (t > 1 - eps) t = 1;
    return std::pair{k, t};
  };
  detail::parallel_for(view_rows * view_cols, [&](std::size_t v) {
    const std::size_t i = v / view_cols, j = v % view_cols;
    const auto [r0, ty] = locate(g.view_y_mm(i), src.view_rows, "y");
    const auto [c0, tx] = locate(g.view_x_mm(j), src.view_cols, "x");
    const float w00 = float((1 - ty) * (1 - tx)), w01 = float((1 - ty) * tx), w10 = float(ty * (1 - tx)),
                w11 = float(ty * tx);
    const float *a = lf.view(r0, c0), *b = lf.view(r0, c0 + 1), *c = lf.view(r0 + 1, c0), *d = lf.view(r0 + 1, c0 + 1);
    float* o = out.view(i, j);
    // A new view exactly on a source view is that view, bit for bit.
    for (auto [w, s] : {std::pair{w00, a}, {w01, b}, {w10, c}, {w11, d}})
      if (w == 1.0f) {
        std::copy(s, s + lf.view_elements(), o);
        return;
      }
    for (std::size_t k = 0; k < lf.view_elements(); ++k) {
      float s = 0;
      if (w00 != 0) s += w00 * a[k];
      if (w01 != 0) s += w01 * b[k];
      if (w10 != 0) s += w10 * c[k];
      if (w11 != 0) s += w11 * d[k];
      o[k] = s;
    }
  });
  return out;
}

LightField resample_pixels(const LightField& lf, std::size_t rows, std::size_t cols) {
  if (rows == 0 || cols == 0 || rows > 65536 || cols > 65536)
    throw Error("resample_pixels",
                "expected 1 to 65536 pixels per axis, got " + std::to_string(rows) + "×" + std::to_string(cols));
  const double sy = double(lf.rows()) / double(rows), sx = double(lf.cols()) / double(cols);
  if (std::fabs(sy / sx - 1) > 5e-3)
    throw Error("resample_pixels", "resampling " + std::to_string(lf.rows()) + "×" + std::to_string(lf.cols()) +
                                       " to " + std::to_string(rows) + "×" + std::to_string(cols) +
                                       " changes the aspect ratio and would make pixels non-square; crop first");
  LightFieldGeometry g = lf.geometry();
  g.pitch_um = lf.geometry().pitch_um * sx;
  LightField out(g, rows, cols, lf.channels());
  struct Tap {
    std::size_t i0, i1;
    float t;
  };
  auto taps = [](std::size_t n_dst, std::size_t n_src, double s) {
    std::vector<Tap> v(n_dst);
    for (std::size_t k = 0; k < n_dst; ++k) {
      const double a = std::clamp((double(k) + 0.5) * s - 0.5, 0.0, double(n_src - 1));
      const std::size_t i0 = std::size_t(std::floor(a));
      v[k] = {i0, std::min(i0 + 1, n_src - 1), float(a - double(i0))};
    }
    return v;
  };
  const auto ty = taps(rows, lf.rows(), sy), tx = taps(cols, lf.cols(), sx);
  const std::size_t planes = lf.views() * lf.channel_count();
  detail::parallel_for(planes, [&](std::size_t p) {
    const float* src = lf.data().data() + p * lf.pixels();
    float* dst = out.data().data() + p * out.pixels();
    for (std::size_t r = 0; r < rows; ++r) {
      const float* a = src + ty[r].i0 * lf.cols();
      const float* b = src + ty[r].i1 * lf.cols();
      const float t = ty[r].t;
      for (std::size_t c = 0; c < cols; ++c) {
        const Tap& x = tx[c];
        const float top = a[x.i0] + x.t * (a[x.i1] - a[x.i0]);
        const float bot = b[x.i0] + x.t * (b[x.i1] - b[x.i0]);
        dst[r * cols + c] = top + t * (bot - top);
      }
    }
  });
  return out;
}

LightField conform(LightField lf, const Optics& optics, const std::string& where) {
  optics.validate();
  const LightFieldGeometry& g = lf.geometry();
  // Attributes are stored as float32: compare lengths to a relative 1e-5, far above that rounding (6e-8).
  auto same = [](double a, double b) { return std::fabs(a - b) <= 1e-5 * std::max(std::fabs(a), std::fabs(b)); };
  if (!same(g.f1_mm, optics.f1_mm))
    throw Error(where, "was made for f1 = " + num(g.f1_mm) + " mm but the optics have f1 = " + num(optics.f1_mm) +
                           " mm: its disparities would not match the coherent model");
  const std::size_t n = optics.channels(), m = lf.channel_count();
  if (!(m == 1 || m == n))
    throw Error(where, "has " + std::to_string(m) + " channels but the optics have " + std::to_string(n) +
                           (n == 1 ? " wavelength; expected a single-channel light field"
                                   : " wavelengths; expected " + std::to_string(n) +
                                         " (one per wavelength) or 1 (replicated to every colour)"));
  if (lf.rows() == optics.rows && lf.cols() == optics.cols) {
    if (!same(g.pitch_um, optics.pitch_um))
      throw Error(where, "has the SLM's size but a pixel pitch of " + num(g.pitch_um) + " µm, not the SLM's " +
                             num(optics.pitch_um) + " µm");
    return lf;
  }
  const double fov_x = g.pitch_um * double(lf.cols()), fov_y = g.pitch_um * double(lf.rows());
  const double slm_x = optics.pitch_um * double(optics.cols), slm_y = optics.pitch_um * double(optics.rows);
  // Within half an LF pixel per axis: Eq. 3 defines pitch = SLM size / LF pixels.
  if (std::fabs(fov_x - slm_x) > 0.5 * g.pitch_um || std::fabs(fov_y - slm_y) > 0.5 * g.pitch_um)
    throw Error(where, "covers " + num(fov_y * 1e-3) + " × " + num(fov_x * 1e-3) + " mm (" + std::to_string(lf.rows()) +
                           "×" + std::to_string(lf.cols()) + " pixels of " + num(g.pitch_um) +
                           " µm) but the SLM covers " + num(slm_y * 1e-3) + " × " + num(slm_x * 1e-3) + " mm (" +
                           std::to_string(optics.rows) + "×" + std::to_string(optics.cols) + " of " +
                           num(optics.pitch_um) + " µm); give optics whose SLM matches the light field");
  LightField out = resample_pixels(lf, optics.rows, optics.cols);
  LightFieldGeometry og = out.geometry();
  og.pitch_um = optics.pitch_um;  // equal up to the half-pixel tolerance above; the SLM's value is the truth
  out.set_geometry(og);
  return out;
}

Optics optics_for_lightfield(const LightField& lf, const ExrAttributes& attributes, const std::string& where) {
  if (auto it = attributes.strings.find("holocl.optics"); it != attributes.strings.end())
    return Optics::from_json(it->second, where + " (holocl.optics)");
  Optics o;
  o.rows = lf.rows();
  o.cols = lf.cols();
  o.pitch_um = lf.geometry().pitch_um;
  o.f1_mm = lf.geometry().f1_mm;
  if (lf.channel_count() == 1) o.wavelengths_nm = {520.0}, o.phase_range_pi = {2.0};
  o.validate();
  return o;
}

}  // namespace holocl

// Registration of the camera onto the model grid (docs/calibration.md, "Registration"): the dot pattern, the dots
// found in its capture (OpenCV), the homography, and every capture resampled onto the model grid.
#include "calibrate/registration.hpp"

#include <algorithm>
#include <cmath>

#include "holocl/calibrate.hpp"
#include "holocl/error.hpp"

#ifdef HOLOCL_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#endif

namespace holocl {

double detail::dot_spacing(std::size_t rows, std::size_t cols) {
  return std::max(8.0, std::round(double(std::min(rows, cols)) / 10.0));
}

std::vector<std::array<double, 2>> detail::dot_centres(std::size_t rows, std::size_t cols) {
  const double s = dot_spacing(rows, cols);
  const std::size_t nx = std::max<std::size_t>(2, std::size_t(double(cols) / s)),
                    ny = std::max<std::size_t>(2, std::size_t(double(rows) / s));
  std::vector<std::array<double, 2>> dots;
  for (std::size_t i = 0; i < ny; ++i)
    for (std::size_t j = 0; j < nx; ++j)
      dots.push_back({0.5 * double(cols - 1) + (double(j) - 0.5 * double(nx - 1)) * s,
                      0.5 * double(rows - 1) + (double(i) - 0.5 * double(ny - 1)) * s});
  return dots;
}

std::vector<float> detail::dot_phase(std::size_t rows, std::size_t cols,
                                     const std::vector<std::array<double, 2>>& dots) {
  std::vector<float> phase(rows * cols);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) phase[r * cols + c] = (r + c) % 2 ? float(M_PI) : 0.0f;
  const double radius = dot_spacing(rows, cols) / 5.0;
  for (const auto& d : dots)
    for (long r = long(std::floor(d[1] - radius)); r <= long(std::ceil(d[1] + radius)); ++r)
      for (long c = long(std::floor(d[0] - radius)); c <= long(std::ceil(d[0] + radius)); ++c)
        if (r >= 0 && c >= 0 && r < long(rows) && c < long(cols) &&
            std::hypot(double(c) - d[0], double(r) - d[1]) <= radius)
          phase[std::size_t(r) * cols + std::size_t(c)] = 0;
  return phase;
}

void detail::lanczos_weights(double t, double w[lanczos_taps]) {
  const double a = lanczos_taps / 2;
  double sum = 0;
  for (int i = 0; i < lanczos_taps; ++i) {
    const double x = t - double(i - (lanczos_taps / 2 - 1));
    w[i] = std::fabs(x) < 1e-12 ? 1.0 : a * std::sin(M_PI * x) * std::sin(M_PI * x / a) / (M_PI * M_PI * x * x);
    sum += w[i];
  }
  for (int i = 0; i < lanczos_taps; ++i) w[i] /= sum;
}

bool detail::lanczos_sample(const float* src, long rows, long cols, double x, double y, double& out,
                            const double* outside) {
  if (!std::isfinite(x) || !std::isfinite(y)) return false;
  const long x0 = long(std::floor(x)) - (lanczos_taps / 2 - 1), y0 = long(std::floor(y)) - (lanczos_taps / 2 - 1);
  const bool inside = x0 >= 0 && y0 >= 0 && x0 + lanczos_taps <= cols && y0 + lanczos_taps <= rows;
  if (!inside && !outside) return false;
  double wx[lanczos_taps], wy[lanczos_taps];
  lanczos_weights(x - std::floor(x), wx);
  lanczos_weights(y - std::floor(y), wy);
  double s = 0;
  for (int i = 0; i < lanczos_taps; ++i) {
    const long r = y0 + i;
    double row = 0;
    for (int j = 0; j < lanczos_taps; ++j) {
      const long c = x0 + j;
      row += wx[j] * (r < 0 || c < 0 || r >= rows || c >= cols ? *outside : double(src[r * cols + c]));
    }
    s += wy[i] * row;
  }
  out = s;
  return true;
}

std::array<double, 2> detail::apply_homography(const std::array<double, 9>& h, double x, double y) {
  const double w = h[6] * x + h[7] * y + h[8];
  return {(h[0] * x + h[1] * y + h[2]) / w, (h[3] * x + h[4] * y + h[5]) / w};
}

std::array<double, 9> detail::invert_homography(const std::array<double, 9>& h) {
  return {h[4] * h[8] - h[5] * h[7], h[2] * h[7] - h[1] * h[8], h[1] * h[5] - h[2] * h[4],
          h[5] * h[6] - h[3] * h[8], h[0] * h[8] - h[2] * h[6], h[2] * h[3] - h[0] * h[5],
          h[3] * h[7] - h[4] * h[6], h[1] * h[6] - h[0] * h[7], h[0] * h[4] - h[1] * h[3]};
}

std::array<double, 9> homography_from(const std::vector<double>& v, const std::string& what) {
  if (v.size() != 6 && v.size() != 9)
    throw Error(what, "expected 6 (affine) or 9 (homography) numbers, got " + std::to_string(v.size()));
  std::array<double, 9> h = {0, 0, 0, 0, 0, 0, 0, 0, 1};
  std::copy(v.begin(), v.end(), h.begin());
  return h;
}

namespace {

using detail::apply_homography;

#ifdef HOLOCL_OPENCV

struct Blob {
  double u, v;
};

// The background (the median) and the blobs well above it relative to their neighbourhood's peak, at their
// components' centroids. `widest`: twice the expected dot spacing; wider components are not dots.
std::vector<Blob> find_blobs(const cv::Mat& gray, double widest, double& bg) {
  std::vector<float> sorted(gray.begin<float>(), gray.end<float>());
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  bg = sorted[sorted.size() / 2];
  double peak = 0;
  cv::minMaxLoc(gray, nullptr, &peak);
  if (!(peak > bg)) return {};
  // 60 % of the way from the background to the brightest pixel within 3/4 of a dot spacing: the beam dims the
  // outer dots, and the zero order's fringes between dots stay under their neighbouring dot's level.
  const int k = 2 * int(std::lround(0.375 * widest)) + 1;
  cv::Mat local;
  cv::dilate(gray, local, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  cv::Mat bin = (gray - bg) > 0.6 * (local - bg), lit = (local - bg) > 0.1 * (peak - bg);
  bin &= lit;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  // The zero order's interference with the scattered light leaves specks between the dots: components under
  // 40 % of the median area are not dots.
  std::vector<int> areas;
  for (int k = 1; k < n; ++k) areas.push_back(stats.at<int>(k, cv::CC_STAT_AREA));
  if (areas.empty()) return {};
  std::vector<int> sorted_areas = areas;
  std::nth_element(sorted_areas.begin(), sorted_areas.begin() + long(sorted_areas.size() / 2), sorted_areas.end());
  const double smallest = 0.4 * sorted_areas[sorted_areas.size() / 2];
  std::vector<Blob> blobs;
  for (int k = 1; k < n; ++k)
    if (stats.at<int>(k, cv::CC_STAT_WIDTH) <= widest && stats.at<int>(k, cv::CC_STAT_HEIGHT) <= widest &&
        areas[std::size_t(k - 1)] >= smallest)
      blobs.push_back({centroids.at<double>(k, 0), centroids.at<double>(k, 1)});
  return blobs;
}

// Each blob centred by an intensity-weighted centroid over a disk of a third of the dot spacing, refined three
// times: the dot's blur is symmetric about its centre, so the window's own symmetry leaves the centroid unbiased.
void refine_blobs(const cv::Mat& gray, double bg, double spacing, std::vector<Blob>& blobs) {
  const double window = spacing / 3;
  for (Blob& b : blobs)
    for (int it = 0; it < 3; ++it) {
      double su = 0, sv = 0, sw = 0;
      for (int r = std::max(0, int(std::floor(b.v - window)));
           r <= std::min(gray.rows - 1, int(std::ceil(b.v + window))); ++r)
        for (int c = std::max(0, int(std::floor(b.u - window)));
             c <= std::min(gray.cols - 1, int(std::ceil(b.u + window))); ++c) {
          if (std::hypot(c - b.u, r - b.v) > window) continue;
          const double w = std::max(0.0, double(gray.at<float>(r, c)) - bg);
          su += w * c;
          sv += w * r;
          sw += w;
        }
      if (sw <= 0) break;
      b.u = su / sw;
      b.v = sv / sw;
    }
}

// The first guess: the dots' bounding box onto the blobs' (the camera sees the whole grid, upright to a few
// degrees, at any scale and position).
std::array<double, 9> bounding_box_map(const std::vector<std::array<double, 2>>& dots, const std::vector<Blob>& blobs) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
  for (const auto& d : dots) {
    x0 = std::min(x0, d[0]), x1 = std::max(x1, d[0]);
    y0 = std::min(y0, d[1]), y1 = std::max(y1, d[1]);
  }
  for (const Blob& b : blobs) {
    u0 = std::min(u0, b.u), u1 = std::max(u1, b.u);
    v0 = std::min(v0, b.v), v1 = std::max(v1, b.v);
  }
  const double sx = (u1 - u0) / std::max(x1 - x0, 1e-9), sy = (v1 - v0) / std::max(y1 - y0, 1e-9);
  return {sx, 0, u0 - sx * x0, 0, sy, v0 - sy * y0, 0, 0, 1};
}

// Similarity taking the points' centroid to 0 and their mean distance to √2 (Hartley's normalization).
cv::Matx33d normalizer(const std::vector<std::array<double, 2>>& p) {
  double cx = 0, cy = 0, d = 0;
  for (const auto& q : p) {
    cx += q[0];
    cy += q[1];
  }
  cx /= double(p.size());
  cy /= double(p.size());
  for (const auto& q : p) d += std::hypot(q[0] - cx, q[1] - cy);
  const double s = std::sqrt(2.0) * double(p.size()) / std::max(d, 1e-12);
  return {s, 0, -s * cx, 0, s, -s * cy, 0, 0, 1};
}

// The homography taking `from` to `to` in the least-squares sense (normalized DLT).
std::array<double, 9> fit_homography(const std::vector<std::array<double, 2>>& from,
                                     const std::vector<std::array<double, 2>>& to) {
  const cv::Matx33d tf = normalizer(from), tt = normalizer(to);
  cv::Mat a(int(2 * from.size()), 9, CV_64F, cv::Scalar(0));
  for (std::size_t i = 0; i < from.size(); ++i) {
    const cv::Vec3d p = tf * cv::Vec3d(from[i][0], from[i][1], 1), q = tt * cv::Vec3d(to[i][0], to[i][1], 1);
    double* r0 = a.ptr<double>(int(2 * i));
    double* r1 = a.ptr<double>(int(2 * i + 1));
    const double x = p[0], y = p[1], u = q[0], v = q[1];
    const double row0[9] = {-x, -y, -1, 0, 0, 0, u * x, u * y, u}, row1[9] = {0, 0, 0, -x, -y, -1, v * x, v * y, v};
    std::copy(row0, row0 + 9, r0);
    std::copy(row1, row1 + 9, r1);
  }
  cv::Mat h;
  cv::SVD::solveZ(a, h);
  const cv::Matx33d hn(h.ptr<double>()), full = tt.inv() * hn * tf;
  std::array<double, 9> out;
  for (int i = 0; i < 9; ++i) out[std::size_t(i)] = full.val[i] / full.val[8];
  return out;
}

#endif

}  // namespace

bool registration_available() {
#ifdef HOLOCL_OPENCV
  return true;
#else
  return false;
#endif
}

Registration register_dots(const Image& capture, const RegistrationShot& shot, std::size_t rows, std::size_t cols,
                           const std::string& where) {
#ifndef HOLOCL_OPENCV
  (void)capture;
  (void)shot;
  (void)rows;
  (void)cols;
  throw Error(where,
              "this holocl was built without OpenCV: registration needs libopencv-imgproc-dev "
              "(scripts/setup.sh installs it) and a fresh CMake configure");
#else
  if (shot.dots.size() < 4) throw Error(where + ".dots", "expected at least 4 dots");
  Registration r;
  r.camera_rows = capture.rows;
  r.camera_cols = capture.cols;
  r.dots = shot.dots.size();
  // One colour: each colour's Fourier-plane tilt shifts its dots (lateral colour is the display's, for the fit to
  // find), so the camera's geometry comes from the middle one (G of R, G, B) alone.
  const std::size_t channel = capture.channels.size() / 2;
  cv::Mat gray(int(capture.rows), int(capture.cols), CV_32F, const_cast<float*>(capture.channel(channel)));
  // Components up to twice the dot spacing scaled by the frames' size ratio may be dots; the bounding boxes then
  // give the scale, the blobs are centred at it, each dot is matched to its nearest blob, the homography fitted,
  // and the dots matched again through it.
  const double ratio = std::sqrt(double(capture.cols) / double(cols) * double(capture.rows) / double(rows));
  double bg = 0;
  std::vector<Blob> blobs = find_blobs(gray, 2 * detail::dot_spacing(rows, cols) * ratio, bg);
  if (blobs.size() < 4)
    throw Error(where, "found " + std::to_string(blobs.size()) +
                           " bright blobs: expected the capture of the dot pattern (" +
                           std::to_string(shot.dots.size()) + " dots)");
  r.homography = bounding_box_map(shot.dots, blobs);
  const double spacing = detail::dot_spacing(rows, cols) * std::sqrt(std::fabs(r.homography[0] * r.homography[4]));
  refine_blobs(gray, bg, spacing, blobs);
  std::vector<std::array<double, 2>> from, to;
  for (int pass = 0; pass < 3; ++pass) {
    from.clear();
    to.clear();
    const double reach = (pass == 0 ? 0.35 : 0.25) * spacing;
    for (const auto& d : shot.dots) {
      const std::array<double, 2> p = apply_homography(r.homography, d[0], d[1]);
      const Blob* best = nullptr;
      double best_d = reach;
      for (const Blob& b : blobs) {
        const double dist = std::hypot(b.u - p[0], b.v - p[1]);
        if (dist < best_d) {
          best_d = dist;
          best = &b;
        }
      }
      if (best) {
        from.push_back(d);
        to.push_back({best->u, best->v});
      }
    }
    const std::size_t needed = std::max<std::size_t>(4, (3 * shot.dots.size() + 4) / 5);
    if (to.size() < needed)
      throw Error(where, "found " + std::to_string(blobs.size()) + " blobs and matched " + std::to_string(to.size()) +
                             " of the pattern's " + std::to_string(shot.dots.size()) + " dots: expected at least " +
                             std::to_string(needed) +
                             " (a capture that sees the whole dot grid, upright to within a few degrees)");
    r.homography = fit_homography(from, to);
  }
  double ss = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const std::array<double, 2> p = apply_homography(r.homography, from[i][0], from[i][1]);
    ss += std::pow(p[0] - to[i][0], 2) + std::pow(p[1] - to[i][1], 2);
  }
  r.matched = from.size();
  r.rms_px = std::sqrt(ss / double(from.size()));
  if (!(r.rms_px < 0.5))
    throw Error(where, "the homography fits the " + std::to_string(r.matched) + " matched dots to " +
                           std::to_string(r.rms_px) +
                           " px RMS: expected under 0.5 px (a camera that sees the SLM through a lens with distortion, "
                           "or blobs that are not the dots)");
  return r;
#endif
}

Image resample_to_model(const Image& capture, const Registration& r, std::size_t rows, std::size_t cols,
                        std::vector<std::uint8_t>* valid) {
  Image out(rows, cols, capture.channels);
  if (valid) valid->assign(rows * cols, 0);
  const long W = long(capture.cols), H = long(capture.rows);
  // The model is periodic and the bench is not: within a kernel's reach of the SLM image's edge the camera sees the
  // image's own edge (its blur spilling out, darkness beyond), where the model wraps the other side in. Masked.
  const std::size_t margin = detail::lanczos_taps / 2;
  for (std::size_t y = 0; y < rows; ++y)
    for (std::size_t x = 0; x < cols; ++x) {
      const std::array<double, 2> p = apply_homography(r.homography, double(x), double(y));
      bool seen = x >= margin && y >= margin && x + margin < cols && y + margin < rows;
      for (std::size_t c = 0; c < capture.channels.size() && seen; ++c) {
        double v = 0;
        seen = detail::lanczos_sample(capture.channel(c), H, W, p[0], p[1], v, nullptr);  // outside: masked
        out.channel(c)[y * cols + x] = float(v);
      }
      if (valid) (*valid)[y * cols + x] = seen ? 1 : 0;
    }
  return out;
}

}  // namespace holocl

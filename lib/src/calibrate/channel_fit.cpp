#include "calibrate/channel_fit.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>

#include "holocl/detail/fftw.hpp"
#include "holocl/error.hpp"
#include "model/display_terms.hpp"
#include "runtime/parallel.hpp"

namespace holocl::detail {
namespace {

using cd = std::complex<double>;
constexpr double two_pi = 2 * M_PI;

long signed_index(std::size_t k, std::size_t n) { return long(k) < long((n + 1) / 2) ? long(k) : long(k) - long(n); }

// The pupil's amplitude at Fourier-plane offset (dx, dy) mm from its centre: kernels/spectrum.cl's
// pupil_amplitude_v in double.
double pupil_amplitude(double X, double Y, const Pupil& p) {
  const double dx = X - p.x, dy = Y - p.y;
  double a;
  if (p.kind == PupilKind::hann) {
    const double h = 0.5 * p.d;
    if (std::fabs(dx) >= h || std::fabs(dy) >= h) return 0;
    const double cx = std::cos(M_PI * dx / p.d), cy = std::cos(M_PI * dy / p.d);
    a = cx * cx * cy * cy;
  } else {
    const double rho = std::hypot(dx, dy), r = 0.5 * p.d;
    if (p.soft_mm > 0) {
      const double t = std::clamp((rho - (r - 0.5 * p.soft_mm)) / p.soft_mm, 0.0, 1.0);
      const double c = std::cos(0.5 * M_PI * t);
      a = t >= 1 ? 0 : c * c;
    } else {
      a = rho <= r ? 1 : 0;
    }
  }
  if (p.filter_radius_mm > 0 && X * X + Y * Y > p.filter_radius_mm * p.filter_radius_mm) a = 0;
  return a;
}

// 10·log10(peak²/MSE) of one shot; a shot the model gets no light through (a shorter colour outside the pupil:
// Σ I² = 0) has no score.
double shot_psnr(double ii, double count, double sse, double peak) {
  return ii > 0 && count > 0 && sse > 0 ? 10 * std::log10(peak * peak * count / sse) : std::nan("");
}

}  // namespace

void check_calibratable(const Optics& optics, const std::string& what) {
  if (optics.lines() > 1)
    throw Error(what, "the display fit models one spectral line per colour; remove \"spectrum\" (got " +
                          std::to_string(optics.lines()) + " lines)");
  if (optics.slm.fringing())
    throw Error(what, "the display fit does not model SLM fringing; remove slm.fringing from the optics");
}

bool is_png_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
  return ext == ".png";
}

ChannelFit::ChannelFit(const Optics& optics, std::size_t c, std::vector<int> noll, std::size_t map_rows,
                       std::size_t map_cols)
    : optics_(optics),
      c_(c),
      rows_(optics.rows),
      cols_(optics.cols),
      mrows_(optics.grid_rows()),
      mcols_(optics.grid_cols()),
      lambda_mm_(optics.wavelength_mm(c)),
      half_diagonal_(0.5 * optics.pitch_mm() * std::hypot(double(optics.rows), double(optics.cols))),
      noll_(std::move(noll)) {
  check_calibratable(optics, "calibrate: optics");
  // D = exp(+i·2π·Σ_fit a_j·Z_j)·D_fixed, D_fixed the optics' own gain with the fitted indices taken out.
  Optics rest = optics;
  if (rest.display.channels.empty()) rest.display.channels.resize(optics.channels());
  DisplayChannel& d = rest.display.channels[c];
  d.zernike_waves.erase(std::remove_if(d.zernike_waves.begin(), d.zernike_waves.end(),
                                       [&](const std::pair<int, double>& t) {
                                         return std::find(noll_.begin(), noll_.end(), t.first) != noll_.end();
                                       }),
                        d.zernike_waves.end());
  FourierMap map;
  if (!optics.display.fourier_map_file.empty()) map = read_fourier_map(optics.display.fourier_map_file, optics);
  map_rows_ = map_rows;
  map_cols_ = map_rows > 0 ? map_cols : 0;
  if (map_rows_ > 0) {  // the fitted map replaces the optics' own in D
    const bool same = map.rows == map_rows_ && map.cols == map_cols_;
    initial_amplitude_ = same ? map.amplitude[c] : std::vector<double>(map_rows_ * map_cols_, 1.0);
    initial_phase_ = same ? map.phase[c] : std::vector<double>(map_rows_ * map_cols_, 0.0);
    map = FourierMap{};
  }
  fixed_ = fourier_gain(rest, c, optics.wavelengths_nm[c], map);
  const double eyebox = optics.eyebox_mm(c), radius = eyebox / std::sqrt(2.0), f1 = optics.f1_mm;
  const double pitch = optics.pitch_mm();
  FourierMap grid;
  grid.rows = map_rows_;
  grid.cols = map_cols_;
  if (map_rows_ > 0) {
    map_weights_.index.resize(16 * mrows_ * mcols_);
    map_weights_.weight.resize(16 * mrows_ * mcols_);
  }
  zernike_.assign(noll_.size(), std::vector<double>(mrows_ * mcols_));
  for (std::size_t k = 0; k < mrows_; ++k) {
    const double y = lambda_mm_ * f1 * double(signed_index(k, mrows_)) / (double(mrows_) * pitch);
    for (std::size_t l = 0; l < mcols_; ++l) {
      const double x = lambda_mm_ * f1 * double(signed_index(l, mcols_)) / (double(mcols_) * pitch);
      for (std::size_t j = 0; j < noll_.size(); ++j)
        zernike_[j][k * mcols_ + l] = zernike(noll_[j], std::hypot(x, y) / radius, std::atan2(y, x));
      if (map_rows_ > 0)
        grid.weights(x, y, eyebox, &map_weights_.index[16 * (k * mcols_ + l)],
                     &map_weights_.weight[16 * (k * mcols_ + l)]);
    }
  }
  std::vector<cd> scratch(mrows_ * mcols_);
  auto* ptr = reinterpret_cast<fftw_complex*>(scratch.data());
  std::lock_guard<std::mutex> lock(fftw_planner_mutex());
  forward_ = fftw_plan_dft_2d(int(mrows_), int(mcols_), ptr, ptr, FFTW_FORWARD, FFTW_ESTIMATE | FFTW_UNALIGNED);
  backward_ = fftw_plan_dft_2d(int(mrows_), int(mcols_), ptr, ptr, FFTW_BACKWARD, FFTW_ESTIMATE | FFTW_UNALIGNED);
  if (!forward_ || !backward_) throw Error("calibrate", "FFTW could not plan the host model's transforms");
}

ChannelFit::~ChannelFit() {
  std::lock_guard<std::mutex> lock(fftw_planner_mutex());
  if (forward_) fftw_destroy_plan(forward_);
  if (backward_) fftw_destroy_plan(backward_);
}

void ChannelFit::transform(std::vector<cd>& x, bool forward) const {
  auto* p = reinterpret_cast<fftw_complex*>(x.data());
  fftw_execute_dft(forward ? forward_ : backward_, p, p);
}

ChannelParams ChannelFit::from_channel(const DisplayChannel& d, bool beam) const {
  ChannelParams p;
  for (int j : noll_) {
    double a = 0;
    for (const auto& t : d.zernike_waves)
      if (t.first == j) a = t.second;
    p.waves.push_back(a);
  }
  p.beam = beam || d.illumination.has_value();
  p.zero = d.zero_order;
  if (d.illumination) {
    const double h = half_diagonal_, x0 = d.illumination->x_mm / h, y0 = d.illumination->y_mm / h;
    p.kappa = h * h / (d.illumination->waist_mm * d.illumination->waist_mm);
    p.beta_x = 2 * p.kappa * x0;
    p.beta_y = 2 * p.kappa * y0;
    p.zero *= std::exp(p.kappa * (x0 * x0 + y0 * y0));
  }
  p.dx = d.pupil_dx_mm;
  p.dy = d.pupil_dy_mm;
  p.dz = d.focus_offset_mm;
  p.map_amplitude = initial_amplitude_;
  p.map_phase = initial_phase_;
  return p;
}

DisplayChannel ChannelFit::to_channel(const ChannelParams& p, const DisplayChannel& base) const {
  DisplayChannel d = base;
  for (std::size_t j = 0; j < noll_.size(); ++j) {
    auto it = std::find_if(d.zernike_waves.begin(), d.zernike_waves.end(),
                           [&](const std::pair<int, double>& t) { return t.first == noll_[j]; });
    if (it != d.zernike_waves.end())
      it->second = p.waves[j];
    else
      d.zernike_waves.emplace_back(noll_[j], p.waves[j]);
  }
  std::sort(d.zernike_waves.begin(), d.zernike_waves.end());
  d.zero_order = p.zero;
  if (p.beam && p.kappa > 0) {
    const double h = half_diagonal_, x0 = p.beta_x / (2 * p.kappa), y0 = p.beta_y / (2 * p.kappa);
    d.illumination = Illumination{x0 * h, y0 * h, h / std::sqrt(p.kappa)};
    d.zero_order = p.zero * std::exp(-p.kappa * (x0 * x0 + y0 * y0));
  } else if (p.beam) {
    d.illumination.reset();
  }
  d.pupil_dx_mm = p.dx;
  d.pupil_dy_mm = p.dy;
  d.focus_offset_mm = p.dz;
  return d;
}

cd ChannelFit::map_at(const ChannelParams& p, std::size_t bin) const {
  double a = 0, ph = 0;
  for (std::size_t k = 16 * bin; k < 16 * bin + 16; ++k) {
    a += map_weights_.weight[k] * p.map_amplitude[map_weights_.index[k]];
    ph += map_weights_.weight[k] * p.map_phase[map_weights_.index[k]];
  }
  return std::polar(a, ph);
}

std::vector<cd> ChannelFit::gain(const ChannelParams& p) const {
  std::vector<cd> d = fixed_;
  for (std::size_t i = 0; i < d.size(); ++i) {
    double w = 0;
    for (std::size_t j = 0; j < noll_.size(); ++j) w += p.waves[j] * zernike_[j][i];
    if (w != 0) d[i] *= std::polar(1.0, two_pi * w);
    if (map_rows_ > 0) d[i] *= map_at(p, i);
  }
  return d;
}

void ChannelFit::slm_field(const ChannelParams& p, const float* phase, std::vector<cd>& u) const {
  u.assign(mrows_ * mcols_, cd(0, 0));
  const double pitch = optics_.pitch_mm(), h = half_diagonal_;
  for (std::size_t r = 0; r < rows_; ++r) {
    const double y = (double(r) - 0.5 * double(rows_ - 1)) * pitch / h;
    for (std::size_t x = 0; x < cols_; ++x) {
      double a = 1;
      if (p.beam) {
        const double xh = (double(x) - 0.5 * double(cols_ - 1)) * pitch / h;
        a = std::exp(-p.kappa * (xh * xh + y * y) + p.beta_x * xh + p.beta_y * y);
      }
      u[r * mcols_ + x] = a * std::polar(1.0, double(phase[r * cols_ + x])) + p.zero;
    }
  }
}

void ChannelFit::pupil_transfer(const Pupil& pupil, std::vector<cd>& g, TransferDerivatives* der) const {
  const std::size_t n = mrows_ * mcols_;
  g.assign(n, cd(0, 0));
  if (der) {
    der->dz.assign(n, cd(0, 0));
    der->dx.assign(n, cd(0, 0));
    der->dy.assign(n, cd(0, 0));
  }
  const double lam = lambda_mm_, dx = optics_.pitch_mm(), f1 = optics_.f1_mm, pz = pupil.z;
  const double bx = 2 * pz / (double(mcols_) * dx), by = 2 * pz / (double(mrows_) * dx);
  const double lim_x = 1 / (lam * std::sqrt(bx * bx + 1)), lim_y = 1 / (lam * std::sqrt(by * by + 1));
  const bool soft_disk = pupil.kind == PupilKind::disk && pupil.soft_mm > 0;
  const double reach = 0.5 * pupil.d + (soft_disk ? 0.5 * pupil.soft_mm : 0.0) + 1e-12;
  for (std::size_t k = 0; k < mrows_; ++k) {
    const double fy = double(signed_index(k, mrows_)) / (double(mrows_) * dx), Y = lam * f1 * fy;
    if (std::fabs(Y - pupil.y) > reach) continue;  // a row the pupil misses: 0 throughout
    for (std::size_t l = 0; l < mcols_; ++l) {
      const double fx = double(signed_index(l, mcols_)) / (double(mcols_) * dx), X = lam * f1 * fx;
      const double a = pupil_amplitude(X, Y, pupil);
      if (a == 0) continue;
      const double f2 = fx * fx + fy * fy, q = lam * lam * f2;
      const double slope = -two_pi * lam * f2 / (1 + std::sqrt(std::max(1 - q, 0.0)));
      const std::size_t i = k * mcols_ + l;
      cd h = 1;
      if (pz != 0) {
        if (!(q < 1 && std::fabs(fx) < lim_x && std::fabs(fy) < lim_y)) continue;
        h = std::polar(1.0, slope * pz);
      }
      g[i] = a * h;
      if (!der) continue;
      der->dz[i] = cd(0, slope) * g[i];
      if (!soft_disk) continue;
      // On the raised-cosine edge a = cos²(π·t/2), t = (ρ − r + s/2)/s: ∂a/∂ρ = −π·sin(π·t)/(2s), and moving the
      // centre by +dx moves ρ by −(X − x)/ρ·dx.
      const double ex = X - pupil.x, ey = Y - pupil.y, rho = std::hypot(ex, ey), s = pupil.soft_mm;
      const double t = (rho - (0.5 * pupil.d - 0.5 * s)) / s;
      if (t <= 0 || t >= 1 || rho == 0) continue;
      const double da_drho = -M_PI * std::sin(M_PI * t) / (2 * s);
      der->dx[i] = (-da_drho * ex / rho) * h;
      der->dy[i] = (-da_drho * ey / rho) * h;
    }
  }
}

ChannelFit::ProbePart ChannelFit::probe_pass(const ChannelParams& p, const std::vector<cd>& d, const Probe& probe,
                                             bool held_out, double norm, bool want_grad, double* scores,
                                             const KeepFn& keep, std::mutex& keep_mutex) const {
  const std::size_t n = mrows_ * mcols_, J = noll_.size();
  const double inv_n = 1.0 / double(n);
  ProbePart part;
  part.g.waves.assign(J, 0.0);
  part.g.map_amplitude.assign(p.map_amplitude.size(), 0.0);
  part.g.map_phase.assign(p.map_phase.size(), 0.0);
  std::vector<cd> v, w, s, acc, gk;
  TransferDerivatives dg;
  slm_field(p, probe.phase, v);
  std::vector<cd> e;  // e^{iφ}·A on the SLM block, for the beam's gradient
  if (want_grad && p.beam) {
    e = v;
    for (cd& x : e) x -= p.zero;
  }
  transform(v, true);
  for (std::size_t i = 0; i < n; ++i) v[i] *= d[i];  // V = D·FFT(u)
  if (want_grad) acc.assign(n, cd(0, 0));
  std::vector<double> image(rows_ * cols_);
  for (std::size_t si = 0; si < probe.shots.size(); ++si) {
    const Shot& shot = probe.shots[si];
    if (shot.held_out != held_out) continue;
    Pupil pu = shot.pupil;
    pu.x += p.dx;
    pu.y += p.dy;
    pu.z += p.dz;
    pupil_transfer(pu, gk, want_grad ? &dg : nullptr);
    w.resize(n);
    for (std::size_t i = 0; i < n; ++i) w[i] = gk[i] * v[i];
    transform(w, false);
    double ic = 0, ii = 0, cc = 0, peak = 0, count = 0;
    for (std::size_t r = 0; r < rows_; ++r)
      for (std::size_t x = 0; x < cols_; ++x) {
        const std::size_t o = r * cols_ + x;
        const double in = std::norm(w[r * mcols_ + x] * inv_n);
        image[o] = in;
        if (shot.mask && !shot.mask[o]) continue;
        const double c = shot.image[o];
        ic += in * c;
        ii += in * in;
        cc += c * c;
        peak = std::max(peak, c);
        count += 1;
      }
    const double g = ii > 0 ? std::max(0.0, ic / ii) : 0.0;
    const double sse = std::max(0.0, cc - 2 * g * ic + g * g * ii);
    part.loss += sse / norm;
    scores[si] = shot_psnr(ii, count, sse, peak);
    if (keep) {
      std::vector<double> pred(image);
      for (double& x : pred) x *= g;
      std::lock_guard<std::mutex> lock(keep_mutex);
      keep(shot, pred);
    }
    if (!want_grad) continue;
    // s = 2·(∂L/∂I)·v with ∂L/∂I = 2·g·(g·I − C)/norm on the unmasked pixels; then S = FFT(s)/N = IFFT^H(s).
    s.assign(n, cd(0, 0));
    for (std::size_t r = 0; r < rows_; ++r)
      for (std::size_t x = 0; x < cols_; ++x) {
        const std::size_t o = r * cols_ + x;
        if (shot.mask && !shot.mask[o]) continue;
        const double t = 2 * g * (g * image[o] - double(shot.image[o])) / norm;
        s[r * mcols_ + x] = 2 * t * w[r * mcols_ + x] * inv_n;
      }
    transform(s, true);
    for (std::size_t i = 0; i < n; ++i) {
      if (gk[i] == cd(0, 0)) continue;
      const cd sk = s[i] * inv_n, sv = std::conj(sk) * v[i];
      // A pupil variable θ moves only G: dL = Re Σ conj(S)·(∂G/∂θ)·V.
      part.g.dz += std::real(sv * dg.dz[i]);
      part.g.dx += std::real(sv * dg.dx[i]);
      part.g.dy += std::real(sv * dg.dy[i]);
      acc[i] += std::conj(gk[i]) * sk;  // W = Σ_shots conj(G)·S, the adjoint of V
    }
  }
  if (!want_grad) return part;
  // ∂L/∂a_j: dV = i·2π·Z_j·V·da_j, so dL = −2π·Σ Z_j·Im(conj(W)·V).
  for (std::size_t i = 0; i < n; ++i) {
    if (acc[i] == cd(0, 0)) continue;
    const double im = std::imag(std::conj(acc[i]) * v[i]);
    for (std::size_t j = 0; j < J; ++j) part.g.waves[j] -= two_pi * zernike_[j][i] * im;
    if (map_rows_ > 0) map_gradient(p, i, acc[i], v[i], part.g);
    acc[i] *= std::conj(d[i]);
  }
  transform(acc, false);  // a = FFT^H(conj(D)·W), the adjoint of u (unnormalized backward transform)
  slm_gradient(p, acc, e, part.g);
  return part;
}

void ChannelFit::slm_gradient(const ChannelParams& p, const std::vector<cd>& a, const std::vector<cd>& e,
                              ChannelGradient& g) const {
  const double pitch = optics_.pitch_mm(), h = half_diagonal_;
  for (std::size_t r = 0; r < rows_; ++r) {
    const double y = (double(r) - 0.5 * double(rows_ - 1)) * pitch / h;
    for (std::size_t x = 0; x < cols_; ++x) {
      const cd ax = a[r * mcols_ + x];
      g.zero += ax;  // Re a toward Re c, Im a toward Im c
      if (!p.beam) continue;
      // du = dA·e^{iφ}: ∂L/∂A = Re(conj(a)·e^{iφ}); e holds A·e^{iφ}, so this times A's log-derivatives.
      const double xh = (double(x) - 0.5 * double(cols_ - 1)) * pitch / h;
      const double da = std::real(std::conj(ax) * e[r * mcols_ + x]);
      g.kappa -= da * (xh * xh + y * y);
      g.beta_x += da * xh;
      g.beta_y += da * y;
    }
  }
}

void ChannelFit::map_gradient(const ChannelParams& p, std::size_t bin, cd w, cd v, ChannelGradient& g) const {
  // V = B·a·e^{iψ} with a, ψ the map's interpolated amplitude and phase: dV = V·(da/a + i·dψ), so
  // ∂L/∂ψ = −Im(conj(W)·V) and ∂L/∂a = Re(conj(W)·V)/a, each spread over the bin's samples by their weights.
  const double a = std::abs(map_at(p, bin));
  const cd wv = std::conj(w) * v;
  for (std::size_t k = 16 * bin; k < 16 * bin + 16; ++k) {
    const double wk = map_weights_.weight[k];
    g.map_phase[map_weights_.index[k]] -= wk * std::imag(wv);
    if (a > 1e-12) g.map_amplitude[map_weights_.index[k]] += wk * std::real(wv) / a;
  }
}

double ChannelFit::evaluate(const ChannelParams& p, const std::vector<Probe>& probes, bool held_out,
                            ChannelGradient* grad, std::vector<double>* psnr, const KeepFn& keep) const {
  const std::size_t J = noll_.size();
  const std::vector<cd> d = gain(p);
  // The normalization Σ_mask C² over the chosen shots, so the loss reads as a relative error.
  double norm = 0;
  std::vector<std::size_t> first(probes.size() + 1, 0);
  for (std::size_t k = 0; k < probes.size(); ++k) {
    first[k + 1] = first[k] + probes[k].shots.size();
    for (const Shot& s : probes[k].shots) {
      if (s.held_out != held_out) continue;
      for (std::size_t i = 0; i < rows_ * cols_; ++i)
        if (!s.mask || s.mask[i]) norm += double(s.image[i]) * double(s.image[i]);
    }
  }
  if (norm <= 0) norm = 1;
  std::vector<ProbePart> parts(probes.size());
  std::vector<double> scores(first.back(), 0.0);
  std::mutex keep_mutex;
  parallel_for(probes.size(), [&](std::size_t k) {
    parts[k] = probe_pass(p, d, probes[k], held_out, norm, grad != nullptr, scores.data() + first[k], keep, keep_mutex);
  });
  double loss = 0;
  if (grad) {
    *grad = ChannelGradient{};
    grad->waves.assign(J, 0.0);
  }
  for (const ProbePart& part : parts) {
    loss += part.loss;
    if (!grad) continue;
    for (std::size_t j = 0; j < J; ++j) grad->waves[j] += part.g.waves[j];
    grad->zero += part.g.zero;
    grad->kappa += part.g.kappa;
    grad->beta_x += part.g.beta_x;
    grad->beta_y += part.g.beta_y;
    grad->dx += part.g.dx;
    grad->dy += part.g.dy;
    grad->dz += part.g.dz;
    if (grad->map_phase.empty()) {
      grad->map_phase.assign(part.g.map_phase.size(), 0.0);
      grad->map_amplitude.assign(part.g.map_amplitude.size(), 0.0);
    }
    for (std::size_t k = 0; k < part.g.map_phase.size(); ++k) {
      grad->map_phase[k] += part.g.map_phase[k];
      grad->map_amplitude[k] += part.g.map_amplitude[k];
    }
  }
  if (psnr) {
    psnr->clear();
    for (std::size_t k = 0; k < probes.size(); ++k)
      for (std::size_t si = 0; si < probes[k].shots.size(); ++si)
        if (probes[k].shots[si].held_out == held_out) psnr->push_back(scores[first[k] + si]);
  }
  return loss;
}

}  // namespace holocl::detail

// Fourier-plane operators: the pupil P (iris, soft iris or Hann window, optionally times a circular filter)
// and the defocus transfer function H, evaluated on the fly per bin, never stored.
//
// Bin (k, l) of a grid mrows × mcols with pitch dx has frequency fy = k'/(mrows·dx), fx = l'/(mcols·dx) in
// fftfreq order (k' signed). For wavelength λ it sits in the Fourier plane at (X, Y) = (λ·f1·fx, λ·f1·fy) mm.
//
// H = exp(+i·2π·z·sqrt(1/λ² − f²)) without its piston: φ_H = −2π·z·λ·f²/(1 + sqrt(1 − λ²f²)), which has no
// cancellation, so float keeps ~1e-7 relative phase accuracy at any z (physics.md fact 5). Evanescent bins
// (λ²f² ≥ 1) are 0 and the root is never taken of a negative number. The band limit of Matsushima & Shimobaba
// (|fx| < 1/(λ·sqrt((2·Δfx·z)² + 1)), same for y, Δf = 1/(m·dx)) zeroes the bins where H would alias.
// Work-item (g, k·c) handles HOLOCL_VEC neighbouring columns of row k: fy is shared, fx differs per lane.

// HOLOCL_PUPIL_SKIP=0 evaluates every bin (the dense form bench_kernels times against the default).
#ifndef HOLOCL_PUPIL_SKIP
#define HOLOCL_PUPIL_SKIP 1
#endif

#define PUPIL_DISK 0
#define PUPIL_HANN 1

inline realV cospi_v(const realV x) {
  realV c;
  sincos_v(REAL_PI * x, &c);
  return c;
}

inline realV pupil_amplitude_v(const realV X, const real Y, const real px, const real py, const real d,
                               const real soft, const real filter_r, const int kind) {
  const realV dx = X - px;
  const real dy = Y - py;
  realV p;
  if (kind == PUPIL_HANN) {
    const real h = REAL_C(0.5) * d;
    const realV cx = cospi_v(dx / d);
    const real cy = cos(REAL_PI * dy / d);
    p = SELECT((realV)0, cx * cx * (cy * cy), fabs(dx) < h);
    if (fabs(dy) >= h) p = 0;
  } else {
    const realV rho = sqrt(dx * dx + dy * dy);
    const real r = REAL_C(0.5) * d;
    if (soft > 0) {
      const realV t = clamp((rho - (r - REAL_C(0.5) * soft)) / soft, (real)0, (real)1);
      const realV c = cospi_v(REAL_C(0.5) * t);
      p = SELECT(c * c, (realV)0, t >= 1);  // exactly 0 past the edge, not cos²(π/2) rounded
    } else {
      p = SELECT((realV)0, (realV)1, rho <= r);
    }
  }
  if (filter_r > 0) p = SELECT(p, (realV)0, X * X + Y * Y > filter_r * filter_r);
  return p;
}

// G = P·H at bins (k, l0 .. l0 + HOLOCL_VEC − 1) for wavelength lambda (all lengths in mm), split re/im.
// Returns 0 when every lane is exactly 0 (outside the pupil or the band limit), before the transfer phase's sincos:
// a pupil covers a few per cent of the spectrum, so most bins skip the math and, in the kernels, their memory too.
inline int pupil_transfer_v(const int k, const int l0, const int mrows, const int mcols, const real lambda,
                             const real dx_mm, const real f1_mm, const real px, const real py, const real pz,
                             const real d, const real soft, const real filter_r, const int kind, realV* gre,
                             realV* gim) {
  const real fy = (real)fft_signed_index(k, mrows) / ((real)mrows * dx_mm);
#if HOLOCL_PUPIL_SKIP
  // A row the pupil does not reach is 0 at every bin: skip it before any per-bin work.
  const real reach = kind == PUPIL_HANN ? REAL_C(0.5) * d : REAL_C(0.5) * d + (soft > 0 ? REAL_C(0.5) * soft : 0);
  if (fabs(lambda * f1_mm * fy - py) > reach) {
    *gre = 0;
    *gim = 0;
    return 0;
  }
#endif
  const intV l = (intV)l0 + LANE_OFFSETS;
  const intV ls = SELECT(l, l - mcols, l >= (mcols + 1) / 2);
  const realV fx = convert_realV(ls) / ((real)mcols * dx_mm);
  const realV p = pupil_amplitude_v(lambda * f1_mm * fx, lambda * f1_mm * fy, px, py, d, soft, filter_r, kind);
  if (pz == 0) {
    *gre = p;
    *gim = 0;
    return !HOLOCL_PUPIL_SKIP || ANY_LANE(p != 0);
  }
  const realV f2 = fx * fx + fy * fy, q = lambda * lambda * f2;
  const real bx = REAL_C(2.0) * pz / ((real)mcols * dx_mm), by = REAL_C(2.0) * pz / ((real)mrows * dx_mm);
  const real lim_x = 1 / (lambda * sqrt(bx * bx + 1)), lim_y = 1 / (lambda * sqrt(by * by + 1));
  // Vector comparisons give −1/0 and scalar ones 1/0: the row's (scalar) y limit is applied apart.
  const intV pass = (q < 1) & (fabs(fx) < lim_x);
  const realV a = SELECT((realV)0, p, pass);
  if (!(fabs(fy) < lim_y) || (HOLOCL_PUPIL_SKIP && !ANY_LANE(a != 0))) {
    *gre = 0;
    *gim = 0;
    return 0;
  }
  const realV phi = -REAL_C(2.0) * REAL_PI * pz * lambda * f2 / (1 + sqrt(fmax(1 - q, (realV)0)));
  realV c;
  const realV s = sincos_v(phi, &c);
  *gre = a * c;
  *gim = a * s;
  return 1;
}

#define PUPIL_ARGS                                                                                           \
  const int mrows, const int mcols, const int channels, __global const real *lambda_mm, const real dx_mm,   \
      const real f1_mm, const real px, const real py, const real pz, const real d, const real soft,          \
      const real filter_r, const int kind

#define PUPIL_INDEX                                                            \
  const int l = get_global_id(0) * HOLOCL_VEC, kc = get_global_id(1);         \
  if (l >= mcols || kc >= mrows * channels) return;                            \
  const int c = kc / mrows, k = kc - c * mrows;                                \
  const size_t i = (size_t)kc * mcols + l;                                     \
  realV gre, gim;                                                              \
  const int active =                                                           \
      pupil_transfer_v(k, l, mrows, mcols, lambda_mm[c], dx_mm, f1_mm, px, py, pz, d, soft, filter_r, kind, &gre, &gim)

// out = P·H·in for every channel (the pupil's physical position is the same, its bins differ per λ).
__kernel void apply_pupil(__global const real2* in, __global real2* out, PUPIL_ARGS) {
  PUPIL_INDEX;
  if (!active) {  // outside the pupil: zeros, without reading `in`
    CSTORE(gre, gim, i, out);
    return;
  }
  realV ure, uim;
  CLOAD(i, in, ure, uim);
  CSTORE(gre * ure - gim * uim, gre * uim + gim * ure, i, out);
}

// acc = (accumulate ? acc : 0) + conj(P·H)·w: the adjoint of apply_pupil, summed over the pupils of an iteration.
__kernel void accumulate_adjoint(__global const real2* w, __global real2* acc, const int accumulate, PUPIL_ARGS) {
  PUPIL_INDEX;
  if (!active) {  // conj(P·H)·w = 0: an accumulator is left as it is, a fresh one set to 0, w never read
    if (!accumulate) CSTORE(gre, gim, i, acc);
    return;
  }
  realV wre, wim;
  CLOAD(i, w, wre, wim);
  realV re = gre * wre + gim * wim, im = gre * wim - gim * wre;
  if (accumulate) {
    realV are, aim;
    CLOAD(i, acc, are, aim);
    re += are;
    im += aim;
  }
  CSTORE(re, im, i, acc);
}

// The pupil·transfer function itself, for tests and diagnostics.
__kernel void pupil_gain(__global real2* out, PUPIL_ARGS) {
  PUPIL_INDEX;
  (void)active;
  CSTORE(gre, gim, i, out);
}

// ---- Pruned (pupil-band-limited) evaluation: docs/pruning.md --------------------------------------------------
// A pupil passes only the bins inside its bounding box, so its field is band-limited to the box and its intensity
// to twice that: the per-pupil work runs on a small grid ms × ns (fftfreq order) holding the box, frequency-shifted
// to the centre bin (kc, lc) of each channel. Small bin (κ, ν) is full bin (kc + κ, lc + ν) when that bin exists
// (signed index inside the full grid's range), and nothing otherwise: bins never wrap around the full grid.
// Built with HOLOCL_VEC = 1 (the small grid's bin → full bin map is not contiguous across its wrap point).
#if HOLOCL_VEC == 1

inline int full_bin(const int ks, const int m) {  // signed full index → storage index, −1 when not on the grid
  if (ks < -(m / 2) || ks > (m + 1) / 2 - 1) return -1;
  return ks < 0 ? ks + m : ks;
}

#define BAND_ARGS                                                                                             \
  const int ms, const int ns, __global const int *centre /* [channels][2]: kc, lc */, const real gain,        \
      const int mrows, const int mcols, const int channels, __global const real *lambda_mm, const real dx_mm, \
      const real f1_mm, const real px, const real py, const real pz, const real d, const real soft,           \
      const real filter_r, const int kind

// small = gain·P·H·U on the pupil's box (gain = ms·ns/(M·N) makes the small inverse FFT sample the full field).
__kernel void crop_pupil(__global const real2* U, __global real2* small, BAND_ARGS) {
  const int nu = get_global_id(0), kc_ = get_global_id(1);
  if (nu >= ns || kc_ >= ms * channels) return;
  const int c = kc_ / ms, kap = kc_ - c * ms;
  const int k = full_bin(centre[2 * c] + fft_signed_index(kap, ms), mrows);
  const int l = full_bin(centre[2 * c + 1] + fft_signed_index(nu, ns), mcols);
  real2 out = (real2)(0, 0);
  if (k >= 0 && l >= 0) {
    realV gre, gim;
    pupil_transfer_v(k, l, mrows, mcols, lambda_mm[c], dx_mm, f1_mm, px, py, pz, d, soft, filter_r, kind, &gre, &gim);
    out = gain * cmul((real2)(gre, gim), U[((size_t)c * mrows + k) * mcols + l]);
  }
  small[(size_t)kc_ * ns + nu] = out;
}

// acc[full bin] += gain·conj(P·H)·W_small: the adjoint of crop_pupil (gain = M·N/(ms·ns)). Each small bin maps
// to its own full bin, so there are no write conflicts.
__kernel void accumulate_box(__global const real2* w, __global real2* acc, BAND_ARGS) {
  const int nu = get_global_id(0), kc_ = get_global_id(1);
  if (nu >= ns || kc_ >= ms * channels) return;
  const int c = kc_ / ms, kap = kc_ - c * ms;
  const int k = full_bin(centre[2 * c] + fft_signed_index(kap, ms), mrows);
  const int l = full_bin(centre[2 * c + 1] + fft_signed_index(nu, ns), mcols);
  if (k < 0 || l < 0) return;
  realV gre, gim;
  pupil_transfer_v(k, l, mrows, mcols, lambda_mm[c], dx_mm, f1_mm, px, py, pz, d, soft, filter_r, kind, &gre, &gim);
  const size_t i = ((size_t)c * mrows + k) * mcols + l;
  acc[i] += gain * cmul_conj(w[(size_t)kc_ * ns + nu], (real2)(gre, gim));
}

// The target low-passed to the small grid's band around 0 without its full 2-D spectrum: row FFTs, then the band's
// columns only (band_columns), column FFTs of those, then the band's rows only (band_rows). The Nyquist bin of an
// even small size is left out of the band, so the band is symmetric and the low-passed target real.

// out[c][ν][k] = X_ck[l(ν)], row k's spectrum at the band's column ν, transposed so that the column FFTs run on
// contiguous lines. X_ck = FFT of the real row. packed = 1 (even mcols): Z holds the FFT of each row read as
// mcols/2 complex values (x[2n] + i·x[2n+1]), a transform of half the length, and X[a] is recovered by the split
// of a real sequence into even and odd samples: X[a] = E[a] + e^{−i2πa/N}·O[a], with X[−a] = conj(X[a]).
// packed = 0: Z holds X itself (mcols complex per row).
// Work-item (g, h) fills a BAND_TILE × BAND_TILE tile (rows 8g.., band columns 8h.. of one channel): one element per
// work-item made every read (or, transposed, every write) a cache miss, ≈ 5× slower on PoCL.
#define BAND_TILE 8
__kernel void band_columns(__global const real2* Z, __global real2* out, const int ns, const int mrows,
                           const int mcols, const int channels, const int packed) {
  const int tiles = (ns + BAND_TILE - 1) / BAND_TILE;
  const int k0 = get_global_id(0) * BAND_TILE, cn = get_global_id(1);
  if (k0 >= mrows || cn >= tiles * channels) return;
  const int c = cn / tiles, nu0 = (cn - c * tiles) * BAND_TILE;
  const int kn = min(BAND_TILE, mrows - k0), nn = min(BAND_TILE, ns - nu0);
  const int h = mcols / 2;
  for (int b = 0; b < nn; ++b) {
    const int ls = fft_signed_index(nu0 + b, ns), l = full_bin(ls, mcols);
    __global real2* o = out + ((size_t)c * ns + nu0 + b) * mrows + k0;
    if (l < 0 || 2 * abs(ls) == ns) {
      for (int a = 0; a < kn; ++a) o[a] = (real2)(0, 0);
      continue;
    }
    if (!packed) {
      for (int a = 0; a < kn; ++a) o[a] = Z[((size_t)c * mrows + k0 + a) * mcols + l];
      continue;
    }
    const int m = abs(ls), i = m % h, j = (h - i) % h;
    const real t = (real)(2 * m) / (real)mcols;
    const real2 w = (real2)(cospi(t), -sinpi(t));
    for (int a = 0; a < kn; ++a) {
      const size_t row = ((size_t)c * mrows + k0 + a) * h;
      const real2 z1 = Z[row + i], z2 = cconj(Z[row + j]);
      const real2 dz = z1 - z2;
      // E + w·O with E = (z1 + z2)/2, O = (z1 − z2)/(2i)
      const real2 x = REAL_C(0.5) * (z1 + z2) + cmul(w, (real2)(REAL_C(0.5) * dz.y, -REAL_C(0.5) * dz.x));
      o[a] = ls < 0 ? cconj(x) : x;
    }
  }
}

// small[c][κ][ν] = gain·Y[c][ν][k(κ)]: the band's rows of the column spectra in the small grid's layout
// (gain = ms·ns/(M·N) makes the small inverse FFT sample the low-passed target).
__kernel void band_rows(__global const real2* Y, __global real2* small, const int ms, const int ns, const real gain,
                        const int mrows, const int channels) {
  const int nu = get_global_id(0), kc_ = get_global_id(1);
  if (nu >= ns || kc_ >= ms * channels) return;
  const int c = kc_ / ms, kap = kc_ - c * ms;
  const int ks = fft_signed_index(kap, ms), k = full_bin(ks, mrows);
  real2 out = (real2)(0, 0);
  if (k >= 0 && 2 * abs(ks) != ms) out = gain * Y[((size_t)c * ns + nu) * mrows + k];
  small[(size_t)kc_ * ns + nu] = out;
}
#endif  // HOLOCL_VEC == 1

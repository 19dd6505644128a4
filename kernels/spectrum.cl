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

#define PUPIL_DISK 0
#define PUPIL_HANN 1

inline real pupil_amplitude(const real X, const real Y, const real px, const real py, const real d, const real soft,
                            const real filter_r, const int kind) {
  const real dx = X - px, dy = Y - py;
  real p;
  if (kind == PUPIL_HANN) {
    const real h = REAL_C(0.5) * d;
    if (fabs(dx) >= h || fabs(dy) >= h) return 0;
    const real cx = cospi(dx / d), cy = cospi(dy / d);
    p = cx * cx * cy * cy;
  } else {
    const real rho = sqrt(dx * dx + dy * dy), r = REAL_C(0.5) * d;
    if (soft > 0) {
      const real t = clamp((rho - (r - REAL_C(0.5) * soft)) / soft, (real)0, (real)1);
      const real c = cospi(REAL_C(0.5) * t);
      p = c * c;
    } else {
      p = rho <= r ? (real)1 : (real)0;
    }
  }
  if (filter_r > 0 && X * X + Y * Y > filter_r * filter_r) p = 0;
  return p;
}

// G = P·H at bin (k, l) for wavelength lambda (all lengths in mm).
inline real2 pupil_transfer(const int k, const int l, const int mrows, const int mcols, const real lambda,
                            const real dx_mm, const real f1_mm, const real px, const real py, const real pz,
                            const real d, const real soft, const real filter_r, const int kind) {
  const real fy = (real)fft_signed_index(k, mrows) / ((real)mrows * dx_mm);
  const real fx = (real)fft_signed_index(l, mcols) / ((real)mcols * dx_mm);
  const real p = pupil_amplitude(lambda * f1_mm * fx, lambda * f1_mm * fy, px, py, d, soft, filter_r, kind);
  if (p == 0) return (real2)(0, 0);
  if (pz == 0) return (real2)(p, 0);
  const real f2 = fx * fx + fy * fy, q = lambda * lambda * f2;
  if (q >= 1) return (real2)(0, 0);
  const real bx = (REAL_C(2.0) * pz / ((real)mcols * dx_mm)), by = (REAL_C(2.0) * pz / ((real)mrows * dx_mm));
  if (fabs(fx) * lambda * sqrt(bx * bx + 1) >= 1 || fabs(fy) * lambda * sqrt(by * by + 1) >= 1) return (real2)(0, 0);
  const real phi = -REAL_C(2.0) * REAL_PI * pz * lambda * f2 / (1 + sqrt(1 - q));
  return p * cexpi(phi);
}

#define PUPIL_ARGS                                                                                           \
  const int mrows, const int mcols, const int channels, __global const real *lambda_mm, const real dx_mm,   \
      const real f1_mm, const real px, const real py, const real pz, const real d, const real soft,          \
      const real filter_r, const int kind

// out = P·H·in for every channel (the pupil's physical position is the same, its bins differ per λ).
__kernel void apply_pupil(__global const real2* in, __global real2* out, PUPIL_ARGS) {
  const int l = get_global_id(0), kc = get_global_id(1);
  if (l >= mcols || kc >= mrows * channels) return;
  const int c = kc / mrows, k = kc - c * mrows;
  const size_t i = (size_t)kc * mcols + l;
  const real2 g = pupil_transfer(k, l, mrows, mcols, lambda_mm[c], dx_mm, f1_mm, px, py, pz, d, soft, filter_r, kind);
  out[i] = cmul(g, in[i]);
}

// acc = (accumulate ? acc : 0) + conj(P·H)·w: the adjoint of apply_pupil, summed over the pupils of an iteration.
__kernel void accumulate_adjoint(__global const real2* w, __global real2* acc, const int accumulate, PUPIL_ARGS) {
  const int l = get_global_id(0), kc = get_global_id(1);
  if (l >= mcols || kc >= mrows * channels) return;
  const int c = kc / mrows, k = kc - c * mrows;
  const size_t i = (size_t)kc * mcols + l;
  const real2 g = pupil_transfer(k, l, mrows, mcols, lambda_mm[c], dx_mm, f1_mm, px, py, pz, d, soft, filter_r, kind);
  const real2 v = cmul_conj(w[i], g);
  acc[i] = accumulate ? acc[i] + v : v;
}

// The pupil·transfer function itself, for tests and diagnostics.
__kernel void pupil_gain(__global real2* out, PUPIL_ARGS) {
  const int l = get_global_id(0), kc = get_global_id(1);
  if (l >= mcols || kc >= mrows * channels) return;
  const int c = kc / mrows, k = kc - c * mrows;
  out[(size_t)kc * mcols + l] =
      pupil_transfer(k, l, mrows, mcols, lambda_mm[c], dx_mm, f1_mm, px, py, pz, d, soft, filter_r, kind);
}

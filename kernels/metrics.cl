// Image-quality metrics (docs/evaluation.md): PSNR and SSIM of a scaled intensity against its target after
// normalization by the target's peak, and the sums of the least-squares scale.
// Images are [channels][rows][cols] reals. Every reduction writes per-(row, lane) partials: work-item (g, y) of
// a row walks x ≡ g (mod stride), so neighbouring work-items read neighbouring pixels, and accumulates with Kahan
// compensation; the host adds the partials in double. No reduction therefore spans more than cols/stride values
// in `real`, whatever the image size.

// Normalized display value: the scaled intensity divided by the target's peak, clipped to [0, 1].
inline real metrics_normalized(real v, real s, real inv_peak) {
  return clamp(s * v * inv_peak, REAL_C(0.0), REAL_C(1.0));
}

inline void metrics_kahan_add(real* sum, real* comp, real v) {
  const real a = v - *comp, b = *sum + a;
  *comp = (b - *sum) - a;
  *sum = b;
}

// partials[(c·rows + y)·stride + g] = (max of the target over the lane, count of non-finite values in the
// intensity and the target). Non-finite values are excluded from the maximum so the count can report them.
__kernel void peak_partials(const int rows, const int cols, const int channels, const int stride,
                            __global const real* intensity, __global const real* target, __global real2* partials) {
  const int g = get_global_id(0), yc = get_global_id(1);
  if (g >= stride || yc >= rows * channels) return;
  __global const real* t = target + (size_t)yc * cols;
  __global const real* v = intensity + (size_t)yc * cols;
  real peak = -INFINITY, bad = 0;
  for (int x = g; x < cols; x += stride) {
    const real a = t[x], b = v[x];
    if (isfinite(a))
      peak = fmax(peak, a);
    else
      bad += 1;
    if (!isfinite(b)) bad += 1;
  }
  partials[(size_t)yc * stride + g] = (real2)(peak, bad);
}

// partials[(c·rows + y)·stride + g] = Σ (normalized(s_c·I) − normalized(T))² over the lane.
__kernel void squared_error_partials(const int rows, const int cols, const int channels, const int stride,
                                     const real inv_peak, __global const real* scale, __global const real* intensity,
                                     __global const real* target, __global real* partials) {
  const int g = get_global_id(0), yc = get_global_id(1);
  if (g >= stride || yc >= rows * channels) return;
  const real s = scale[yc / rows];
  __global const real* t = target + (size_t)yc * cols;
  __global const real* v = intensity + (size_t)yc * cols;
  real sum = 0, comp = 0;
  for (int x = g; x < cols; x += stride) {
    const real e = metrics_normalized(v[x], s, inv_peak) - metrics_normalized(t[x], REAL_C(1.0), inv_peak);
    metrics_kahan_add(&sum, &comp, e * e);
  }
  partials[(size_t)yc * stride + g] = sum;
}

// partials[(c·rows + y)·stride + g] = (Σ I·T, Σ I²) over the lane, on the raw (unnormalized, unclipped) images:
// s*_c = ΣI·T / ΣI² is the scale minimizing Σ(s·I − T)².
__kernel void ls_partials(const int rows, const int cols, const int channels, const int stride,
                          __global const real* intensity, __global const real* target, __global real2* partials) {
  const int g = get_global_id(0), yc = get_global_id(1);
  if (g >= stride || yc >= rows * channels) return;
  __global const real* t = target + (size_t)yc * cols;
  __global const real* v = intensity + (size_t)yc * cols;
  real it = 0, cit = 0, ii = 0, cii = 0;
  for (int x = g; x < cols; x += stride) {
    const real a = v[x];
    metrics_kahan_add(&it, &cit, a * t[x]);
    metrics_kahan_add(&ii, &cii, a * a);
  }
  partials[(size_t)yc * stride + g] = (real2)(it, ii);
}

// out[r] = Σ_x x[r·cols + x]² of row r: the target's energy for the pruned path's out-of-band loss term. One row per
// work-item in eight compensated lanes of contiguous loads (ls_partials(T, T), strided and scalar, took ≈ 3.5× as
// long on PoCL); the host sums the rows in double.
#define METRICS_REAL8 HOLOCL_CAT(HOLOCL_REAL, 8)
__kernel void row_sum_squares(const int rows, const int cols, __global const real* x, __global real* out) {
  const int r = get_global_id(0);
  if (r >= rows) return;
  __global const real* p = x + (size_t)r * cols;
  METRICS_REAL8 s = (METRICS_REAL8)(REAL_C(0.0)), e = (METRICS_REAL8)(REAL_C(0.0));
  int i = 0;
  for (; i + 8 <= cols; i += 8) {
    const METRICS_REAL8 v = vload8(0, p + i);
    const METRICS_REAL8 y = v * v - e, t = s + y;
    e = (t - s) - y;
    s = t;
  }
  real tail = 0;
  for (; i < cols; ++i) tail += p[i] * p[i];
  out[r] = ((s.s0 + s.s1) + (s.s2 + s.s3)) + ((s.s4 + s.s5) + (s.s6 + s.s7)) + tail;
}

// SSIM, first (horizontal) pass of the separable Gaussian window, 'valid' part only: for output column
// x' ∈ [0, cols − W + 1) of row y, the window covers input columns x' … x' + W − 1. Writes five planes
// [5][channels][rows][vcols] of filtered a, b, a², b², a·b with a = normalized(s·I), b = normalized(T).
__kernel void ssim_horizontal(const int rows, const int cols, const int channels, const int width, const real inv_peak,
                              __global const real* scale, __global const real* window, __global const real* intensity,
                              __global const real* target, __global real* planes) {
  const int xo = get_global_id(0), yc = get_global_id(1);
  const int vcols = cols - width + 1;
  if (xo >= vcols || yc >= rows * channels) return;
  const real s = scale[yc / rows];
  __global const real* t = target + (size_t)yc * cols + xo;
  __global const real* v = intensity + (size_t)yc * cols + xo;
  real ma = 0, mb = 0, aa = 0, bb = 0, ab = 0;
  for (int k = 0; k < width; ++k) {
    const real w = window[k];
    const real a = metrics_normalized(v[k], s, inv_peak), b = metrics_normalized(t[k], REAL_C(1.0), inv_peak);
    ma += w * a;
    mb += w * b;
    aa += w * a * a;
    bb += w * b * b;
    ab += w * a * b;
  }
  const size_t plane = (size_t)channels * rows * vcols, o = (size_t)yc * vcols + xo;
  planes[o] = ma;
  planes[plane + o] = mb;
  planes[2 * plane + o] = aa;
  planes[3 * plane + o] = bb;
  planes[4 * plane + o] = ab;
}

// SSIM, second (vertical) pass fused with the SSIM map and its row sums. Output row y' ∈ [0, rows − W + 1) of
// channel c filters rows y' … y' + W − 1 of the planes; Wang et al. (2004), Eq. 13:
//   SSIM = (2·μa·μb + C1)(2·σab + C2) / ((μa² + μb² + C1)(σa² + σb² + C2)).
// partials[(c·vrows + y')·stride + g] = Σ SSIM over the lane's output columns.
__kernel void ssim_vertical_partials(const int rows, const int cols, const int channels, const int width,
                                     const int stride, const real c1, const real c2, __global const real* window,
                                     __global const real* planes, __global real* partials) {
  const int g = get_global_id(0), yc = get_global_id(1);
  const int vrows = rows - width + 1, vcols = cols - width + 1;
  if (g >= stride || yc >= vrows * channels) return;
  const int c = yc / vrows, yo = yc - c * vrows;
  const size_t plane = (size_t)channels * rows * vcols;
  __global const real* base = planes + ((size_t)c * rows + yo) * vcols;
  real sum = 0, comp = 0;
  for (int x = g; x < vcols; x += stride) {
    real ma = 0, mb = 0, aa = 0, bb = 0, ab = 0;
    for (int k = 0; k < width; ++k) {
      const real w = window[k];
      const size_t o = (size_t)k * vcols + x;
      ma += w * base[o];
      mb += w * base[plane + o];
      aa += w * base[2 * plane + o];
      bb += w * base[3 * plane + o];
      ab += w * base[4 * plane + o];
    }
    const real va = aa - ma * ma, vb = bb - mb * mb, cov = ab - ma * mb;
    const real ssim = ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    metrics_kahan_add(&sum, &comp, ssim);
  }
  partials[(size_t)yc * stride + g] = sum;
}

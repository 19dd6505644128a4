// Image-plane operators: intensity, residual, the adjoint source of the L2 loss and its reductions.
// Layout as in field.cl: v on the computational grid [channels][mrows][mcols], images on the SLM block
// [channels][rows][cols].

// I = |v|² on the SLM block (what a camera behind the pupil records; no scale applied).
__kernel void intensity(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                        __global const real2* v, __global real* out) {
  const int x = get_global_id(0), yc = get_global_id(1);
  if (x >= cols || yc >= rows * channels) return;
  const int c = yc / rows, y = yc - c * rows;
  out[((size_t)c * rows + y) * cols + x] = cabs2(v[((size_t)c * mrows + y) * mcols + x]);
}

// sum += v with Kahan compensation (comp carries the lost low part), lane by lane. A macro, not a function, so
// that `v` stays part of one expression with the subtraction, as the compiler contracted it before.
#define KAHAN_ADD(sum, comp, v)            \
  do {                                     \
    const realV kahan_a = (v) - (comp);    \
    const realV kahan_b = (sum) + kahan_a; \
    (comp) = (kahan_b - (sum)) - kahan_a;  \
    (sum) = kahan_b;                       \
  } while (0)

// The sum of the lanes of v, in lane order.
inline real lane_sum(realV v) {
#if HOLOCL_VEC == 1
  return v;
#else
  real s = 0;
  for (int lane = 0; lane < HOLOCL_VEC; ++lane) s += ((real*)&v)[lane];
  return s;
#endif
}

// One pupil's share of L = (1/B)·Σ_j mean_{c,x} (s_c·I − T)², with I = |v|²:
//   r = s·I − T;   v ← coef·s·r·v  (coef = 4/(B·C·N): the adjoint source w = 2·(∂L/∂I)·v), 0 in the padding;
//   partials[c][y][g] = (Σ r², Σ r·I) over the pixels of row y that work-item g visits.
// Work-item (g, y, c) walks its row in steps of stride·HOLOCL_VEC, HOLOCL_VEC neighbouring pixels at a time, so
// neighbouring work-items touch neighbouring pixels (coalesced on GPUs, vector units on PoCL). Its sums are
// Kahan-compensated per lane; the host adds the partials in double.
__kernel void residual_adjoint(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                               const int stride, const real coef, __global const real* scale,
                               __global const real* target, __global real2* v, __global real2* partials) {
  const int g = get_global_id(0), yc = get_global_id(1);
  if (g >= stride || yc >= mrows * channels) return;
  const int c = yc / mrows, y = yc - c * mrows;
  __global real2* row = v + ((size_t)c * mrows + y) * mcols;
  const int step = stride * HOLOCL_VEC;
  realV srr = 0, crr = 0, sri = 0, cri = 0;
  const realV zero = 0;
  if (y < rows) {
    const real s = scale[c];
    __global const real* t = target + ((size_t)c * rows + y) * cols;
    for (int x = g * HOLOCL_VEC; x < cols; x += step) {
      realV ure, uim;
      CLOAD(x, row, ure, uim);
      const realV I = ure * ure + uim * uim;
      const realV r = s * I - VLOAD(x, t);
      const realV k = (coef * s) * r;
      CSTORE(k * ure, k * uim, x, row);
      KAHAN_ADD(srr, crr, r * r);
      KAHAN_ADD(sri, cri, r * I);
    }
    for (int x = cols + g * HOLOCL_VEC; x < mcols; x += step) CSTORE(zero, zero, x, row);
  } else {
    for (int x = g * HOLOCL_VEC; x < mcols; x += step) CSTORE(zero, zero, x, row);
  }
  const real rr = lane_sum(srr), ri = lane_sum(sri);
  partials[((size_t)c * mrows + y) * stride + g] = (real2)(rr, ri);
}

// Incoherent modes (docs/conventions.md): the image is I = Σ_m w_m·|v_m|² over the modes (frames and spectral
// lines), accumulated mode by mode; `first` starts the sum.
__kernel void accumulate_intensity(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                                   const real weight, const int first, __global const real2* v, __global real* out) {
  const int x = get_global_id(0) * HOLOCL_VEC, yc = get_global_id(1);
  if (x >= cols || yc >= rows * channels) return;
  const int c = yc / rows, y = yc - c * rows;
  const size_t o = ((size_t)c * rows + y) * cols + x;
  realV re, im;
  CLOAD(((size_t)c * mrows + y) * mcols + x, v, re, im);
  realV I = weight * (re * re + im * im);
  if (!first) I += VLOAD(o, out);
  VSTORE(I, o, out);
}

// The residual of a multi-mode image, r = s·I − T, as residual_adjoint computes it for one mode, but over the
// image: I is replaced by g = coef·s·r (coef = 4/(B·C·N)), which weight_field turns into each mode's adjoint
// source; partials[c][y][g] = (Σ r², Σ r·I) as in residual_adjoint.
__kernel void residual_image(const int rows, const int cols, const int channels, const int stride, const real coef,
                             __global const real* scale, __global const real* target, __global real* image,
                             __global real2* partials) {
  const int g = get_global_id(0), yc = get_global_id(1);
  if (g >= stride || yc >= rows * channels) return;
  const int c = yc / rows;
  const real s = scale[c];
  const size_t row = (size_t)yc * cols;
  __global const real* t = target + row;
  __global real* im = image + row;
  const int step = stride * HOLOCL_VEC;
  realV srr = 0, crr = 0, sri = 0, cri = 0;
  for (int x = g * HOLOCL_VEC; x < cols; x += step) {
    const realV I = VLOAD(x, im);
    const realV r = s * I - VLOAD(x, t);
    VSTORE((coef * s) * r, x, im);
    KAHAN_ADD(srr, crr, r * r);
    KAHAN_ADD(sri, cri, r * I);
  }
  const real rr = lane_sum(srr), ri = lane_sum(sri);
  partials[(size_t)yc * stride + g] = (real2)(rr, ri);
}

// One mode's adjoint source from the image's g: v ← w·g·v on the SLM block (w = the mode's weight, from
// I = Σ w_m |v_m|²), 0 in the padding.
__kernel void weight_field(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                           const real weight, __global const real* g, __global real2* v) {
  const int x = get_global_id(0) * HOLOCL_VEC, yc = get_global_id(1);
  if (x >= mcols || yc >= mrows * channels) return;
  const int c = yc / mrows, y = yc - c * mrows;
  const size_t i = ((size_t)c * mrows + y) * mcols + x;
  realV re = 0, im = 0;
  if (x < cols && y < rows) {
    CLOAD(i, v, re, im);
    const realV k = weight * VLOAD(((size_t)c * rows + y) * cols + x, g);
    re *= k;
    im *= k;
  }
  CSTORE(re, im, i, v);
}

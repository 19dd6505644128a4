// Pupil-weighted shift-and-add refocusing (refocus.hpp): T(p) = Σ_v w_v·L_v(p + s_v), bilinear in p + s_v.
//
// The host splits each view's shift s_v into an integer part (taps[t].yz) and a fraction folded into four tap
// weights (w·(1−fx)(1−fy), w·fx(1−fy), w·(1−fx)fy, w·fx·fy), computed in double: the fraction is the same for
// every pixel, so there is no per-pixel floor() and no large-coordinate rounding in float builds.
// Only the compact list of views with non-zero weight is passed.
//
// Border policy (BORDER_*): taps outside the view repeat the edge pixel, read zero, or wrap around.
//
// Each work-item computes RF_VEC consecutive pixels of a row (set at build time: 8 on CPUs, 1 on GPUs). Where all
// four taps of a run lie inside the view — everywhere but a band of |shift| pixels along the edges — they are
// plain unaligned vector loads; PoCL turns a scalar per-pixel version of this kernel into gathers, which measured
// ~7× slower (16 views at 1080×1920). Runs that touch the border take the scalar path with the border policy.

#ifndef RF_VEC
#define RF_VEC 8
#endif

#define BORDER_CLAMP 0
#define BORDER_ZERO 1
#define BORDER_WRAP 2

#if RF_VEC == 1
typedef real realv;
#define VLOAD_F(p) ((real)(*(p)))
#define VLOAD_R(p) (*(p))
#define VSTORE_R(v, p) (*(p) = (v))
#else
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#ifdef HOLOCL_DOUBLE
typedef CAT(double, RF_VEC) realv;
#define VLOAD_F(p) CAT(convert_double, RF_VEC)(CAT(vload, RF_VEC)(0, (p)))
#else
typedef CAT(float, RF_VEC) realv;
#define VLOAD_F(p) CAT(vload, RF_VEC)(0, (p))
#endif
#define VLOAD_R(p) CAT(vload, RF_VEC)(0, (p))
#define VSTORE_R(v, p) CAT(vstore, RF_VEC)((v), 0, (p))
#endif

// The index actually read for coordinate i of an axis of length n, and whether it carries light.
inline int border_index(int i, int n, int border, real* weight) {
  if (border == BORDER_WRAP) {
    const int m = i % n;
    *weight = REAL_C(1.0);
    return m < 0 ? m + n : m;
  }
  *weight = (border == BORDER_ZERO && (i < 0 || i >= n)) ? REAL_C(0.0) : REAL_C(1.0);
  return clamp(i, 0, n - 1);
}

// One pixel of one tap, through the border policy.
inline real tap_scalar(__global const float* p, int x, int y, int rows, int cols, int border, real4 w) {
  real vx0, vx1, vy0, vy1;
  const int x0 = border_index(x, cols, border, &vx0);
  const int x1 = border_index(x + 1, cols, border, &vx1);
  const int y0 = border_index(y, rows, border, &vy0);
  const int y1 = border_index(y + 1, rows, border, &vy1);
  const ulong r0 = (ulong)y0 * (ulong)cols, r1 = (ulong)y1 * (ulong)cols;
  return w.x * (vx0 * vy0) * (real)p[r0 + x0] + w.y * (vx1 * vy0) * (real)p[r0 + x1] +
         w.z * (vx0 * vy1) * (real)p[r1 + x0] + w.w * (vx1 * vy1) * (real)p[r1 + x1];
}

// lf: float32 views, view-major then channel-major planes of rows × cols.
// taps[t] = (view index i·C + j, integer x shift, integer y shift, unused); tap_weights[t] as above.
// target[offset + (c·rows + y)·cols + x], c < channels; a single-channel light field feeds every target channel.
// Global size: ceil(cols / RF_VEC) × rows.
__kernel void refocus(__global const float* lf, __global const int4* taps, __global const real4* tap_weights,
                      const int n_taps, const int rows, const int cols, const int lf_channels, const int channels,
                      const int border, __global real* target, const ulong offset) {
  const int x = (int)get_global_id(0) * RF_VEC;
  const int y = get_global_id(1);
  if (x >= cols || y >= rows) return;
  const int run = min(RF_VEC, cols - x);
  const ulong plane = (ulong)rows * (ulong)cols;
  for (int c = 0; c < channels; ++c) {
    const int lc = lf_channels == 1 ? 0 : c;
    realv acc = (realv)(REAL_C(0.0));
    for (int t = 0; t < n_taps; ++t) {
      const int4 tap = taps[t];
      const real4 w = tap_weights[t];
      __global const float* p = lf + ((ulong)tap.x * (ulong)lf_channels + (ulong)lc) * plane;
      const int xa = x + tap.y, ya = y + tap.z;
      if (run == RF_VEC && xa >= 0 && xa + RF_VEC < cols && ya >= 0 && ya + 1 < rows) {
        __global const float* q = p + (ulong)ya * (ulong)cols + (ulong)xa;
        acc += w.x * VLOAD_F(q) + w.y * VLOAD_F(q + 1) + w.z * VLOAD_F(q + cols) + w.w * VLOAD_F(q + cols + 1);
      } else {
        real tmp[RF_VEC];
        for (int k = 0; k < RF_VEC; ++k)
          tmp[k] = k < run ? tap_scalar(p, xa + k, ya, rows, cols, border, w) : REAL_C(0.0);
        acc += VLOAD_R(tmp);
      }
    }
    __global real* out = target + offset + (ulong)c * plane + (ulong)y * (ulong)cols + (ulong)x;
    if (run == RF_VEC) {
      VSTORE_R(acc, out);
    } else {
      real tmp[RF_VEC];
      VSTORE_R(acc, tmp);
      for (int k = 0; k < run; ++k) out[k] = tmp[k];
    }
  }
}

// The same sum, organized for CPUs: one work-item per (segment of RF_SEG pixels, row, channel), taps outermost.
// Each tap streams two rows of one view through the segment's accumulator, which stays in L1; the pixel-parallel
// kernel above instead keeps 4·views rows in flight per pixel and thrashes the cache once a pupil covers many
// views. Row borders cost nothing per pixel (the two rows and their weights are picked once per tap); column
// borders are handled for the few pixels within |shift| of an edge.
// Global size: ceil(cols / RF_SEG) × (rows·channels).
#ifndef RF_SEG
#define RF_SEG 256
#endif
__kernel void refocus_rows(__global const float* lf, __global const int4* taps, __global const real4* tap_weights,
                           const int n_taps, const int rows, const int cols, const int lf_channels, const int channels,
                           const int border, __global real* target, const ulong offset) {
  const int x0 = (int)get_global_id(0) * RF_SEG;
  const int y = (int)get_global_id(1) % rows;
  const int c = (int)get_global_id(1) / rows;
  if (x0 >= cols || c >= channels) return;
  const int x1 = min(cols, x0 + RF_SEG);
  const ulong plane = (ulong)rows * (ulong)cols;
  __global real* out = target + offset + (ulong)c * plane + (ulong)y * (ulong)cols;
  for (int x = x0; x < x1; ++x) out[x] = REAL_C(0.0);
  const int lc = lf_channels == 1 ? 0 : c;
  for (int t = 0; t < n_taps; ++t) {
    const int4 tap = taps[t];
    const real4 w = tap_weights[t];
    __global const float* p = lf + ((ulong)tap.x * (ulong)lf_channels + (ulong)lc) * plane;
    real vy0, vy1;
    const int y0 = border_index(y + tap.z, rows, border, &vy0);
    const int y1 = border_index(y + tap.z + 1, rows, border, &vy1);
    __global const float* r0 = p + (ulong)y0 * (ulong)cols;
    __global const float* r1 = p + (ulong)y1 * (ulong)cols;
    const real a = w.x * vy0, b = w.y * vy0, d = w.z * vy1, e = w.w * vy1;
    // Interior: both column taps inside the view.
    const int lo = max(x0, -tap.y), hi = min(x1, cols - 1 - tap.y);
    for (int x = x0; x < min(lo, x1); ++x) out[x] += tap_scalar(p, x + tap.y, y + tap.z, rows, cols, border, w);
    int x = lo;
    for (; x + RF_VEC <= hi; x += RF_VEC) {
      __global const float* q0 = r0 + x + tap.y;
      __global const float* q1 = r1 + x + tap.y;
      VSTORE_R(VLOAD_R(out + x) + a * VLOAD_F(q0) + b * VLOAD_F(q0 + 1) + d * VLOAD_F(q1) + e * VLOAD_F(q1 + 1),
               out + x);
    }
    for (; x < hi; ++x)
      out[x] +=
          a * (real)r0[x + tap.y] + b * (real)r0[x + tap.y + 1] + d * (real)r1[x + tap.y] + e * (real)r1[x + tap.y + 1];
    for (x = max(hi, x0); x < x1; ++x) out[x] += tap_scalar(p, x + tap.y, y + tap.z, rows, cols, border, w);
  }
}

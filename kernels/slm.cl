// The SLM model (docs/conventions.md, "The SLM model"): the optimized phase φ → the phase the SLM drives
// (quantized to a drive code through the LUT, or its surrogate) → fringing (a phase-domain convolution).
// Layout: phases [images][rows][cols], images = frames × channels (channel = image mod channels).
// Per channel c the host gives the candidate codes' LUT values modulo 2π in ascending order,
// wrapped[woff[c] … woff[c] + wlen[c]), their codes wcode[…], and the LUT itself lut[c·levels + k].

#define SLM_TWO_PI REAL_C(6.283185307179586)

inline real slm_wrap(const real phi) {
  real p = phi - SLM_TWO_PI * floor(phi * (REAL_C(1.0) / SLM_TWO_PI));
  return p >= SLM_TWO_PI ? REAL_C(0.0) : p;
}

// Index (into the channel's table) of the last entry ≤ p, −1 when none.
inline int slm_below(__global const real* w, const int n, const real p) {
  int lo = 0, hi = n;  // first entry > p lies in [lo, hi]
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (w[mid] <= p)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo - 1;
}

// The nearest candidate modulo 2π (ties to the lower wrapped value), as a table index.
inline int slm_nearest(__global const real* w, const int n, const real p) {
  const int j = slm_below(w, n, p);
  const real below = j >= 0 ? w[j] : w[n - 1] - SLM_TWO_PI;
  const real above = j + 1 < n ? w[j + 1] : w[0] + SLM_TWO_PI;
  if (p - below <= above - p) return j >= 0 ? j : n - 1;
  return j + 1 < n ? j + 1 : 0;
}

// mode 0: the continuous phase wrapped into [0, 2π) (its derivative is 1); mode 1: LUT[nearest code].
// `codes` (may be the same buffer on every call) gets the code in mode 1.
__kernel void slm_drive(const int n, const int plane, const int channels, const int levels, const int mode,
                        __global const real* phase, __global const real* wrapped, __global const int* wcode,
                        __global const int* woff, __global const int* wlen, __global const real* lut,
                        __global real* out) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int c = (i / plane) % channels;
  const real p = slm_wrap(phase[i]);
  if (mode == 0) {
    out[i] = p;
    return;
  }
  const int t = slm_nearest(wrapped + woff[c], wlen[c], p);
  out[i] = lut[c * levels + wcode[woff[c] + t]];
}

// The reflect surrogate: tri(φ) = φ mod 4π folded into [0, 2π] (φ on [0, 2π), 4π − φ on [2π, 4π)), a driven phase
// that is continuous in φ, so that fringing never sees a jump the gradient cannot; jac = ±1, its derivative.
__kernel void slm_reflect(const int n, __global const real* phase, __global real* out, __global real* jac) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const real four_pi = REAL_C(2.0) * SLM_TWO_PI;
  const real m = phase[i] - four_pi * floor(phase[i] * (REAL_C(1.0) / four_pi));
  const int up = m < SLM_TWO_PI;
  out[i] = up ? m : four_pi - m;
  if (jac) jac[i] = up ? REAL_C(1.0) : REAL_C(-1.0);
}

// Counter-based uniform in (0, 1) from (seed, index): splitmix64's finalizer.
inline real slm_uniform(ulong seed, ulong index) {
  ulong z = seed + (index + 1) * 0x9E3779B97F4A7C15UL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9UL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBUL;
  z = z ^ (z >> 31);
  // 23 bits, so that the largest value stays below 1 in float too.
  return ((real)(z >> 41) + REAL_C(0.5)) * (REAL_C(1.0) / REAL_C(8388608.0));
}

// Gumbel-softmax over the drive codes (TMNH's quantization surrogate). Candidates: the whole table when it has at
// most 16 entries, else the 16 around the nearest (7 below, 8 above, circularly). Scores ℓ_m = −(d_m/Δ)², d_m the
// signed circular difference φ − LUT_m in (−π, π], Δ = 2π/n the mean step; logits ℓ_m/τ, so the temperature
// sharpens both the sampled distribution and the soft one: y = softmax(ℓ/τ + g), g Gumbel noise.
// Forward (straight-through): the hard sample, LUT[argmax(ℓ/τ + g)] (the nearest code as τ → 0). Backward: the
// derivative of the soft expectation E = Σ y_m·v_m (v_m = φ − d_m, the level unwrapped next to φ):
// ∂E/∂φ = (1/τ)·Σ y_m·v_m·(ℓ'_m − Σ_k y_k·ℓ'_k), ℓ'_m = −2·d_m/Δ², written to `jac` for slm_scale.
// soft 1 (soft-to-hard annealing): no noise, and the forward pass is the soft expectation E itself (wrapped into
// [0, 2π) as the continuous surrogate is), so that forward and backward are one function; it tends to the nearest
// code as τ → 0.
__kernel void slm_gumbel(const int n, const int plane, const int channels, const int levels, const real tau,
                         const ulong seed, __global const real* phase, __global const real* wrapped,
                         __global const int* wcode, __global const int* woff, __global const int* wlen,
                         __global const real* lut, __global real* out, __global real* jac, const int soft) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const int c = (i / plane) % channels;
  const real phi = phase[i], p = slm_wrap(phi);
  __global const real* w = wrapped + woff[c];
  const int nw = wlen[c];
  const int m = nw <= 16 ? nw : 16;
  const int first = nw <= 16 ? 0 : slm_nearest(w, nw, p) - 7 + nw;
  const real step = SLM_TWO_PI / (real)nw, inv2 = REAL_C(1.0) / (step * step);
  real best = -INFINITY, zmax = -INFINITY;  // zmax: the softmax's shift
  int pick = 0;
  real d[16], z[16];
  for (int k = 0; k < m; ++k) {
    const int t = (first + k) % nw;
    real dk = p - w[t];
    dk -= SLM_TWO_PI * rint(dk * (REAL_C(1.0) / SLM_TWO_PI));
    d[k] = dk;
    z[k] = -dk * dk * inv2 / tau;
    if (!soft) z[k] -= log(-log(slm_uniform(seed, (ulong)i * 16 + (ulong)k)));
    if (z[k] > best) best = z[k], pick = t;
    zmax = fmax(zmax, z[k]);
  }
  real sy = 0, syv = 0, syl = 0, syvl = 0;
  for (int k = 0; k < m; ++k) {
    const real y = exp(z[k] - zmax), v = phi - d[k], l = REAL_C(-2.0) * d[k] * inv2;
    sy += y, syv += y * v, syl += y * l, syvl += y * v * l;
  }
  syv /= sy, syl /= sy, syvl /= sy;
  out[i] = soft ? slm_wrap(syv) : lut[c * levels + wcode[woff[c] + pick]];
  jac[i] = (syvl - syv * syl) / tau;
}

// g ← g·jac (the backward pass of a pointwise surrogate).
__kernel void slm_scale(const int n, __global const real* jac, __global real* g) {
  const int i = get_global_id(0);
  if (i < n) g[i] *= jac[i];
}

// One pass of a separable fringing convolution along columns (axis 0: out[y][x] = Σ_t g[t]·in[y][x + t]) or
// rows (axis 1: along y), taps g[−R … R]. edge 0: circular (padding 1); 1: edge-replicated (padding 2).
// adjoint 0: the forward pass; 1: its exact adjoint. Circular: the flipped kernel. Replicated: a tap that falls
// outside in the forward pass read the edge pixel, so the adjoint folds it back onto that pixel: pixel q gathers
// g[t]·in[p] for every p with clamp(p + t) = q, which is p = q − t inside and a run of p at the edges.
__kernel void slm_fringe_1d(const int rows, const int cols, const int images, const int axis, const int radius,
                            const int edge, const int adjoint, __global const real* taps, __global const real* in,
                            __global real* out) {
  const int x = get_global_id(0), yi = get_global_id(1);
  if (x >= cols || yi >= rows * images) return;
  const int img = yi / rows, y = yi - img * rows;
  const int len = axis == 0 ? cols : rows, q = axis == 0 ? x : y;
  const size_t base = (size_t)img * rows * cols;
  const int stride = axis == 0 ? 1 : cols;
  const size_t at = base + (size_t)(axis == 0 ? y * cols : x);  // the line's first element
  real acc = 0;
  for (int t = -radius; t <= radius; ++t) {
    const real g = taps[t + radius];
    if (edge == 0) {
      int p = adjoint ? q - t : q + t;
      p %= len;
      if (p < 0) p += len;
      acc += g * in[at + (size_t)p * stride];
    } else if (!adjoint) {
      const int p = clamp(q + t, 0, len - 1);
      acc += g * in[at + (size_t)p * stride];
    } else {
      // p ∈ [lo − t, hi − t] ∩ [0, len − 1], lo/hi = q inside, −∞ / +∞ at the first / last pixel.
      const int lo = q == 0 ? 0 : q - t, hi = q == len - 1 ? len - 1 : q - t;
      for (int p = max(lo, 0); p <= min(hi, len - 1); ++p) acc += g * in[at + (size_t)p * stride];
    }
  }
  out[base + (size_t)y * cols + x] = acc;
}

// A measured n×n fringing kernel (k[(s + R)·n + (t + R)], s along rows, t along columns), same edges and adjoint.
__kernel void slm_fringe_2d(const int rows, const int cols, const int images, const int radius, const int edge,
                            const int adjoint, __global const real* k, __global const real* in, __global real* out) {
  const int x = get_global_id(0), yi = get_global_id(1);
  if (x >= cols || yi >= rows * images) return;
  const int img = yi / rows, y = yi - img * rows, n = 2 * radius + 1;
  const size_t base = (size_t)img * rows * cols;
  real acc = 0;
  for (int s = -radius; s <= radius; ++s)
    for (int t = -radius; t <= radius; ++t) {
      const real g = k[(s + radius) * n + (t + radius)];
      if (edge == 0) {
        int py = (adjoint ? y - s : y + s) % rows, px = (adjoint ? x - t : x + t) % cols;
        if (py < 0) py += rows;
        if (px < 0) px += cols;
        acc += g * in[base + (size_t)py * cols + px];
      } else if (!adjoint) {
        acc += g * in[base + (size_t)clamp(y + s, 0, rows - 1) * cols + clamp(x + t, 0, cols - 1)];
      } else {
        const int ylo = y == 0 ? 0 : y - s, yhi = y == rows - 1 ? rows - 1 : y - s;
        const int xlo = x == 0 ? 0 : x - t, xhi = x == cols - 1 ? cols - 1 : x - t;
        for (int py = max(ylo, 0); py <= min(yhi, rows - 1); ++py)
          for (int px = max(xlo, 0); px <= min(xhi, cols - 1); ++px) acc += g * in[base + (size_t)py * cols + px];
      }
    }
  out[base + (size_t)y * cols + x] = acc;
}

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

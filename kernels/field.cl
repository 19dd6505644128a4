// SLM phase <-> complex field on the computational grid.
// Layout: phase and gradients [channels][rows][cols] (SLM grid); fields [channels][mrows][mcols] (computational
// grid, padding × the SLM). The SLM occupies the top-left rows × cols block of the grid; the rest is the zero
// padding of a linear convolution (empty when padding = 1). Work-item (g, y·c) handles HOLOCL_VEC neighbouring
// columns starting at g·HOLOCL_VEC; the host picks HOLOCL_VEC dividing cols.

// ∂L/∂φ = Im(e^{−iφ}·a), a = the adjoint field (IFFT of the accumulated residual spectra), on the SLM block.
// (u = e^{iφ}, du = i·u·dφ, dL = Re(conj(a)·du) ⇒ ∂L/∂φ = Re(i·u·conj(a)) = Im(conj(u)·a).)
__kernel void phase_gradient(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                             __global const real* phase, __global const real2* adjoint, __global real* grad) {
  const int x = get_global_id(0) * HOLOCL_VEC, yc = get_global_id(1);
  if (x >= cols || yc >= rows * channels) return;
  const int c = yc / rows, y = yc - c * rows;
  const size_t i = ((size_t)c * rows + y) * cols + x;
  realV cu, are, aim;
  const realV su = sincos_v(VLOAD(i, phase), &cu);
  CLOAD(((size_t)c * mrows + y) * mcols + x, adjoint, are, aim);
  VSTORE(cu * aim - su * are, i, grad);
}

// Incoherent modes (docs/conventions.md, "Incoherent modes"): the field of one (frame, spectral line) mode.
// Frame k's phase starts at element `offset` of the frames' buffer [frames][channels][rows][cols]. A line λ' of a
// channel of centre λ sees the SLM's delay scaled by alpha_c = λ/λ' (an LCOS delay is a path length, so its phase
// goes as 1/λ). With `wrap` the phase is first taken modulo 2π into [0, 2π), the delay the drive images show, so
// the scaling acts on what the display shows rather than on the optimizer's unwrapped variable.
inline realV displayed_phase(const realV phi, const int wrap) {
  const real two_pi = REAL_C(6.283185307179586);
  if (!wrap) return phi;
  return phi - two_pi * floor(phi * (REAL_C(1.0) / two_pi));
}

// One work-item of phase_to_field (alpha null, offset 0, no wrap) and of phase_to_field_mode.
inline void mode_field(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                       const ulong offset, __global const real* alpha, const int wrap, __global const real* phase,
                       __global real2* field) {
  const int x = get_global_id(0) * HOLOCL_VEC, yc = get_global_id(1);
  if (x >= mcols || yc >= mrows * channels) return;
  const int c = yc / mrows, y = yc - c * mrows;
  const size_t out = ((size_t)c * mrows + y) * mcols + x;
  realV re = 0, im = 0;
  if (x < cols && y < rows) {
    realV phi = displayed_phase(VLOAD(offset + ((size_t)c * rows + y) * cols + x, phase), wrap);
    if (alpha) phi = alpha[c] * phi;
    im = sincos_v(phi, &re);
  }
  CSTORE(re, im, out, field);
}

// field = e^{iφ} inside the SLM block, 0 in the padding. Unit illumination: |field| = 1 on the SLM.
__kernel void phase_to_field(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                             __global const real* phase, __global real2* field) {
  mode_field(rows, cols, mrows, mcols, channels, 0, 0, 0, phase, field);
}

__kernel void phase_to_field_mode(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                                  const ulong offset, __global const real* alpha, const int wrap,
                                  __global const real* phase, __global real2* field) {
  mode_field(rows, cols, mrows, mcols, channels, offset, alpha, wrap, phase, field);
}

// ∂L/∂φ of one mode, α·Im(e^{−iαφ}·a) (the chain rule through the scaling; the wrap has derivative 1 almost
// everywhere), written into frame k's slice of the gradient, or added to it when `accumulate` (the frame's
// further spectral lines).
__kernel void phase_gradient_mode(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                                  const ulong offset, __global const real* alpha, const int wrap, const int accumulate,
                                  __global const real* phase, __global const real2* adjoint, __global real* grad) {
  const int x = get_global_id(0) * HOLOCL_VEC, yc = get_global_id(1);
  if (x >= cols || yc >= rows * channels) return;
  const int c = yc / rows, y = yc - c * rows;
  const size_t i = offset + ((size_t)c * rows + y) * cols + x;
  const real a = alpha[c];
  realV cu, are, aim;
  const realV su = sincos_v(a * displayed_phase(VLOAD(i, phase), wrap), &cu);
  CLOAD(((size_t)c * mrows + y) * mcols + x, adjoint, are, aim);
  realV g = a * (cu * aim - su * are);
  if (accumulate) g += VLOAD(i, grad);
  VSTORE(g, i, grad);
}

// SLM phase <-> complex field on the computational grid.
// Layout: phase and gradients [channels][rows][cols] (SLM grid, N = rows·cols); fields [channels][mrows][mcols]
// (computational grid, M = padding·N). The SLM occupies the top-left rows × cols block of the grid; the rest is
// the zero padding of a linear convolution (empty when padding = 1).

// field = e^{iφ} inside the SLM block, 0 in the padding. Unit illumination: |field| = 1 on the SLM.
__kernel void phase_to_field(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                             __global const real* phase, __global real2* field) {
  const int x = get_global_id(0), yc = get_global_id(1);
  if (x >= mcols || yc >= mrows * channels) return;
  const int c = yc / mrows, y = yc - c * mrows;
  real2 v = (real2)(0, 0);
  if (x < cols && y < rows) v = cexpi(phase[((size_t)c * rows + y) * cols + x]);
  field[((size_t)c * mrows + y) * mcols + x] = v;
}

// ∂L/∂φ = Im(e^{−iφ}·a), a = the adjoint field (IFFT of the accumulated residual spectra), on the SLM block.
// (u = e^{iφ}, du = i·u·dφ, dL = Re(conj(a)·du) ⇒ ∂L/∂φ = Re(i·u·conj(a)) = Im(conj(u)·a).)
__kernel void phase_gradient(const int rows, const int cols, const int mrows, const int mcols, const int channels,
                             __global const real* phase, __global const real2* adjoint, __global real* grad) {
  const int x = get_global_id(0), yc = get_global_id(1);
  if (x >= cols || yc >= rows * channels) return;
  const int c = yc / rows, y = yc - c * rows;
  const size_t i = ((size_t)c * rows + y) * cols + x;
  const real2 u = cexpi(phase[i]);
  const real2 a = adjoint[((size_t)c * mrows + y) * mcols + x];
  grad[i] = u.x * a.y - u.y * a.x;
}

// Small real convolutions over a stack of images [images][rows][cols] and their exact adjoints: the SLM's
// fringing (docs/conventions.md, "The SLM model") and the loss's image blur (docs/optimization.md, "The loss").

// One pass of a separable convolution along columns (axis 0: out[y][x] = Σ_t g[t]·in[y][x + t]) or
// rows (axis 1: along y), taps g[−R … R]. edge 0: circular; 1: edge-replicated.
// adjoint 0: the forward pass; 1: its exact adjoint. Circular: the flipped kernel. Replicated: a tap that falls
// outside in the forward pass read the edge pixel, so the adjoint folds it back onto that pixel: pixel q gathers
// g[t]·in[p] for every p with clamp(p + t) = q, which is p = q − t inside and a run of p at the edges.
__kernel void convolve_1d(const int rows, const int cols, const int images, const int axis, const int radius,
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

// An n×n kernel (k[(s + R)·n + (t + R)], s along rows, t along columns), same edges and adjoint.
__kernel void convolve_2d(const int rows, const int cols, const int images, const int radius, const int edge,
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

// Adam with PyTorch semantics (torch.optim.Adam, no weight decay, no amsgrad):
//   m ← m + (1 − β1)·(g − m);  v ← β2·v + (1 − β2)·g²;
//   p ← p − (lr / (1 − β1^t)) · m / (sqrt(v) / sqrt(1 − β2^t) + eps)
// The bias corrections are computed on the host in double and passed in (step_size = lr/bc1, rsqrt_bc2 = 1/sqrt(bc2)).
__kernel void adam_step(const int n, __global real* param, __global const real* grad, __global real* m,
                        __global real* v, const real beta1, const real beta2, const real eps, const real step_size,
                        const real rsqrt_bc2) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const real g = grad[i];
  const real mi = m[i] + (1 - beta1) * (g - m[i]);
  const real vi = beta2 * v[i] + (1 - beta2) * g * g;
  m[i] = mi;
  v[i] = vi;
  param[i] -= step_size * mi / (sqrt(vi) * rsqrt_bc2 + eps);
}

// Counts non-finite gradient values (a guard: a NaN must name its iteration, never propagate silently).
__kernel void count_nonfinite(const int n, __global const real* x, __global int* count) {
  const int i = get_global_id(0);
  if (i >= n) return;
  if (!isfinite(x[i])) atomic_inc(count);
}

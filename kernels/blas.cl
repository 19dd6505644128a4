// Elementwise helpers on complex and real arrays (the building blocks of tests and the bench triad).

// y[i] = a·x[i] + y[i] on n reals: the STREAM-like triad the bench uses to measure device bandwidth.
__kernel void triad(const int n, const real a, __global const real* x, __global const real* y, __global real* z) {
  const int i = get_global_id(0);
  if (i >= n) return;
  z[i] = y[i] + a * x[i];
}

// data[i] *= s for n complex values.
__kernel void cscale(const int n, const real s, __global real2* data) {
  const int i = get_global_id(0);
  if (i >= n) return;
  data[i] *= s;
}

// b[i] = a[i]·b[i] (conj_a = 0) or conj(a[i])·b[i] (conj_a = 1) for n complex values.
__kernel void cmul_inplace(const int n, const int conj_a, __global const real2* a, __global real2* b) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const real2 x = conj_a ? cconj(a[i]) : a[i];
  b[i] = cmul(x, b[i]);
}

// x[i] *= s for n reals.
__kernel void rscale(const int n, const real s, __global real* x) {
  const int i = get_global_id(0);
  if (i >= n) return;
  x[i] *= s;
}

// Complex from real: out[i] = (x[i], 0) for n values.
__kernel void real_to_complex(const int n, __global const real* x, __global real2* out) {
  const int i = get_global_id(0);
  if (i >= n) return;
  out[i] = (real2)(x[i], 0);
}

// Real part: out[i] = x[i].x for n values.
__kernel void complex_real_part(const int n, __global const real2* x, __global real* out) {
  const int i = get_global_id(0);
  if (i >= n) return;
  out[i] = x[i].x;
}

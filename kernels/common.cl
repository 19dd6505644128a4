// Prepended to every holocl kernel file. One source, two precisions: the host builds each program with or
// without -DHOLOCL_DOUBLE=1. OpenCL C 1.2 only, so the same kernels run on PoCL and GPU drivers.
#ifdef HOLOCL_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
typedef double2 real2;
typedef double4 real4;
#define REAL_C(x) (x)
#define REAL_PI 3.14159265358979323846
#else
typedef float real;
typedef float2 real2;
typedef float4 real4;
#define REAL_C(x) (x##f)
#define REAL_PI 3.14159265358979323846f
#endif

// Complex numbers are real2 (x = real part, y = imaginary part).
inline real2 cmul(real2 a, real2 b) { return (real2)(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }
inline real2 cmul_conj(real2 a, real2 b) { return (real2)(a.x * b.x + a.y * b.y, a.y * b.x - a.x * b.y); }  // a·conj(b)
inline real2 cconj(real2 a) { return (real2)(a.x, -a.y); }
inline real cabs2(real2 a) { return a.x * a.x + a.y * a.y; }
// e^{iθ}; sincos keeps full accuracy for the large arguments that appear before reduction.
inline real2 cexpi(real theta) {
  real c;
  real s = sincos(theta, &c);
  return (real2)(c, s);
}

// Signed FFT index in fftfreq order: k for k < ceil(n/2), else k - n.
inline int fft_signed_index(int k, int n) { return k < (n + 1) / 2 ? k : k - n; }

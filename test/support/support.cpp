#include "support/support.hpp"

#include <cmath>
#include <memory>
#include <random>

namespace bc = boost::compute;

namespace holocl::test {

Device& device() {
  static std::unique_ptr<Device> d = std::make_unique<Device>(Device::select());
  return *d;
}

bc::buffer upload(const cvec& x, Precision p) {
  Device& d = device();
  bc::buffer b(d.context(), std::max<std::size_t>(1, x.size()) * 2 * real_size(p));
  if (x.empty()) return b;
  if (p == Precision::f64) {
    d.queue().enqueue_write_buffer(b, 0, x.size() * 16, x.data());
  } else {
    std::vector<std::complex<float>> f(x.begin(), x.end());
    d.queue().enqueue_write_buffer(b, 0, f.size() * 8, f.data());
  }
  return b;
}

cvec download(const bc::buffer& b, std::size_t n, Precision p) {
  Device& d = device();
  cvec out(n);
  if (n == 0) return out;
  if (p == Precision::f64) {
    d.queue().enqueue_read_buffer(b, 0, n * 16, out.data());
  } else {
    std::vector<std::complex<float>> f(n);
    d.queue().enqueue_read_buffer(b, 0, n * 8, f.data());
    for (std::size_t i = 0; i < n; ++i) out[i] = f[i];
  }
  return out;
}

bc::buffer upload_real(const std::vector<double>& x, Precision p) {
  Device& d = device();
  bc::buffer b(d.context(), std::max<std::size_t>(1, x.size()) * real_size(p));
  if (x.empty()) return b;
  if (p == Precision::f64) {
    d.queue().enqueue_write_buffer(b, 0, x.size() * 8, x.data());
  } else {
    std::vector<float> f(x.begin(), x.end());
    d.queue().enqueue_write_buffer(b, 0, f.size() * 4, f.data());
  }
  return b;
}

std::vector<double> download_real(const bc::buffer& b, std::size_t n, Precision p) {
  Device& d = device();
  std::vector<double> out(n);
  if (n == 0) return out;
  if (p == Precision::f64) {
    d.queue().enqueue_read_buffer(b, 0, n * 8, out.data());
  } else {
    std::vector<float> f(n);
    d.queue().enqueue_read_buffer(b, 0, n * 4, f.data());
    for (std::size_t i = 0; i < n; ++i) out[i] = f[i];
  }
  return out;
}

cvec random_complex(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  cvec x(n);
  for (auto& v : x) v = {u(rng), u(rng)};
  return x;
}

double rel_l2(const std::vector<double>& a, const std::vector<double>& b) {
  long double num = 0, den = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += (a[i] - b[i]) * (a[i] - b[i]);
    den += b[i] * b[i];
  }
  return den == 0 ? (num == 0 ? 0.0 : INFINITY) : double(std::sqrt(num / den));
}

}  // namespace holocl::test

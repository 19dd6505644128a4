#include "holocl/detail/launch.hpp"

#include <algorithm>
#include <boost/compute/exception/opencl_error.hpp>

#include "holocl/error.hpp"

namespace bc = boost::compute;

namespace holocl {

namespace {
std::size_t round_up(std::size_t n, std::size_t m) { return ((n + m - 1) / m) * m; }
}  // namespace

void launch_1d(bc::command_queue& queue, const bc::kernel& kernel, std::size_t n) {
  if (n == 0) return;
  const std::size_t global = round_up(n, 64);
  cl_int err = clEnqueueNDRangeKernel(queue.get(), kernel.get(), 1, nullptr, &global, nullptr, 0, nullptr, nullptr);
  if (err != CL_SUCCESS)
    throw Error("clEnqueueNDRangeKernel(" + kernel.name() + ")", "kernel launch failed", cl_error_name(err));
}

void launch_2d(bc::command_queue& queue, const bc::kernel& kernel, std::size_t cols, std::size_t rows) {
  if (cols == 0 || rows == 0) return;
  const std::size_t global[2] = {round_up(cols, 8), round_up(rows, 8)};
  cl_int err = clEnqueueNDRangeKernel(queue.get(), kernel.get(), 2, nullptr, global, nullptr, 0, nullptr, nullptr);
  if (err != CL_SUCCESS)
    throw Error("clEnqueueNDRangeKernel(" + kernel.name() + ")", "kernel launch failed", cl_error_name(err));
}

void set_real_arg(bc::kernel& kernel, unsigned index, double value, Precision precision) {
  if (precision == Precision::f32)
    kernel.set_arg(index, static_cast<float>(value));
  else
    kernel.set_arg(index, value);
}

void write_reals(bc::command_queue& q, bc::buffer& b, const std::vector<double>& v, Precision p) {
  if (p == Precision::f64) {
    q.enqueue_write_buffer(b, 0, v.size() * sizeof(double), v.data());
  } else {
    std::vector<float> f(v.begin(), v.end());
    q.enqueue_write_buffer(b, 0, f.size() * sizeof(float), f.data());
  }
}

std::vector<double> read_reals(bc::command_queue& q, const bc::buffer& b, std::size_t n, Precision p) {
  std::vector<double> out(n);
  if (p == Precision::f64) {
    q.enqueue_read_buffer(b, 0, n * sizeof(double), out.data());
  } else {
    std::vector<float> f(n);
    q.enqueue_read_buffer(b, 0, n * sizeof(float), f.data());
    std::copy(f.begin(), f.end(), out.begin());
  }
  return out;
}

void read_floats(bc::command_queue& q, const bc::buffer& b, std::vector<float>& out, Precision p) {
  if (p == Precision::f32) {
    q.enqueue_read_buffer(b, 0, out.size() * sizeof(float), out.data());
  } else {
    const std::vector<double> d = read_reals(q, b, out.size(), p);
    std::copy(d.begin(), d.end(), out.begin());
  }
}

}  // namespace holocl

#include "holocl/detail/launch.hpp"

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

}  // namespace holocl

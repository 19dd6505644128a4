#pragma once
// Kernel launch helpers. PoCL refuses a global size that no local size divides, so 1-D launches are
// rounded up to a multiple of 64 and every kernel guards its tail with an element count argument.
#include <boost/compute/buffer.hpp>
#include <boost/compute/command_queue.hpp>
#include <boost/compute/kernel.hpp>
#include <cstddef>
#include <vector>

#include "holocl/precision.hpp"

namespace holocl {

/// Enqueues `kernel` over n work-items (rounded up to a multiple of 64); throws holocl::Error naming
/// the kernel on failure.
void launch_1d(boost::compute::command_queue& queue, const boost::compute::kernel& kernel, std::size_t n);
/// 2-D launch over cols × rows (x fastest), both rounded up to a multiple of 8.
void launch_2d(boost::compute::command_queue& queue, const boost::compute::kernel& kernel, std::size_t cols,
               std::size_t rows);

/// Sets a `real` kernel argument in the kernel's precision.
void set_real_arg(boost::compute::kernel& kernel, unsigned index, double value, Precision precision);

/// A `real` kernel argument for set_args: set in the kernel's precision.
struct RealArg {
  double value;
};

namespace detail {
inline void set_one_arg(boost::compute::kernel& kernel, unsigned index, Precision precision, RealArg r) {
  set_real_arg(kernel, index, r.value, precision);
}
template <class T>
void set_one_arg(boost::compute::kernel& kernel, unsigned index, Precision, const T& value) {
  kernel.set_arg(index, value);
}
}  // namespace detail

/// Sets the kernel's arguments 0, 1, 2, ... to `args` in order (RealArg ones in `precision`): a kernel's whole
/// argument list in one place, in the order of its signature.
template <class... Args>
void set_args(boost::compute::kernel& kernel, Precision precision, const Args&... args) {
  unsigned index = 0;
  (detail::set_one_arg(kernel, index++, precision, args), ...);
}

/// Host doubles to a device buffer of reals in `precision` (converted to float for f32), and back: the one
/// place that branches on the precision of a host copy.
void write_reals(boost::compute::command_queue& queue, boost::compute::buffer& buffer, const std::vector<double>& v,
                 Precision precision);
std::vector<double> read_reals(boost::compute::command_queue& queue, const boost::compute::buffer& buffer,
                               std::size_t n, Precision precision);
/// The first out.size() reals of `buffer` into floats (an image's storage), without a double copy for f32.
void read_floats(boost::compute::command_queue& queue, const boost::compute::buffer& buffer, std::vector<float>& out,
                 Precision precision);

}  // namespace holocl

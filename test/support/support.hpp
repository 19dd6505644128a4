#pragma once
// Shared by the test programs: one Device per program (one OpenCL context for all its cases), host <-> device
// copies in either precision, and error measures. Tolerances live beside each assertion with their reason.
#include <boost/compute/buffer.hpp>
#include <complex>
#include <vector>

#include "holocl/detail/host_fft.hpp"
#include "holocl/detail/launch.hpp"
#include "holocl/detail/programs.hpp"
#include "holocl/detail/tuning.hpp"
#include "holocl/holocl.hpp"

namespace holocl::test {

/// The program's one device (HOLOCL_DEVICE honoured), created on first use.
Device& device();

using cvec = std::vector<std::complex<double>>;

/// Uploads complex values in precision p into a new buffer.
boost::compute::buffer upload(const cvec& x, Precision p);
cvec download(const boost::compute::buffer& b, std::size_t n, Precision p);
boost::compute::buffer upload_real(const std::vector<double>& x, Precision p);
std::vector<double> download_real(const boost::compute::buffer& b, std::size_t n, Precision p);

cvec random_complex(std::size_t n, unsigned seed);
double rel_l2(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace holocl::test

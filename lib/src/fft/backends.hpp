#pragma once
// The FFT backends behind FftPlanner (private to lib/src/fft): one factory per backend, chosen by fft.cpp.
#include <boost/compute/command_queue.hpp>
#include <boost/compute/context.hpp>
#include <boost/compute/device.hpp>
#include <memory>

#include "holocl/fft.hpp"

namespace holocl {

namespace detail {
std::shared_ptr<FftPlan> make_clfft_plan(const boost::compute::context&, const boost::compute::device&,
                                         boost::compute::command_queue&, FftShape, Precision);
std::shared_ptr<FftPlan> make_vkfft_plan(const boost::compute::context&, const boost::compute::device&,
                                         boost::compute::command_queue&, FftShape, Precision);
std::shared_ptr<FftPlan> make_fftw_plan(const boost::compute::context&, const boost::compute::device&,
                                        boost::compute::command_queue&, FftShape, Precision, FftPlanning);
bool fftw_usable(const boost::compute::device&);
}  // namespace detail

}  // namespace holocl

// VkFFT backend (OpenCL, VKFFT_BACKEND=3). VkFFT's inverse is unnormalized unless configuration.normalize = 1,
// which we always set, so both backends share one convention. VkFFT handles every length (Bluestein for
// large primes). Plans run in place; an out-of-place call copies the input into the output first, which on
// the CPU costs one pass over memory (~1 ms at 1080×1920) against a 17 ms transform.
#include <vkFFT.h>

#include <mutex>

#include "fft/backends.hpp"
#include "holocl/error.hpp"
#include "holocl/fft.hpp"

namespace bc = boost::compute;

namespace holocl {
namespace {

std::mutex& vkfft_mutex() {
  static std::mutex m;
  return m;
}

class VkfftPlan final : public FftPlan {
 public:
  VkfftPlan(const bc::context& ctx, const bc::device& dev, bc::command_queue& queue, FftShape shape, Precision p)
      : FftPlan(shape, p, FftBackend::vkfft), context_(ctx), device_(dev), queue_(queue) {
    cl_device_id device_id = device_.get();
    cl_context context_id = context_.get();
    cl_command_queue queue_id = queue_.get();
    device_id_ = device_id;
    context_id_ = context_id;
    queue_id_ = queue_id;
    buffer_size_ = bytes();
    VkFFTConfiguration config = {};
    if (shape.rows == 1 || shape.cols == 1) {
      config.FFTdim = 1;
      config.size[0] = shape.rows == 1 ? shape.cols : shape.rows;
    } else {
      config.FFTdim = 2;
      config.size[0] = shape.cols;  // VkFFT's first axis is the fastest (W of WHD)
      config.size[1] = shape.rows;
    }
    config.numberBatches = shape.batch;
    config.doublePrecision = p == Precision::f64 ? 1 : 0;
    config.normalize = 1;
    config.device = &device_id_;
    config.context = &context_id_;
    config.commandQueue = &queue_id_;
    config.bufferSize = &buffer_size_;
    std::lock_guard<std::mutex> lock(vkfft_mutex());
    VkFFTResult r = initializeVkFFT(&app_, config);
    if (r != VKFFT_SUCCESS)
      throw Error("initializeVkFFT(" + std::to_string(shape.batch) + "x" + std::to_string(shape.rows) + "x" +
                      std::to_string(shape.cols) + ")",
                  "VkFFT plan creation failed", "VKFFT_ERROR_" + std::to_string(int(r)));
    initialized_ = true;
  }
  ~VkfftPlan() override {
    if (initialized_) {
      std::lock_guard<std::mutex> lock(vkfft_mutex());
      deleteVkFFT(&app_);
    }
  }

 protected:
  void run(bc::command_queue& queue, FftDirection dir, const bc::buffer& in, const bc::buffer& out) override {
    if (in.get() != out.get()) {
      cl_int err = clEnqueueCopyBuffer(queue.get(), in.get(), out.get(), 0, 0, bytes(), 0, nullptr, nullptr);
      if (err != CL_SUCCESS) throw Error("clEnqueueCopyBuffer(vkfft out of place)", "copy failed", cl_error_name(err));
    }
    cl_mem buf = out.get();
    cl_command_queue q = queue.get();
    VkFFTLaunchParams lp = {};
    lp.commandQueue = &q;
    lp.buffer = &buf;
    std::lock_guard<std::mutex> lock(vkfft_mutex());
    VkFFTResult r = VkFFTAppend(&app_, dir == FftDirection::forward ? -1 : 1, &lp);
    if (r != VKFFT_SUCCESS) throw Error("VkFFTAppend", "VkFFT launch failed", "VKFFT_ERROR_" + std::to_string(int(r)));
  }

 private:
  bc::context context_;
  bc::device device_;
  bc::command_queue queue_;
  cl_device_id device_id_{};
  cl_context context_id_{};
  cl_command_queue queue_id_{};
  uint64_t buffer_size_ = 0;
  VkFFTApplication app_ = {};
  bool initialized_ = false;
};

}  // namespace

namespace detail {
std::shared_ptr<FftPlan> make_vkfft_plan(const bc::context& ctx, const bc::device& dev, bc::command_queue& queue,
                                         FftShape shape, Precision precision) {
  return std::make_shared<VkfftPlan>(ctx, dev, queue, shape, precision);
}
}  // namespace detail

}  // namespace holocl

#pragma once
// 2-D complex-to-complex FFTs on OpenCL buffers, behind one interface and one convention:
//   forward  X[k] = Σ_n x[n]·e^{−i2πkn/N}   (unnormalized)
//   inverse  x[n] = (1/N)·Σ_k X[k]·e^{+i2πkn/N}
// Data are interleaved complex (real2), row-major rows × cols, `batch` images back to back.
// Plan, then execute (FFTW's model): plans are cached per (shape, precision, backend) and reusable.
#include <boost/compute/buffer.hpp>
#include <boost/compute/command_queue.hpp>
#include <boost/compute/context.hpp>
#include <boost/compute/device.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include "holocl/precision.hpp"

namespace holocl {

enum class FftBackend { automatic, clfft, vkfft, fftw };
enum class FftDirection { forward, inverse };

const char* to_string(FftBackend b);
inline std::ostream& operator<<(std::ostream& o, FftBackend b) { return o << to_string(b); }
/// Parses "auto", "clfft", "vkfft", "fftw"; holocl::Error naming `what` otherwise.
FftBackend parse_fft_backend(const std::string& text, const std::string& what = "fft backend");

struct FftShape {
  std::size_t rows = 0, cols = 0, batch = 1;
  std::size_t elements() const { return rows * cols * batch; }
  bool operator<(const FftShape& o) const { return std::tie(rows, cols, batch) < std::tie(o.rows, o.cols, o.batch); }
};

class FftPlan {
 public:
  FftPlan(FftShape shape, Precision precision, FftBackend backend)
      : shape_(shape), precision_(precision), backend_(backend) {}
  virtual ~FftPlan() = default;

  /// Enqueues the transform on `queue`. In place when `in` and `out` are the same buffer.
  /// Buffers must hold at least shape().elements() complex values of the plan's precision.
  void execute(boost::compute::command_queue& queue, FftDirection direction, const boost::compute::buffer& in,
               const boost::compute::buffer& out);
  void forward(boost::compute::command_queue& q, const boost::compute::buffer& data) {
    execute(q, FftDirection::forward, data, data);
  }
  void inverse(boost::compute::command_queue& q, const boost::compute::buffer& data) {
    execute(q, FftDirection::inverse, data, data);
  }

  const FftShape& shape() const noexcept { return shape_; }
  Precision precision() const noexcept { return precision_; }
  FftBackend backend() const noexcept { return backend_; }
  std::size_t bytes() const noexcept { return shape_.elements() * 2 * real_size(precision_); }

 protected:
  virtual void run(boost::compute::command_queue& queue, FftDirection direction, const boost::compute::buffer& in,
                   const boost::compute::buffer& out) = 0;

 private:
  FftShape shape_;
  Precision precision_;
  FftBackend backend_;
};

/// How much planning a shape is worth. `thorough`: the backend may time candidate plans (FFTW_MEASURE for
/// transforms of 2^18 points or more, the batch counted; kept in the wisdom file beside the kernel cache).
/// `transient`: one of many short-lived shapes (the pruned pupils' small grids, one per pupil size): FFTW takes a
/// measured plan only from wisdom, else plans by estimate and measures once the plan has run
/// fftw_measure_after_runs times. clFFT and VkFFT plan the same either way.
enum class FftPlanning { thorough, transient };
inline constexpr std::size_t fftw_measure_after_runs = 64;

/// True when clFFT 2.12 can transform length n (only prime factors 2, 3, 5, 7, 11, 13).
bool clfft_supports_length(std::size_t n);

class FftPlanner {
 public:
  FftPlanner(const boost::compute::context& context, const boost::compute::device& device,
             const boost::compute::command_queue& queue);
  ~FftPlanner();

  /// A cached plan. `backend` automatic resolves through resolve(); a shape of 0, a length clFFT cannot do
  /// when clFFT is forced, or double on a device without fp64 throws holocl::Error naming the length/precision.
  std::shared_ptr<FftPlan> plan(FftShape shape, Precision precision, FftBackend backend = FftBackend::automatic,
                                FftPlanning planning = FftPlanning::thorough);

  /// The backend `automatic` stands for: $HOLOCL_FFT if set, else the fastest backend measured by the bench for
  /// this device, precision and the nearest size (stored in <cache dir>/fft-choice.tsv), else the built-in default
  /// from the measured table in docs/conventions.md (VkFFT on OpenCL; clFFT never for lengths it cannot do).
  FftBackend resolve(FftShape shape, Precision precision, FftBackend requested) const;
  /// Where the bench stores its measured backend choice for this device.
  std::string choice_file() const;
  /// Backends compiled into this build and usable on this device.
  std::vector<FftBackend> available() const;

 private:
  boost::compute::context context_;
  boost::compute::device device_;
  boost::compute::command_queue queue_;
  std::map<std::tuple<FftShape, Precision, FftBackend, FftPlanning>, std::shared_ptr<FftPlan>> plans_;
  std::mutex mutex_;
};

}  // namespace holocl

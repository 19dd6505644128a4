#include "holocl/fft.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "fft/backends.hpp"
#include "holocl/detail/enum_names.hpp"
#include "holocl/error.hpp"
#include "holocl/detail/programs.hpp"

namespace bc = boost::compute;

namespace holocl {

namespace {
constexpr EnumName<FftBackend> kFftBackends[] = {{FftBackend::automatic, "auto"},
                                                 {FftBackend::clfft, "clfft"},
                                                 {FftBackend::vkfft, "vkfft"},
                                                 {FftBackend::fftw, "fftw"}};
}  // namespace

const char* to_string(FftBackend b) { return enum_to_string(kFftBackends, b); }

FftBackend parse_fft_backend(const std::string& text, const std::string& what) {
  return parse_enum(kFftBackends, text, what, "FFT backend");
}

bool clfft_supports_length(std::size_t n) {
  if (n == 0) return false;
  for (std::size_t p : {2, 3, 5, 7, 11, 13})
    while (n % p == 0) n /= p;
  return n == 1;
}

void FftPlan::execute(bc::command_queue& queue, FftDirection direction, const bc::buffer& in, const bc::buffer& out) {
  const std::size_t need = bytes();
  if (in.size() < need || out.size() < need)
    throw Error(std::string("FftPlan::execute(") + to_string(backend_) + ")",
                "buffer of " + std::to_string(std::min(in.size(), out.size())) + " bytes is smaller than the " +
                    std::to_string(need) + " bytes of a " + std::to_string(shape_.batch) + "×" +
                    std::to_string(shape_.rows) + "×" + std::to_string(shape_.cols) + " " + to_string(precision_) +
                    " complex transform");
  run(queue, direction, in, out);
}

namespace {
// A length-1 transform is the identity in both directions (1/N = 1); no library handles it, so it is done here.
class IdentityPlan final : public FftPlan {
 public:
  using FftPlan::FftPlan;

 protected:
  void run(bc::command_queue& queue, FftDirection, const bc::buffer& in, const bc::buffer& out) override {
    if (in.get() == out.get()) return;
    cl_int err = clEnqueueCopyBuffer(queue.get(), in.get(), out.get(), 0, 0, bytes(), 0, nullptr, nullptr);
    if (err != CL_SUCCESS) throw Error("clEnqueueCopyBuffer(fft 1x1)", "copy failed", cl_error_name(err));
  }
};
}  // namespace

FftPlanner::FftPlanner(const bc::context& context, const bc::device& device, const bc::command_queue& queue)
    : context_(context), device_(device), queue_(queue) {}

FftPlanner::~FftPlanner() = default;

std::vector<FftBackend> FftPlanner::available() const {
  std::vector<FftBackend> out{FftBackend::clfft, FftBackend::vkfft};
  if (detail::fftw_usable(device_)) out.push_back(FftBackend::fftw);
  return out;
}

std::string FftPlanner::choice_file() const { return Programs::default_cache_dir() + "/fft-choice.tsv"; }

FftBackend FftPlanner::resolve(FftShape shape, Precision precision, FftBackend requested) const {
  if (requested != FftBackend::automatic) return requested;
  if (const char* env = std::getenv("HOLOCL_FFT"); env && *env) {
    FftBackend b = parse_fft_backend(env, "HOLOCL_FFT");
    if (b != FftBackend::automatic) return b;
  }
  const bool clfft_ok = clfft_supports_length(shape.rows) && clfft_supports_length(shape.cols);
  const auto usable = available();
  // Measured choice: rows "device<TAB>precision<TAB>rows<TAB>cols<TAB>batch<TAB>backend<TAB>ms", written by bench/fft.
  std::ifstream in(choice_file());
  std::string line, dev = device_.name();
  double best_distance = 1e300;
  FftBackend best = FftBackend::automatic;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string d, p, backend;
    std::size_t r = 0, c = 0, b = 0;
    if (!std::getline(s, d, '\t') || d != dev) continue;
    if (!(s >> p >> r >> c >> b >> backend) || p != to_string(precision)) continue;
    FftBackend fb;
    try {
      fb = parse_fft_backend(backend, choice_file());
    } catch (const Error&) {
      continue;
    }
    if (fb == FftBackend::clfft && !clfft_ok) continue;
    if (std::find(usable.begin(), usable.end(), fb) == usable.end()) continue;
    const double dist = std::fabs(std::log(double(r * c * b) / double(std::max<std::size_t>(1, shape.elements()))));
    if (dist < best_distance) {
      best_distance = dist;
      best = fb;
    }
  }
  if (best != FftBackend::automatic) return best;
  // Without a measurement for this device, the defaults the bench measured per device type
  // (bench/results/pocl-*/fft.md): on a CPU whose buffers live in host memory, FFTW on the mapped buffer (4× faster
  // than VkFFT, 7× than clFFT at 1080×1920 on PoCL); elsewhere VkFFT, which does every length.
  if (std::find(usable.begin(), usable.end(), FftBackend::fftw) != usable.end()) return FftBackend::fftw;
  return FftBackend::vkfft;
}

std::shared_ptr<FftPlan> FftPlanner::plan(FftShape shape, Precision precision, FftBackend requested,
                                          FftPlanning planning) {
  if (shape.rows == 0 || shape.cols == 0 || shape.batch == 0)
    throw Error("FftPlanner::plan", "FFT shape " + std::to_string(shape.batch) + "×" + std::to_string(shape.rows) +
                                        "×" + std::to_string(shape.cols) +
                                        " has a zero length; every length must be ≥ 1");
  if (precision == Precision::f64 && !(device_.supports_extension("cl_khr_fp64")))
    throw Error("FftPlanner::plan", "double-precision FFT requested but the device has no cl_khr_fp64");
  const FftBackend backend = resolve(shape, precision, requested);
  if (backend == FftBackend::clfft) {
    for (std::size_t n : {shape.rows, shape.cols})
      if (!clfft_supports_length(n))
        throw Error("FftPlanner::plan(clfft)", "length " + std::to_string(n) +
                                                   " has a prime factor above 13, which clFFT 2.12 cannot "
                                                   "transform; use HOLOCL_FFT=vkfft or auto");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  // Only FFTW plans differently for a transient shape; the others share one plan per shape.
  if (backend != FftBackend::fftw) planning = FftPlanning::thorough;
  auto key = std::make_tuple(shape, precision, backend, planning);
  if (auto it = plans_.find(key); it != plans_.end()) return it->second;
  std::shared_ptr<FftPlan> p;
  if (shape.rows * shape.cols == 1) {
    p = std::make_shared<IdentityPlan>(shape, precision, backend);
    plans_.emplace(key, p);
    return p;
  }
  switch (backend) {
    case FftBackend::clfft: p = detail::make_clfft_plan(context_, device_, queue_, shape, precision); break;
    case FftBackend::vkfft: p = detail::make_vkfft_plan(context_, device_, queue_, shape, precision); break;
    case FftBackend::fftw:
      if (!detail::fftw_usable(device_))
        throw Error("FftPlanner::plan(fftw)",
                    "the host FFT backend needs a CPU device whose buffers live in host "
                    "memory; this device is not one");
      p = detail::make_fftw_plan(context_, device_, queue_, shape, precision, planning);
      break;
    case FftBackend::automatic: break;
  }
  plans_.emplace(key, p);
  return p;
}

}  // namespace holocl

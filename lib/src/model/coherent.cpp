#include "holocl/coherent.hpp"

#include <atomic>
#include <cmath>
#include <sstream>

#include "holocl/error.hpp"
#include "holocl/detail/kernel_args.hpp"
#include "holocl/detail/launch.hpp"
#include "holocl/detail/programs.hpp"
#include "holocl/detail/tuning.hpp"

namespace bc = boost::compute;

namespace holocl {

CoherentModel::CoherentModel(Device& device, const Optics& optics, Precision precision, FftBackend fft,
                             std::size_t frames)
    : device_(device), optics_(optics), precision_(precision), frames_(frames) {
  static std::atomic<std::uint64_t> next_id{1};
  id_ = next_id++;
  optics_.validate();
  if (frames_ < 1 || frames_ > max_frames)
    throw Error("CoherentModel(frames)",
                "expected 1 to " + std::to_string(max_frames) + " frames, got " + std::to_string(frames_));
  device_.require(precision_, "CoherentModel");
  const std::size_t C = optics_.channels(), M = optics_.grid_rows() * optics_.grid_cols();
  const std::size_t rs = real_size(precision_), L = optics_.lines();
  for (std::size_t k = 0; k < frames_; ++k)
    for (std::size_t m = 0; m < L; ++m)
      modes_.push_back(Mode{k, m, optics_.spectral_lines(0)[m].weight / double(frames_)});
  const std::size_t nm = modes_.size();
  const KernelParams tuned = kernel_params(device_.info());
  stride_ = std::size_t(tuned.partial_stride);
  band_run_ = std::size_t(tuned.band_run);
  tuned_prune_max_fraction_ = prune_max_fraction_ = tuned.prune_max_fraction;
  // Too large for the device: say so with the sizes before any plan or buffer exists, instead of a bare
  // CL_INVALID_BUFFER_SIZE (or an out-of-memory) from whichever allocation happens to fail first.
  {
    const std::size_t spectrum = C * M * 2 * rs;
    const std::size_t total = 3 * nm * spectrum + (nm > 1 ? 2 : 1) * image_size() * rs;
    const DeviceInfo& info = device_.info();
    auto mib = [](std::size_t b) { return std::to_string((b + (1 << 20) - 1) >> 20) + " MiB"; };
    std::string what = std::to_string(C) + " channel(s) of a " + std::to_string(optics_.grid_rows()) + "×" +
                       std::to_string(optics_.grid_cols()) + " " + to_string(precision_) + " grid";
    if (nm > 1)
      what += " in " + std::to_string(nm) + " modes (" + std::to_string(frames_) + " frames × " + std::to_string(L) +
              " spectral lines)";
    if (spectrum > info.max_alloc_bytes)
      throw Error("CoherentModel(optics)",
                  "one spectrum buffer for " + what + " needs " + mib(spectrum) +
                      ", more than the device's largest allocation of " + mib(info.max_alloc_bytes) +
                      " (CL_DEVICE_MAX_MEM_ALLOC_SIZE)",
                  "CL_INVALID_BUFFER_SIZE");
    if (total > info.global_mem_bytes)
      throw Error("CoherentModel(optics)",
                  "the model's buffers for " + what + " need " + mib(total) + ", more than the device's " +
                      mib(info.global_mem_bytes) + " of global memory (CL_DEVICE_GLOBAL_MEM_SIZE)",
                  "CL_OUT_OF_RESOURCES");
  }
  // One batched plan transforms every channel at once: same FFT count per channel, fewer launches.
  fft_ = device_.fft().plan({optics_.grid_rows(), optics_.grid_cols(), C}, precision_, fft);
  auto& ctx = device_.context();
  for (std::size_t i = 0; i < nm; ++i) {
    spectrum_.emplace_back(ctx, C * M * 2 * rs);
    work_.emplace_back(ctx, C * M * 2 * rs);
    adjoint_.emplace_back(ctx, C * M * 2 * rs);
  }
  target_ = bc::buffer(ctx, image_size() * rs);
  scale_ = bc::buffer(ctx, C * rs);
  partials_ = bc::buffer(ctx, C * optics_.grid_rows() * stride_ * 2 * rs);
  if (nm > 1) image_ = bc::buffer(ctx, image_size() * rs);
  for (std::size_t m = 0; m < L; ++m) {
    std::vector<double> lam(C);
    for (std::size_t c = 0; c < C; ++c) lam[c] = optics_.spectral_lines(c)[m].wavelength_nm * 1e-6;
    lambda_.emplace_back(ctx, C * rs);
    write_reals(device_.queue(), lambda_.back(), lam, precision_);
  }
  Programs& p = device_.programs();
  vec_ = vector_width_for(tuned.vec, optics_.cols);
  spectrum_defines_ = spectrum_defines(tuned, vec_);
  const std::string v = vec_define(vec_), &sv = spectrum_defines_;
  // field.cl first, then spectrum.cl and intensity.cl (a build failure names the first program that fails).
  if (single_mode()) {
    k_field_ = p.kernel("field.cl", "phase_to_field", precision_, v);
    k_grad_ = p.kernel("field.cl", "phase_gradient", precision_, v);
  } else {
    make_mode_kernels();
  }
  k_apply_ = p.kernel("spectrum.cl", "apply_pupil", precision_, sv);
  k_accumulate_ = p.kernel("spectrum.cl", "accumulate_adjoint", precision_, sv);
  k_gain_ = p.kernel("spectrum.cl", "pupil_gain", precision_, sv);
  // The pruned path's kernels are built on first use: a run without pruning never compiles them.
  if (single_mode()) {
    k_intensity_ = p.kernel("intensity.cl", "intensity", precision_);
    k_residual_ = p.kernel("intensity.cl", "residual_adjoint", precision_, v);
  }
}

// The multi-mode path's kernels and buffers: every phase scaled by λ/λ_m, an image buffer for the modes' sum.
void CoherentModel::make_mode_kernels() {
  const std::size_t C = optics_.channels(), rs = real_size(precision_);
  auto& ctx = device_.context();
  for (std::size_t m = alpha_.size(); m < lines(); ++m) {
    std::vector<double> alpha(C);
    for (std::size_t c = 0; c < C; ++c)
      alpha[c] = optics_.wavelengths_nm[c] / optics_.spectral_lines(c)[m].wavelength_nm;
    alpha_.emplace_back(ctx, C * rs);
    write_reals(device_.queue(), alpha_.back(), alpha, precision_);
  }
  if (!image_.get()) image_ = bc::buffer(ctx, image_size() * rs);
  Programs& p = device_.programs();
  const std::string v = vec_define(vec_);
  k_field_mode_ = p.kernel("field.cl", "phase_to_field_mode", precision_, v);
  k_grad_mode_ = p.kernel("field.cl", "phase_gradient_mode", precision_, v);
  k_acc_intensity_ = p.kernel("intensity.cl", "accumulate_intensity", precision_, v);
  k_residual_image_ = p.kernel("intensity.cl", "residual_image", precision_, v);
  k_weight_field_ = p.kernel("intensity.cl", "weight_field", precision_, v);
}

void CoherentModel::share_frames(std::size_t total_frames, ImageReduce reduce) {
  if (total_frames < frames_ || total_frames > max_frames || !reduce)
    throw Error("CoherentModel::share_frames", "expected " + std::to_string(frames_) + " to " +
                                                   std::to_string(max_frames) + " frames in all and a reduction, got " +
                                                   std::to_string(total_frames));
  for (Mode& m : modes_) m.weight = optics_.spectral_lines(0)[m.line].weight / double(total_frames);
  reduce_ = std::move(reduce);
  if (!k_field_mode_.get()) make_mode_kernels();
}

bc::buffer CoherentModel::make_image() const {
  return bc::buffer(device_.context(), image_size() * real_size(precision_));
}

bc::buffer CoherentModel::make_phase() const {
  return bc::buffer(device_.context(), phase_size() * real_size(precision_));
}

bc::buffer CoherentModel::make_phase(const std::vector<float>& radians) const {
  if (radians.size() != phase_size())
    throw Error("CoherentModel::make_phase(radians)",
                "expected " + std::to_string(phase_size()) + " values (" + std::to_string(frames_) + " frame(s) of " +
                    std::to_string(image_size()) + "), got " + std::to_string(radians.size()));
  bc::buffer b = make_phase();
  write_reals(device_.queue(), b, std::vector<double>(radians.begin(), radians.end()), precision_);
  return b;
}

void CoherentModel::check_phase(const bc::buffer& b, const char* what) const {
  if (frames_ == 1) return check_image(b, what);
  const std::size_t need = phase_size() * real_size(precision_);
  if (b.get() == nullptr || b.size() < need)
    throw Error(what, "expected a buffer of " + std::to_string(frames_) + " frames of " +
                          std::to_string(optics_.channels()) + "×" + std::to_string(optics_.rows) + "×" +
                          std::to_string(optics_.cols) + " " + to_string(precision_) + " values (" +
                          std::to_string(need) + " bytes), got " + std::to_string(b.get() ? b.size() : 0) + " bytes");
}

void CoherentModel::check_image(const bc::buffer& b, const char* what) const {
  const std::size_t need = image_size() * real_size(precision_);
  if (b.get() == nullptr || b.size() < need)
    throw Error(what, "expected a buffer of " + std::to_string(optics_.channels()) + "×" +
                          std::to_string(optics_.rows) + "×" + std::to_string(optics_.cols) + " " +
                          to_string(precision_) + " values (" + std::to_string(need) + " bytes), got " +
                          std::to_string(b.get() ? b.size() : 0) + " bytes");
}

void CoherentModel::set_pupil_args(bc::kernel& k, unsigned i, const Pupil& p, std::size_t line) {
  kernel_args::pupil(k, i, optics_, lambda_.at(line), p, precision_);
}

void CoherentModel::set_phase(const bc::buffer& phase) {
  check_phase(phase, "CoherentModel::set_phase(phase)");
  const int C = int(optics_.channels());
  const std::size_t gx = optics_.grid_cols() / vec_, gy = optics_.grid_rows() * C;
  if (single_mode()) {
    kernel_args::phase_to_field(k_field_, kernel_args::field_grid(optics_), phase, spectrum_[0]);
    launch_2d(device_.queue(), k_field_, gx, gy);
    fft_->forward(device_.queue(), spectrum_[0]);
    fft_count_ += C;
  } else {
    for (std::size_t i = 0; i < modes_.size(); ++i) {
      k_field_mode_.set_arg(0, int(optics_.rows));
      k_field_mode_.set_arg(1, int(optics_.cols));
      k_field_mode_.set_arg(2, int(optics_.grid_rows()));
      k_field_mode_.set_arg(3, int(optics_.grid_cols()));
      k_field_mode_.set_arg(4, C);
      k_field_mode_.set_arg(5, cl_ulong(modes_[i].frame * image_size()));
      k_field_mode_.set_arg(6, alpha_[modes_[i].line]);
      k_field_mode_.set_arg(7, int(lines() > 1));
      k_field_mode_.set_arg(8, phase);
      k_field_mode_.set_arg(9, spectrum_[i]);
      launch_2d(device_.queue(), k_field_mode_, gx, gy);
      fft_->forward(device_.queue(), spectrum_[i]);
      fft_count_ += C;
    }
  }
  have_phase_ = true;
}

void CoherentModel::apply_pupil(std::size_t mode, const Pupil& p, bc::buffer& out) {
  kernel_args::apply_pupil(k_apply_, spectrum_[mode], out, optics_, lambda_.at(modes_[mode].line), p, precision_);
  launch_2d(device_.queue(), k_apply_, optics_.grid_cols() / vec_, optics_.grid_rows() * optics_.channels());
}

void CoherentModel::accumulate_intensity(std::size_t rows, std::size_t cols, std::size_t mrows, std::size_t mcols,
                                         double weight, bool first, const bc::buffer& v, bc::buffer& image) {
  set_args(k_acc_intensity_, precision_, int(rows), int(cols), int(mrows), int(mcols), int(optics_.channels()),
           RealArg{weight}, int(first), v, image);
  launch_2d(device_.queue(), k_acc_intensity_, cols / vec_, rows * optics_.channels());
}

void CoherentModel::view(const Pupil& pupil, bc::buffer& intensity) {
  pupil.validate(optics_);
  check_image(intensity, "CoherentModel::view(intensity)");
  if (!have_phase_) throw Error("CoherentModel::view", "no phase: call set_phase first");
  view_fields(
      pupil, [&](std::size_t) -> bc::buffer& { return work_[0]; }, intensity);
}

void CoherentModel::view_fields(const Pupil& pupil, const std::function<bc::buffer&(std::size_t)>& field,
                                bc::buffer& intensity) {
  const int C = int(optics_.channels());
  if (!single_mode()) {
    for (std::size_t i = 0; i < modes_.size(); ++i) {
      bc::buffer& v = field(i);
      apply_pupil(i, pupil, v);
      fft_->inverse(device_.queue(), v);
      fft_count_ += C;
      accumulate_intensity(optics_.rows, optics_.cols, optics_.grid_rows(), optics_.grid_cols(), modes_[i].weight,
                           i == 0, v, intensity);
    }
    if (reduce_) reduce_(intensity, image_size());
    return;
  }
  bc::buffer& v = field(0);
  apply_pupil(0, pupil, v);
  fft_->inverse(device_.queue(), v);
  fft_count_ += C;
  k_intensity_.set_arg(0, int(optics_.rows));
  k_intensity_.set_arg(1, int(optics_.cols));
  k_intensity_.set_arg(2, int(optics_.grid_rows()));
  k_intensity_.set_arg(3, int(optics_.grid_cols()));
  k_intensity_.set_arg(4, C);
  k_intensity_.set_arg(5, v);
  k_intensity_.set_arg(6, intensity);
  launch_2d(device_.queue(), k_intensity_, optics_.cols, optics_.rows * C);
}

void CoherentModel::view_frame(std::size_t frame, const Pupil& pupil, bc::buffer& intensity) {
  if (frame >= frames_)
    throw Error("CoherentModel::view_frame(frame)",
                "expected a frame in [0, " + std::to_string(frames_ - 1) + "], got " + std::to_string(frame));
  if (single_mode()) return view(pupil, intensity);
  pupil.validate(optics_);
  check_image(intensity, "CoherentModel::view_frame(intensity)");
  if (!have_phase_) throw Error("CoherentModel::view_frame", "no phase: call set_phase first");
  bool first = true;
  for (std::size_t i = 0; i < modes_.size(); ++i) {
    if (modes_[i].frame != frame) continue;
    apply_pupil(i, pupil, work_[0]);
    fft_->inverse(device_.queue(), work_[0]);
    fft_count_ += optics_.channels();
    // The line's own weight (not the mode's w/K times K, which can differ from it in the last bit).
    accumulate_intensity(optics_.rows, optics_.cols, optics_.grid_rows(), optics_.grid_cols(),
                         optics_.spectral_lines(0)[modes_[i].line].weight, first, work_[0], intensity);
    first = false;
  }
}

void CoherentModel::pupil_gain(const Pupil& pupil, bc::buffer& out) {
  const std::size_t need = optics_.channels() * optics_.grid_rows() * optics_.grid_cols() * 2 * real_size(precision_);
  if (out.size() < need) throw Error("CoherentModel::pupil_gain(out)", "buffer smaller than the computational grid");
  kernel_args::pupil_gain(k_gain_, out, optics_, lambda_.at(0), pupil, precision_);
  launch_2d(device_.queue(), k_gain_, optics_.grid_cols() / vec_, optics_.grid_rows() * optics_.channels());
}

namespace {
// Smallest size ≥ n that is a multiple of 8 (every vector width) with no prime factor above 5 (fast for every FFT
// backend): at most ~12 % larger than needed, from a short list, so the small grids reuse few FFT plans.
std::size_t friendly_size(std::size_t n) {
  for (std::size_t s = (n + 7) / 8 * 8;; s += 8) {
    std::size_t r = s / 8;
    for (std::size_t f : {2, 3, 5})
      while (r % f == 0) r /= f;
    if (r == 1) return s;
  }
}
}  // namespace

PrunePlan CoherentModel::prune_plan(const Pupil& p) const {
  PrunePlan plan;
  const std::size_t C = optics_.channels(), M = optics_.grid_rows(), N = optics_.grid_cols(), L = lines();
  plan.centre.assign(2 * C * L, 0);
  // Half-width of the pupil's box in bins, per axis, over every channel and spectral line (the shortest λ spans
  // the most bins). Each line's field is centred on its own bin; the intensity, a modulus, does not see the shift.
  const double reach = 0.5 * p.d + 0.5 * p.soft_mm;
  double hy = 0, hx = 0;
  for (std::size_t c = 0; c < C; ++c) {
    const std::vector<SpectralLine> spectral = optics_.spectral_lines(c);
    for (std::size_t m = 0; m < L; ++m) {
      const double lambda_mm = L == 1 ? optics_.wavelength_mm(c) : spectral[m].wavelength_nm * 1e-6;
      const double bins_per_mm_y = double(M) * optics_.pitch_mm() / (lambda_mm * optics_.f1_mm);
      const double bins_per_mm_x = double(N) * optics_.pitch_mm() / (lambda_mm * optics_.f1_mm);
      hy = std::max(hy, reach * bins_per_mm_y);
      hx = std::max(hx, reach * bins_per_mm_x);
      plan.centre[2 * (m * C + c)] = int(std::lround(p.y * bins_per_mm_y));
      plan.centre[2 * (m * C + c) + 1] = int(std::lround(p.x * bins_per_mm_x));
    }
  }
  // The box is the centre bin ± (ceil(h) + 1) (one bin of margin for the rounding of the centre): width W.
  // Intensity and adjoint are exact on a small grid of m ≥ 2·W + 1 (docs/pruning.md).
  const std::size_t wy = 2 * std::size_t(std::ceil(hy) + 1) + 1, wx = 2 * std::size_t(std::ceil(hx) + 1) + 1;
  plan.rows = friendly_size(2 * wy + 1);
  plan.cols = friendly_size(2 * wx + 1);
  plan.row_lo = -int(wy / 2);
  plan.col_lo = -int(wx / 2);
  plan.box_rows = wy;
  plan.box_cols = wx;
  if (plan.cols % std::size_t(vec_) != 0) plan.cols = N;  // the residual kernel's width must divide the columns
  // An axis the small grid would not shrink keeps the full length and no shift, so every bin maps to itself.
  if (plan.rows >= M) {
    plan.rows = M;
    plan.row_lo = -int(M / 2);
    plan.box_rows = M;
    for (std::size_t c = 0; c < C * L; ++c) plan.centre[2 * c] = 0;
  }
  if (plan.cols >= N) {
    plan.cols = N;
    plan.col_lo = -int(N / 2);
    plan.box_cols = N;
    for (std::size_t c = 0; c < C * L; ++c) plan.centre[2 * c + 1] = 0;
  }
  // The target's low-pass costs its row FFTs over the full grid and a read of the whole target for its energy, so
  // a pruned pupil pays off only below a share of the pixels (prune_max_fraction_, below the break-even
  // bench_pruning measured).
  plan.pruned = pruning() && double(plan.rows * plan.cols) <= prune_max_fraction_ * double(M * N);
  return plan;
}

void CoherentModel::residual(std::size_t rows, std::size_t cols, std::size_t mrows, std::size_t mcols, double coef,
                             const bc::buffer& scale, const bc::buffer& target, const bc::buffer& v) {
  const kernel_args::FieldGrid g{int(rows), int(cols), int(mrows), int(mcols), int(optics_.channels())};
  kernel_args::residual_adjoint(k_residual_, precision_, g, int(stride_), coef, scale, target, v, partials_);
  launch_2d(device_.queue(), k_residual_, stride_, mrows * optics_.channels());
}

void CoherentModel::residual_image(std::size_t rows, std::size_t cols, double coef, const bc::buffer& target,
                                   bc::buffer& image) {
  set_args(k_residual_image_, precision_, int(rows), int(cols), int(optics_.channels()), int(stride_), RealArg{coef},
           scale_, target, image, partials_);
  launch_2d(device_.queue(), k_residual_image_, stride_, rows * optics_.channels());
}

void CoherentModel::weight_field(std::size_t rows, std::size_t cols, std::size_t mrows, std::size_t mcols,
                                 double weight, const bc::buffer& g, bc::buffer& v) {
  set_args(k_weight_field_, precision_, int(rows), int(cols), int(mrows), int(mcols), int(optics_.channels()),
           RealArg{weight}, g, v);
  launch_2d(device_.queue(), k_weight_field_, mcols / vec_, mrows * optics_.channels());
}

void CoherentModel::accumulate_adjoint(std::size_t mode, const Pupil& p, bool add) {
  accumulate_adjoint(mode, p, add, work_[mode]);
}

void CoherentModel::accumulate_adjoint(std::size_t mode, const Pupil& p, bool add, const bc::buffer& from) {
  kernel_args::accumulate_adjoint(k_accumulate_, from, adjoint_[mode], add, optics_, lambda_.at(modes_[mode].line), p,
                                  precision_);
  launch_2d(device_.queue(), k_accumulate_, optics_.grid_cols() / vec_, optics_.grid_rows() * optics_.channels());
}

// The partials are small (C·rows·64 pairs); summing them in double on the host keeps L and ∂L/∂s exact to double
// rounding whatever the image size.
void CoherentModel::sum_partials(std::size_t mrows, std::vector<double>& host, std::vector<double>& rr,
                                 std::vector<double>& ri) {
  const std::size_t C = optics_.channels(), np = C * mrows * stride_ * 2, rs = real_size(precision_);
  if (precision_ == Precision::f64) {
    device_.queue().enqueue_read_buffer(partials_, 0, np * rs, host.data());
  } else {
    std::vector<float> f(np);
    device_.queue().enqueue_read_buffer(partials_, 0, np * rs, f.data());
    std::copy(f.begin(), f.end(), host.begin());
  }
  rr.assign(C, 0.0);
  ri.assign(C, 0.0);
  for (std::size_t c = 0; c < C; ++c) {
    const double* p = host.data() + c * mrows * stride_ * 2;
    for (std::size_t i = 0; i < mrows * stride_; ++i) rr[c] += p[2 * i], ri[c] += p[2 * i + 1];
  }
}

double CoherentModel::target_energy(const bc::buffer& target, std::size_t rows, std::size_t cols,
                                    std::vector<double>& host_rows) {
  const std::size_t n = optics_.channels() * rows, rs = real_size(precision_);
  k_energy_.set_arg(0, int(n));
  k_energy_.set_arg(1, int(cols));
  k_energy_.set_arg(2, target);
  k_energy_.set_arg(3, energy_);
  launch_1d(device_.queue(), k_energy_, n);
  double e = 0;
  if (precision_ == Precision::f64) {
    host_rows.resize(n);
    device_.queue().enqueue_read_buffer(energy_, 0, n * rs, host_rows.data());
    for (double x : host_rows) e += x;
  } else {
    std::vector<float> f(n);
    device_.queue().enqueue_read_buffer(energy_, 0, n * rs, f.data());
    for (float x : f) e += x;
  }
  return e;
}

namespace {
// Buffers of the pruned path grow to the largest small grid seen, so a run that never prunes allocates none.
void reserve(bc::buffer& b, const bc::context& ctx, std::size_t bytes) {
  if (b.get() == nullptr || b.size() < bytes) b = bc::buffer(ctx, bytes);
}
}  // namespace

std::size_t CoherentModel::device_bytes() const {
  std::size_t n = 0;
  for (const bc::buffer* b : {&target_, &scale_, &partials_, &image_, &small_t_, &small_treal_, &small_image_,
                              &rowspec_, &colspec_, &energy_})
    if (b->get() != nullptr) n += b->size();
  for (const auto* list : {&lambda_, &alpha_, &spectrum_, &work_, &adjoint_, &small_, &centre_})
    for (const bc::buffer& b : *list)
      if (b.get() != nullptr) n += b.size();
  return n;
}

void CoherentModel::stage(const char* name) {
  // With a stage hook set (bench_pruning's stage table), each stage is waited for and reported by name.
  if (!stage_hook_) return;
  device_.queue().finish();
  stage_hook_(name);
}

void CoherentModel::reserve_pruned(const PrunePlan& plan) {
  auto& ctx = device_.context();
  const std::size_t C = optics_.channels(), M = optics_.grid_rows(), N = optics_.grid_cols(), L = lines();
  const std::size_t ms = plan.rows, ns = plan.cols, rs = real_size(precision_), nm = modes_.size();
  const bool half = N % 2 == 0;
  if (!k_crop_.get()) {
    Programs& pr = device_.programs();
    // The spectrum.cl program the full path already built (same defines): no further build.
    const std::string& v = spectrum_defines_;
    k_crop_ = pr.kernel("spectrum.cl", "crop_pupil", precision_, v);
    k_accbox_ = pr.kernel("spectrum.cl", "accumulate_box", precision_, v);
    k_bandcols_ = pr.kernel("spectrum.cl", "band_columns", precision_, v);
    k_bandrows_ = pr.kernel("spectrum.cl", "band_rows", precision_, v);
    if (!half) k_r2c_ = pr.kernel("blas.cl", "real_to_complex", precision_);
    k_re_ = pr.kernel("blas.cl", "complex_real_part", precision_);
    k_energy_ = pr.kernel("metrics.cl", "row_sum_squares", precision_);
    rowspec_ = bc::buffer(ctx, C * M * N * (half ? 1 : 2) * rs);
    energy_ = bc::buffer(ctx, C * M * rs);
    for (std::size_t m = 0; m < L; ++m) centre_.emplace_back(ctx, 2 * C * sizeof(cl_int));
    small_.resize(nm);
  }
  for (bc::buffer& b : small_) reserve(b, ctx, C * ms * ns * 2 * rs);
  reserve(small_t_, ctx, C * ms * ns * 2 * rs);
  reserve(small_treal_, ctx, C * ms * ns * rs);
  if (!single_mode()) reserve(small_image_, ctx, C * ms * ns * rs);
  reserve(colspec_, ctx, C * ns * M * 2 * rs);
  for (std::size_t m = 0; m < L; ++m) {
    std::vector<cl_int> centre(plan.centre.begin() + 2 * C * m, plan.centre.begin() + 2 * C * (m + 1));
    device_.queue().enqueue_write_buffer(centre_[m], 0, centre.size() * sizeof(cl_int), centre.data());
  }
}

void CoherentModel::set_band_args(bc::kernel& k, unsigned i, const Pupil& p, const PrunePlan& plan, double gain,
                                  std::size_t mode) {
  const std::size_t line = modes_[mode].line;
  k.set_arg(i++, int(plan.rows));
  k.set_arg(i++, int(plan.cols));
  k.set_arg(i++, centre_[line]);
  set_real_arg(k, i++, gain, precision_);
  k.set_arg(i++, plan.row_lo);
  k.set_arg(i++, int(plan.box_rows));
  k.set_arg(i++, plan.col_lo);
  k.set_arg(i++, int(plan.box_cols));
  set_pupil_args(k, i, p, line);
}

double CoherentModel::band_limited_target(const PrunePlan& plan, FftPlan& small_fft,
                                          std::vector<double>& host_partials) {
  auto& q = device_.queue();
  const std::size_t C = optics_.channels(), M = optics_.grid_rows(), N = optics_.grid_cols();
  const std::size_t ms = plan.rows, ns = plan.cols;
  // A real row of even length is transformed as N/2 complex values (half the work, no complex copy of the target).
  const bool half = N % 2 == 0;
  // Plans are cached by the planner: after the first pupil of a size these are lookups. The band's columns come
  // in one size per pupil size: transient (no measuring on first use). The row pass has one shape per model and
  // is worth measuring.
  auto& planner = device_.fft();
  auto row_fft = planner.plan({1, half ? N / 2 : N, C * M}, precision_, fft_->backend());
  auto col_fft = planner.plan({1, M, C * ns}, precision_, fft_->backend(), FftPlanning::transient);
  // Row FFTs (the target itself read as complex pairs when half), the band's ns columns, their column FFTs, the
  // band's ms rows. Exact: the separable 2-D DFT restricted to the band's bins.
  if (half) {
    row_fft->execute(q, FftDirection::forward, target_, rowspec_);
  } else {
    k_r2c_.set_arg(0, int(C * M * N));
    k_r2c_.set_arg(1, target_);
    k_r2c_.set_arg(2, rowspec_);
    launch_1d(q, k_r2c_, C * M * N);
    row_fft->forward(q, rowspec_);
  }
  stage("target row FFTs");
  k_bandcols_.set_arg(0, rowspec_);
  k_bandcols_.set_arg(1, colspec_);
  k_bandcols_.set_arg(2, int(ns));
  k_bandcols_.set_arg(3, int(M));
  k_bandcols_.set_arg(4, int(N));
  k_bandcols_.set_arg(5, int(C));
  k_bandcols_.set_arg(6, int(half));
  launch_2d(q, k_bandcols_, ns / 2 + 1, (M + band_run_ - 1) / band_run_ * C);  // column pair ±m × runs of rows
  stage("band_columns");
  col_fft->forward(q, colspec_);
  stage("target column FFTs");
  const double to_small = double(ms * ns) / double(M * N);
  k_bandrows_.set_arg(0, colspec_);
  k_bandrows_.set_arg(1, small_t_);
  k_bandrows_.set_arg(2, int(ms));
  k_bandrows_.set_arg(3, int(ns));
  set_real_arg(k_bandrows_, 4, to_small, precision_);
  k_bandrows_.set_arg(5, int(M));
  k_bandrows_.set_arg(6, int(C));
  launch_2d(q, k_bandrows_, ms, (ns + band_run_ - 1) / band_run_ * C);  // small row × runs of columns
  stage("band_rows");
  small_fft.inverse(q, small_t_);
  stage("small inverse FFT, target");
  k_re_.set_arg(0, int(C * ms * ns));
  k_re_.set_arg(1, small_t_);
  k_re_.set_arg(2, small_treal_);
  launch_1d(q, k_re_, C * ms * ns);
  stage("real part");
  // The loss stays the full-grid loss: add the target's energy outside the band, Σ_x T² − (M·N/(ms·ns))·Σ T_lp².
  const double to_full = 1.0 / to_small;
  const double energy_out =
      target_energy(target_, M, N, host_partials) - to_full * target_energy(small_treal_, ms, ns, host_partials);
  stage("target energies");
  return energy_out;
}

void CoherentModel::evaluate_pruned(const Pupil& p, const PrunePlan& plan, double coef, double norm,
                                    std::vector<double>& host_partials, double& loss_j,
                                    std::vector<double>& grad_scale) {
  auto& q = device_.queue();
  stage("target");  // the TargetFn's work and whatever else was queued before this pupil
  const std::size_t C = optics_.channels(), M = optics_.grid_rows(), N = optics_.grid_cols();
  const std::size_t ms = plan.rows, ns = plan.cols, rs = real_size(precision_), nm = modes_.size();
  reserve_pruned(plan);
  const double to_small = double(ms * ns) / double(M * N), to_full = 1.0 / to_small;
  // The small grid comes in one size per pupil size: transient (no measuring on first use).
  auto small_fft = device_.fft().plan({ms, ns, C}, precision_, fft_->backend(), FftPlanning::transient);
  // Each mode's field, sampled on the small grid (frequency-shifted to the pupil's centre bin for its line).
  const std::size_t box_items = (plan.box_cols + vec_ - 1) / vec_;
  for (std::size_t i = 0; i < nm; ++i) {
    k_crop_.set_arg(0, spectrum_[i]);
    k_crop_.set_arg(1, small_[i]);
    const int zero = 0;
    q.enqueue_fill_buffer(small_[i], &zero, 1, 0, C * ms * ns * 2 * rs);
    set_band_args(k_crop_, 2, p, plan, to_small, i);
    launch_2d(q, k_crop_, box_items, plan.box_rows * C);
    stage("crop_pupil");
    small_fft->inverse(q, small_[i]);
    stage("small inverse FFT, field");
  }
  // The target low-passed to the small grid's band.
  const double energy_out = band_limited_target(plan, *small_fft, host_partials);
  // Residual and adjoint source on the small grid; sums scale back to the full grid by M·N/(ms·ns).
  if (single_mode()) {
    residual(ms, ns, ms, ns, coef, scale_, small_treal_, small_[0]);
  } else {
    for (std::size_t i = 0; i < nm; ++i)
      accumulate_intensity(ms, ns, ms, ns, modes_[i].weight, i == 0, small_[i], small_image_);
    if (reduce_) reduce_(small_image_, C * ms * ns);
    residual_image(ms, ns, coef, small_treal_, small_image_);
    for (std::size_t i = 0; i < nm; ++i) weight_field(ms, ns, ms, ns, modes_[i].weight, small_image_, small_[i]);
  }
  stage("residual_adjoint");
  for (std::size_t i = 0; i < nm; ++i) {
    small_fft->forward(q, small_[i]);
    stage("small FFT, adjoint");
    k_accbox_.set_arg(0, small_[i]);
    k_accbox_.set_arg(1, adjoint_[i]);
    set_band_args(k_accbox_, 2, p, plan, to_full, i);
    launch_2d(q, k_accbox_, box_items, plan.box_rows * C);
    stage("accumulate_box");
  }
  small_fft_count_ += (2 * nm + 3) * C;  // per mode two on the small grid; the target's row, column and small passes
  std::vector<double> rr, ri;
  sum_partials(ms, host_partials, rr, ri);
  loss_j = energy_out * norm;
  for (std::size_t c = 0; c < C; ++c) {
    loss_j += rr[c] * norm * to_full;
    grad_scale[c] += 2.0 * ri[c] * norm * to_full;
  }
}

LossResult CoherentModel::loss_and_gradient(const bc::buffer& phase, const std::vector<double>& scale,
                                            const std::vector<Pupil>& pupils, const std::vector<bc::buffer>& targets,
                                            bc::buffer& grad_phase) {
  if (targets.size() != pupils.size())
    throw Error(
        "CoherentModel::loss_and_gradient(targets)",
        "expected one target per pupil (" + std::to_string(pupils.size()) + "), got " + std::to_string(targets.size()));
  for (std::size_t j = 0; j < targets.size(); ++j)
    check_image(targets[j], ("CoherentModel::loss_and_gradient(targets[" + std::to_string(j) + "])").c_str());
  return loss_and_gradient(
      phase, scale, pupils,
      [&](std::size_t j, const Pupil&, bc::buffer& t) {
        device_.queue().enqueue_copy_buffer(targets[j], t, 0, 0, image_size() * real_size(precision_));
      },
      grad_phase);
}

double CoherentModel::evaluate_full(const Pupil& p, double coef, double norm, bool add,
                                    std::vector<double>& host_partials, std::vector<double>& grad_scale) {
  auto& q = device_.queue();
  const std::size_t C = optics_.channels(), nm = modes_.size();
  const std::size_t mrows = optics_.grid_rows(), mcols = optics_.grid_cols();
  std::vector<double> rr, ri;
  if (single_mode()) {
    apply_pupil(0, p, work_[0]);
    fft_->inverse(q, work_[0]);
    residual(optics_.rows, optics_.cols, mrows, mcols, coef, scale_, target_, work_[0]);
    fft_->forward(q, work_[0]);
    accumulate_adjoint(0, p, add);
    fft_count_ += 2 * C;
    sum_partials(mrows, host_partials, rr, ri);
  } else {
    // Every mode's field through the pupil first: the residual is that of their weighted intensity sum.
    for (std::size_t i = 0; i < nm; ++i) {
      apply_pupil(i, p, work_[i]);
      fft_->inverse(q, work_[i]);
      accumulate_intensity(optics_.rows, optics_.cols, mrows, mcols, modes_[i].weight, i == 0, work_[i], image_);
    }
    if (reduce_) reduce_(image_, image_size());
    residual_image(optics_.rows, optics_.cols, coef, target_, image_);
    for (std::size_t i = 0; i < nm; ++i) {
      weight_field(optics_.rows, optics_.cols, mrows, mcols, modes_[i].weight, image_, work_[i]);
      fft_->forward(q, work_[i]);
      accumulate_adjoint(i, p, add);
    }
    fft_count_ += 2 * nm * C;
    sum_partials(optics_.rows, host_partials, rr, ri);
  }
  double lj = 0;
  for (std::size_t c = 0; c < C; ++c) {
    lj += rr[c] * norm;
    grad_scale[c] += 2.0 * ri[c] * norm;
  }
  return lj;
}

void CoherentModel::phase_gradient(const bc::buffer& phase, bc::buffer& grad_phase) {
  auto& q = device_.queue();
  const std::size_t C = optics_.channels(), nm = modes_.size();
  const std::size_t mrows = optics_.grid_rows(), mcols = optics_.grid_cols();
  if (single_mode()) {
    fft_->inverse(q, adjoint_[0]);
    fft_count_ += C;
    kernel_args::phase_gradient(k_grad_, kernel_args::field_grid(optics_), phase, adjoint_[0], grad_phase);
    launch_2d(q, k_grad_, optics_.cols / vec_, optics_.rows * C);
  } else {
    // Each mode's adjoint into its frame's slice; a frame's further lines add to it.
    for (std::size_t i = 0; i < nm; ++i) {
      fft_->inverse(q, adjoint_[i]);
      fft_count_ += C;
      set_args(k_grad_mode_, precision_, int(optics_.rows), int(optics_.cols), int(mrows), int(mcols), int(C),
               cl_ulong(modes_[i].frame * image_size()), alpha_[modes_[i].line], int(lines() > 1),
               int(modes_[i].line > 0), phase, adjoint_[i], grad_phase);
      launch_2d(q, k_grad_mode_, optics_.cols / vec_, optics_.rows * C);
    }
  }
}

LossResult CoherentModel::loss_and_gradient(const bc::buffer& phase, const std::vector<double>& scale,
                                            const std::vector<Pupil>& pupils, const TargetFn& targets,
                                            bc::buffer& grad_phase) {
  const std::size_t C = optics_.channels();
  // Everything is checked before the first kernel is enqueued.
  check_phase(phase, "CoherentModel::loss_and_gradient(phase)");
  check_phase(grad_phase, "CoherentModel::loss_and_gradient(grad_phase)");
  if (pupils.empty()) throw Error("CoherentModel::loss_and_gradient(pupils)", "expected at least one pupil");
  if (scale.size() != C)
    throw Error("CoherentModel::loss_and_gradient(scale)",
                "expected one scale per channel (" + std::to_string(C) + "), got " + std::to_string(scale.size()));
  for (std::size_t c = 0; c < C; ++c)
    if (!std::isfinite(scale[c]))
      throw Error("CoherentModel::loss_and_gradient(scale[" + std::to_string(c) + "])", "must be finite");
  for (std::size_t j = 0; j < pupils.size(); ++j) pupils[j].validate(optics_, "pupil " + std::to_string(j));

  auto& q = device_.queue();
  write_reals(q, scale_, scale, precision_);
  set_phase(phase);

  const std::size_t B = pupils.size(), N = optics_.rows * optics_.cols;
  const double coef = 4.0 / (double(B) * double(C) * double(N));
  const double norm = 1.0 / (double(B) * double(C) * double(N));
  LossResult out;
  out.grad_scale.assign(C, 0.0);
  std::vector<double> host_partials(C * optics_.grid_rows() * stride_ * 2);

  std::vector<PrunePlan> plans;
  bool any_pruned = false;
  for (const Pupil& p : pupils) {
    plans.push_back(pruning() ? prune_plan(p) : PrunePlan{});
    any_pruned = any_pruned || plans.back().pruned;
  }
  // Pruned pupils add into their boxes only, so the accumulator starts from zero instead of the first pupil.
  if (any_pruned) {
    const int zero = 0;
    for (bc::buffer& a : adjoint_) q.enqueue_fill_buffer(a, &zero, 1, 0, a.size());
  }
  for (std::size_t j = 0; j < B; ++j) {
    targets(j, pupils[j], target_);
    if (plans[j].pruned) {
      double lj = 0;
      evaluate_pruned(pupils[j], plans[j], coef, norm, host_partials, lj, out.grad_scale);
      out.pupil_loss.push_back(lj);
      out.loss += lj;
      ++out.pruned_pupils;
      continue;
    }
    const double lj = evaluate_full(pupils[j], coef, norm, j > 0 || any_pruned, host_partials, out.grad_scale);
    out.pupil_loss.push_back(lj);
    out.loss += lj;
  }

  phase_gradient(phase, grad_phase);
  if (!std::isfinite(out.loss))
    throw Error("CoherentModel::loss_and_gradient",
                "the loss is not finite (NaN or Inf in the phase, targets or scale)");
  return out;
}

void CoherentModel::view_vjp(const bc::buffer& phase, const std::vector<Pupil>& pupils,
                             const std::vector<bc::buffer>& grad_images, bc::buffer& grad_phase) {
  check_vjp_inputs("CoherentModel::view_vjp", phase, pupils, grad_images, grad_phase);
  set_phase(phase);
  auto& q = device_.queue();
  const std::size_t C = optics_.channels(), mrows = optics_.grid_rows(), mcols = optics_.grid_cols();
  // I = Σ_i w_i |v_i|², dI = Σ_i 2 w_i Re(conj(v_i) dv_i): the adjoint source of mode i is 2·w_i·(∂L/∂I)·v_i, what
  // the L2 path's residual kernels produce with ∂L/∂I in place of coef·s·r/2.
  for (std::size_t j = 0; j < pupils.size(); ++j)
    for (std::size_t i = 0; i < modes_.size(); ++i) {
      apply_pupil(i, pupils[j], work_[i]);
      fft_->inverse(q, work_[i]);
      weight_field(optics_.rows, optics_.cols, mrows, mcols, 2.0 * modes_[i].weight, grad_images[j], work_[i]);
      fft_->forward(q, work_[i]);
      accumulate_adjoint(i, pupils[j], j > 0);
      fft_count_ += 2 * C;
    }
  phase_gradient(phase, grad_phase);
}

}  // namespace holocl

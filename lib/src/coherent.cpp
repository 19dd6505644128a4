#include "holocl/coherent.hpp"

#include <cmath>
#include <sstream>

#include "holocl/error.hpp"
#include "holocl/launch.hpp"
#include "holocl/programs.hpp"
#include "holocl/tuning.hpp"

namespace bc = boost::compute;

namespace holocl {

CoherentModel::CoherentModel(Device& device, const Optics& optics, Precision precision, FftBackend fft)
    : device_(device), optics_(optics), precision_(precision) {
  optics_.validate();
  device_.require(precision_, "CoherentModel");
  const std::size_t C = optics_.channels(), M = optics_.grid_rows() * optics_.grid_cols();
  const std::size_t rs = real_size(precision_);
  // One batched plan transforms every channel at once: same FFT count per channel, fewer launches.
  fft_ = device_.fft().plan({optics_.grid_rows(), optics_.grid_cols(), C}, precision_, fft);
  auto& ctx = device_.context();
  spectrum_ = bc::buffer(ctx, C * M * 2 * rs);
  work_ = bc::buffer(ctx, C * M * 2 * rs);
  adjoint_ = bc::buffer(ctx, C * M * 2 * rs);
  target_ = bc::buffer(ctx, image_size() * rs);
  scale_ = bc::buffer(ctx, C * rs);
  partials_ = bc::buffer(ctx, C * optics_.grid_rows() * stride_ * 2 * rs);
  lambda_ = bc::buffer(ctx, C * rs);
  std::vector<double> lam(C);
  for (std::size_t c = 0; c < C; ++c) lam[c] = optics_.wavelength_mm(c);
  if (precision_ == Precision::f64) {
    device_.queue().enqueue_write_buffer(lambda_, 0, C * rs, lam.data());
  } else {
    std::vector<float> f(lam.begin(), lam.end());
    device_.queue().enqueue_write_buffer(lambda_, 0, C * rs, f.data());
  }
  Programs& p = device_.programs();
  vec_ = vector_width_for(kernel_params(device_.info()).vec, optics_.cols);
  const std::string v = vec_define(vec_);
  k_field_ = p.kernel("field.cl", "phase_to_field", precision_, v);
  k_grad_ = p.kernel("field.cl", "phase_gradient", precision_, v);
  k_apply_ = p.kernel("spectrum.cl", "apply_pupil", precision_, v);
  k_accumulate_ = p.kernel("spectrum.cl", "accumulate_adjoint", precision_, v);
  k_gain_ = p.kernel("spectrum.cl", "pupil_gain", precision_, v);
  k_intensity_ = p.kernel("intensity.cl", "intensity", precision_);
  k_residual_ = p.kernel("intensity.cl", "residual_adjoint", precision_, v);
}

bc::buffer CoherentModel::make_image() const {
  return bc::buffer(device_.context(), image_size() * real_size(precision_));
}

void CoherentModel::check_image(const bc::buffer& b, const char* what) const {
  const std::size_t need = image_size() * real_size(precision_);
  if (b.get() == nullptr || b.size() < need)
    throw Error(what, "expected a buffer of " + std::to_string(optics_.channels()) + "×" + std::to_string(optics_.rows) +
                          "×" + std::to_string(optics_.cols) + " " + to_string(precision_) + " values (" +
                          std::to_string(need) + " bytes), got " + std::to_string(b.get() ? b.size() : 0) + " bytes");
}

void CoherentModel::set_pupil_args(bc::kernel& k, unsigned i, const Pupil& p) {
  k.set_arg(i++, int(optics_.grid_rows()));
  k.set_arg(i++, int(optics_.grid_cols()));
  k.set_arg(i++, int(optics_.channels()));
  k.set_arg(i++, lambda_);
  set_real_arg(k, i++, optics_.pitch_mm(), precision_);
  set_real_arg(k, i++, optics_.f1_mm, precision_);
  set_real_arg(k, i++, p.x, precision_);
  set_real_arg(k, i++, p.y, precision_);
  set_real_arg(k, i++, p.z, precision_);
  set_real_arg(k, i++, p.d, precision_);
  set_real_arg(k, i++, p.soft_mm, precision_);
  set_real_arg(k, i++, p.filter_radius_mm, precision_);
  k.set_arg(i++, int(p.kind == PupilKind::hann ? 1 : 0));
}

void CoherentModel::set_phase(const bc::buffer& phase) {
  check_image(phase, "CoherentModel::set_phase(phase)");
  const int C = int(optics_.channels());
  k_field_.set_arg(0, int(optics_.rows));
  k_field_.set_arg(1, int(optics_.cols));
  k_field_.set_arg(2, int(optics_.grid_rows()));
  k_field_.set_arg(3, int(optics_.grid_cols()));
  k_field_.set_arg(4, C);
  k_field_.set_arg(5, phase);
  k_field_.set_arg(6, spectrum_);
  launch_2d(device_.queue(), k_field_, optics_.grid_cols() / vec_, optics_.grid_rows() * C);
  fft_->forward(device_.queue(), spectrum_);
  fft_count_ += C;
  have_phase_ = true;
}

void CoherentModel::view(const Pupil& pupil, bc::buffer& intensity) {
  pupil.validate(optics_);
  check_image(intensity, "CoherentModel::view(intensity)");
  if (!have_phase_) throw Error("CoherentModel::view", "no phase: call set_phase first");
  const int C = int(optics_.channels());
  k_apply_.set_arg(0, spectrum_);
  k_apply_.set_arg(1, work_);
  set_pupil_args(k_apply_, 2, pupil);
  launch_2d(device_.queue(), k_apply_, optics_.grid_cols() / vec_, optics_.grid_rows() * C);
  fft_->inverse(device_.queue(), work_);
  fft_count_ += C;
  k_intensity_.set_arg(0, int(optics_.rows));
  k_intensity_.set_arg(1, int(optics_.cols));
  k_intensity_.set_arg(2, int(optics_.grid_rows()));
  k_intensity_.set_arg(3, int(optics_.grid_cols()));
  k_intensity_.set_arg(4, C);
  k_intensity_.set_arg(5, work_);
  k_intensity_.set_arg(6, intensity);
  launch_2d(device_.queue(), k_intensity_, optics_.cols, optics_.rows * C);
}

void CoherentModel::pupil_gain(const Pupil& pupil, bc::buffer& out) {
  const std::size_t need = optics_.channels() * optics_.grid_rows() * optics_.grid_cols() * 2 * real_size(precision_);
  if (out.size() < need) throw Error("CoherentModel::pupil_gain(out)", "buffer smaller than the computational grid");
  k_gain_.set_arg(0, out);
  set_pupil_args(k_gain_, 1, pupil);
  launch_2d(device_.queue(), k_gain_, optics_.grid_cols() / vec_, optics_.grid_rows() * optics_.channels());
}

LossResult CoherentModel::loss_and_gradient(const bc::buffer& phase, const std::vector<double>& scale,
                                            const std::vector<Pupil>& pupils, const std::vector<bc::buffer>& targets,
                                            bc::buffer& grad_phase) {
  if (targets.size() != pupils.size())
    throw Error("CoherentModel::loss_and_gradient(targets)", "expected one target per pupil (" +
                                                                 std::to_string(pupils.size()) + "), got " +
                                                                 std::to_string(targets.size()));
  for (std::size_t j = 0; j < targets.size(); ++j)
    check_image(targets[j], ("CoherentModel::loss_and_gradient(targets[" + std::to_string(j) + "])").c_str());
  return loss_and_gradient(
      phase, scale, pupils,
      [&](std::size_t j, const Pupil&, bc::buffer& t) {
        device_.queue().enqueue_copy_buffer(targets[j], t, 0, 0, image_size() * real_size(precision_));
      },
      grad_phase);
}

LossResult CoherentModel::loss_and_gradient(const bc::buffer& phase, const std::vector<double>& scale,
                                            const std::vector<Pupil>& pupils, const TargetFn& targets,
                                            bc::buffer& grad_phase) {
  const std::size_t C = optics_.channels();
  // Everything is checked before the first kernel is enqueued.
  check_image(phase, "CoherentModel::loss_and_gradient(phase)");
  check_image(grad_phase, "CoherentModel::loss_and_gradient(grad_phase)");
  if (pupils.empty()) throw Error("CoherentModel::loss_and_gradient(pupils)", "expected at least one pupil");
  if (scale.size() != C)
    throw Error("CoherentModel::loss_and_gradient(scale)",
                "expected one scale per channel (" + std::to_string(C) + "), got " + std::to_string(scale.size()));
  for (std::size_t c = 0; c < C; ++c)
    if (!std::isfinite(scale[c]))
      throw Error("CoherentModel::loss_and_gradient(scale[" + std::to_string(c) + "])", "must be finite");
  for (std::size_t j = 0; j < pupils.size(); ++j) pupils[j].validate(optics_, "pupil " + std::to_string(j));

  auto& q = device_.queue();
  const std::size_t rs = real_size(precision_);
  if (precision_ == Precision::f64) {
    q.enqueue_write_buffer(scale_, 0, C * rs, scale.data());
  } else {
    std::vector<float> f(scale.begin(), scale.end());
    q.enqueue_write_buffer(scale_, 0, C * rs, f.data());
  }
  set_phase(phase);

  const std::size_t B = pupils.size(), N = optics_.rows * optics_.cols;
  const double coef = 4.0 / (double(B) * double(C) * double(N));
  const double norm = 1.0 / (double(B) * double(C) * double(N));
  const std::size_t mrows = optics_.grid_rows(), mcols = optics_.grid_cols();
  LossResult out;
  out.grad_scale.assign(C, 0.0);
  std::vector<double> host_partials(C * mrows * stride_ * 2);
  std::vector<float> host_partials_f(precision_ == Precision::f32 ? host_partials.size() : 0);

  for (std::size_t j = 0; j < B; ++j) {
    targets(j, pupils[j], target_);
    k_apply_.set_arg(0, spectrum_);
    k_apply_.set_arg(1, work_);
    set_pupil_args(k_apply_, 2, pupils[j]);
    launch_2d(q, k_apply_, mcols / vec_, mrows * C);
    fft_->inverse(q, work_);

    k_residual_.set_arg(0, int(optics_.rows));
    k_residual_.set_arg(1, int(optics_.cols));
    k_residual_.set_arg(2, int(mrows));
    k_residual_.set_arg(3, int(mcols));
    k_residual_.set_arg(4, int(C));
    k_residual_.set_arg(5, int(stride_));
    set_real_arg(k_residual_, 6, coef, precision_);
    k_residual_.set_arg(7, scale_);
    k_residual_.set_arg(8, target_);
    k_residual_.set_arg(9, work_);
    k_residual_.set_arg(10, partials_);
    launch_2d(q, k_residual_, stride_, mrows * C);

    fft_->forward(q, work_);
    k_accumulate_.set_arg(0, work_);
    k_accumulate_.set_arg(1, adjoint_);
    k_accumulate_.set_arg(2, int(j > 0));
    set_pupil_args(k_accumulate_, 3, pupils[j]);
    launch_2d(q, k_accumulate_, mcols / vec_, mrows * C);
    fft_count_ += 2 * C;

    // The partials are small (C·rows·64 pairs); summing them in double on the host keeps L and ∂L/∂s exact to
    // double rounding whatever the image size.
    if (precision_ == Precision::f64) {
      q.enqueue_read_buffer(partials_, 0, host_partials.size() * rs, host_partials.data());
    } else {
      q.enqueue_read_buffer(partials_, 0, host_partials_f.size() * rs, host_partials_f.data());
      std::copy(host_partials_f.begin(), host_partials_f.end(), host_partials.begin());
    }
    double lj = 0;
    for (std::size_t c = 0; c < C; ++c) {
      double rr = 0, ri = 0;
      const double* p = host_partials.data() + c * mrows * stride_ * 2;
      for (std::size_t i = 0; i < mrows * stride_; ++i) rr += p[2 * i], ri += p[2 * i + 1];
      lj += rr * norm;
      out.grad_scale[c] += 2.0 * ri * norm;
    }
    out.pupil_loss.push_back(lj);
    out.loss += lj;
  }

  fft_->inverse(q, adjoint_);
  fft_count_ += C;
  k_grad_.set_arg(0, int(optics_.rows));
  k_grad_.set_arg(1, int(optics_.cols));
  k_grad_.set_arg(2, int(mrows));
  k_grad_.set_arg(3, int(mcols));
  k_grad_.set_arg(4, int(C));
  k_grad_.set_arg(5, phase);
  k_grad_.set_arg(6, adjoint_);
  k_grad_.set_arg(7, grad_phase);
  launch_2d(q, k_grad_, optics_.cols / vec_, optics_.rows * C);
  if (!std::isfinite(out.loss))
    throw Error("CoherentModel::loss_and_gradient", "the loss is not finite (NaN or Inf in the phase, targets or scale)");
  return out;
}

}  // namespace holocl

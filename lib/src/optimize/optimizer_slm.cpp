// The optimizer's half of the SLM model (holocl/slm.hpp): one loss and gradient through it, and the phase the
// display shows.
#include <cmath>

#include "holocl/optimizer.hpp"
#include "holocl/error.hpp"
#include "holocl/detail/launch.hpp"

namespace bc = boost::compute;

namespace holocl {

namespace {
void ensure(bc::buffer& b, const CoherentModel& m) {
  if (!b.get()) b = m.make_phase();
}
}  // namespace

const char* to_string(ScaleFit f) { return f == ScaleFit::pupil ? "pupil" : "learned"; }

ScaleFit parse_scale_fit(const std::string& t, const std::string& what) {
  if (t == "learned") return ScaleFit::learned;
  if (t == "pupil") return ScaleFit::pupil;
  throw Error(what, "expected learned or pupil, got '" + t + "'");
}

LossResult Optimizer::slm_loss_and_gradient(const std::vector<Pupil>& pupils, const TargetFn& targets) {
  const bool model = !slm_.identity(settings_.quantize);
  if (model) {
    ensure(shown_, model_);
    ensure(grad_shown_, model_);
    slm_.forward(phase_, shown_, settings_.quantize, iteration_, settings_.iterations, settings_.seed);
  }
  const bc::buffer& shown = model ? shown_ : phase_;
  bc::buffer& grad = model ? grad_shown_ : grad_;
  LossResult r = image_path() ? image_loss(shown, pupils, targets, grad)
                              : model_.loss_and_gradient(shown, scale_, pupils, targets, grad);
  if (model) slm_.adjoint(grad_shown_, grad_);
  return r;
}

// L = (1/B)·Σ_j mean_{c,x} (s_jc·GI_j − GT_j)², G the loss blur (the identity without one), s_jc the learned
// scale or, with ScaleFit::pupil, the least-squares one ΣGI_j·GT_j / Σ(GI_j)² over channel c. A least-squares s_jc
// minimizes L, so ∂L/∂s_jc = 0 and ∂L/∂I_j is the fixed-scale one at s = s_jc: Gᵀ[2·s_jc·(s_jc·GI_j − GT_j)]/(B·n),
// which view_vjp takes back to the phase. grad_scale is that of the learned-scale loss at scale_, which keeps
// training scale_ either way.
LossResult Optimizer::image_loss(const bc::buffer& shown, const std::vector<Pupil>& pupils, const TargetFn& targets,
                                 bc::buffer& grad) {
  const std::size_t B = pupils.size(), n = model_.image_size(), C = optics_.channels(), N = n / C;
  const Precision prec = settings_.precision;
  const bool pupil_fit = settings_.scale_fit == ScaleFit::pupil;
  auto& q = device_.queue();
  while (fit_images_.size() < B) fit_images_.push_back(model_.make_image());
  if (!fit_target_.get()) fit_target_ = model_.make_image();
  if (loss_blur_ && !blur_image_.get()) {
    blur_image_ = model_.make_image();
    blur_target_ = model_.make_image();
  }
  model_.set_phase(shown);
  LossResult r;
  r.grad_scale.assign(C, 0.0);
  const double norm = 1.0 / (double(B) * double(n));
  for (std::size_t j = 0; j < B; ++j) {
    model_.view(pupils[j], fit_images_[j]);
    targets(j, pupils[j], fit_target_);
    if (loss_blur_) {
      loss_blur_->forward(fit_images_[j], blur_image_);
      loss_blur_->forward(fit_target_, blur_target_);
    }
    const bc::buffer& im = loss_blur_ ? blur_image_ : fit_images_[j];
    const std::vector<double> I = read_reals(q, im, n, prec),
                              T = read_reals(q, loss_blur_ ? blur_target_ : fit_target_, n, prec);
    std::vector<double> g(n);
    double lj = 0;
    for (std::size_t c = 0; c < C; ++c) {
      double ii = 0, it = 0;
      for (std::size_t i = c * N; i < (c + 1) * N; ++i) ii += I[i] * I[i], it += I[i] * T[i];
      const double s = !pupil_fit ? scale_[c] : ii > 0 ? it / ii : 0.0;
      for (std::size_t i = c * N; i < (c + 1) * N; ++i) {
        const double e = s * I[i] - T[i];
        lj += e * e * norm;
        g[i] = 2 * s * e * norm;
      }
      r.grad_scale[c] += 2 * (scale_[c] * ii - it) * norm;
    }
    r.pupil_loss.push_back(lj);
    r.loss += lj;
    if (loss_blur_) {
      write_reals(q, blur_image_, g, prec);
      loss_blur_->adjoint(blur_image_, fit_images_[j]);
    } else {
      write_reals(q, fit_images_[j], g, prec);
    }
  }
  const std::vector<bc::buffer> grads(fit_images_.begin(), fit_images_.begin() + std::ptrdiff_t(B));
  model_.view_vjp(shown, pupils, grads, grad);
  return r;
}

const bc::buffer& Optimizer::shown_phase() {
  ensure(shown_, model_);
  slm_.display(phase_, shown_, settings_.quantize);
  return shown_;
}

std::vector<float> Optimizer::driven_phase() const {
  if (settings_.quantize != Quantize::reflect) return SlmCoder(optics_).driven(phase());
  // reflect: the codes of tri(φ), from the unwrapped variable (phase() has lost φ mod 4π).
  return SlmCoder(optics_).driven(SlmModel::drive_input(all_frames_raw(), Quantize::reflect));
}

void Optimizer::set_phase(const std::vector<float>& radians) {
  const std::size_t n = settings_.frames * model_.image_size();
  if (radians.size() != n)
    throw Error("Optimizer::set_phase", "expected " + std::to_string(n) + " values (" +
                                            std::to_string(settings_.frames) + " frame(s) of the optics), got " +
                                            std::to_string(radians.size()));
  const auto mine = radians.begin() + std::ptrdiff_t(frame_lo_ * model_.image_size());  // this rank's frames
  write_reals(device_.queue(), phase_, std::vector<double>(mine, mine + std::ptrdiff_t(model_.phase_size())),
              settings_.precision);
}

std::vector<float> Optimizer::continuous_phase() const {
  if (settings_.quantize != Quantize::reflect) return phase();
  return SlmModel::drive_input(all_frames_raw(), Quantize::reflect);
}

}  // namespace holocl

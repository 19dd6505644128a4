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

LossResult Optimizer::slm_loss_and_gradient(const std::vector<Pupil>& pupils, const TargetFn& targets) {
  ensure(shown_, model_);
  ensure(grad_shown_, model_);
  slm_.forward(phase_, shown_, settings_.quantize, iteration_, settings_.iterations, settings_.seed);
  LossResult r = model_.loss_and_gradient(shown_, scale_, pupils, targets, grad_shown_);
  slm_.adjoint(grad_shown_, grad_);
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

// The optimizer's half of the SLM model (holocl/slm.hpp): one loss and gradient through it, and the phase the
// display shows.
#include <cmath>

#include "holocl/optimizer.hpp"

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
  slm_.display(phase_, shown_);
  return shown_;
}

std::vector<float> Optimizer::driven_phase() const { return SlmCoder(optics_).driven(phase()); }

}  // namespace holocl

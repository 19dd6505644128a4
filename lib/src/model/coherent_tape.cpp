// CoherentModel's batched views and the vector-Jacobian product that reuses their fields (ViewTape): the forward
// keeps v_jkm, so the backward is the adjoint half alone (docs/physics.md §4).
#include <string>

#include "holocl/coherent.hpp"
#include "holocl/error.hpp"
#include "holocl/detail/programs.hpp"
#include "holocl/detail/tuning.hpp"

namespace bc = boost::compute;

namespace holocl {

std::size_t ViewTape::bytes() const {
  std::size_t n = 0;
  for (const bc::buffer& b : fields_)
    if (b.get() != nullptr) n += b.size();
  return n;
}

bool ViewTape::recorded_by(const CoherentModel& model) const noexcept { return model_id_ == model.id_; }

std::size_t CoherentModel::tape_bytes(std::size_t pupils) const {
  return pupils * modes_.size() * optics_.channels() * optics_.grid_rows() * optics_.grid_cols() * 2 *
         real_size(precision_);
}

void CoherentModel::check_vjp_inputs(const char* what, const bc::buffer& phase, const std::vector<Pupil>& pupils,
                                     const std::vector<bc::buffer>& grad_images, const bc::buffer& grad_phase) {
  const std::string w = what;
  check_phase(phase, (w + "(phase)").c_str());
  check_phase(grad_phase, (w + "(grad_phase)").c_str());
  if (pupils.empty()) throw Error(w + "(pupils)", "expected at least one pupil");
  if (grad_images.size() != pupils.size())
    throw Error(w + "(grad_images)", "expected one image per pupil (" + std::to_string(pupils.size()) + "), got " +
                                         std::to_string(grad_images.size()));
  for (std::size_t j = 0; j < pupils.size(); ++j) {
    pupils[j].validate(optics_, "pupil " + std::to_string(j));
    check_image(grad_images[j], (w + "(grad_images[" + std::to_string(j) + "])").c_str());
  }
  if (!k_weight_field_.get())
    k_weight_field_ = device_.programs().kernel("intensity.cl", "weight_field", precision_, vec_define(vec_));
}

void CoherentModel::view_batch(const bc::buffer& phase, const std::vector<Pupil>& pupils,
                               std::vector<bc::buffer>& intensities, ViewTape* tape) {
  check_phase(phase, "CoherentModel::view_batch(phase)");
  if (pupils.empty()) throw Error("CoherentModel::view_batch(pupils)", "expected at least one pupil");
  if (intensities.size() != pupils.size())
    throw Error("CoherentModel::view_batch(intensities)", "expected one image buffer per pupil (" +
                                                              std::to_string(pupils.size()) + "), got " +
                                                              std::to_string(intensities.size()));
  for (std::size_t j = 0; j < pupils.size(); ++j) {
    pupils[j].validate(optics_, "pupil " + std::to_string(j));
    check_image(intensities[j], ("CoherentModel::view_batch(intensities[" + std::to_string(j) + "])").c_str());
  }
  const std::size_t B = pupils.size(), nm = modes_.size(), each = tape_bytes(1) / nm;
  if (tape) {
    // A used tape of this size keeps its buffers: a training loop records one per step.
    tape->fields_.resize(B * nm);
    for (bc::buffer& f : tape->fields_)
      if (f.get() == nullptr || f.size() != each) f = bc::buffer(device_.context(), each);
  }
  set_phase(phase);
  for (std::size_t j = 0; j < B; ++j)
    view_fields(
        pupils[j], [&](std::size_t i) -> bc::buffer& { return tape ? tape->fields_[j * nm + i] : work_[0]; },
        intensities[j]);
  if (tape) {
    tape->model_id_ = id_;
    tape->phase_ = phase;
    tape->pupils_ = pupils;
    tape->consumed_ = false;
  }
}

namespace {
bool same_pupil(const Pupil& a, const Pupil& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z && a.d == b.d && a.kind == b.kind && a.soft_mm == b.soft_mm &&
         a.filter_radius_mm == b.filter_radius_mm;
}
}  // namespace

void CoherentModel::check_tape(const ViewTape& tape, const bc::buffer& phase, const std::vector<Pupil>& pupils) const {
  const char* what = "CoherentModel::view_vjp(tape)";
  if (tape.model_id_ == 0) throw Error(what, "the tape holds no fields: record it with view_batch first");
  if (!tape.recorded_by(*this))
    throw Error(what, "the tape was recorded by another CoherentModel; tapes hold that model's fields and grid");
  if (tape.consumed_)
    throw Error(what,
                "the tape was already used by a view_vjp (which works on its fields in place): record it "
                "again with view_batch, or call view_vjp without a tape");
  if (tape.phase_.get() != phase.get())
    throw Error(what, "the tape was recorded for another phase buffer: pass the phase given to view_batch");
  if (tape.pupils_.size() != pupils.size())
    throw Error(what, "the tape was recorded for " + std::to_string(tape.pupils_.size()) + " pupil(s), got " +
                          std::to_string(pupils.size()));
  for (std::size_t j = 0; j < pupils.size(); ++j)
    if (!same_pupil(tape.pupils_[j], pupils[j]))
      throw Error(what, "pupil " + std::to_string(j) + " (" + pupils[j].to_string() +
                            ") differs from the one the tape was recorded for (" + tape.pupils_[j].to_string() + ")");
}

void CoherentModel::view_vjp(const bc::buffer& phase, const std::vector<Pupil>& pupils, ViewTape& tape,
                             const std::vector<bc::buffer>& grad_images, bc::buffer& grad_phase) {
  check_vjp_inputs("CoherentModel::view_vjp", phase, pupils, grad_images, grad_phase);
  check_tape(tape, phase, pupils);
  auto& q = device_.queue();
  const std::size_t C = optics_.channels(), mrows = optics_.grid_rows(), mcols = optics_.grid_cols();
  const std::size_t nm = modes_.size();
  // As the recomputing view_vjp from the inverse FFT on: the adjoint source 2·w_i·(∂L/∂I)·v_i of every mode, its
  // FFT accumulated through the pupil, one inverse FFT per mode for ∂L/∂φ.
  tape.consumed_ = true;
  for (std::size_t j = 0; j < pupils.size(); ++j)
    for (std::size_t i = 0; i < nm; ++i) {
      bc::buffer& v = tape.fields_[j * nm + i];
      weight_field(optics_.rows, optics_.cols, mrows, mcols, 2.0 * modes_[i].weight, grad_images[j], v);
      fft_->forward(q, v);
      accumulate_adjoint(i, pupils[j], j > 0, v);
      fft_count_ += C;
    }
  phase_gradient(phase, grad_phase);
  // A spent tape keeps its field buffers for the next view_batch, not the phase (the queued kernels hold their
  // own reference).
  tape.phase_ = bc::buffer();
}

}  // namespace holocl

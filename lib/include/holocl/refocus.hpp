#pragma once
// Pupil-weighted shift-and-add refocusing of a light field, matched to the coherent model (docs/physics.md §3, fact 2):
//
//     T(p) = Σ_v w_v · L_v(p − z·u_v/(f1·pitch))        [pixels; p = (column, row)]
//
// u_v = (x_v, y_v): the view's ABSOLUTE Fourier-plane position (lightfield.hpp), not relative to the pupil centre,
// so content on z = 0 seen through an off-centre pupil moves by z·(x, y)/f1 when refocused to z, as the ASM does.
// Sub-pixel shifts are bilinear. Weights: the pupil disk integrated against each view's tent (bilinear angular
// basis) of half-width b, divided by b²:
//
//     w_ij = (1/b²) ∫∫_disk Λ((ξ − x_j)/b)·Λ((η − y_i)/b) dξ dη,   Λ(t) = max(0, 1 − |t|)
//
// so T is continuous in the pupil's (x, y, z, d), never empty for d > 0 inside the view hull, and Σw = πd²/(4b²)
// for a disk inside the hull: brightness grows with pupil area and is never normalized per image (fact 3).
// The integrals are evaluated to rounding error (docs/lightfields.md), not sampled.
#include <boost/compute/buffer.hpp>
#include <cstddef>
#include <string>
#include <vector>

#include "holocl/image.hpp"
#include "holocl/lightfield.hpp"
#include "holocl/precision.hpp"
#include "holocl/pupil.hpp"

namespace holocl {

class Device;

/// How a shifted view is sampled beyond its edges.
enum class Border {
  clamp,  ///< repeat the edge pixel (default: no dark or wrapped seams; the LF is a window onto a wider scene)
  zero,   ///< no light outside the view (matches a zero-padded coherent model's "no light outside the SLM")
  wrap,   ///< periodic (matches the circular convolution of an unpadded coherent model)
};
const char* to_string(Border b);
/// "clamp", "zero" or "wrap"; holocl::Error naming `what` otherwise.
Border parse_border(const std::string& text, const std::string& what = "border");

/// One view a pupil touches.
struct ViewWeight {
  std::size_t row = 0, col = 0;           ///< the view (i, j)
  double weight = 0;                      ///< w_ij > 0 (dimensionless; Σw = πd²/(4b²) inside the hull)
  double shift_x_px = 0, shift_y_px = 0;  ///< the view is read at p + shift: −z·(x, y)/(f1·pitch) pixels
};

/// The views with non-zero weight for `pupil`, row-major. The pupil must be a binary disk (kind=disk, no soft
/// edge, no filter) with finite values and d > 0; holocl::Error naming `what` otherwise. May be empty when the
/// pupil lies more than b beyond the outermost views.
std::vector<ViewWeight> view_weights(const LightFieldGeometry& geometry, const Pupil& pupil,
                                     const std::string& what = "pupil");

struct RefocusOptions {
  Border border = Border::clamp;
  /// Channels of the target. 0: the light field's. A single-channel light field may fill any number of channels
  /// (a grey scene is the same target for every colour); otherwise it must equal the light field's.
  std::size_t channels = 0;
  /// Pixels per work-item (1, 2, 4, 8 or 16); 0: 8 on CPU devices (explicit vector loads), 1 on GPUs.
  std::size_t vector_width = 0;
  /// Which of the two equivalent kernels (kernels/refocus.cl); automatic: per_row on CPUs, per_pixel on GPUs.
  enum class Kernel { automatic, per_pixel, per_row } kernel = Kernel::automatic;
};

class Refocuser {
 public:
  /// Uploads `lf` (float32) to `device`; builds kernels/refocus.cl for `precision`. The light field need not
  /// outlive the Refocuser.
  Refocuser(Device& device, const LightField& lf, Precision precision, RefocusOptions options = {});
  /// Takes the views instead of copying them: where device buffers live in host memory (PoCL on a CPU) the device
  /// buffer wraps the light field's own storage (CL_MEM_USE_HOST_PTR: no copy, half the memory); elsewhere they are
  /// uploaded and the host copy is freed. `lf` is left empty.
  Refocuser(Device& device, LightField&& lf, Precision precision, RefocusOptions options = {});
  Refocuser(const Refocuser&) = delete;  // the device buffer may wrap this object's host storage
  Refocuser& operator=(const Refocuser&) = delete;
  Refocuser(Refocuser&&) = default;  // moving a vector keeps its heap block, so the wrapped pointer stays valid
  Refocuser& operator=(Refocuser&&) = default;

  /// view_weights() for this light field.
  std::vector<ViewWeight> weights(const Pupil& pupil) const;

  /// Enqueues T for `pupil` into `target` at element `offset`: channels × rows × cols values of the precision,
  /// channel-major. Only views with non-zero weight are read. A pupil that touches no view, a target too small,
  /// or a shift beyond ±2^30 px are holocl::Error, raised before any device work.
  void refocus(const Pupil& pupil, const boost::compute::buffer& target, std::size_t offset = 0);
  /// Copies view (i, j) into `target` at `offset` as refocus() lays out a target (channels replicated from a grey
  /// light field): the per-view targets of the STFT baseline.
  void view(std::size_t i, std::size_t j, const boost::compute::buffer& target, std::size_t offset = 0);
  /// refocus() into a temporary buffer, downloaded as float32 (channel names: the light field's, or R, G, B / C<i>
  /// when a grey light field is replicated).
  Image refocus_image(const Pupil& pupil);

  std::size_t rows() const noexcept { return rows_; }
  std::size_t cols() const noexcept { return cols_; }
  std::size_t channels() const noexcept { return channels_; }
  std::size_t target_elements() const noexcept { return channels_ * rows_ * cols_; }
  const LightFieldGeometry& geometry() const noexcept { return geometry_; }
  Precision precision() const noexcept { return precision_; }
  Border border() const noexcept { return border_; }
  /// Bytes of its device buffers: the views (wrapping host storage on host-memory devices) and the tap tables.
  std::size_t device_bytes() const noexcept { return lf_.size() + taps_.size() + tap_weights_.size(); }
  /// Channel names of the target (see refocus_image).
  const std::vector<std::string>& channel_names() const noexcept { return names_; }

 private:
  Device* device_;
  Precision precision_;
  Border border_ = Border::clamp;
  LightFieldGeometry geometry_;
  std::size_t rows_ = 0, cols_ = 0, lf_channels_ = 0, channels_ = 0, vec_ = 1;
  std::size_t segment_ = 256;  ///< RF_SEG, from the tuning table
  bool per_row_ = false;
  std::string defines_;
  std::vector<std::string> names_;
  boost::compute::buffer lf_, taps_, tap_weights_;

  struct Tap {
    std::size_t view;
    long dx, dy;
    double w00, w01, w10, w11;
  };
  std::vector<float> host_;  ///< the views, when lf_ wraps them (rvalue constructor on host-memory devices)

  void init(Device& device, const LightField& lf, RefocusOptions options);
  void check_target(const boost::compute::buffer& target, std::size_t offset) const;
  void run(const std::vector<Tap>& taps, const boost::compute::buffer& target, std::size_t offset);
};

}  // namespace holocl

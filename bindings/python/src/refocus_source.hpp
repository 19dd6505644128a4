#pragma once
// A Refocuser owned by Python, and the optimizer's TargetSource built on one.
#include <optional>

#include "common.hpp"
#include "pytypes.hpp"

namespace holocl::py {

struct PyRefocuser {
  PyRefocuser(DevicePtr d, const PyLightField& lf, const std::optional<Optics>& optics, Precision p, Border border,
              std::size_t channels);
  /// ValueError naming `what` when the pupil is not a binary disk or touches no view (before device work).
  void check_pupil(const Pupil& pupil, const std::string& what) const;
  nb::object refocus(const std::vector<Pupil>& pupils, bool single);
  nb::object view(std::size_t i, std::size_t j);

  DevicePtr device;  // declared first: destroyed after the Refocuser that refers to it
  std::unique_ptr<Refocuser> refocuser;
};

/// Targets of the optimizer and of evaluate(): refocused from a light field (slfh, focal-stack) or its raw views
/// (stft), as the C++ methods expect of a scene.
class RefocusSource : public TargetSource {
 public:
  RefocusSource(Refocuser& r, std::string name) : r_(r), name_(std::move(name)) {}
  void refocus(const Pupil& pupil, bc::buffer& target) override { r_.refocus(pupil, target); }
  void view(std::size_t i, std::size_t j, bc::buffer& target) override { r_.view(i, j, target); }
  std::size_t view_rows() const override { return r_.geometry().view_rows; }
  std::size_t view_cols() const override { return r_.geometry().view_cols; }
  double baseline_mm() const override { return r_.geometry().baseline_mm; }
  std::string name() const override { return name_; }

 private:
  Refocuser& r_;
  std::string name_;
};

}  // namespace holocl::py

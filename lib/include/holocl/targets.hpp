#pragma once
// The light field as the optimizer's target source: refocused targets for disk pupils (Refocuser) and raw views
// for the STFT baseline, on the device, in the coherent model's layout.
#include <memory>
#include <string>

#include "holocl/lightfield.hpp"
#include "holocl/optimizer.hpp"
#include "holocl/refocus.hpp"

namespace holocl {

class LightFieldTargets : public TargetSource {
 public:
  /// `lf` must already fit `optics` (conform()); its channels are replicated to the optics' when it is grey.
  LightFieldTargets(Device& device, const LightField& lf, const Optics& optics, Precision precision, std::string name,
                    RefocusOptions options = {});
  void refocus(const Pupil& pupil, boost::compute::buffer& target) override;
  void view(std::size_t i, std::size_t j, boost::compute::buffer& target) override;
  std::size_t view_rows() const override { return refocuser_.geometry().view_rows; }
  std::size_t view_cols() const override { return refocuser_.geometry().view_cols; }
  double baseline_mm() const override { return refocuser_.geometry().baseline_mm; }
  std::string name() const override { return name_; }
  std::size_t device_bytes() const override { return refocuser_.device_bytes(); }
  Refocuser& refocuser() noexcept { return refocuser_; }
  /// A TargetFn for evaluate(): target j = the refocused light field through pupil j.
  TargetFn target_fn();

 private:
  Refocuser refocuser_;
  std::string name_;
};

}  // namespace holocl

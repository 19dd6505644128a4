#pragma once
// Adam with PyTorch semantics (β 0.9/0.999, eps added to the bias-corrected root), on the device for the phase
// and on the host for the per-channel scale. Bias corrections are computed in double.
#include <boost/compute/buffer.hpp>
#include <cstdint>
#include <vector>

#include "holocl/device.hpp"

namespace holocl {

struct AdamSettings {
  double lr = 0.1;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  /// Throws holocl::Error naming `what` for non-positive lr/eps or betas outside [0, 1).
  void validate(const std::string& what) const;
};

/// Adam over n device reals (the SLM phase of every channel).
class DeviceAdam {
 public:
  DeviceAdam(Device& device, Precision precision, std::size_t n, AdamSettings settings);
  /// One step: param ← Adam(param, grad). grad is checked for NaN/Inf first (holocl::Error naming `what`).
  void step(boost::compute::buffer& param, const boost::compute::buffer& grad, const std::string& what = "phase");
  std::uint64_t steps() const noexcept { return t_; }
  const AdamSettings& settings() const noexcept { return settings_; }
  /// Bytes of its device buffers (the two moments and a counter).
  std::size_t device_bytes() const noexcept { return m_.size() + v_.size() + count_.size(); }
  /// Raw moment buffers, for checkpoints (bit-exact, in the model's precision).
  std::vector<unsigned char> save_state() const;
  void load_state(const std::vector<unsigned char>& bytes, std::uint64_t steps);

 private:
  Device& device_;
  Precision precision_;
  std::size_t n_;
  AdamSettings settings_;
  boost::compute::buffer m_, v_, count_;
  boost::compute::kernel k_step_, k_count_;
  std::uint64_t t_ = 0;
};

/// Adam over a few host doubles (the per-channel intensity scale).
class HostAdam {
 public:
  HostAdam(std::size_t n, AdamSettings settings) : settings_(settings), m_(n, 0.0), v_(n, 0.0) {}
  void step(std::vector<double>& param, const std::vector<double>& grad);
  std::uint64_t steps() const noexcept { return t_; }
  std::vector<double>& m() { return m_; }
  std::vector<double>& v() { return v_; }
  void set_steps(std::uint64_t t) { t_ = t; }

 private:
  AdamSettings settings_;
  std::vector<double> m_, v_;
  std::uint64_t t_ = 0;
};

}  // namespace holocl

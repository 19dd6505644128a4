#pragma once
// Per-device kernel parameters, CLBlast-style: a small table of measured choices keyed by device name, with a
// default per device type. $HOLOCL_VEC overrides the vector width (the bench sweeps it to fill the table).
#include <string>

#include "holocl/device.hpp"

namespace holocl {

struct KernelParams {
  int vec = 1;  ///< HOLOCL_VEC: neighbouring elements per work-item in the math-heavy kernels (1, 2, 4, 8)
  std::string source;  ///< where the choice came from ("table: pthread", "default GPU", "HOLOCL_VEC")
};

/// The parameters for `device`; holocl::Error naming HOLOCL_VEC if it is set to anything but 1, 2, 4 or 8.
KernelParams kernel_params(const DeviceInfo& device);

/// The largest width ≤ preferred that divides n (so a row never straddles a vector).
int vector_width_for(int preferred, std::size_t n);

/// "-DHOLOCL_VEC=<w>".
std::string vec_define(int width);

}  // namespace holocl

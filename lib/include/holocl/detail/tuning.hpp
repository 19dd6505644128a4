#pragma once
// Per-device tuned parameters, CLBlast's idea: one table (lib/src/device/tuning.cpp) of named parameter → value,
// each row keyed by device type, vendor and name, the most specific matching row winning. The kernels get the
// values as -D defines and the host code reads the same struct, so a kernel and its launch cannot disagree.
// $HOLOCL_VEC overrides the vector width (the bench sweeps it to fill the table). docs/architecture.md, "Tuning",
// says how to regenerate and extend the table; fft-choice.tsv stays the FFT backends' run-time overlay.
#include <string>
#include <vector>

#include "holocl/device.hpp"

namespace holocl {

struct KernelParams {
  int vec = 1;          ///< HOLOCL_VEC: neighbouring elements per work-item in the math-heavy kernels (1, 2, 4, 8)
  std::string source;   ///< where `vec` came from ("table: pthread", "default GPU", "HOLOCL_VEC")
  int refocus_vec = 8;  ///< RF_VEC: pixels per work-item of refocus.cl
  int refocus_segment = 256;        ///< RF_SEG: pixels per work-item of refocus_rows
  bool refocus_per_row = true;      ///< refocus_rows (taps outermost, CPUs) rather than refocus (one pixel per item)
  int band_run = 32;                ///< HOLOCL_BAND_RUN: bins per work-item of band_columns and band_rows
  int partial_stride = 64;          ///< work-items per row of the residual kernels' partial sums
  double prune_max_fraction = 0.3;  ///< CoherentModel's prune bar: a pupil prunes at most at this share of pixels
};

/// The parameters for `device`; holocl::Error naming HOLOCL_VEC if it is set to anything but 1, 2, 4 or 8.
KernelParams kernel_params(const DeviceInfo& device);

/// One row of the table, for tools and docs: parameter, key (type "cpu"/"gpu"/"any", vendor and name substrings,
/// empty = any) and value.
struct TuningEntry {
  const char* param;
  const char* type;
  const char* vendor;
  const char* name;
  double value;
};
/// Every row of the table, in order.
std::vector<TuningEntry> tuning_table();

/// The largest width ≤ preferred that divides n (so a row never straddles a vector).
int vector_width_for(int preferred, std::size_t n);

/// "-DHOLOCL_VEC=<w>".
std::string vec_define(int width);
/// The defines of spectrum.cl: vec_define(width) and -DHOLOCL_BAND_RUN.
std::string spectrum_defines(const KernelParams& params, int width);

}  // namespace holocl

#include "holocl/detail/tuning.hpp"

#include <cstdlib>
#include <cstring>

#include "holocl/error.hpp"

namespace holocl {

namespace {

// The table. A row applies to a device when its type ("cpu", "gpu" or "any") matches and its vendor and name
// substrings (empty: any) occur in the device's; among the rows of one parameter the most specific applies (name
// over vendor over type over "any"), the later of two equally specific ones. Every parameter has an "any" row.
// Where the values come from:
//   vec              bench_kernels (bench/results/<device>/kernels.md): PoCL's pthread CPU device runs the float8
//                    forms of the sincos/pupil kernels 10–50× faster than scalar ones; GPUs coalesce best with one
//                    element per work-item.
//   refocus_*        bench_refocus: per-row segments of 256 pixels keep the accumulator in L1 on CPUs and still
//                    give a 1080-row image thousands of work-items; GPUs run one pixel per work-item.
//   band_run         bench_pruning: runs of 32 bins per work-item of the band passes.
//   partial_stride   work-items per row of the residual's compensated partial sums (C·rows·stride pairs summed
//                    on the host in double).
//   prune_max_fraction  bench_pruning at 1080×1920×3 on PoCL: a pruned pupil 1.22× faster at 0.28 of the pixels
//                    and 0.87× at 0.44 (docs/pruning.md).
const TuningEntry kTable[] = {
    {"vec", "cpu", "", "", 8},
    {"vec", "gpu", "", "", 1},
    {"vec", "any", "", "pthread", 8},
    {"refocus_vec", "cpu", "", "", 8},
    {"refocus_vec", "gpu", "", "", 1},
    {"refocus_segment", "any", "", "", 256},
    {"refocus_per_row", "cpu", "", "", 1},
    {"refocus_per_row", "gpu", "", "", 0},
    {"band_run", "any", "", "", 32},
    {"partial_stride", "any", "", "", 64},
    {"prune_max_fraction", "any", "", "", 0.3},
};

// 0: no match; otherwise larger is more specific.
int specificity(const TuningEntry& e, const DeviceInfo& d) {
  const bool any_type = std::strcmp(e.type, "any") == 0;
  if (!any_type && (std::strcmp(e.type, "gpu") == 0) != d.gpu) return 0;
  if (*e.vendor && d.vendor.find(e.vendor) == std::string::npos) return 0;
  if (*e.name && d.name.find(e.name) == std::string::npos) return 0;
  return 1 + (any_type ? 0 : 1) + (*e.vendor ? 2 : 0) + (*e.name ? 4 : 0);
}

const TuningEntry& lookup(const DeviceInfo& d, const char* param) {
  const TuningEntry* best = nullptr;
  int best_rank = 0;
  for (const TuningEntry& e : kTable) {
    if (std::strcmp(e.param, param) != 0) continue;
    const int rank = specificity(e, d);
    if (rank > 0 && rank >= best_rank) best = &e, best_rank = rank;
  }
  if (!best) throw Error("tuning table", std::string("no row of parameter '") + param + "' fits this device");
  return *best;
}

std::string describe(const TuningEntry& e) {
  if (*e.name) return std::string("table: ") + e.name;
  if (*e.vendor) return std::string("table: ") + e.vendor;
  if (std::strcmp(e.type, "gpu") == 0) return "default GPU";
  if (std::strcmp(e.type, "cpu") == 0) return "default CPU";
  return "default";
}

}  // namespace

KernelParams kernel_params(const DeviceInfo& d) {
  KernelParams p;
  if (const char* env = std::getenv("HOLOCL_VEC"); env && *env) {
    const std::string v = env;
    if (v != "1" && v != "2" && v != "4" && v != "8")
      throw Error("HOLOCL_VEC=" + v, "expected a vector width of 1, 2, 4 or 8");
    p.vec = std::atoi(env);
    p.source = "HOLOCL_VEC";
  } else {
    const TuningEntry& e = lookup(d, "vec");
    p.vec = int(e.value);
    p.source = describe(e);
  }
  p.refocus_vec = int(lookup(d, "refocus_vec").value);
  p.refocus_segment = int(lookup(d, "refocus_segment").value);
  p.refocus_per_row = lookup(d, "refocus_per_row").value != 0;
  p.band_run = int(lookup(d, "band_run").value);
  p.partial_stride = int(lookup(d, "partial_stride").value);
  p.prune_max_fraction = lookup(d, "prune_max_fraction").value;
  return p;
}

std::vector<TuningEntry> tuning_table() { return {std::begin(kTable), std::end(kTable)}; }

int vector_width_for(int preferred, std::size_t n) {
  for (int w = preferred; w > 1; w /= 2)
    if (n % std::size_t(w) == 0) return w;
  return 1;
}

std::string vec_define(int width) { return "-DHOLOCL_VEC=" + std::to_string(width); }

std::string spectrum_defines(const KernelParams& params, int width) {
  return vec_define(width) + " -DHOLOCL_BAND_RUN=" + std::to_string(params.band_run);
}

}  // namespace holocl

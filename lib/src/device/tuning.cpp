#include "holocl/detail/tuning.hpp"

#include <cstdlib>
#include <cstring>

#include "holocl/error.hpp"

namespace holocl {

namespace {

// The table (rows, and where their values come from): tuning_table.inc. A row applies to a device when its type
// ("cpu", "gpu" or "any") matches and its vendor and name substrings (empty: any) occur in the device's; among the
// rows of one parameter the most specific applies (name over vendor over type over "any"), the later of two
// equally specific ones. Every parameter has an "any" row.
const TuningEntry kTable[] = {
#include "tuning_table.inc"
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

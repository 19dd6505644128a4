#include "holocl/detail/tuning.hpp"

#include <cstdlib>

#include "holocl/error.hpp"

namespace holocl {

namespace {
struct Entry {
  const char* name_contains;
  int vec;
};
// Measured by bench_kernels (bench/results/<device>/kernels.md): PoCL's pthread CPU device runs the float8 forms
// of the sincos/pupil kernels 10–50× faster than the scalar ones; GPUs coalesce best with one element per item.
const Entry kTable[] = {
    {"pthread", 8},
};
}  // namespace

KernelParams kernel_params(const DeviceInfo& d) {
  if (const char* env = std::getenv("HOLOCL_VEC"); env && *env) {
    const std::string v = env;
    if (v != "1" && v != "2" && v != "4" && v != "8")
      throw Error("HOLOCL_VEC=" + v, "expected a vector width of 1, 2, 4 or 8");
    return {std::atoi(env), "HOLOCL_VEC"};
  }
  for (const Entry& e : kTable)
    if (d.name.find(e.name_contains) != std::string::npos) return {e.vec, std::string("table: ") + e.name_contains};
  if (d.gpu) return {1, "default GPU"};
  return {8, "default CPU"};
}

int vector_width_for(int preferred, std::size_t n) {
  for (int w = preferred; w > 1; w /= 2)
    if (n % std::size_t(w) == 0) return w;
  return 1;
}

std::string vec_define(int width) { return "-DHOLOCL_VEC=" + std::to_string(width); }

}  // namespace holocl

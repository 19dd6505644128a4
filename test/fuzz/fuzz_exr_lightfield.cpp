// libFuzzer entry for holocl::fuzz::exr_lightfield (targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  holocl::fuzz::exr_lightfield(data, size);
  return 0;
}

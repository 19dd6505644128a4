// libFuzzer entry for holocl::fuzz::pfm_file (targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  holocl::fuzz::pfm_file(data, size);
  return 0;
}

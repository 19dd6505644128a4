// libFuzzer entry for holocl::fuzz::optics_json (targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  holocl::fuzz::optics_json(data, size);
  return 0;
}

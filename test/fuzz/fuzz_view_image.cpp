// libFuzzer entry for holocl::fuzz::view_image (targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  holocl::fuzz::view_image(data, size);
  return 0;
}

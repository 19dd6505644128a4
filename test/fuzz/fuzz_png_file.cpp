// libFuzzer entry for holocl::fuzz::png_file (targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  holocl::fuzz::png_file(data, size);
  return 0;
}

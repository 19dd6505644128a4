// libFuzzer entry for holocl::fuzz::pupil_text (targets.hpp).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  holocl::fuzz::pupil_text(data, size);
  return 0;
}

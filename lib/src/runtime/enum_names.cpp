#include "holocl/detail/enum_names.hpp"

#include "holocl/error.hpp"

namespace holocl::detail {

std::string choice_list(const char* const* names, std::size_t count) {
  std::string s;
  for (std::size_t i = 0; i < count; ++i) {
    if (i > 0) s += i + 1 == count ? " or " : ", ";
    s += names[i];
  }
  return s;
}

void throw_unknown_name(const std::string& what, const std::string& text, const char* const* names, std::size_t count,
                        const char* noun) {
  if (noun)
    throw Error(what, "unknown " + std::string(noun) + " '" + text + "'; expected " + choice_list(names, count));
  throw Error(what, "expected " + choice_list(names, count) + ", got '" + text + "'");
}

}  // namespace holocl::detail

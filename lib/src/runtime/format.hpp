#pragma once
// Numbers in messages and names: the shortest %g-style text of a value to a given number of significant digits.
#include <sstream>
#include <string>

namespace holocl::detail {

/// v as an ostream writes it with precision(digits): "0.5", "1e-05", "12.3457".
inline std::string format_number(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace holocl::detail

#include "holocl/precision.hpp"

#include "holocl/error.hpp"

namespace holocl {

Precision parse_precision(const std::string& text, const std::string& what) {
  for (const char* t : {"float", "float32", "f32", "single"})
    if (text == t) return Precision::f32;
  for (const char* t : {"double", "float64", "f64"})
    if (text == t) return Precision::f64;
  throw Error(what, "expected float or double, got '" + text + "'");
}

}  // namespace holocl

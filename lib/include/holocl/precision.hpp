#pragma once
// Floating-point precision of a computation. Every kernel compiles for both from one source;
// double is the reference the float path is tested against.
#include <cstddef>
#include <ostream>
#include <string>

namespace holocl {

enum class Precision { f32, f64 };

template <class T>
struct precision_of;
template <>
struct precision_of<float> {
  static constexpr Precision value = Precision::f32;
};
template <>
struct precision_of<double> {
  static constexpr Precision value = Precision::f64;
};

inline std::size_t real_size(Precision p) { return p == Precision::f32 ? 4 : 8; }
inline const char* to_string(Precision p) { return p == Precision::f32 ? "float" : "double"; }
inline std::ostream& operator<<(std::ostream& o, Precision p) { return o << to_string(p); }
/// "float" or "double" (also "float32", "f32", "single"; "float64", "f64"): the one precision grammar of the
/// command line, Python and the bench. holocl::Error naming `what` ("expected float or double, got 'x'") otherwise.
Precision parse_precision(const std::string& text, const std::string& what = "precision");

}  // namespace holocl

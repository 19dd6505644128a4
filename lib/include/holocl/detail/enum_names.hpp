#pragma once
// One table per enum gives both directions of its names: to_string and parse_* are two lookups in it, so the
// strings a file, a flag or a Python argument uses cannot drift apart.
//
//   constexpr EnumName<Border> kBorders[] = {{Border::clamp, "clamp"}, {Border::zero, "zero"}, ...};
//   const char* to_string(Border b) { return enum_to_string(kBorders, b); }
//   Border parse_border(const std::string& t, const std::string& what) { return parse_enum(kBorders, t, what); }
#include <cstddef>
#include <string>

namespace holocl {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

namespace detail {
/// "a, b or c" of the names.
std::string choice_list(const char* const* names, std::size_t count);
/// holocl::Error naming `what`: "expected a, b or c, got 'text'", or with a `noun`,
/// "unknown <noun> 'text'; expected a, b or c".
[[noreturn]] void throw_unknown_name(const std::string& what, const std::string& text, const char* const* names,
                                     std::size_t count, const char* noun);
}  // namespace detail

/// The name of `value` in `table`; "?" for a value the table does not hold.
template <class E, std::size_t N>
const char* enum_to_string(const EnumName<E> (&table)[N], E value) {
  for (const EnumName<E>& e : table)
    if (e.value == value) return e.name;
  return "?";
}

/// The value named `text` in `table`; holocl::Error naming `what` (see detail::throw_unknown_name) otherwise.
template <class E, std::size_t N>
E parse_enum(const EnumName<E> (&table)[N], const std::string& text, const std::string& what,
             const char* noun = nullptr) {
  for (const EnumName<E>& e : table)
    if (text == e.name) return e.value;
  const char* names[N];
  for (std::size_t i = 0; i < N; ++i) names[i] = table[i].name;
  detail::throw_unknown_name(what, text, names, N, noun);
}

}  // namespace holocl

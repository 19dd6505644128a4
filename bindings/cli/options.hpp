// The `--name`, `--name=value` and `--name value` grammar of the command-line tool and the bench programs: one
// reading of an argument, so that the two parsers cannot come to disagree about what an option is.
#pragma once

#include <string>

#include "holocl/error.hpp"

namespace holocl {
namespace detail {

/// One option as argv spells it: its name, and its value when given inline (`--name=value`).
struct OptionArg {
  std::string name, value;
  bool inline_value = false;
};

/// False when `arg` does not start with "--"; else splits it at its first '='.
inline bool read_option(const std::string& arg, OptionArg& out) {
  if (arg.rfind("--", 0) != 0) return false;
  out = {arg.substr(2), {}, false};
  if (auto eq = out.name.find('='); eq != std::string::npos) {
    out.value = out.name.substr(eq + 1);
    out.name = out.name.substr(0, eq);
    out.inline_value = true;
  }
  return true;
}

/// A flag takes no value: `--name=value` for one is an Error naming it.
inline void check_flag(const OptionArg& o) {
  if (o.inline_value) throw Error("--" + o.name, "is a flag and takes no value");
}

/// The value of an option that takes one: the inline one, else argv[i + 1] (i moves past it). False when the
/// option has no inline value and argv ends at i.
inline bool take_value(int argc, char** argv, int& i, OptionArg& o) {
  if (o.inline_value) return true;
  if (i + 1 >= argc) return false;
  o.value = argv[++i];
  return true;
}

}  // namespace detail
}  // namespace holocl

#pragma once
// The one exception type of holocl: every OpenCL, clFFT, VkFFT, I/O and argument error is a holocl::Error.
#include <stdexcept>
#include <string>

namespace holocl {

class Error : public std::runtime_error {
 public:
  /// `where`: the call or input that failed ("clEnqueueNDRangeKernel(field_from_phase)",
  /// "OptimizeSettings.iterations"); a front end may rename it to its own spelling of the input (a flag).
  /// `code`: the symbolic name of the error code ("CL_OUT_OF_RESOURCES"), empty for argument/I/O errors.
  /// `log`: the compiler log for kernel builds, empty otherwise.
  Error(std::string where, std::string message, std::string code = {}, std::string log = {});

  const std::string& where() const noexcept { return where_; }
  /// The message without the `where: ` prefix and code suffix.
  const std::string& message() const noexcept { return message_; }
  const std::string& code() const noexcept { return code_; }
  const std::string& build_log() const noexcept { return log_; }

 private:
  std::string where_, message_, code_, log_;
};

/// Symbolic name of an OpenCL error code (CL_INVALID_VALUE for -30); "CL_UNKNOWN_ERROR(<n>)" otherwise.
std::string cl_error_name(int code);

/// Throws holocl::Error naming `call` when `code` is not CL_SUCCESS.
void check_cl(int code, const char* call);

}  // namespace holocl

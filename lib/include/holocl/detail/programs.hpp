#pragma once
// Kernel programs: sources embedded at build time from kernels/*.cl, built per (file, precision,
// defines), cached per context in memory and on disk as device binaries.
//
// Disk cache: $HOLOCL_CACHE_DIR, else $XDG_CACHE_HOME/holocl, else $HOME/.cache/holocl. The key hashes
// the device name, platform, driver version, device version, build options and full source, so a
// driver update or an edited kernel never loads a stale binary. Entries are written to a per-process
// temporary file and renamed into place, so concurrent processes never see a partial binary.
#include <boost/compute/kernel.hpp>
#include <boost/compute/program.hpp>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "holocl/precision.hpp"

namespace holocl {

struct ProgramStats {
  std::size_t built_from_source = 0;
  std::size_t loaded_from_disk = 0;
  std::size_t memory_hits = 0;
};

class Programs {
 public:
  Programs(const boost::compute::context& context, const boost::compute::device& device, std::string cache_dir);

  /// The embedded source of `file` (e.g. "field.cl"); holocl::Error when no such kernel file exists.
  static std::string_view source(const std::string& file);
  /// Names of every embedded kernel file.
  static std::vector<std::string> files();
  /// Resolved default cache directory (see the header comment).
  static std::string default_cache_dir();

  /// The program of `file` prefixed by common.cl, built for `precision` with extra `defines`
  /// ("-DVEC=8"). Build failures throw holocl::Error with the build log.
  boost::compute::program program(const std::string& file, Precision precision, const std::string& defines = {});
  boost::compute::kernel kernel(const std::string& file, const std::string& name, Precision precision,
                                const std::string& defines = {});

  const std::string& cache_dir() const noexcept { return cache_dir_; }
  ProgramStats stats() const;
  /// Extra options appended to every build (used by tests to inject build failures).
  void set_extra_options(std::string options) { extra_options_ = std::move(options); }

 private:
  boost::compute::context context_;
  boost::compute::device device_;
  std::string key_prefix_;
  std::string cache_dir_;
  std::string extra_options_;
  std::map<std::string, boost::compute::program> cache_;
  mutable std::mutex mutex_;
  ProgramStats stats_;
};

}  // namespace holocl

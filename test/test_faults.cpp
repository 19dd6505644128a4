// Resource faults (docs/bad-inputs.md, rows R*): a model too large for the device, a kernel build that fails, an
// output that cannot be written (a path under a regular file, a FIFO, a full disk), a damaged kernel-cache entry.
// Each must end in a holocl::Error that says what failed, and leave any earlier result intact and no temporary
// file behind. Interrupts and two processes sharing a cache are in test/cli/faults.sh.
#define BOOST_TEST_MODULE faults
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/test/unit_test.hpp>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "holocl/outputs.hpp"
#include "support/support.hpp"

namespace {

using namespace holocl::test;  // row(), Match, scratch(), slurp()

std::size_t temporaries(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().extension() == ".tmp") ++n;
  return n;
}

// A "full disk" for this process: writes past `bytes` fail with EFBIG instead of raising SIGXFSZ. A tiny tmpfs would
// need mount privileges; the failing write() is the same either way.
struct DiskFull {
  rlimit saved{};
  void (*old_handler)(int);
  explicit DiskFull(rlim_t bytes) {
    old_handler = std::signal(SIGXFSZ, SIG_IGN);
    getrlimit(RLIMIT_FSIZE, &saved);
    rlimit r = saved;
    r.rlim_cur = bytes;
    BOOST_REQUIRE(setrlimit(RLIMIT_FSIZE, &r) == 0);
  }
  ~DiskFull() {
    setrlimit(RLIMIT_FSIZE, &saved);
    std::signal(SIGXFSZ, old_handler);
  }
};

Image noise(std::size_t rows, std::size_t cols, unsigned seed) {
  Image img(rows, cols, {"R", "G", "B"});
  Rng rng(seed);
  for (float& v : img.data) v = float(rng.uniform());  // incompressible, so the file is as large as the pixels
  return img;
}

}  // namespace

BOOST_AUTO_TEST_CASE(oversize_optics_fail_before_any_allocation) {
  // 32768² zero-padded to 65536², RGB: one complex float spectrum is 96 GiB, beyond any device's single allocation.
  Optics o;
  o.rows = o.cols = 32768;
  o.padding = 2;
  const DeviceInfo& info = device().info();
  const std::string limit = std::to_string((info.max_alloc_bytes + (1 << 20) - 1) >> 20) + " MiB";
  const std::string expected =
      "CoherentModel(optics): one spectrum buffer for 3 channel(s) of a 65536×65536 float grid "
      "needs 98304 MiB, more than the device's largest allocation of " +
      limit + " (CL_DEVICE_MAX_MEM_ALLOC_SIZE) (CL_INVALID_BUFFER_SIZE)";
  row(
      "R1", [&] { CoherentModel(device(), o, Precision::f32); }, expected);
  // The optimizer builds its model first, so it fails the same way before its own buffers exist.
  FlatScene scene(1);
  OptimizeSettings s;
  s.probe_every = 0;
  row(
      "R2", [&] { Optimizer(device(), o, scene, s); }, expected);
}

BOOST_AUTO_TEST_CASE(kernel_build_failures_name_the_file_options_and_log) {
  Optics o;
  o.rows = 8;
  o.cols = 8;
  o.wavelengths_nm = {520};
  o.phase_range_pi = {2};
  Programs& p = device().programs();
  // A compile error: the last -D wins, and common.cl refuses a vector width of 3 with #error, in the build log.
  p.set_extra_options("-DHOLOCL_VEC=3");
  const std::string got = row(
      "R3", [&] { CoherentModel(device(), o, Precision::f32); }, "clBuildProgram(field.cl, \"-cl-std=CL1.2 ",
      Match::prefix);
  BOOST_TEST(got.find(" -DHOLOCL_VEC=3\"): kernel build failed (CL_BUILD_PROGRAM_FAILURE)\n--- build log ---\n") !=
             std::string::npos);
  BOOST_TEST(got.find("HOLOCL_VEC must be 1, 2, 4 or 8") != std::string::npos);
  // An option the compiler does not know.
  p.set_extra_options("-cl-no-such-option");
  const std::string opt = row(
      "R4", [&] { CoherentModel(device(), o, Precision::f32); }, "clBuildProgram(field.cl, \"-cl-std=CL1.2 ",
      Match::prefix);
  BOOST_TEST((opt.find("(CL_INVALID_BUILD_OPTIONS)") != std::string::npos ||
              opt.find("(CL_BUILD_PROGRAM_FAILURE)") != std::string::npos));
  // The failures were not cached: with the options gone, the same model builds.
  p.set_extra_options("");
  BOOST_CHECK_NO_THROW(CoherentModel(device(), o, Precision::f32));
  BOOST_TEST(temporaries(p.cache_dir()) == 0u);
}

BOOST_AUTO_TEST_CASE(unwritable_outputs_keep_the_old_result) {
  const std::string file = scratch().path("file.txt");
  std::ofstream(file) << "a regular file";
  const Image img = noise(16, 16, 1);
  row(
      "R5", [&] { write_exr(file + "/out.exr", img); },
      file + "/out.exr: output directory '" + file + "' does not exist");
  // A FIFO (as a device such as /dev/null would be) is refused, not replaced by a regular file.
  const std::string fifo = scratch().path("fifo.exr");
  BOOST_REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  row(
      "R6", [&] { write_exr(fifo, img); }, fifo + ": exists and is not a regular file; refusing to replace it");
  BOOST_TEST(fs::is_fifo(fifo));
  BOOST_TEST(temporaries(scratch().dir) == 0u);
}

BOOST_AUTO_TEST_CASE(full_disk_keeps_the_old_result) {
  // Each writer: a first result, then a second write into a "full disk"; the first result must survive whole.
  const std::string exr = scratch().path("phase.exr");
  write_exr(exr, noise(64, 64, 1));
  const std::string exr_before = slurp(exr);
  const std::string png = scratch().path("slm.png");
  write_png(png, std::vector<std::uint8_t>(64 * 64, 7), 64, 64, 1);
  const std::string png_before = slurp(png);
  const std::string json = scratch().path("metrics.json");
  RunFacts facts;
  facts.method = "slfh";
  write_metrics_json(json, facts, {1.0}, EvalResult{}, EvalSettings{});
  const std::string json_before = slurp(json);

  const Optics o = make_optics(16, 16);
  FlatScene scene(256);
  OptimizeSettings s;
  s.iterations = 4;
  s.probe_every = 0;
  Optimizer opt(device(), o, scene, s);
  opt.run();
  const std::string ck = scratch().path("ck.bin");
  opt.save_checkpoint(ck);
  const std::string ck_before = slurp(ck);
  s.iterations = 8;
  Optimizer later(device(), o, scene, s);
  later.resume(ck);
  later.run();
  {
    DiskFull full(512);
    row(
        "R7", [&] { write_exr(exr, noise(64, 64, 2)); }, exr + ": cannot write EXR: ", Match::prefix);
    std::vector<std::uint8_t> px(64 * 64 * 3);
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = std::uint8_t((i * 2654435761u) >> 13);  // incompressible
    row(
        "R8", [&] { write_png(png, px, 64, 64, 3); }, png + ": cannot finish writing: File too large");
    EvalSettings es;
    es.count = 1000;  // a longer settings block than the 512 bytes left
    row(
        "R9", [&] { write_metrics_json(json, facts, std::vector<double>(200, 0.123456789), EvalResult{}, es); },
        json + ": cannot write (disk full or not writable?)");
    // Regression: the checkpoint's last buffer was flushed after the check, so a short file could be renamed over
    // the good one.
    row(
        "R10", [&] { later.save_checkpoint(ck); }, ck + ": writing the checkpoint failed (disk full?)");
  }
  BOOST_TEST(slurp(exr) == exr_before);
  BOOST_TEST(slurp(png) == png_before);
  BOOST_TEST(slurp(json) == json_before);
  BOOST_TEST(slurp(ck) == ck_before);
  BOOST_TEST(temporaries(scratch().dir) == 0u);
  // The surviving checkpoint still resumes.
  Optimizer again(device(), o, scene, s);
  BOOST_CHECK_NO_THROW(again.resume(ck));
  BOOST_TEST(again.iteration() == 4u);
}

BOOST_AUTO_TEST_CASE(kernel_cache_survives_damage_and_a_full_disk) {
  const fs::path cache = scratch().dir / "kernel-cache";
  auto entries = [&] {
    std::vector<fs::path> out;
    for (const auto& e : fs::directory_iterator(cache)) out.push_back(e.path());
    return out;
  };
  {
    Programs p(device().context(), device().device(), cache.string());
    p.program("adam.cl", Precision::f32);
    BOOST_TEST(p.stats().built_from_source == 1u);
  }
  BOOST_REQUIRE(entries().size() == 1u);
  const fs::path entry = entries().front();
  const std::string good = slurp(entry.string());
  // A damaged entry (garbage, then a truncated copy) is rebuilt from source and replaced.
  // Regression: PoCL asserted (aborting the process) on such a binary.
  for (const std::string& damage : {std::string(4096, '\x5a'), good.substr(0, good.size() / 2)})
    BOOST_TEST_CONTEXT("catalogue row R15") {
      std::ofstream(entry, std::ios::binary | std::ios::trunc) << damage;
      Programs p(device().context(), device().device(), cache.string());
      BOOST_CHECK_NO_THROW(p.program("adam.cl", Precision::f32));
      BOOST_TEST(p.stats().built_from_source == 1u);
      BOOST_TEST(p.stats().loaded_from_disk == 0u);
      // The replacement is a whole entry: the next Programs loads it instead of building (its bytes need not equal
      // the first build's, PoCL's binaries carry the work-group variants compiled so far).
      Programs again(device().context(), device().device(), cache.string());
      BOOST_CHECK_NO_THROW(again.program("adam.cl", Precision::f32));
      BOOST_TEST(again.stats().loaded_from_disk == 1u);
      BOOST_TEST(again.stats().built_from_source == 0u);
    }
  {
    Programs p(device().context(), device().device(), cache.string());
    p.program("adam.cl", Precision::f32);
    BOOST_TEST(p.stats().loaded_from_disk == 1u);
  }
}

BOOST_AUTO_TEST_CASE(kernel_cache_on_a_full_disk) {
  // A cache write into a full disk costs only the entry: the build succeeds and leaves no temporary. The "disk" is a
  // 16 KiB tmpfs (smaller than any device binary), so that PoCL's own cache, elsewhere, keeps working.
  // Regression: the failed temporary used to stay in the cache folder.
  const fs::path cache = scratch().dir / "full-cache";
  fs::create_directories(cache);
  if (::mount("tmpfs", cache.c_str(), "tmpfs", 0, "size=16k") != 0) {
    BOOST_TEST_MESSAGE("kernel_cache_on_a_full_disk skipped: cannot mount a tmpfs here (" << std::strerror(errno)
                                                                                          << ")");
    return;
  }
  BOOST_TEST_CONTEXT("catalogue row R16") {
    {
      Programs p(device().context(), device().device(), cache.string());
      BOOST_CHECK_NO_THROW(p.program("adam.cl", Precision::f32));
      BOOST_TEST(p.stats().built_from_source == 1u);
    }
    BOOST_TEST(temporaries(cache) == 0u);
    BOOST_TEST(fs::is_empty(cache));
  }
  // FFTW's wisdom goes to the same folder. Fill the disk, then plan: the export fails and leaves no temporary.
  // Regression: the half-written wisdom temporary stayed behind.
  BOOST_TEST_CONTEXT("catalogue row R17") {
    {
      std::ofstream fill(cache / "filler", std::ios::binary);
      const std::string block(4096, 'x');
      for (int i = 0; i < 64 && fill; ++i) fill << block;
    }
    const char* old = std::getenv("HOLOCL_CACHE_DIR");
    const std::string saved = old ? old : "";
    ::setenv("HOLOCL_CACHE_DIR", cache.c_str(), 1);
    if (device().info().host_unified_memory) {
      auto plan = device().fft().plan({8, 24, 1}, Precision::f32, FftBackend::fftw);
      bc::buffer data(device().context(), 8 * 24 * 2 * sizeof(float));
      const float zero = 0;
      device().queue().enqueue_fill_buffer(data, &zero, sizeof zero, 0, data.size());
      BOOST_CHECK_NO_THROW(plan->forward(device().queue(), data));
      device().queue().finish();
    }
    if (old)
      ::setenv("HOLOCL_CACHE_DIR", saved.c_str(), 1);
    else
      ::unsetenv("HOLOCL_CACHE_DIR");
    BOOST_TEST(temporaries(cache) == 0u);
  }
  ::umount(cache.c_str());
}

// holocl info: platforms, devices, fp64, FFT backends; holocl selftest: an FFT check on the selected device.
#include <boost/compute/algorithm/copy.hpp>
#include <cmath>
#include <complex>
#include <cstdio>
#include <iostream>
#include <random>

#include "cli.hpp"
#include "holocl/detail/host_fft.hpp"
#include "holocl/detail/programs.hpp"
#include "holocl/holocl.hpp"

namespace bc = boost::compute;

namespace holocl::cli {
namespace {

int info(int argc, char** argv) {
  Args args("info", "[--device TEXT]");
  args.option("device", "select the device whose name or platform contains TEXT (else $HOLOCL_DEVICE)");
  if (!args.parse(argc, argv)) return 0;
  std::cout << "holocl " << version() << "\n\nOpenCL devices:\n";
  auto devices = Device::all();
  if (devices.empty()) std::cout << describe_devices();
  for (std::size_t i = 0; i < devices.size(); ++i) {
    Device d(devices[i]);
    const DeviceInfo& in = d.info();
    std::cout << "  [" << i << "] " << in.platform << " / " << in.name << "\n"
              << "      type " << (in.gpu ? "GPU" : "CPU") << ", " << in.version << ", driver " << in.driver_version
              << "\n      compute units " << in.compute_units << ", global memory "
              << in.global_mem_bytes / (1024 * 1024) << " MiB, max allocation " << in.max_alloc_bytes / (1024 * 1024)
              << " MiB\n      fp64 " << (in.fp64 ? "yes" : "no") << ", host-unified memory "
              << (in.host_unified_memory ? "yes" : "no") << "\n      FFT backends:";
    for (FftBackend b : d.fft().available()) std::cout << " " << to_string(b);
    std::cout << "\n      default FFT (auto) at 1080x1920 float: "
              << to_string(d.fft().resolve({1080, 1920, 1}, Precision::f32, FftBackend::automatic)) << "\n";
  }
  Device sel = Device::select(args.get("device"));
  std::cout << "\nselected device: " << sel.info().platform << " / " << sel.info().name << "  (slug " << sel.slug()
            << ")\nkernel cache: " << sel.programs().cache_dir() << "\nembedded kernel files:";
  for (const auto& f : Programs::files()) std::cout << " " << f;
  std::cout << "\n";
  return 0;
}
HOLOCL_VERB("info", "platforms, devices, fp64 support and FFT backends", info);

int selftest(int argc, char** argv) {
  Args args("selftest", "[--device TEXT] [--size RxC]");
  args.option("device", "device filter (else $HOLOCL_DEVICE)");
  args.option("rows", "rows of the test transform", "1080");
  args.option("cols", "columns of the test transform", "1920");
  if (!args.parse(argc, argv)) return 0;
  const auto rows = std::size_t(args.get_int("rows", 1, 16384));
  const auto cols = std::size_t(args.get_int("cols", 1, 16384));
  Device dev = Device::select(args.get("device"));
  std::cout << "FFT self-check on " << dev.info().name << ", " << rows << "x" << cols << " (forward against "
            << "double FFTW, then round trip)\n";
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<std::complex<double>> x(rows * cols);
  for (auto& v : x) v = {u(rng), u(rng)};
  auto ref = x;
  host::fft2d(ref, rows, cols, 1, FftDirection::forward);
  bool ok = true;
  for (Precision p : {Precision::f32, Precision::f64}) {
    if (!dev.supports(p)) continue;
    for (FftBackend b : dev.fft().available()) {
      if (b == FftBackend::clfft && !(clfft_supports_length(rows) && clfft_supports_length(cols))) continue;
      const double t0 = now_s();
      auto plan = dev.fft().plan({rows, cols, 1}, p, b);
      const double t_plan = now_s() - t0;
      bc::buffer buf(dev.context(), x.size() * 2 * real_size(p));
      std::vector<double> host(2 * x.size());
      for (std::size_t i = 0; i < x.size(); ++i) host[2 * i] = x[i].real(), host[2 * i + 1] = x[i].imag();
      auto upload = [&] {
        if (p == Precision::f64)
          dev.queue().enqueue_write_buffer(buf, 0, buf.size(), host.data());
        else {
          std::vector<float> f(host.begin(), host.end());
          dev.queue().enqueue_write_buffer(buf, 0, buf.size(), f.data());
        }
      };
      auto download = [&] {
        std::vector<std::complex<double>> out(x.size());
        if (p == Precision::f64) {
          dev.queue().enqueue_read_buffer(buf, 0, buf.size(), out.data());
        } else {
          std::vector<std::complex<float>> f(x.size());
          dev.queue().enqueue_read_buffer(buf, 0, buf.size(), f.data());
          for (std::size_t i = 0; i < f.size(); ++i) out[i] = f[i];
        }
        return out;
      };
      upload();
      plan->forward(dev.queue(), buf);
      const double e_fwd = host::rel_l2(download(), ref);
      plan->inverse(dev.queue(), buf);
      const double e_rt = host::rel_l2(download(), x);
      const double tol = p == Precision::f32 ? 1e-5 : 1e-12;
      const bool pass = e_fwd <= tol && e_rt <= tol;
      ok = ok && pass;
      std::printf("  %-6s %-6s forward rel L2 %.2e, round trip %.2e, plan %.2f s  %s\n", to_string(b), to_string(p),
                  e_fwd, e_rt, t_plan, pass ? "ok" : "FAIL");
    }
  }
  std::cout << (ok ? "self-check passed\n" : "self-check FAILED\n");
  return ok ? 0 : 1;
}
HOLOCL_VERB("selftest", "FFT self-check of every backend against double-precision FFTW", selftest);

}  // namespace
}  // namespace holocl::cli

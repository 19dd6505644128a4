// bench_soak: a long optimize at a small size, watched for what only shows over thousands of iterations: NaN/Inf,
// growing memory (host RSS, and device memory where the driver can report it), leaked file descriptors, and a
// resumed run that drifts from the straight one. Run A goes straight to N iterations, writing a checkpoint every
// 500 as `holocl optimize --checkpoint` does; run B stops at N/2 and checkpoints; run C resumes from that file in a
// fresh Optimizer and goes on to N. C must equal A bit for bit (phase, scale, every loss).
#include <dirent.h>

#include <cstring>

#include "bench_common.hpp"
#include "holocl/targets.hpp"

namespace fs = std::filesystem;
using namespace holocl;
using namespace holocl::bench;

namespace {

// VmRSS and VmHWM (peak) of this process, MiB.
std::pair<double, double> rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  double rss = NAN, hwm = NAN;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) rss = std::stod(line.substr(6)) / 1024.0;
    if (line.rfind("VmHWM:", 0) == 0) hwm = std::stod(line.substr(6)) / 1024.0;
  }
  return {rss, hwm};
}

std::size_t open_fds() {
  std::size_t n = 0;
  if (DIR* d = ::opendir("/proc/self/fd")) {
    while (const dirent* e = ::readdir(d))
      if (e->d_name[0] != '.') ++n;
    ::closedir(d);
  }
  return n - 1;  // the directory stream itself
}

// Free device memory where OpenCL can report it (cl_amd_device_attribute_query); NaN otherwise. PoCL's CPU device
// keeps buffers in host memory, so there RSS is the device memory too.
double device_free_mib(Device& dev) {
  if (!dev.device().supports_extension("cl_amd_device_attribute_query")) return NAN;
  constexpr cl_device_info kFreeMemoryAmd = 0x4039;  // CL_DEVICE_GLOBAL_FREE_MEMORY_AMD: KiB per memory, first = total
  std::size_t kib[4] = {};
  if (clGetDeviceInfo(dev.device().get(), kFreeMemoryAmd, sizeof kib, kib, nullptr) != CL_SUCCESS) return NAN;
  return double(kib[0]) / 1024.0;
}

struct Sample {
  std::size_t iteration = 0;
  double wall_s = 0, rss = 0, hwm = 0, device_free = NAN, loss = 0, probe_psnr = NAN;
  std::size_t fds = 0;
};

}  // namespace

int run(int argc, char** argv) {
  Cli cli("bench_soak", "A long optimize: NaN/Inf, memory and descriptor growth, and bit-exact resume.");
  cli.add_common();
  cli.value("iterations", "N", "iterations of the straight run (default 5000; 1000 with --quick)");
  cli.value("rows", "N", "SLM rows (default 64)");
  cli.value("cols", "N", "SLM columns (default 96)");
  cli.value("sample-every", "K", "iterations between memory samples (default 100)");
  if (!cli.parse(argc, argv)) return 0;
  Device dev = Device::select(cli.get("device"));
  if (cli.has("print-slug")) {
    std::cout << dev.slug() << "\n";
    return 0;
  }
  const bool quick = cli.has("quick");
  const std::size_t N = std::size_t(cli.get_int("iterations", quick ? 1000 : 5000, 10, 100000000));
  const std::size_t every = std::size_t(cli.get_int("sample-every", 100, 1, 1000000));
  Optics o;
  o.rows = std::size_t(cli.get_int("rows", 64, 16, 4096));
  o.cols = std::size_t(cli.get_int("cols", 96, 16, 4096));
  const std::string dir = results_dir(cli, dev);
  Json m = meta(dev, cli, "soak");

  SceneOptions so;
  so.rows = o.rows;
  so.cols = o.cols;
  const LightFieldGeometry g = LightFieldGeometry::for_optics(o, 5, 5);
  LightFieldTargets scene(dev, render_scene(make_scene("layers", so, g), g), o, Precision::f32, "layers");
  OptimizeSettings s;
  s.iterations = N;
  s.pupils = 4;
  s.probe_every = every;
  const std::string ck_dir = dir + "/raw";
  fs::create_directories(ck_dir);
  const std::string ck_a = ck_dir + "/soak_a.ck", ck_b = ck_dir + "/soak_b.ck";

  // Run A, sampled.
  std::vector<Sample> samples;
  bool finite = true;
  std::string first_bad;
  const CpuSample c0 = cpu_sample();
  Optimizer a(dev, o, scene, s);
  const ProgressFn watch = [&](const IterationRecord& r, const std::vector<double>& scale) {
    bool ok = std::isfinite(r.loss);
    for (double v : scale) ok = ok && std::isfinite(v) && v > 0;
    if (!ok && finite) first_bad = "iteration " + std::to_string(r.iteration) + ": loss " + std::to_string(r.loss);
    finite = finite && ok;
    if (r.iteration % 500 == 0) a.save_checkpoint(ck_a);
    if (r.iteration == 1 || r.iteration % every == 0) {
      const auto [rss, hwm] = rss_mib();
      samples.push_back({r.iteration, r.wall_s, rss, hwm, device_free_mib(dev), r.loss, r.probe_psnr, open_fds()});
    }
    return true;
  };
  a.run(watch);
  const CpuSample c1 = cpu_sample();
  for (float v : a.phase()) finite = finite && std::isfinite(v);

  // Runs B and C: stop at N/2, checkpoint, resume in a fresh optimizer.
  OptimizeSettings half = s;
  half.iterations = N / 2;
  {
    Optimizer b(dev, o, scene, half);
    b.run();
    b.save_checkpoint(ck_b);
  }
  Optimizer c(dev, o, scene, s);
  c.resume(ck_b);
  c.run();
  const auto pa = a.phase(), pc = c.phase();
  const bool phase_equal = pa.size() == pc.size() && std::memcmp(pa.data(), pc.data(), pa.size() * 4) == 0;
  const bool scale_equal = a.scale() == c.scale();
  bool losses_equal = a.history().size() == c.history().size();
  for (std::size_t i = 0; losses_equal && i < a.history().size(); ++i)
    losses_equal = a.history()[i].loss == c.history()[i].loss;
  double max_dphi = 0;
  for (std::size_t i = 0; i < std::min(pa.size(), pc.size()); ++i)
    max_dphi = std::max(max_dphi, double(std::fabs(pa[i] - pc[i])));
  const bool bit_exact = phase_equal && scale_equal && losses_equal;

  // Memory: growth from the first sample after warm-up (10 % of the run) to the last.
  const Sample& first = samples.front();
  const Sample* warm = &samples.front();
  for (const Sample& x : samples)
    if (x.iteration >= N / 10) {
      warm = &x;
      break;
    }
  const Sample& last = samples.back();
  double rss_max = 0, rss_min = 1e300;
  std::size_t fd_min = SIZE_MAX, fd_max = 0;
  for (const Sample& x : samples) {
    rss_max = std::max(rss_max, x.rss), rss_min = std::min(rss_min, x.rss);
    fd_min = std::min(fd_min, x.fds), fd_max = std::max(fd_max, x.fds);
  }
  const double growth = last.rss - warm->rss;
  // Stable: after warm-up RSS grows by less than 8 MiB over the run (allocator noise, not a per-iteration leak: a
  // leak of one 96×64 RGB float image per iteration would add 350 MiB over 5000 iterations), and no descriptor leaks.
  const bool memory_stable = growth < 8.0 && fd_max == fd_min;
  const bool pass = finite && bit_exact && memory_stable;

  Json rows = Json::array();
  for (const Sample& x : samples) {
    Json r = Json::object();
    r.set("iteration", x.iteration)
        .set("wall_s", x.wall_s)
        .set("rss_mib", x.rss)
        .set("peak_rss_mib", x.hwm)
        .set("open_fds", x.fds)
        .set("loss", x.loss);
    if (std::isfinite(x.probe_psnr)) r.set("probe_psnr_db", x.probe_psnr);
    if (std::isfinite(x.device_free)) r.set("device_free_mib", x.device_free);
    rows.push(r);
  }
  Json summary = Json::object();
  summary.set("iterations", N)
      .set("rows", o.rows)
      .set("cols", o.cols)
      .set("channels", o.channels())
      .set("pupils_per_iteration", s.pupils)
      .set("views", "5x5")
      .set("optimization_s", a.history().back().wall_s)
      .set("iterations_per_s", double(N) / a.history().back().wall_s)
      .set("wall_s_with_probes_and_checkpoints", c1.wall_s - c0.wall_s)
      .set("others_cpu_share", others_cpu_share(c0, c1))
      .set("all_finite", finite)
      .set("first_loss", a.history().front().loss)
      .set("last_loss", a.history().back().loss)
      .set("scale_projections", a.scale_projections())
      .set("rss_first_mib", first.rss)
      .set("rss_after_warmup_mib", warm->rss)
      .set("rss_last_mib", last.rss)
      .set("rss_min_mib", rss_min)
      .set("rss_max_mib", rss_max)
      .set("rss_growth_after_warmup_mib", growth)
      .set("peak_rss_mib", rss_mib().second)
      .set("open_fds_min", fd_min)
      .set("open_fds_max", fd_max)
      .set("device_memory", std::isfinite(first.device_free)
                                ? "CL_DEVICE_GLOBAL_FREE_MEMORY_AMD sampled (rows.device_free_mib)"
                                : "not reported by this driver; PoCL CPU buffers are host memory, inside RSS")
      .set("resume_at", N / 2)
      .set("resume_bit_exact", bit_exact)
      .set("resume_phase_equal", phase_equal)
      .set("resume_scale_equal", scale_equal)
      .set("resume_losses_equal", losses_equal)
      .set("resume_max_abs_phase_diff", max_dphi)
      .set("memory_stable", memory_stable)
      .set("pass", pass);
  if (!first_bad.empty()) summary.set("first_non_finite", first_bad);
  Json doc = Json::object();
  doc.set("bench", "soak").set("schema", 1).set("meta", m).set("summary", summary).set("rows", rows);
  atomic_write(dir + "/soak.json", doc.dump(2) + "\n");

  std::ostringstream md;
  md << "## Soak: " << N << " SLFH iterations\n\n"
     << md_device_line(dev) << "\n\n"
     << "Built-in scene `layers`, 5×5 views, " << o.rows << "×" << o.cols << " RGB SLM, B = " << s.pupils
     << ", probe PSNR every " << every << " iterations, a checkpoint every 500 (as `holocl optimize --checkpoint`). "
     << "Memory sampled every " << every << " iterations from /proc/self/status; other processes used "
     << percent(others_cpu_share(c0, c1)) << " of the CPUs meanwhile. Then a second run stopped at " << N / 2
     << ", checkpointed, and a fresh optimizer resumed from the file to " << N << ".\n\n";
  MdTable t({"check", "result"});
  t.row({"every loss, scale and phase value finite", finite ? "yes" : "NO: " + first_bad});
  t.row({"loss, first → last iteration", sci(a.history().front().loss) + " → " + sci(a.history().back().loss)});
  t.row({"speed", fmt(double(N) / a.history().back().wall_s) + " it/s (" + fmt(a.history().back().wall_s) +
                      " s of optimization)"});
  t.row({"RSS after warm-up (iteration " + std::to_string(warm->iteration) + ") → last",
         fmt(warm->rss) + " → " + fmt(last.rss) + " MiB (" + fmt(growth) + " MiB)"});
  t.row({"RSS min / max over the run", fmt(rss_min) + " / " + fmt(rss_max) + " MiB"});
  t.row({"peak RSS (VmHWM, whole bench)", fmt(rss_mib().second) + " MiB"});
  t.row({"open file descriptors",
         std::to_string(fd_min) + (fd_min == fd_max ? " throughout" : " to " + std::to_string(fd_max))});
  t.row({"device memory", std::isfinite(first.device_free)
                              ? fmt(first.device_free) + " → " + fmt(last.device_free) + " MiB free"
                              : "not reported by the driver (PoCL: host memory, inside RSS)"});
  t.row({"resumed at " + std::to_string(N / 2) + ", bit for bit equal to the straight run",
         bit_exact ? "yes (phase, scale and all " + std::to_string(N) + " losses)"
                   : "NO (max |Δφ| " + sci(max_dphi) + " rad)"});
  t.row({"scale steps kept from crossing 0", std::to_string(a.scale_projections())});
  md << t.str() << "\nVerdict: " << (pass ? "pass" : "FAIL") << ". Rerun: `build/bench/bench_soak"
     << (quick ? " --quick" : "") << "`.\n";
  atomic_write(dir + "/soak.md", md.str());
  std::cout << md.str();
  std::error_code ec;
  fs::remove(ck_a, ec);
  fs::remove(ck_b, ec);
  return pass ? 0 : 1;
}

int main(int argc, char** argv) {
  return guarded_main("bench_soak", [&] { return run(argc, argv); });
}

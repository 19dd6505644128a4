// bench_pruning: what pupil-band-limited evaluation saves. Per pupil diameter: the marginal cost of one more
// pupil, (t(B = 4) − t(B = 1))/3, with pruning off and on; and a whole SLFH loss-and-gradient with the default
// pupil sampler (B = 4). Same inputs, same kernels, same FFT backend; targets are a fixed image copied per pupil.
#include "bench_common.hpp"

namespace bc = boost::compute;
using namespace holocl;
using namespace holocl::bench;

int run(int argc, char** argv) {
  Cli cli("bench_pruning", "Pupil-band-limited evaluation: per-pupil and per-iteration speed-up against pupil size.");
  cli.add_common();
  add_slm_size_options(cli, 1080, 1920, 540, 960);
  cli.value("max-fraction", "F", "prune pupils whose small grid has at most this share of the pixels (≤ 0.5; "
                                 "default the model's); 0.5 measures the pruned path at every size it can take");
  if (!cli.parse(argc, argv)) return 0;
  Device dev = Device::select(cli.get("device"));
  if (printed_slug(cli, dev)) return 0;
  const bool quick = cli.has("quick");
  const Optics o = slm_optics(cli, 1080, 1920, 540, 960);
  const int reps = quick ? 5 : 10;
  const std::string dir = results_dir(cli, dev);
  Json m = meta(dev, cli, "pruning");
  CoherentModel model(dev, o, Precision::f32);
  double max_fraction = model.prune_max_fraction();
  if (cli.has("max-fraction")) {
    const std::string v = cli.get("max-fraction");
    char* end = nullptr;
    max_fraction = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !(max_fraction >= 0 && max_fraction <= 0.5))
      throw Error("--max-fraction", "expected a number in [0, 0.5], got '" + v + "'");
  }
  Rng rng(1);
  std::vector<float> ph(model.image_size()), tg(model.image_size());
  for (auto& v : ph) v = float(M_PI * rng.normal());
  for (auto& v : tg) v = float(0.5 * rng.uniform());
  bc::buffer phase = model.make_image(), grad = model.make_image(), target = model.make_image();
  dev.queue().enqueue_write_buffer(phase, 0, ph.size() * 4, ph.data());
  dev.queue().enqueue_write_buffer(target, 0, tg.size() * 4, tg.data());
  const TargetFn targets = [&](std::size_t, const Pupil&, bc::buffer& t) {
    dev.queue().enqueue_copy_buffer(target, t, 0, 0, model.image_size() * 4);
  };
  const std::vector<double> scale(o.channels(), 1.0);
  auto time_lg = [&](const std::vector<Pupil>& pupils) {
    model.loss_and_gradient(phase, scale, pupils, targets, grad);  // warm-up: kernels and small plans
    dev.queue().finish();
    std::vector<double> ms;
    for (int r = 0; r < reps; ++r) {
      const double t0 = now_ms();
      model.loss_and_gradient(phase, scale, pupils, targets, grad);
      dev.queue().finish();
      ms.push_back(now_ms() - t0);
    }
    return stats(ms);
  };
  const double Eb = o.eyebox_min_mm();
  Json rows = Json::array();
  MdTable t({"pupil d", "small grid", "share of pixels", "per pupil, off (ms)", "per pupil, on (ms)", "speed-up"});
  const std::vector<std::pair<double, std::string>> sizes{
      {1.0 / 16, "E_b/16"}, {1.0 / 8, "E_b/8"}, {3.0 / 16, "3E_b/16"}, {1.0 / 4, "E_b/4"}, {1.0 / 2, "E_b/2"}};
  for (const auto& [frac, label] : sizes) {
    Pupil p;
    p.x = 0.1 * Eb;
    p.y = -0.05 * Eb;
    p.z = 10;
    p.d = frac * Eb;
    const std::vector<Pupil> one{p}, four{p, p, p, p};
    double per[2];
    for (int on : {0, 1}) {
      model.set_pruning(on, max_fraction);
      std::cerr << "bench_pruning: d = E_b·" << frac << ", pruning " << (on ? "on" : "off") << "\n";
      const Stats s1 = time_lg(one), s4 = time_lg(four);
      per[on] = (s4.median - s1.median) / 3;
    }
    const PrunePlan plan = model.prune_plan(p);
    const std::string grid = plan.pruned ? std::to_string(plan.rows) + "×" + std::to_string(plan.cols) : "full";
    rows.push(Json::object()
                  .set("case", "per_pupil")
                  .set("d_over_Eb", frac)
                  .set("small_rows", plan.rows)
                  .set("small_cols", plan.cols)
                  .set("pruned", plan.pruned)
                  .set("pixel_share", double(plan.rows * plan.cols) / double(o.rows * o.cols))
                  .set("per_pupil_ms_off", per[0])
                  .set("per_pupil_ms_on", per[1])
                  .set("speedup", per[0] / per[1])
                  .set("time_unit", "ms"));
    t.row({label, grid, fmt(double(plan.rows * plan.cols) / double(o.rows * o.cols)), fmt(per[0]), fmt(per[1]),
           fmt(per[0] / per[1])});
  }
  PupilSampler sampler(o, SamplerSettings{}, 7);
  const std::vector<Pupil> batch = sampler.sample(4);
  double it[2];
  Stats st[2];
  for (int on : {0, 1}) {
    model.set_pruning(on, max_fraction);
    st[on] = time_lg(batch);
    it[on] = st[on].median;
  }
  std::size_t pruned = 0;
  for (const Pupil& p : batch) pruned += model.prune_plan(p).pruned;
  rows.push(Json::object()
                .set("case", "iteration_default_sampler")
                .set("pupils", 4)
                .set("pruned_pupils", pruned)
                .set("median_ms_off", it[0])
                .set("median_ms_on", it[1])
                .set("min_ms_off", st[0].min)
                .set("min_ms_on", st[1].min)
                .set("speedup", it[0] / it[1])
                .set("time_unit", "ms"));
  Json root = Json::object();
  root.set("bench", "pruning").set("schema", 1).set("meta", m).set("max_fraction", max_fraction).set("rows", rows);
  std::ostringstream md;
  md << "## Pupil-band-limited evaluation at " << o.rows << "×" << o.cols << "×" << o.channels() << " (bench_pruning)\n\n"
     << md_device_line(dev) << "\n\n"
     << "Per pupil: (t(B = 4) − t(B = 1))/3 of `loss_and_gradient` (FFT " << to_string(model.fft_backend())
     << ", float), the marginal cost of one more pupil of diameter d at (0.1, −0.05)·E_b, z = 10 mm, medians of " << reps
     << ", pruning below " << fmt(max_fraction) << " of the pixels. With pruning its inverse FFT, residual, FFT "
     << "back and accumulation run on the small grid; the target's low-pass costs its row FFTs (half length: the "
     << "target is real) and the band columns' FFTs. Targets are a fixed image copied per pupil (the refocus is the "
     << "same either way).\n\n"
     << t.str() << "\nWhole `loss_and_gradient` with the default sampler (B = 4, d ~ U[E_b/8, E_b/2], " << pruned
     << " of 4 pupils pruned): " << fmt(it[0]) << " ms off, " << fmt(it[1]) << " ms on, speed-up "
     << fmt(it[0] / it[1]) << "×.\n";
  atomic_write(dir + "/pruning.json", root.dump(2, true) + "\n");
  atomic_write(dir + "/pruning.md", md.str());
  std::cout << md.str() << "\nwrote " << dir << "/pruning.json and pruning.md\n";
  return 0;
}

int main(int argc, char** argv) { return guarded_main("bench_pruning", [&] { return run(argc, argv); }); }

// holocl view: the intensity a camera sees through one pupil, from an SLM phase map.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <random>

#include "cli.hpp"
#include "holocl/holocl.hpp"

namespace bc = boost::compute;

namespace holocl::cli {
namespace {

int view(int argc, char** argv) {
  Args args("view", "--phase PHASE.exr --pupil x=MM,y=MM,z=MM,d=MM [--optics OPTICS.json] --out IMAGE.exr");
  args.required("phase", "SLM phase: float32 EXR, one channel per colour (R, G, B or Y) in radians, sized as the SLM");
  args.required("pupil", "pupil centre x, y (mm, Fourier plane), focus z (mm, SLM space) and diameter d (mm)");
  args.option("optics", "optics JSON (default: the optics stored in PHASE.exr, else the built-in prototype)");
  args.required("out", "output EXR: intensity per colour, float32, no scale applied");
  args.option("precision", "float or double", "float");
  args.option("fft", "FFT backend: auto, clfft, vkfft or fftw", "auto");
  args.option("device", "device filter (else $HOLOCL_DEVICE)");
  args.option("frame", "show frame K alone of a multi-frame phase (default: the mean intensity of all frames)");
  if (!args.parse(argc, argv)) return 0;

  // Every input is read and checked before a device is touched.
  const Pupil pupil = parse_pupil(args.get("pupil"));
  Optics given;
  if (args.has("optics")) given = Optics::load(args.get("optics"));
  // Single- or multi-frame (frame0 … frame<K−1> parts), checked against the optics.
  PhaseFile pf = read_phase_exr(args.get("phase"), args.has("optics") ? &given : nullptr);
  const Optics& optics = pf.optics;
  std::vector<std::string> want;
  for (std::size_t c = 0; c < optics.channels(); ++c) want.push_back(optics.channel_name(c));
  std::optional<std::size_t> frame;
  if (args.has("frame")) {
    frame = std::size_t(args.get_int("frame", 0, 1000000));
    if (*frame >= pf.frames)
      throw Error("--frame", args.get("phase") + " holds " + std::to_string(pf.frames) + " frame(s): expected 0 to " +
                                 std::to_string(pf.frames - 1) + ", got " + std::to_string(*frame));
  }
  pupil.validate(optics, "--pupil");
  const Precision prec = parse_precision(args.get("precision"), "--precision");
  const FftBackend fft = parse_fft_backend(args.get("fft"), "--fft");
  const std::string out_path = args.get("out");
  check_output_file(out_path, "--out");

  Device dev = Device::select(args.get("device"));
  const double t0 = now_s();
  CoherentModel model(dev, optics, prec, fft, pf.frames);
  bc::buffer phase_buf = model.make_phase(pf.phase), img = model.make_image();
  if (optics.slm.fringing()) {  // the display's fringing, applied to the driven phase the file holds
    SlmModel slm(dev, optics, prec, pf.frames);
    bc::buffer driven = phase_buf;
    phase_buf = model.make_phase();
    slm.fringe(driven, phase_buf);
  }
  const double t1 = now_s();
  model.set_phase(phase_buf);
  if (frame)
    model.view_frame(*frame, pupil, img);
  else
    model.view(pupil, img);
  Image out(optics.rows, optics.cols, want);
  if (prec == Precision::f64) {
    std::vector<double> d(model.image_size());
    dev.queue().enqueue_read_buffer(img, 0, d.size() * 8, d.data());
    std::copy(d.begin(), d.end(), out.data.begin());
  } else {
    dev.queue().enqueue_read_buffer(img, 0, out.data.size() * 4, out.data.data());
  }
  const double t2 = now_s();
  for (float v : out.data)
    if (!std::isfinite(v)) throw Error("holocl view", "the simulated image has a non-finite value");
  ExrAttributes oa;
  oa.strings["holocl.pupil"] = pupil.to_string();
  if (pf.frames > 1)
    oa.strings["holocl.frames"] = frame ? "frame " + std::to_string(*frame) : "mean of " + std::to_string(pf.frames);
  oa.strings["holocl.optics"] = optics.to_json();
  write_exr(out_path, out, oa);
  std::fprintf(
      stderr,
      "view: %zux%zu×%zu %s on %s (fft %s): %.1f ms (setup incl. kernel/plan load %.1f ms), peak RSS %.0f MiB\n",
      optics.rows, optics.cols, optics.channels(), to_string(prec), dev.info().name.c_str(),
      to_string(model.fft_backend()), 1e3 * (t2 - t1), 1e3 * (t1 - t0), peak_rss_mib());
  std::cout << "wrote " << out_path << "\n";
  return 0;
}
int phase(int argc, char** argv) {
  Args args("phase", "[--optics OPTICS.json] [--sigma RAD] [--seed S] --out PHASE.exr");
  args.option("optics", "optics JSON (default: the built-in prototype)");
  args.option("sigma", "standard deviation of the N(0, σ) phase in radians; 0 gives a constant phase",
              "3.14159265358979");
  args.option("seed", "random seed", "1");
  args.required("out", "output phase EXR (float32 radians, one channel per colour)");
  if (!args.parse(argc, argv)) return 0;
  check_output_file(args.get("out"), "--out");
  Optics optics = args.has("optics") ? Optics::load(args.get("optics")) : Optics{};
  const double sigma = args.get_double("sigma", 0, 1e3);
  std::mt19937_64 rng(std::uint64_t(args.get_int("seed", 0, (1ll << 62))));
  std::normal_distribution<double> g(0, 1);
  std::vector<std::string> names;
  for (std::size_t c = 0; c < optics.channels(); ++c) names.push_back(optics.channel_name(c));
  Image img(optics.rows, optics.cols, names);
  for (float& v : img.data) v = float(sigma * g(rng));
  ExrAttributes a;
  a.strings["holocl.optics"] = optics.to_json();
  write_exr(args.get("out"), img, a);
  std::cout << "wrote " << args.get("out") << "\n";
  return 0;
}
HOLOCL_VERB("phase", "write a random N(0, σ) or constant SLM phase map", phase);

HOLOCL_VERB("view", "the image seen through one pupil (x, y, z, d) from an SLM phase", view);

}  // namespace
}  // namespace holocl::cli

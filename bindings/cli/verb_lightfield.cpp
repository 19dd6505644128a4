// holocl scene: a built-in procedural light field; holocl refocus: the target a pupil sees in a light field.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli.hpp"
#include "holocl/holocl.hpp"

namespace holocl::cli {
namespace {

int scene(int argc, char** argv) {
  Args args("scene", "--builtin NAME --views N --size HxW [--optics OPTICS.json] [--seed S] --out LF.exr");
  std::string names;
  for (const auto& n : builtin_scenes()) names += (names.empty() ? "" : ", ") + n;
  args.required("builtin", "built-in scene: " + names);
  args.required("views", "views per axis N (N×N), or RxC; at least 2 per axis");
  args.required("size", "light-field pixels HxW; the SLM size the scene is made for (overrides the optics' SLM)");
  args.option("optics",
              "optics JSON (default: the built-in prototype): pitch, f1, and the blue eyebox for the baseline");
  args.option("seed", "random seed of the layout and textures", "1");
  args.option("depth", "depth in mm of the single plane of scene 'plane'", "5");
  args.option("compression", "EXR compression, all lossless: none (fastest), zip or piz", "none");
  args.required("out", "output light-field EXR (multi-part, one part per view)");
  if (!args.parse(argc, argv)) return 0;

  const double t0 = now_s();
  Optics optics = args.has("optics") ? Optics::load(args.get("optics")) : Optics{};
  const auto [vr, vc] = parse_dims(args.get("views"), "--views", true, 2, 64);
  const auto [rows, cols] = parse_dims(args.get("size"), "--size", false, 16, 16384);
  optics.rows = rows;
  optics.cols = cols;
  optics.validate();
  if (optics.channels() != 3 && optics.channels() != 1)
    throw Error(args.has("optics") ? args.get("optics") : "optics",
                "has " + std::to_string(optics.channels()) + " wavelengths; built-in scenes are RGB (3) or grey (1)");
  SceneOptions so;
  so.rows = rows;
  so.cols = cols;
  so.seed = std::uint64_t(args.get_int("seed", 0, (1ll << 62)));
  so.plane_z_mm = args.get_double("depth", -50, 50);
  so.channels = optics.channels();
  const std::string name = args.get("builtin");
  const auto known = builtin_scenes();
  if (std::find(known.begin(), known.end(), name) == known.end())
    throw Error("--builtin", "unknown scene '" + name + "'; expected one of " + names);
  const LightFieldGeometry geometry = LightFieldGeometry::for_optics(optics, vr, vc);
  const std::string out = args.get("out");
  check_output_file(out, "--out");
  const LightFieldCompression compression = parse_compression(args.get("compression"), "--compression");

  const double t1 = now_s();
  Scene sc = make_scene(name, so, geometry);
  double zmin = 1e300, zmax = -1e300;
  for (const auto& L : sc.layers) zmin = std::min(zmin, L.z_mm), zmax = std::max(zmax, L.z_mm);
  const double t2 = now_s();
  LightField lf = render_scene(sc, geometry);
  const std::size_t layers = sc.layers.size();
  sc = Scene();  // the textures are no longer needed: free them before the file is written
  const double t3 = now_s();
  ExrAttributes extra;
  extra.strings["holocl.scene"] =
      name + " seed=" + args.get("seed") + (name == "plane" ? " depth=" + args.get("depth") : "");
  extra.strings["holocl.optics"] = optics.to_json();
  write_lightfield(out, lf, extra, compression);
  const double t4 = now_s();
  double mean = 0, peak = 0;
  for (float v : lf.data()) mean += v, peak = std::max(peak, double(v));
  mean /= double(lf.data().size());
  std::fprintf(stderr,
               "scene: %s, %zux%zu views of %zux%zu %s, baseline %.4f mm, %zu layers at %.2f..%.2f mm; mean %.3f, "
               "max %.3f\n  generate %.2f s, render %.2f s, write %.2f s, total %.2f s; peak RSS %.0f MiB\n",
               name.c_str(), vr, vc, rows, cols, lf.channel_count() == 3 ? "RGB" : "grey", geometry.baseline_mm, layers,
               zmin, zmax, mean, peak, t2 - t1, t3 - t2, t4 - t3, t4 - t0, peak_rss_mib());
  std::cout << "wrote " << out << "\n";
  return 0;
}
HOLOCL_VERB("scene", "write a built-in procedural light field (layered planes at 0..20 mm) as EXR", scene);

int refocus(int argc, char** argv) {
  Args args("refocus", "--lightfield LF.exr --pupil x=MM,y=MM,z=MM,d=MM [--optics OPTICS.json] --out T.exr");
  args.required("lightfield", "light field: a multi-part EXR, or a folder of r<i>_c<j>.exr files");
  args.required("pupil", "pupil centre x, y (mm, Fourier plane), focus z (mm, SLM space) and diameter d (mm)");
  args.option("optics",
              "optics JSON (default: the optics stored in the light field by 'holocl scene', else the "
              "light field's own grid, f1 and the prototype's wavelengths)");
  args.option("border", "how shifted views are read beyond their edges: clamp, zero or wrap", "clamp");
  args.option("precision", "float or double", "float");
  args.option("device", "device filter (else $HOLOCL_DEVICE)");
  args.required("out", "output EXR: float32, one channel per colour (R G B or Y), not normalized (Σw·L)");
  if (!args.parse(argc, argv)) return 0;

  // Every input is read and checked before a device is touched.
  const double t0 = now_s();
  const Pupil pupil = parse_pupil(args.get("pupil"));
  const Border border = parse_border(args.get("border"), "--border");
  const Precision prec = parse_precision(args.get("precision"), "--precision");
  const std::string path = args.get("lightfield"), out = args.get("out");
  check_output_file(out, "--out");
  Optics optics;
  ExrAttributes attrs;
  LightField lf;
  if (args.has("optics")) {
    optics = Optics::load(args.get("optics"));
    lf = read_lightfield(path, &optics, &attrs);
  } else {
    const Optics prototype;
    lf = read_lightfield(path, &prototype, &attrs);
    optics = optics_for_lightfield(lf, attrs, path);
  }
  const double t1 = now_s();
  lf = conform(std::move(lf), optics, path);
  pupil.validate(optics, "--pupil");
  const auto weights = view_weights(lf.geometry(), pupil, "--pupil");
  if (weights.empty())
    throw Error("--pupil", "pupil " + pupil.to_string() + " lies more than one baseline (" +
                               std::to_string(lf.geometry().baseline_mm) + " mm) beyond the outermost views");
  double sum_w = 0;
  for (const auto& w : weights) sum_w += w.weight;

  Device dev = Device::select(args.get("device"));
  const double t2 = now_s();
  RefocusOptions ro;
  ro.border = border;
  ro.channels = optics.channels();
  const bool replicated = lf.channel_count() == 1 && optics.channels() > 1;
  Refocuser refocuser(dev, std::move(lf), prec, ro);  // takes the views: one copy in memory, not two
  const double t3 = now_s();
  Image img = refocuser.refocus_image(pupil);
  const double t4 = now_s();
  for (float v : img.data)
    if (!std::isfinite(v)) throw Error("holocl refocus", "the refocused image has a non-finite value");
  ExrAttributes oa;
  oa.strings["holocl.pupil"] = pupil.to_string();
  oa.strings["holocl.optics"] = optics.to_json();
  oa.strings["holocl.refocus.border"] = to_string(border);
  oa.floats["holocl.refocus.sum_weights"] = sum_w;
  write_exr(out, img, oa);
  const double t5 = now_s();
  const double b = refocuser.geometry().baseline_mm;
  std::fprintf(stderr,
               "refocus: %zux%zu views of %zux%zu, pupil %s: %zu views touched, sum of weights %.4f (pi d^2/(4 b^2) "
               "= %.4f inside the hull)%s\n  read %.2f s, conform+weights %.2f s, upload %.2f s, refocus %.1f ms "
               "(%s, border %s, kernel build in upload), write %.2f s, total %.2f s; peak RSS %.0f MiB\n",
               refocuser.geometry().view_rows, refocuser.geometry().view_cols, refocuser.rows(), refocuser.cols(),
               pupil.to_string().c_str(), weights.size(), sum_w, 3.14159265358979 * pupil.d * pupil.d / (4 * b * b),
               replicated ? "; grey light field replicated to every colour" : "", t1 - t0, t2 - t1, t3 - t2,
               1e3 * (t4 - t3), to_string(prec), to_string(border), t5 - t4, t5 - t0, peak_rss_mib());
  std::cout << "wrote " << out << "\n";
  return 0;
}
HOLOCL_VERB("refocus", "the target a pupil (x, y, z, d) sees in a light field (pupil-weighted shift-and-add)", refocus);

}  // namespace
}  // namespace holocl::cli

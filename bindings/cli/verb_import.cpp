// holocl import: a folder of per-view images (HCI benchmark and similar) → a light-field EXR (docs/import.md).
#include <cstdio>
#include <iostream>
#include <map>

#include "cli.hpp"
#include "holocl/holocl.hpp"
#include "holocl/import.hpp"

namespace holocl::cli {
namespace {

// The library names its settings import.<field>; the user typed options.
const std::map<std::string, std::string>& option_of() {
  static const std::map<std::string, std::string> m = {{"import.folder", "--folder"},
                                                       {"import.pattern", "--pattern"},
                                                       {"import.grid", "--grid"},
                                                       {"import.index_base", "--base"},
                                                       {"import.bit_depth", "--bit-depth"},
                                                       {"import.baseline_mm", "--baseline"},
                                                       {"import.zero_disparity_px", "--zero-disparity"},
                                                       {"import.disparity_range", "--disparity-range"},
                                                       {"import.view_step", "--view-step"},
                                                       {"import.block", "--view-block"},
                                                       {"import.fit", "--fit"}};
  return m;
}

// What the import did, on stderr: files, grid, views, fit, baseline, pitch, the disparity-to-depth map, times.
void print_import_report(const ImportResult& r, const ImportSettings& s, double read_s, double write_s) {
  const LightField& lf = r.lightfield;
  std::fprintf(stderr,
               "import: %zu files (%s%s, %s decoding) of %zux%zu from a %zux%zu grid -> %zux%zu views of %zux%zu %s "
               "(fit %s), baseline %.4f mm, pitch %.3f um\n",
               r.files.size(), to_string(r.format),
               r.bit_depth ? (" " + std::to_string(r.bit_depth) + "-bit").c_str() : "", to_string(r.transfer),
               r.source_rows, r.source_cols, r.grid_rows, r.grid_cols, lf.view_rows(), lf.view_cols(), lf.rows(),
               lf.cols(), lf.channel_count() == 3 ? "RGB" : "grey", to_string(s.fit), lf.geometry().baseline_mm,
               lf.geometry().pitch_um);
  std::fprintf(stderr, "import: z = (d - %g) * %.5f mm per pixel of disparity", r.zero_disparity_px,
               r.mm_per_disparity_px);
  if (r.depth_range_mm)
    std::fprintf(stderr, "; disparity %.4g..%.4g px -> depth range %.4g..%.4g mm (%s)\n", r.disparity_range->first,
                 r.disparity_range->second, r.depth_range_mm->first, r.depth_range_mm->second, kDepthRangeAttribute);
  else
    std::fprintf(stderr, "; no disparity range given: no depth range stored (optimize will use 0..20 mm)\n");
  std::fprintf(stderr, "import: read %.2f s, write %.2f s; peak RSS %.0f MiB\n", read_s, write_s, peak_rss_mib());
}

int import_verb(int argc, char** argv) {
  Args a(
      "import",
      "--folder DIR --pattern 'input_Cam{index:03}.png' [--grid RxC] [--optics OPTICS.json | --size HxW] "
      "[--zero-disparity D] [--disparity-range MIN:MAX | --disparity-map MAP.pfm] [--fit crop|resample] --out LF.exr");
  a.required("folder", "folder of per-view images (PNG 8/16-bit, JPEG or EXR; the format is read from each file)");
  a.required("pattern",
             "file names: {row} and {col}, or {index} = row*cols + col, each optionally zero-padded "
             "({index:03}); e.g. input_Cam{index:03}.png or {row:02}_{col:02}.png");
  a.option("grid", "the file grid RxC (or N) as the pattern counts it (required for {index}; else from the files)");
  a.option("base", "0 or 1: the number of the first row, column or index in the names", "0");
  a.flag("transpose", "the pattern's row field runs along holocl's view columns (applied first)");
  a.flag("flip-rows", "view rows run bottom to top in the names (applied after --transpose)");
  a.flag("flip-cols", "view columns run right to left in the names (applied after --transpose)");
  a.option("bit-depth", "demand 8- or 16-bit PNG/JPEG samples (error otherwise; default: either)");
  a.option("transfer", "auto (sRGB decoding for PNG/JPEG, linear for EXR), srgb or linear", "auto");
  a.option("optics",
           "optics JSON: the SLM (size, pitch), f1 and wavelengths (default: the prototype, with the SLM "
           "the size of the views unless --size is given)");
  a.option("size", "SLM size HxW (overrides the optics' rows and cols)");
  a.option("baseline",
           "view spacing of the file grid in the Fourier plane, mm (default: the blue eyebox / (views - 1))");
  a.option("zero-disparity", "disparity (pixels per view step) of the plane put at z = 0", "0");
  a.option("disparity-range", "the scene's disparity range MIN:MAX in pixels per view step");
  a.option("disparity-map", "PFM disparity map of the centre view; its range is the scene's");
  a.option("view-step", "keep every K-th view about the centre (the baseline grows by K)", "1");
  a.option("view-block", "then keep the central block N or RxC of views (the baseline stays)");
  a.option("fit",
           "views larger or smaller than the SLM: crop (centre crop) or resample (crop to the SLM's aspect "
           "ratio, then resample); none demands the SLM's size",
           "none");
  a.option("compression", "EXR compression, all lossless: none (fastest), zip or piz", "none");
  a.required("out", "output light-field EXR (multi-part, one part per view)");
  if (!a.parse(argc, argv)) return 0;

  const double t0 = now_s();
  ImportSettings s;
  s.folder = a.get("folder");
  s.pattern = a.get("pattern");
  if (a.has("grid")) std::tie(s.grid_rows, s.grid_cols) = parse_dims(a.get("grid"), "--grid", true, 2, 1024);
  s.index_base = int(a.get_int("base", 0, 1));
  s.transpose = a.is_set("transpose");
  s.flip_rows = a.is_set("flip-rows");
  s.flip_cols = a.is_set("flip-cols");
  if (a.has("bit-depth")) {
    s.bit_depth = int(a.get_int("bit-depth", 8, 16));
    if (s.bit_depth != 8 && s.bit_depth != 16)
      throw Error("--bit-depth", "expected 8 or 16, got " + a.get("bit-depth"));
  }
  s.transfer = parse_transfer(a.get("transfer"), "--transfer");
  if (a.has("optics")) s.optics = Optics::load(a.get("optics"));
  if (a.has("size")) std::tie(s.optics.rows, s.optics.cols) = parse_dims(a.get("size"), "--size", false, 16, 16384);
  if (a.has("baseline")) s.baseline_mm = a.get_double("baseline", 1e-6, 1e6);
  s.zero_disparity_px = a.get_double("zero-disparity", -1e6, 1e6);
  if (a.has("disparity-range")) s.disparity_range = parse_range(a.get("disparity-range"), "--disparity-range");
  if (a.has("disparity-map")) s.disparity_map = a.get("disparity-map");
  if (a.has("disparity-range") && a.has("disparity-map"))
    throw Error("--disparity-range", "give a disparity range or --disparity-map, not both");
  s.view_step = std::size_t(a.get_int("view-step", 1, 1024));
  if (a.has("view-block"))
    std::tie(s.block_rows, s.block_cols) = parse_dims(a.get("view-block"), "--view-block", true, 2, 1024);
  s.fit = parse_spatial_fit(a.get("fit"), "--fit");
  const LightFieldCompression compression = parse_compression(a.get("compression"), "--compression");
  const std::string out = a.get("out");

  // Without --optics or --size the SLM is the views' size (as for a light field without stored optics).
  s.slm_from_views = !a.has("optics") && !a.has("size");
  ImportResult r;
  try {
    r = import_lightfield(s);
  } catch (const Error& e) {
    auto it = option_of().find(e.where());
    if (it == option_of().end()) throw;
    throw Error(it->second, e.message());
  }
  const double t1 = now_s();
  const ExrAttributes attrs = r.attributes(s);
  if (r.depth_range_mm)
    write_lightfield_with_depth_range(out, r.lightfield, *r.depth_range_mm, attrs, compression);
  else
    write_lightfield(out, r.lightfield, attrs, compression);
  const double t2 = now_s();
  print_import_report(r, s, t1 - t0, t2 - t1);
  std::cout << "wrote " << out << "\n";
  return 0;
}
HOLOCL_VERB("import", "a folder of per-view images (PNG, JPEG, EXR) -> a light-field EXR with its depth range",
            import_verb);

}  // namespace
}  // namespace holocl::cli

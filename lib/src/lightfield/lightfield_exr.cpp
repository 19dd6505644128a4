// The light-field OpenEXR container (lightfield.hpp): one part per view, or a folder of per-view files.
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFloatVectorAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>
#include <ImfVecAttribute.h>

#include <Iex.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <regex>
#include <exception>
#include <thread>

#include "io/exr_guard.hpp"
#include "holocl/detail/atomic_file.hpp"
#include "holocl/detail/enum_names.hpp"
#include "holocl/error.hpp"
#include "holocl/lightfield.hpp"

namespace fs = std::filesystem;

namespace holocl {

namespace {

const char* const kViews = "lightfield.views";
const char* const kBaseline = "lightfield.baseline_mm";
const char* const kPitch = "lightfield.pitch_um";
const char* const kF1 = "lightfield.f1_mm";

// OpenEXR compresses and decompresses line blocks on its global pool, which is empty unless someone sizes it; a
// 1.1 GiB light field is worth both cores.
void ensure_exr_threads() {
  if (Imf::globalThreadCount() == 0) Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency())));
}

// The centre view goes first, so tools that show a file's first part show the centre view.
std::pair<std::size_t, std::size_t> centre_view(const LightFieldGeometry& g) {
  return {(g.view_rows - 1) / 2, (g.view_cols - 1) / 2};
}

// "r<i>_c<j>" with decimal indices and no leading zeros (so that r1_c2 and r01_c02 cannot both name one view).
bool parse_view_name(const std::string& s, std::size_t& i, std::size_t& j) {
  static const std::regex re("r(0|[1-9][0-9]{0,5})_c(0|[1-9][0-9]{0,5})");
  std::smatch m;
  if (!std::regex_match(s, m, re)) return false;
  i = std::stoul(m[1].str());
  j = std::stoul(m[2].str());
  return true;
}

const Imf::Attribute* find_attribute(const Imf::Header& h, const char* name) {
  auto it = h.find(name);
  return it == h.end() ? nullptr : &it.attribute();
}

// One view's header, checked on its own.
struct PartHeader {
  std::string label;  // "part 3 (view r1_c2)" or "r1_c2.exr"
  std::optional<std::pair<std::size_t, std::size_t>> view;
  std::optional<std::pair<std::size_t, std::size_t>> views;  // lightfield.views
  std::optional<double> baseline, pitch, f1;
  int min_x = 0, min_y = 0;
  std::size_t rows = 0, cols = 0;
  std::vector<std::string> channels;  // R, G, B order, or the single channel
};

PartHeader parse_header(const Imf::Header& h, const std::string& path, const std::string& label) {
  PartHeader p;
  p.label = label;
  auto fail = [&](const std::string& msg) { return Error(path, label + ": " + msg); };
  if (const Imf::Attribute* a = find_attribute(h, "view")) {
    auto* s = dynamic_cast<const Imf::StringAttribute*>(a);
    if (!s) throw fail("attribute 'view' must be a string");
    std::size_t i = 0, j = 0;
    if (!parse_view_name(s->value(), i, j)) throw fail("attribute 'view' is '" + s->value() + "', expected r<i>_c<j>");
    p.view = std::pair{i, j};
  }
  if (const Imf::Attribute* a = find_attribute(h, kViews)) {
    auto* v = dynamic_cast<const Imf::V2iAttribute*>(a);
    if (!v) throw fail(std::string("attribute ") + kViews + " must be a V2i (rows, cols)");
    if (v->value().x < 2 || v->value().y < 2 || v->value().x > 1024 || v->value().y > 1024)
      throw fail(std::string("attribute ") + kViews + " is (" + std::to_string(v->value().x) + ", " +
                 std::to_string(v->value().y) + "), expected 2 to 1024 views per axis");
    p.views = std::pair{std::size_t(v->value().x), std::size_t(v->value().y)};
  }
  auto length = [&](const char* name, std::optional<double>& out) {
    const Imf::Attribute* a = find_attribute(h, name);
    if (!a) return;
    auto* f = dynamic_cast<const Imf::FloatAttribute*>(a);
    if (!f) throw fail(std::string("attribute ") + name + " must be a float");
    if (!std::isfinite(f->value()) || f->value() <= 0)
      throw fail(std::string("attribute ") + name + " must be positive and finite, got " + std::to_string(f->value()));
    out = f->value();
  };
  length(kBaseline, p.baseline);
  length(kPitch, p.pitch);
  length(kF1, p.f1);
  const auto dw = h.dataWindow();
  const long w = long(dw.max.x) - dw.min.x + 1, hgt = long(dw.max.y) - dw.min.y + 1;
  if (w <= 0 || hgt <= 0 || w > 65536 || hgt > 65536)
    throw fail("data window of " + std::to_string(w) + "×" + std::to_string(hgt) + " pixels is not a valid view");
  p.min_x = dw.min.x;
  p.min_y = dw.min.y;
  p.rows = std::size_t(hgt);
  p.cols = std::size_t(w);
  std::vector<std::string> names;
  for (auto it = h.channels().begin(); it != h.channels().end(); ++it) names.push_back(it.name());
  std::vector<std::string> sorted = names;
  std::sort(sorted.begin(), sorted.end());
  if (sorted == std::vector<std::string>{"B", "G", "R"})
    p.channels = {"R", "G", "B"};
  else if (names.size() == 1)
    p.channels = names;
  else {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ",") + n;
    throw fail("channels {" + list + "}; expected R,G,B or a single channel");
  }
  return p;
}

// The attributes a caller may want beside the container's own (reserved names and OpenEXR's required ones).
ExrAttributes other_attributes(const Imf::Header& h) {
  ExrAttributes out;
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string name = it.name();
    if (name == "view" || name.rfind("lightfield.", 0) == 0 || name == "name" || name == "type" ||
        name == "pixelAspectRatio" || name == "screenWindowWidth")
      continue;
    if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
      out.strings[name] = s->value();
    else if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&it.attribute()))
      out.floats[name] = f->value();
    else if (auto* v = dynamic_cast<const Imf::FloatVectorAttribute*>(&it.attribute()))
      out.float_vectors[name] = v->value();
  }
  return out;
}

bool has_geometry(const PartHeader& p) { return p.baseline || p.pitch || p.f1; }

// What every part must agree on, taken from the first and compared with the rest.
void check_consistent(const PartHeader& first, const PartHeader& p, const std::string& path) {
  auto fail = [&](const std::string& msg) {
    return Error(path, p.label + ": " + msg + " (" + first.label + " differs)");
  };
  if (p.rows != first.rows || p.cols != first.cols || p.min_x != first.min_x || p.min_y != first.min_y)
    throw fail("data window " + std::to_string(p.rows) + "×" + std::to_string(p.cols) + " at (" +
               std::to_string(p.min_x) + ", " + std::to_string(p.min_y) + ")");
  if (p.channels != first.channels) throw fail("channels differ");
  if (p.views != first.views) throw fail(std::string("attribute ") + kViews + " is missing or differs");
  if (p.baseline != first.baseline) throw fail(std::string("attribute ") + kBaseline + " is missing or differs");
  if (p.pitch != first.pitch) throw fail(std::string("attribute ") + kPitch + " is missing or differs");
  if (p.f1 != first.f1) throw fail(std::string("attribute ") + kF1 + " is missing or differs");
}

// A light-field source after its headers were read and checked: where each view's pixels are.
struct Source {
  bool folder = false;
  LightFieldInfo info;
  std::vector<std::string> files;                  // folder: file per slot; file: one entry
  std::vector<int> part;                           // part index in files[slot]
  std::vector<std::size_t> slot_of_view;           // view (i·C + j) → slot
  std::vector<std::string> labels;                 // per slot
  std::unique_ptr<Imf::MultiPartInputFile> multi;  // file mode: kept open for the pixels
};

std::unique_ptr<Imf::MultiPartInputFile> open_exr(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path, "no such file");
  detail::check_exr_structure(path);  // sizes a damaged header declares, before OpenEXR or we allocate them
  try {
    return std::make_unique<Imf::MultiPartInputFile>(path.c_str(), Imf::globalThreadCount());
  } catch (const Iex::BaseExc& e) {
    throw Error(path, std::string("cannot read the EXR headers (truncated or not an EXR file?): ") + e.what());
  } catch (const std::exception& e) {  // OpenEXR lets std::length_error/bad_alloc through on some damaged headers
    throw Error(path, std::string("cannot read the EXR headers (damaged file?): ") + e.what());
  }
}

Source scan_file(const std::string& path) {
  Source s;
  s.files = {path};
  s.multi = open_exr(path);
  const int n = s.multi->parts();
  std::vector<PartHeader> parts;
  for (int k = 0; k < n; ++k) {
    const Imf::Header& h = s.multi->header(k);
    std::string label = "part " + std::to_string(k);
    if (h.hasName()) label += " ('" + h.name() + "')";
    PartHeader p = parse_header(h, path, label);
    auto fail = [&](const std::string& msg) { return Error(path, label + ": " + msg); };
    if (!p.view) throw fail("has no string attribute 'view' (r<i>_c<j>)");
    if (!p.views) throw fail(std::string("has no attribute ") + kViews + " (V2i: rows, cols)");
    if (!p.baseline) throw fail(std::string("has no attribute ") + kBaseline);
    if (!p.pitch) throw fail(std::string("has no attribute ") + kPitch);
    if (!p.f1) throw fail(std::string("has no attribute ") + kF1);
    if (!parts.empty()) check_consistent(parts.front(), p, path);
    parts.push_back(std::move(p));
  }
  if (parts.empty()) throw Error(path, "the file has no parts");
  const auto [R, C] = *parts.front().views;
  if (std::size_t(n) != R * C)
    throw Error(path, "has " + std::to_string(n) + " parts but " + kViews + " says " + std::to_string(R) + "×" +
                          std::to_string(C) + " = " + std::to_string(R * C) + " views");
  s.slot_of_view.assign(R * C, std::size_t(-1));
  for (int k = 0; k < n; ++k) {
    const auto [i, j] = *parts[std::size_t(k)].view;
    if (i >= R || j >= C)
      throw Error(path, parts[std::size_t(k)].label + ": view " + view_name(i, j) + " is outside the " +
                            std::to_string(R) + "×" + std::to_string(C) + " grid");
    std::size_t& slot = s.slot_of_view[i * C + j];
    if (slot != std::size_t(-1))
      throw Error(path, parts[std::size_t(k)].label + ": view " + view_name(i, j) + " appears twice (also in " +
                            parts[slot].label + ")");
    slot = std::size_t(k);
    s.part.push_back(k);
    s.labels.push_back(parts[std::size_t(k)].label);
  }
  const PartHeader& f = parts.front();
  s.info.geometry = {R, C, *f.baseline, *f.pitch, *f.f1};
  s.info.geometry.validate(path);
  s.info.attributes = other_attributes(s.multi->header(s.part[s.slot_of_view[((R - 1) / 2) * C + (C - 1) / 2]]));
  s.info.rows = f.rows;
  s.info.cols = f.cols;
  s.info.channels = f.channels;
  return s;
}

Source scan_folder(const std::string& dir, const Optics* defaults) {
  Source s;
  s.folder = true;
  std::map<std::pair<std::size_t, std::size_t>, std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() < 5 || name.substr(name.size() - 4) != ".exr") continue;
    std::size_t i = 0, j = 0;
    if (!parse_view_name(name.substr(0, name.size() - 4), i, j)) continue;
    found[{i, j}] = e.path().string();
  }
  if (ec) throw Error(dir, "cannot list the folder: " + ec.message());
  if (found.empty()) throw Error(dir, "the folder has no per-view files named r<i>_c<j>.exr");
  std::size_t R = 0, C = 0;
  for (const auto& [ij, _] : found) R = std::max(R, ij.first + 1), C = std::max(C, ij.second + 1);
  if (R < 2 || C < 2)
    throw Error(dir, "the files span " + std::to_string(R) + "×" + std::to_string(C) +
                         " views; a light field needs at least 2 per axis");
  for (std::size_t i = 0; i < R; ++i)
    for (std::size_t j = 0; j < C; ++j)
      if (!found.count({i, j}))
        throw Error(dir, "view " + view_name(i, j) + ".exr is missing from the " + std::to_string(R) + "×" +
                             std::to_string(C) + " grid the files span");
  std::vector<PartHeader> parts;
  s.slot_of_view.resize(R * C);
  for (std::size_t i = 0; i < R; ++i)
    for (std::size_t j = 0; j < C; ++j) {
      const std::string& file = found[{i, j}];
      auto in = open_exr(file);
      if (in->parts() != 1)
        throw Error(file, "has " + std::to_string(in->parts()) + " parts; a per-view file holds one view");
      if (i == 0 && j == 0) s.info.attributes = other_attributes(in->header(0));
      PartHeader p = parse_header(in->header(0), file, "view " + view_name(i, j));
      if (p.view && *p.view != std::pair{i, j})
        throw Error(file, "its 'view' attribute says " + view_name(p.view->first, p.view->second) +
                              " but the file name says " + view_name(i, j));
      if (p.views && *p.views != std::pair{R, C})
        throw Error(file, std::string("attribute ") + kViews + " says " + std::to_string(p.views->first) + "×" +
                              std::to_string(p.views->second) + " but the folder holds " + std::to_string(R) + "×" +
                              std::to_string(C) + " views");
      p.views.reset();  // the file names define the grid in a folder
      if (has_geometry(p) && !(p.baseline && p.pitch && p.f1))
        throw Error(file, std::string("has only some of ") + kBaseline + ", " + kPitch + ", " + kF1 +
                              "; give all three or none");
      if (!parts.empty()) check_consistent(parts.front(), p, file);
      s.slot_of_view[i * C + j] = s.files.size();
      s.files.push_back(file);
      s.part.push_back(0);
      s.labels.push_back(p.label);
      parts.push_back(std::move(p));
    }
  const PartHeader& f = parts.front();
  s.info.rows = f.rows;
  s.info.cols = f.cols;
  s.info.channels = f.channels;
  if (has_geometry(f)) {
    s.info.geometry = {R, C, *f.baseline, *f.pitch, *f.f1};
  } else {
    if (!defaults)
      throw Error(dir, std::string("the per-view files carry no ") + kBaseline + "/" + kPitch + "/" + kF1 +
                           " attributes and no optics were given for the default geometry");
    s.info.geometry = LightFieldGeometry::for_optics(*defaults, R, C);
    // Seed Eq. 3: the light field spans the SLM, so its pitch is the SLM width over its own width.
    s.info.geometry.pitch_um = defaults->pitch_um * double(defaults->cols) / double(f.cols);
  }
  s.info.geometry.validate(dir);
  return s;
}

Source scan(const std::string& path, const Optics* defaults) {
  ensure_exr_threads();
  std::error_code ec;
  if (fs::is_directory(path, ec)) return scan_folder(path, defaults);
  return scan_file(path);
}

void read_part(Imf::MultiPartInputFile& in, int part, const std::string& file, const std::string& label,
               const LightFieldInfo& info, float* view) {
  const Imf::Header& h = in.header(part);
  const auto dw = h.dataWindow();
  const std::size_t pixels = info.rows * info.cols;
  try {
    Imf::InputPart ip(in, part);
    Imf::FrameBuffer fb;
    for (std::size_t c = 0; c < info.channels.size(); ++c) {
      // OpenEXR addresses the slice at data-window coordinates; shift the base so (min.x, min.y) lands on [0].
      char* base = reinterpret_cast<char*>(view + c * pixels) -
                   (long(dw.min.x) + long(dw.min.y) * long(info.cols)) * long(sizeof(float));
      fb.insert(info.channels[c], Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * info.cols));
    }
    ip.setFrameBuffer(fb);
    ip.readPixels(dw.min.y, dw.max.y);
  } catch (const Iex::BaseExc& e) {
    throw Error(file, label + ": cannot read the pixels (truncated or damaged file?): " + e.what());
  } catch (const std::exception& e) {
    throw Error(file, label + ": cannot read the pixels (damaged file?): " + e.what());
  }
  for (std::size_t c = 0; c < info.channels.size(); ++c) {
    const float* p = view + c * pixels;
    for (std::size_t k = 0; k < pixels; ++k)
      if (!std::isfinite(p[k]))
        throw Error(file, label + ": channel " + info.channels[c] + " has a non-finite value (NaN or Inf) at row " +
                              std::to_string(k / info.cols) + ", column " + std::to_string(k % info.cols));
  }
}

}  // namespace

namespace {
constexpr EnumName<LightFieldCompression> kCompressions[] = {
    {LightFieldCompression::none, "none"}, {LightFieldCompression::zip, "zip"}, {LightFieldCompression::piz, "piz"}};
}  // namespace

const char* to_string(LightFieldCompression c) { return enum_to_string(kCompressions, c); }

LightFieldCompression parse_compression(const std::string& text, const std::string& what) {
  return parse_enum(kCompressions, text, what);
}

void write_lightfield(const std::string& path, const LightField& lf, const ExrAttributes& extra,
                      LightFieldCompression compression) {
  lf.validate(path);
  if (lf.data().empty()) throw Error(path, "refusing to write a light field without pixels");
  // The container's own attributes and OpenEXR's required ones (a clash would corrupt the part list).
  static const char* const required[] = {
      "name",          "type",      "channels",         "compression",        "dataWindow",
      "displayWindow", "lineOrder", "pixelAspectRatio", "screenWindowCenter", "screenWindowWidth",
      "chunkCount",    "tiles",     "version"};
  auto reserved = [&](const std::string& k) {
    bool clash = k == "view" || k.rfind("lightfield.", 0) == 0;
    for (const char* r : required) clash = clash || k == r;
    if (clash) throw Error(path, "extra attribute '" + k + "' would overwrite the light-field or OpenEXR metadata");
  };
  for (const auto& kv : extra.strings) reserved(kv.first);
  for (const auto& kv : extra.floats) reserved(kv.first);
  for (const auto& kv : extra.float_vectors) reserved(kv.first);
  const LightFieldGeometry& g = lf.geometry();
  if (lf.rows() > 65536 || lf.cols() > 65536) throw Error(path, "views larger than 65536 pixels per axis");
  ensure_exr_threads();
  // Part order: centre view, then the others row-major.
  std::vector<std::pair<std::size_t, std::size_t>> order;
  const auto centre = centre_view(g);
  order.push_back(centre);
  for (std::size_t i = 0; i < g.view_rows; ++i)
    for (std::size_t j = 0; j < g.view_cols; ++j)
      if (std::pair{i, j} != centre) order.emplace_back(i, j);
  write_atomically(path, [&](const std::string& tmp) {
    try {
      std::vector<Imf::Header> headers;
      for (const auto& [i, j] : order) {
        Imf::Header h(int(lf.cols()), int(lf.rows()));
        h.compression() = compression == LightFieldCompression::zip   ? Imf::ZIP_COMPRESSION
                          : compression == LightFieldCompression::piz ? Imf::PIZ_COMPRESSION
                                                                      : Imf::NO_COMPRESSION;
        h.setName(view_name(i, j));
        h.setType(Imf::SCANLINEIMAGE);
        for (const auto& name : lf.channels()) h.channels().insert(name, Imf::Channel(Imf::FLOAT));
        h.insert("view", Imf::StringAttribute(view_name(i, j)));
        h.insert(kViews, Imf::V2iAttribute(Imath::V2i(int(g.view_rows), int(g.view_cols))));
        h.insert(kBaseline, Imf::FloatAttribute(float(g.baseline_mm)));
        h.insert(kPitch, Imf::FloatAttribute(float(g.pitch_um)));
        h.insert(kF1, Imf::FloatAttribute(float(g.f1_mm)));
        for (const auto& [k, v] : extra.strings) h.insert(k, Imf::StringAttribute(v));
        for (const auto& [k, v] : extra.floats) h.insert(k, Imf::FloatAttribute(float(v)));
        for (const auto& [k, v] : extra.float_vectors) h.insert(k, Imf::FloatVectorAttribute(v));
        headers.push_back(std::move(h));
      }
      Imf::MultiPartOutputFile file(tmp.c_str(), headers.data(), int(headers.size()), false, Imf::globalThreadCount());
      for (std::size_t k = 0; k < order.size(); ++k) {
        const auto [i, j] = order[k];
        Imf::OutputPart part(file, int(k));
        Imf::FrameBuffer fb;
        for (std::size_t c = 0; c < lf.channel_count(); ++c)
          fb.insert(lf.channels()[c],
                    Imf::Slice(Imf::FLOAT, (char*)lf.plane(i, j, c), sizeof(float), sizeof(float) * lf.cols()));
        part.setFrameBuffer(fb);
        part.writePixels(int(lf.rows()));
      }
    } catch (const Iex::BaseExc& e) {
      throw Error(path, std::string("cannot write the light-field EXR: ") + e.what());
    }
  });
}

LightFieldInfo read_lightfield_info(const std::string& path, const Optics* defaults) {
  return scan(path, defaults).info;
}

LightField read_lightfield(const std::string& path, const Optics* defaults, ExrAttributes* attributes) {
  Source s = scan(path, defaults);
  if (attributes) *attributes = s.info.attributes;
  LightField lf(s.info.geometry, s.info.rows, s.info.cols, s.info.channels);
  const auto& g = s.info.geometry;
  // Parts are read concurrently, one open file per worker (an Imf file object is not shared between threads):
  // uncompressed parts are a copy and a finiteness scan each, which one core does at a fraction of the disk's rate.
  // The error reported is that of the first bad part in file order, whatever finished first.
  const std::size_t n = g.views();
  std::vector<std::exception_ptr> errors(n);
  const std::size_t workers = std::max<std::size_t>(1, std::min<std::size_t>(n, std::thread::hardware_concurrency()));
  auto work = [&](std::size_t w) {
    std::unique_ptr<Imf::MultiPartInputFile> own;
    for (std::size_t v = w; v < n; v += workers) {
      const std::size_t slot = s.slot_of_view[v];
      try {
        if (s.folder) {
          auto in = open_exr(s.files[slot]);
          read_part(*in, 0, s.files[slot], s.labels[slot], s.info, lf.view(v / g.view_cols, v % g.view_cols));
        } else {
          if (!own) own = w == 0 ? std::move(s.multi) : open_exr(path);
          read_part(*own, s.part[slot], path, s.labels[slot], s.info, lf.view(v / g.view_cols, v % g.view_cols));
        }
      } catch (...) {
        errors[slot] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work, w);
  work(0);
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return lf;
}

}  // namespace holocl

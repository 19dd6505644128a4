#include "io/exr_guard.hpp"

#include <openexr.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "holocl/error.hpp"

namespace holocl::detail {

namespace {

constexpr std::uint32_t kMagic = 20000630;
constexpr std::uint32_t kTiledFlag = 0x200, kLongNamesFlag = 0x400, kMultiPartFlag = 0x1000;

struct PartFacts {
  bool have_window = false, tiled = false, have_tiles = false;
  std::int32_t x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  std::size_t channels = 0;
  int compression = 0;
  std::uint32_t tile_x = 1, tile_y = 1;
  double chunk_count = 0;  // the multi-part chunkCount attribute: OpenEXR sizes its offset table by it
};

class Reader {
 public:
  Reader(const std::string& path, std::uintmax_t size) : path_(path), in_(path, std::ios::binary), size_(size) {
    if (!in_) throw Error(path, "cannot open");
  }
  std::uintmax_t remaining() { return size_ - std::uintmax_t(in_.tellg()); }
  [[noreturn]] void fail(const std::string& msg) { throw Error(path_, "damaged EXR header: " + msg); }
  void bytes(void* out, std::size_t n, const char* what) {
    if (n > remaining()) fail(std::string("the file ends inside ") + what);
    in_.read(static_cast<char*>(out), std::streamsize(n));
    if (!in_) fail(std::string("cannot read ") + what);
  }
  template <class T>
  T value(const char* what) {
    unsigned char b[sizeof(T)];
    bytes(b, sizeof b, what);
    std::uint64_t v = 0;  // EXR is little-endian whatever the host
    for (std::size_t i = sizeof(T); i-- > 0;) v = (v << 8) | b[i];
    T t;
    std::memcpy(&t, &v, sizeof t);  // low bytes on a little-endian host, which is all OpenEXR supports too
    return t;
  }
  // A NUL-terminated name of at most `limit` characters.
  std::string name(std::size_t limit, const char* what) {
    std::string s;
    for (;;) {
      char c = 0;
      bytes(&c, 1, what);
      if (c == 0) return s;
      if (s.size() >= limit) fail(std::string(what) + " longer than " + std::to_string(limit) + " characters");
      s += c;
    }
  }
  void skip(std::uintmax_t n) { in_.seekg(std::streamoff(n), std::ios::cur); }

 private:
  std::string path_;
  std::ifstream in_;
  std::uintmax_t size_;
};

// The attribute types OpenEXR 3.1 reads with a fixed layout, and its size in bytes.
const std::map<std::string, std::uintmax_t> kFixedSizes = {{"box2i", 16},      {"box2f", 16},   {"chromaticities", 32},
                                                           {"compression", 1}, {"double", 8},   {"envmap", 1},
                                                           {"float", 4},       {"int", 4},      {"keycode", 28},
                                                           {"lineOrder", 1},   {"m33f", 36},    {"m33d", 72},
                                                           {"m44f", 64},       {"m44d", 128},   {"rational", 8},
                                                           {"tiledesc", 9},    {"timecode", 8}, {"v2i", 8},
                                                           {"v2f", 8},         {"v2d", 16},     {"v3i", 12},
                                                           {"v3f", 12},        {"v3d", 24},     {"deepImageState", 1}};

int lines_per_chunk(int compression) {
  switch (compression) {
    case 0:
    case 1:
    case 2: return 1;  // none, RLE, ZIPS
    case 3:
    case 5: return 16;  // ZIP, PXR24
    case 4:
    case 6:
    case 7:
    case 8: return 32;   // PIZ, B44, B44A, DWAA
    case 9: return 256;  // DWAB
    default: return 1;   // unknown: OpenEXR refuses it; count the most chunks
  }
}

}  // namespace

namespace {
// OpenEXR's C core (the format's reference parser, fuzzed upstream) validates every attribute against the file
// before the C++ library, whose 3.1 reader is looser, parses the same bytes: a header the walk above accepts but
// the C++ reader would parse differently (fuzzing found one whose shifted parse declared a 1.7 GB attribute) is
// refused here with the core's own description. Headers only; no pixel data is read.
void core_error(exr_const_context_t ctxt, exr_result_t, const char* msg) {
  void* user = nullptr;
  if (exr_get_user_data(ctxt, &user) == EXR_ERR_SUCCESS && user && msg) *static_cast<std::string*>(user) = msg;
}

void check_with_openexr_core(const std::string& path) {
  std::string message;
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = core_error;
  init.user_data = &message;
  exr_context_t ctx = nullptr;
  const exr_result_t rv = exr_start_read(&ctx, path.c_str(), &init);
  if (ctx) exr_finish(&ctx);
  if (rv != EXR_ERR_SUCCESS)
    throw Error(path,
                "damaged EXR header: " + (message.empty() ? std::string(exr_get_default_error_message(rv)) : message) +
                    " (OpenEXR core)");
}
}  // namespace

namespace {

// One header's attributes, each checked against its type's layout before OpenEXR would allocate by it; the facts
// the chunk bounds need go into `p`. Returns the number of attributes (0: the empty header ending a part list).
std::size_t read_attributes(Reader& r, std::size_t name_limit, PartFacts& p) {
  std::size_t attributes = 0;
  for (;;) {
    const std::string name = r.name(name_limit, "an attribute name");
    if (name.empty()) break;
    const std::string type = r.name(name_limit, "an attribute type");
    const std::int32_t n = r.value<std::int32_t>("an attribute size");
    if (n < 0 || std::uintmax_t(n) > r.remaining())
      r.fail("attribute '" + name + "' (" + type + ") declares " + std::to_string(n) + " bytes but " +
             std::to_string(r.remaining()) + " remain in the file");
    ++attributes;
    // OpenEXR reads a known type by its own layout, not by the declared size: a size that disagrees with the
    // layout shifts every later read, and the next "size" is whatever bytes follow. Valid files always agree.
    auto expect = [&](std::uintmax_t bytes) {
      if (std::uintmax_t(n) != bytes)
        r.fail("attribute '" + name + "' of type " + type + " declares " + std::to_string(n) +
               " bytes; its layout is " + std::to_string(bytes));
    };
    if (const auto f = kFixedSizes.find(type); f != kFixedSizes.end()) {
      expect(f->second);
      if (name == "dataWindow" && type == "box2i") {
        p.x0 = r.value<std::int32_t>("dataWindow");
        p.y0 = r.value<std::int32_t>("dataWindow");
        p.x1 = r.value<std::int32_t>("dataWindow");
        p.y1 = r.value<std::int32_t>("dataWindow");
        p.have_window = true;
      } else if (name == "chunkCount" && type == "int") {
        const std::int32_t c = r.value<std::int32_t>("chunkCount");
        if (c < 0) r.fail("chunkCount is " + std::to_string(c));
        p.chunk_count = c;
      } else if (name == "compression" && type == "compression") {
        p.compression = r.value<std::uint8_t>("compression");
      } else if (name == "tiles" && type == "tiledesc") {
        p.tile_x = r.value<std::uint32_t>("tiles");
        p.tile_y = r.value<std::uint32_t>("tiles");
        r.skip(1);
        p.have_tiles = true;
      } else {
        r.skip(f->second);
      }
    } else if (type == "chlist") {
      // Entries: name NUL, pixel type (4), pLinear + 3 reserved (4), x and y sampling (8); an empty name ends it.
      std::uintmax_t used = 0;
      std::size_t count = 0;
      for (;;) {
        const std::string ch = r.name(255, "a channel name");
        used += ch.size() + 1;
        if (ch.empty()) break;
        if (r.remaining() < 16) r.fail("channel list entry '" + ch + "' is cut short");
        r.skip(16);
        used += 16;
        ++count;
      }
      expect(used);
      p.channels = count;
    } else if (type == "preview") {
      const std::uint32_t w = r.value<std::uint32_t>("a preview size"), h = r.value<std::uint32_t>("a preview size");
      expect(8 + 4 * std::uintmax_t(w) * h);
      r.skip(4 * std::uintmax_t(w) * h);
    } else if (type == "stringvector") {
      // Each string: a 4-byte length and its bytes; OpenEXR allocates each length as given.
      std::uintmax_t used = 0;
      while (used < std::uintmax_t(n)) {
        const std::int32_t len = r.value<std::int32_t>("a string length");
        used += 4;
        if (len < 0 || std::uintmax_t(len) > std::uintmax_t(n) - used)
          r.fail("attribute '" + name + "' holds a string of " + std::to_string(len) + " bytes in " +
                 std::to_string(n) + " bytes");
        r.skip(std::uintmax_t(len));
        used += std::uintmax_t(len);
      }
    } else if (type == "idmanifest") {
      // A 4-byte uncompressed size, then zlib data: OpenEXR allocates the uncompressed size as given.
      if (n < 4) r.fail("attribute '" + name + "' (idmanifest) is shorter than its size field");
      const std::uint32_t raw = r.value<std::uint32_t>("an idmanifest size");
      if (double(raw) > 2048.0 * double(n - 4) + 1024)
        r.fail("attribute '" + name + "' (idmanifest) claims " + std::to_string(raw) + " bytes from " +
               std::to_string(n - 4) + " compressed ones");
      r.skip(std::uintmax_t(n) - 4);
    } else if (type == "floatvector") {
      // OpenEXR reads size/4 floats: any other size leaves bytes it then parses as the next attribute.
      if (n % 4 != 0)
        r.fail("attribute '" + name + "' (floatvector) declares " + std::to_string(n) +
               " bytes, not a "
               "whole number of floats");
      r.skip(std::uintmax_t(n));
    } else if (name == "type" && type == "string") {
      std::string t(std::size_t(n), '\0');
      r.bytes(t.data(), t.size(), "the part type");
      p.tiled = p.tiled || t == "tiledimage";
    } else {
      r.skip(std::uintmax_t(n));  // string and opaque (unknown) types: read by the declared size
    }
  }
  return attributes;
}

// The declared chunks, the largest chunk and the pixels must fit what a file of `size` bytes can hold.
void check_declared_sizes(Reader& r, const std::vector<PartFacts>& parts, std::uintmax_t size) {
  // Chunks need room: each has an 8-byte offset-table entry and at least an 8-byte header of its own.
  // OpenEXR also sizes its per-chunk buffers by the chunk (a tile, or the compressor's block of lines), not by the
  // data window, so a 2×134217730 tile on a 4×3 image asks for a gigabyte: the largest chunk is bounded too.
  double chunks = 0, pixels_bytes = 0, chunk_bytes = 0;
  for (const PartFacts& p : parts) {
    chunks += p.chunk_count;
    const double ch = double(std::max<std::size_t>(p.channels, 1));
    // A tile's buffer does not depend on the data window: OpenEXR builds the tile compressor even for a header
    // whose dataWindow is missing (it keeps its 64×64 default), so the tile is bounded before the window check.
    if (p.tiled && p.have_tiles) chunk_bytes = std::max(chunk_bytes, double(p.tile_x) * double(p.tile_y) * ch * 4);
    if (!p.have_window) continue;  // OpenEXR refuses a header without one
    const double w = double(p.x1) - double(p.x0) + 1, h = double(p.y1) - double(p.y0) + 1;
    if (w <= 0 || h <= 0) continue;  // OpenEXR's "invalid data window" is the better message
    // The larger of chunkCount and the count the window implies (a lower bound for mip-mapped files).
    chunks -= p.chunk_count;
    if (p.tiled && p.have_tiles && p.tile_x > 0 && p.tile_y > 0)
      chunks += std::max(p.chunk_count, std::ceil(w / p.tile_x) * std::ceil(h / p.tile_y));
    else
      chunks += std::max(p.chunk_count, std::ceil(h / lines_per_chunk(p.compression)));
    pixels_bytes += w * h * ch * 4;
    if (!(p.tiled && p.have_tiles))
      chunk_bytes = std::max(chunk_bytes, w * double(lines_per_chunk(p.compression)) * ch * 4);
  }
  const double file_bytes = double(size);
  if (16 * chunks > file_bytes) {
    std::ostringstream s;
    s << "the headers declare " << chunks << " chunks of pixel data, which need at least " << 16 * chunks
      << " bytes; the file has " << size << " (truncated, or a damaged data window)";
    r.fail(s.str());
  }
  if (chunk_bytes > std::max(16.0 * (1 << 20), 4096.0 * file_bytes)) {
    std::ostringstream s;
    s << "one chunk of pixel data (a tile, or a block of scanlines) would need " << chunk_bytes / (1 << 20)
      << " MiB of buffer, more than a file of " << size << " bytes can hold; a damaged tile size or data window";
    r.fail(s.str());
  }
  if (pixels_bytes > std::max(16.0 * (1 << 20), 4096.0 * file_bytes)) {
    std::ostringstream s;
    s << "the headers declare " << pixels_bytes / (1 << 20) << " MiB of float32 pixels, more than a file of " << size
      << " bytes can hold (no lossless EXR compression exceeds ~1000:1); a damaged data window or channel list";
    r.fail(s.str());
  }
}

}  // namespace

void check_exr_structure(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return;  // not a regular file: OpenEXR reports it
  Reader r(path, size);
  if (size < 8) return;  // OpenEXR's own "not an EXR" message is clearer
  if (r.value<std::uint32_t>("the magic number") != kMagic) return;
  const std::uint32_t version = r.value<std::uint32_t>("the version");
  const bool multi = version & kMultiPartFlag;
  const std::size_t name_limit = (version & kLongNamesFlag) ? 255 : 31;
  std::vector<PartFacts> parts;
  for (;;) {
    PartFacts p;
    p.tiled = !multi && (version & kTiledFlag);
    const std::size_t attributes = read_attributes(r, name_limit, p);
    if (attributes == 0 && (multi || parts.empty())) break;  // the empty header that ends a multi-part list
    parts.push_back(p);
    if (!multi) break;
  }

  check_declared_sizes(r, parts, size);
  check_with_openexr_core(path);
}

}  // namespace holocl::detail

// Writes the seed corpora of the fuzz harnesses (committed under test/fuzz/corpus/<target>/): small valid inputs
// of each kind a reader accepts, so that mutation starts from every code path rather than from the magic bytes.
// Usage: make_seeds CORPUS_DIR. Regenerating gives the same files.
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfTiledOutputFile.h>
#include <png.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <vector>

#include "holocl/image.hpp"
#include "holocl/lightfield.hpp"
#include "holocl/optics.hpp"
#include "holocl/png.hpp"

namespace fs = std::filesystem;
using namespace holocl;

namespace {

void text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

Image ramp(std::size_t rows, std::size_t cols, std::vector<std::string> ch) {
  Image img(rows, cols, std::move(ch));
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = float(i % 7) * 0.25f - 0.5f;
  return img;
}

// Scanline or tiled EXR of HALF or FLOAT channels, data window starting at (x0, y0), written with OpenEXR directly.
void raw_exr(const fs::path& p, int w, int h, int x0, int y0, Imf::PixelType type, Imf::Compression comp,
             bool tiled) {
  Imath::Box2i dw(Imath::V2i(x0, y0), Imath::V2i(x0 + w - 1, y0 + h - 1));
  Imf::Header hd(dw, dw);
  hd.compression() = comp;
  hd.channels().insert("Y", Imf::Channel(type));
  std::vector<float> f(std::size_t(w * h));
  std::vector<half> hv(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = float(i) * 0.125f, hv[i] = half(f[i]);
  char* base = type == Imf::HALF ? reinterpret_cast<char*>(hv.data()) : reinterpret_cast<char*>(f.data());
  const std::size_t xs = type == Imf::HALF ? 2 : 4;
  Imf::FrameBuffer fb;
  fb.insert("Y", Imf::Slice::Make(type, base, dw, xs, xs * std::size_t(w)));
  if (tiled) {
    hd.setTileDescription(Imf::TileDescription(2, 2, Imf::ONE_LEVEL));
    Imf::TiledOutputFile out(p.c_str(), hd);
    out.setFrameBuffer(fb);
    out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
  } else {
    Imf::OutputFile out(p.c_str(), hd);
    out.setFrameBuffer(fb);
    out.writePixels(h);
  }
}

// PNGs of the formats holocl's writer does not produce: 16-bit, palette with tRNS, interlaced, 1-bit gray.
void raw_png(const fs::path& p, int w, int h, int depth, int color, bool interlace) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, png_uint_32(w), png_uint_32(h), depth, color,
               interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (color == PNG_COLOR_TYPE_PALETTE) {
    png_color pal[3] = {{0, 0, 0}, {255, 0, 0}, {0, 0, 255}};
    png_byte alpha[2] = {0, 128};
    png_set_PLTE(png, info, pal, 3);
    png_set_tRNS(png, info, alpha, 2, nullptr);
  }
  png_write_info(png, info);
  const int channels = color == PNG_COLOR_TYPE_RGB ? 3 : color == PNG_COLOR_TYPE_RGB_ALPHA ? 4
                       : color == PNG_COLOR_TYPE_GRAY_ALPHA                                 ? 2
                                                                                            : 1;
  const std::size_t rowbytes = (std::size_t(w) * std::size_t(channels) * std::size_t(depth) + 7) / 8;
  std::vector<png_byte> rows(rowbytes * std::size_t(h));
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = png_byte(color == PNG_COLOR_TYPE_PALETTE ? i % 3 : i * 37);
  std::vector<png_bytep> ptr(static_cast<std::size_t>(h));
  for (int r = 0; r < h; ++r) ptr[std::size_t(r)] = rows.data() + std::size_t(r) * rowbytes;
  png_write_image(png, ptr.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

LightField small_lf(std::size_t vr, std::size_t vc, std::size_t rows, std::size_t cols,
                    std::vector<std::string> channels) {
  Optics o;
  o.rows = rows;
  o.cols = cols;
  LightField lf(LightFieldGeometry::for_optics(o, vr, vc), rows, cols, std::move(channels));
  for (std::size_t i = 0; i < lf.data().size(); ++i) lf.data()[i] = float(i % 5) * 0.2f;
  return lf;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seeds CORPUS_DIR\n";
    return 2;
  }
  const fs::path root = argv[1];
  for (const char* t : {"optics_json", "pupil_text", "exr_image", "exr_lightfield", "png_file"})
    fs::create_directories(root / t);

  const fs::path oj = root / "optics_json";
  text(oj / "prototype.json", Optics().to_json());
  text(oj / "readme.json",
       R"({"slm": {"rows": 1080, "cols": 1920, "pitch_um": 8.0}, "f1_mm": 400.0, "wavelengths_nm": [660, 520, 440],)"
       R"( "phase_range_pi": [2.0, 4.9, 6.1], "padding": 1})");
  text(oj / "grey.json", R"({"slm": {"rows": 48, "cols": 64}, "wavelengths_nm": [520]})");
  text(oj / "four.json", R"({"wavelengths_nm": [400, 500, 600, 700], "padding": 2, "f1_mm": 200})");
  text(oj / "empty.json", "{}");
  text(oj / "unknown_key.json", R"({"slm": {"rows": 48}, "focal_mm": 400})");

  const fs::path pt = root / "pupil_text";
  text(pt / "readme", "x=2,y=-1,z=10,d=6");
  text(pt / "d_only", "d=1");
  text(pt / "hann", "kind=hann,x=1,y=1,d=2,filter=3");
  text(pt / "soft", "soft=0.5,d=3,z=-4");
  text(pt / "edge", "x=13.75,y=-13.75,z=20,d=0.1");

  const fs::path ei = root / "exr_image";
  {
    Optics o;
    o.rows = 4;
    o.cols = 4;
    ExrAttributes a;
    a.strings["holocl.optics"] = o.to_json();
    a.float_vectors["holocl.scale"] = {1.0f, 0.5f, 2.0f};
    write_exr((ei / "phase_rgb.exr").string(), ramp(4, 4, {"R", "G", "B"}), a);
  }
  write_exr((ei / "grey_3x5.exr").string(), ramp(3, 5, {"Y"}));
  raw_exr(ei / "half_rle_offset.exr", 3, 2, -2, 5, Imf::HALF, Imf::RLE_COMPRESSION, false);
  raw_exr(ei / "float_piz_tiled.exr", 4, 3, 0, 0, Imf::FLOAT, Imf::PIZ_COMPRESSION, true);
  raw_exr(ei / "float_none.exr", 2, 2, 0, 0, Imf::FLOAT, Imf::NO_COMPRESSION, false);

  const fs::path el = root / "exr_lightfield";
  write_lightfield((el / "rgb_2x2_none.exr").string(), small_lf(2, 2, 4, 4, {"R", "G", "B"}));
  write_lightfield((el / "grey_2x3_zip.exr").string(), small_lf(2, 3, 3, 3, {"Y"}), {}, LightFieldCompression::zip);
  {
    ExrAttributes extra;
    Optics o;
    o.rows = 2;
    o.cols = 3;
    extra.strings["holocl.optics"] = o.to_json();
    write_lightfield((el / "rgb_3x2_piz_optics.exr").string(), small_lf(3, 2, 2, 3, {"R", "G", "B"}), extra,
                     LightFieldCompression::piz);
  }

  const fs::path pf = root / "png_file";
  write_png((pf / "gray8.png").string(), {0, 64, 128, 255, 7, 9}, 2, 3, 1);
  write_png((pf / "gray_alpha8.png").string(), {0, 255, 128, 0}, 1, 2, 2);
  write_png((pf / "rgb8.png").string(), std::vector<std::uint8_t>(2 * 2 * 3, 200), 2, 2, 3);
  write_png((pf / "rgba8.png").string(), std::vector<std::uint8_t>(2 * 1 * 4, 99), 1, 2, 4);
  raw_png(pf / "rgb16.png", 2, 2, 16, PNG_COLOR_TYPE_RGB, false);
  raw_png(pf / "palette_trns.png", 3, 2, 8, PNG_COLOR_TYPE_PALETTE, false);
  raw_png(pf / "gray1_interlaced.png", 9, 9, 1, PNG_COLOR_TYPE_GRAY, true);
  std::cout << "seeds written under " << root << "\n";
  return 0;
}

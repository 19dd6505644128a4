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

#include <cmath>
#include <cstdio>
#include <cstring>
// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <vector>

#include "holocl/image.hpp"
#include "holocl/import.hpp"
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
void raw_exr(const fs::path& p, int w, int h, int x0, int y0, Imf::PixelType type, Imf::Compression comp, bool tiled) {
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
  const int channels = color == PNG_COLOR_TYPE_RGB          ? 3
                       : color == PNG_COLOR_TYPE_RGB_ALPHA  ? 4
                       : color == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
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

// JPEGs of the kinds the view reader meets: grey, YCbCr with chroma subsampling, RGB without a colour transform
// (Adobe marker), progressive, arithmetic-coded, with restart markers, and CMYK (refused).
struct JpegKind {
  int components = 3;
  J_COLOR_SPACE space = JCS_YCbCr;
  bool progressive = false, arithmetic = false;
  int restart_rows = 0;
  int h_samp = 2, v_samp = 2;
};

void raw_jpeg(const fs::path& p, int w, int h, const JpegKind& k) {
  jpeg_compress_struct c;
  jpeg_error_mgr err;
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  std::FILE* f = std::fopen(p.c_str(), "wb");
  jpeg_stdio_dest(&c, f);
  c.image_width = JDIMENSION(w);
  c.image_height = JDIMENSION(h);
  c.input_components = k.components;
  c.in_color_space = k.components == 1 ? JCS_GRAYSCALE : k.components == 4 ? JCS_CMYK : JCS_RGB;
  jpeg_set_defaults(&c);
  jpeg_set_colorspace(&c, k.space);
  jpeg_set_quality(&c, 75, TRUE);
  if (k.components >= 3) c.comp_info[0].h_samp_factor = k.h_samp, c.comp_info[0].v_samp_factor = k.v_samp;
  if (k.progressive) jpeg_simple_progression(&c);
  c.arith_code = k.arithmetic ? TRUE : FALSE;
  c.restart_in_rows = k.restart_rows;
  jpeg_start_compress(&c, TRUE);
  std::vector<JSAMPLE> row(std::size_t(w) * std::size_t(k.components));
  while (c.next_scanline < c.image_height) {
    for (std::size_t i = 0; i < row.size(); ++i) row[i] = JSAMPLE((i * 29 + c.next_scanline * 53) % 256);
    JSAMPROW r = row.data();
    jpeg_write_scanlines(&c, &r, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  std::fclose(f);
}

// PFM: 'Pf' (grey) or 'PF' (RGB), rows bottom to top, little-endian for a negative scale.
void raw_pfm(const fs::path& p, const char* magic, int w, int h, double scale, const char* sep) {
  const int ch = magic[1] == 'F' ? 3 : 1;
  std::ofstream o(p, std::ios::binary);
  o << magic << sep << w << " " << h << sep << scale << "\n";
  const bool little = scale < 0;
  for (int i = 0; i < w * h * ch; ++i) {
    float v = i == 1 ? NAN : i == 2 ? INFINITY : float(i) * 0.5f - 1.0f;
    unsigned char b[4];
    std::memcpy(b, &v, 4);  // the host (x86-64, aarch64) is little-endian
    if (!little) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
    o.write(reinterpret_cast<const char*>(b), 4);
  }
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
  for (const char* t : {"optics_json", "pupil_text", "exr_image", "exr_lightfield", "png_file", "view_image",
                        "pfm_file", "view_pattern"})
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
  const fs::path vi = root / "view_image";
  raw_jpeg(vi / "gray.jpg", 9, 7, {1, JCS_GRAYSCALE});
  raw_jpeg(vi / "ycc420.jpg", 17, 9, {});
  raw_jpeg(vi / "rgb_adobe.jpg", 8, 8, {3, JCS_RGB, false, false, 0, 1, 1});
  raw_jpeg(vi / "progressive.jpg", 16, 12, {3, JCS_YCbCr, true});
  raw_jpeg(vi / "progressive_gray.jpg", 10, 10, {1, JCS_GRAYSCALE, true});
  raw_jpeg(vi / "arithmetic.jpg", 12, 8, {3, JCS_YCbCr, false, true});
  raw_jpeg(vi / "restart_422.jpg", 24, 16, {3, JCS_YCbCr, false, false, 1, 2, 1});
  raw_jpeg(vi / "cmyk.jpg", 8, 8, {4, JCS_CMYK, false, false, 0, 1, 1});
  write_png((vi / "rgb8.png").string(), std::vector<std::uint8_t>(2 * 3 * 3, 200), 2, 3, 3);
  write_png((vi / "gray_alpha8.png").string(), {0, 255, 128, 255}, 1, 2, 2);
  raw_png(vi / "rgb16.png", 2, 2, 16, PNG_COLOR_TYPE_RGB, false);
  {
    Image rgb(2, 3, {"R", "G", "B"});
    for (std::size_t i = 0; i < rgb.data.size(); ++i) rgb.data[i] = float(i) * 0.1f;
    write_exr((vi / "rgb.exr").string(), rgb);
    Image ya(2, 2, {"Y", "A"});
    for (std::size_t i = 0; i < ya.data.size(); ++i) ya.data[i] = i < 4 ? float(i) * 0.25f : 1.0f;
    write_exr((vi / "y_opaque_a.exr").string(), ya);
  }

  const fs::path pm = root / "pfm_file";
  raw_pfm(pm / "grey_le.pfm", "Pf", 3, 2, -1.0, "\n");
  raw_pfm(pm / "grey_be.pfm", "Pf", 2, 2, 1.0, "\n");
  raw_pfm(pm / "rgb_le.pfm", "PF", 2, 3, -1.0, "\n");
  raw_pfm(pm / "rgb_be_scale.pfm", "PF", 1, 2, 0.5, " ");

  const fs::path vp = root / "view_pattern";
  text(vp / "hci", "input_Cam{index:03}.png\ninput_Cam007.png\n42");
  text(vp / "row_col", "{row:02}_{col:02}.png\n03_11.png\n3 11");
  text(vp / "unpadded", "r{row}_c{col}.exr\nr10_c2.exr\n0 0");
  text(vp / "digit_literal", "{index}0.jpg\n100.jpg\n10");
  text(vp / "col_first", "view{col}-{row:04}.tif\nview3-0012.tif\n12345 3");
  std::cout << "seeds written under " << root << "\n";
  return 0;
}

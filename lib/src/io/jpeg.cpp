// JPEG decoding with libjpeg(-turbo). libjpeg reports errors through error_exit, which longjmps back here; the
// frame that calls setjmp holds only trivially destructible locals, and the buffers libjpeg writes into belong
// to the caller's frame, so no destructor is skipped by the jump.
#include <algorithm>
#include <cstdio>
#include <csetjmp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

#include "holocl/error.hpp"
#include "holocl/jpeg.hpp"

namespace holocl {
namespace {

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void on_error(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// Corrupt-data warnings (e.g. "premature end of data segment") are the one sign of a truncated file that libjpeg
// would otherwise fill with grey: treat them as errors.
void on_warning(j_common_ptr cinfo, int level) {
  if (level < 0) on_error(cinfo);
}

struct Header {
  unsigned width, height;
  int components;
};

// Huffman coding spends at least one bit per 8×8 block and scan (DC and end-of-block codes), so an interleaved
// 4:2:0 file holds at most 512 output bytes per file byte (flat 4096×4096 images, libjpeg-turbo 2.1.5 at quality
// 75: 255 grey with optimized tables, 192 RGB 4:2:0 with the standard ones). 2048 leaves room for other layouts
// and keeps the fuzzers' 64 KiB inputs under 128 MiB of samples. Arithmetic coding has no such floor (a flat
// 4096×4096 grey image takes 128 bytes), so a flat arithmetic-coded view over 16 MiB of samples is refused.
constexpr double kMaxSamplesPerFileByte = 2048;
constexpr double kMinSampleLimit = 16.0 * (1 << 20);

bool decode(const unsigned char* data, unsigned long size, std::vector<std::uint8_t>* out, Header* h, JpegError* err,
            const char** refusal, bool* too_large) {
  jpeg_decompress_struct cinfo;
  cinfo.err = jpeg_std_error(&err->mgr);
  err->mgr.error_exit = on_error;
  err->mgr.emit_message = on_warning;
  if (setjmp(err->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, size);
  jpeg_read_header(&cinfo, TRUE);
  if (cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK) {
    *refusal = "CMYK/YCCK JPEG: expected grey or colour (YCbCr/RGB)";
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  cinfo.out_color_space = cinfo.num_components == 1 ? JCS_GRAYSCALE : JCS_RGB;
  // Before jpeg_start_decompress, which allocates a progressive file's whole coefficient image, and before the
  // sample buffer: a damaged 65500×65500 header in a 381-byte file asked for 4.3 GB.
  h->width = cinfo.image_width;
  h->height = cinfo.image_height;
  h->components = cinfo.num_components == 1 ? 1 : 3;
  if (double(h->width) * double(h->height) * double(h->components) >
      std::max(kMinSampleLimit, kMaxSamplesPerFileByte * double(size))) {
    *too_large = true;
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_start_decompress(&cinfo);
  h->width = cinfo.output_width;
  h->height = cinfo.output_height;
  h->components = cinfo.output_components;
  const std::size_t stride = std::size_t(h->width) * std::size_t(h->components);
  out->resize(stride * h->height);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out->data() + std::size_t(cinfo.output_scanline) * stride;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

}  // namespace

JpegSamples read_jpeg_samples(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path, "no such file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() < 3 || bytes[0] != 0xFF || bytes[1] != 0xD8 || bytes[2] != 0xFF)
    throw Error(path, "not a JPEG file (bad signature)");
  JpegSamples out;
  Header h{};
  JpegError err{};
  const char* refusal = nullptr;
  bool too_large = false;
  if (!decode(bytes.data(), (unsigned long)bytes.size(), &out.samples, &h, &err, &refusal, &too_large)) {
    if (too_large)
      throw Error(path, "the header declares " + std::to_string(h.width) + "×" + std::to_string(h.height) +
                            " pixels, more than a file of " + std::to_string(bytes.size()) +
                            " bytes can hold; the file is damaged");
    throw Error(path, refusal ? std::string(refusal) : std::string("cannot read JPEG: ") + err.message);
  }
  out.rows = h.height;
  out.cols = h.width;
  out.channels = std::size_t(h.components);
  return out;
}

}  // namespace holocl

// JPEG decoding with libjpeg(-turbo). libjpeg reports errors through error_exit, which longjmps back here; the
// frame that calls setjmp holds only trivially destructible locals, and the buffers libjpeg writes into belong
// to the caller's frame, so no destructor is skipped by the jump.
#include <cstdio>
#include <csetjmp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

#include "holocl/error.hpp"
#include "holocl/import.hpp"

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

bool decode(const unsigned char* data, unsigned long size, std::vector<std::uint8_t>* out, Header* h, JpegError* err,
            const char** refusal) {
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
  if (!decode(bytes.data(), (unsigned long)bytes.size(), &out.samples, &h, &err, &refusal))
    throw Error(path, refusal ? std::string(refusal) : std::string("cannot read JPEG: ") + err.message);
  out.rows = h.height;
  out.cols = h.width;
  out.channels = std::size_t(h.components);
  return out;
}

}  // namespace holocl

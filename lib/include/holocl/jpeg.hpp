#pragma once
// JPEG files (libjpeg-turbo) as stored samples, for importing captured light fields (import.hpp decodes them to
// linear intensity). A file format only: no colour or transfer conversion here.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace holocl {

/// 8-bit JPEG through libjpeg(-turbo): interleaved samples like read_png_samples (1 gray or 3 RGB channels;
/// CMYK/YCCK files are an error naming `path`).
struct JpegSamples {
  std::size_t rows = 0, cols = 0, channels = 0;
  std::vector<std::uint8_t> samples;
};
JpegSamples read_jpeg_samples(const std::string& path);

}  // namespace holocl

#pragma once
// Float32 images on the host and their OpenEXR files (phase maps, simulated views, refocused targets).
// Layout: planar, channel-major: data[(c·rows + r)·cols + x].
#include <cstddef>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace holocl {

struct Image {
  std::size_t rows = 0, cols = 0;
  std::vector<std::string> channels;  ///< channel names in file order ("R", "G", "B" or "Y")
  std::vector<float> data;

  Image() = default;
  Image(std::size_t rows, std::size_t cols, std::vector<std::string> channels);
  std::size_t pixels() const { return rows * cols; }
  float* channel(std::size_t c) { return data.data() + c * pixels(); }
  const float* channel(std::size_t c) const { return data.data() + c * pixels(); }
};

/// Extra header attributes of an EXR file: strings and floats (and float vectors) by name.
struct ExrAttributes {
  std::map<std::string, std::string> strings;
  std::map<std::string, double> floats;
  std::map<std::string, std::vector<float>> float_vectors;
};

/// Writes a single-part float32 EXR, atomically (temporary file in the same directory, then rename), so an
/// interrupted write leaves the old file or none. Throws holocl::Error naming the path.
void write_exr(const std::string& path, const Image& image, const ExrAttributes& attributes = {});

/// Reads a single-part EXR as float32 in the file's channel order (R, G, B first when present, then others).
/// Non-finite pixels, an unreadable or truncated file → holocl::Error naming the path (and channel).
Image read_exr(const std::string& path, ExrAttributes* attributes = nullptr);

/// Writes a multi-part float32 EXR, part i holding images[i] under the part name names[i] with `attributes`;
/// atomically, as write_exr.
void write_exr_parts(const std::string& path, const std::vector<Image>& images, const std::vector<std::string>& names,
                     const ExrAttributes& attributes = {});
/// The part names of an EXR file, in file order (one empty name for a single-part file without one).
std::vector<std::string> exr_part_names(const std::string& path);
/// Reads part `part` of an EXR file (single- or multi-part) with the checks of read_exr.
Image read_exr_part(const std::string& path, std::size_t part, ExrAttributes* attributes = nullptr);

}  // namespace holocl

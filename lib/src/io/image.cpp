#include "holocl/image.hpp"

#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFloatVectorAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <unistd.h>

#include <Iex.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "io/exr_guard.hpp"
#include "holocl/detail/atomic_file.hpp"
#include "holocl/error.hpp"

namespace fs = std::filesystem;

namespace holocl {

Image::Image(std::size_t r, std::size_t c, std::vector<std::string> ch)
    : rows(r), cols(c), channels(std::move(ch)), data(r * c * channels.size(), 0.0f) {}

namespace {

void check_writable(const std::string& path, const Image& image) {
  if (image.rows == 0 || image.cols == 0 || image.channels.empty())
    throw Error(path, "refusing to write an empty image");
  if (image.data.size() != image.pixels() * image.channels.size())
    throw Error(path, "image data size does not match rows × cols × channels");
}

Imf::Header make_header(const Image& image, const ExrAttributes& attributes) {
  Imf::Header header(int(image.cols), int(image.rows));
  header.compression() = Imf::ZIP_COMPRESSION;
  for (const auto& name : image.channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
  for (const auto& [k, v] : attributes.strings) header.insert(k, Imf::StringAttribute(v));
  for (const auto& [k, v] : attributes.floats) header.insert(k, Imf::FloatAttribute(float(v)));
  for (const auto& [k, v] : attributes.float_vectors) header.insert(k, Imf::FloatVectorAttribute(v));
  return header;
}

Imf::FrameBuffer write_slices(const Image& image) {
  Imf::FrameBuffer fb;
  for (std::size_t c = 0; c < image.channels.size(); ++c)
    fb.insert(image.channels[c],
              Imf::Slice(Imf::FLOAT, (char*)image.channel(c), sizeof(float), sizeof(float) * image.cols));
  return fb;
}

}  // namespace

void write_exr(const std::string& path, const Image& image, const ExrAttributes& attributes) {
  check_writable(path, image);
  write_atomically(path, [&](const std::string& tmp) {
    try {
      Imf::OutputFile file(tmp.c_str(), make_header(image, attributes));
      file.setFrameBuffer(write_slices(image));
      file.writePixels(int(image.rows));
    } catch (const Iex::BaseExc& e) {
      throw Error(path, std::string("cannot write EXR: ") + e.what());
    }
  });
}

void write_exr_parts(const std::string& path, const std::vector<Image>& images, const std::vector<std::string>& names,
                     const ExrAttributes& attributes) {
  if (images.empty() || images.size() != names.size())
    throw Error(path, "expected one part name per image and at least one image");
  for (const Image& image : images) check_writable(path, image);
  write_atomically(path, [&](const std::string& tmp) {
    try {
      std::vector<Imf::Header> headers;
      for (std::size_t i = 0; i < images.size(); ++i) {
        headers.push_back(make_header(images[i], attributes));
        // OpenEXR requires one display window for all parts; each part's data window holds its own size.
        headers.back().displayWindow() =
            Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(int(images[0].cols) - 1, int(images[0].rows) - 1));
        headers.back().setName(names[i]);
        headers.back().setType(Imf::SCANLINEIMAGE);
      }
      Imf::MultiPartOutputFile file(tmp.c_str(), headers.data(), int(headers.size()));
      for (std::size_t i = 0; i < images.size(); ++i) {
        Imf::OutputPart part(file, int(i));
        part.setFrameBuffer(write_slices(images[i]));
        part.writePixels(int(images[i].rows));
      }
    } catch (const Iex::BaseExc& e) {
      throw Error(path, std::string("cannot write EXR: ") + e.what());
    }
  });
}

namespace {

// Reads one part through `reader` (an InputFile or an InputPart: same header and pixel calls).
template <class Reader>
Image read_part(const std::string& path, Reader& file, ExrAttributes* attributes) {
  const Imf::Header& h = file.header();
  const auto dw = h.dataWindow();
  const long w = long(dw.max.x) - dw.min.x + 1, hgt = long(dw.max.y) - dw.min.y + 1;
  if (w <= 0 || hgt <= 0 || w > 65536 || hgt > 65536)
    throw Error(path, "data window of " + std::to_string(w) + "×" + std::to_string(hgt) + " is not a valid image");
  std::vector<std::string> names;
  for (auto it = h.channels().begin(); it != h.channels().end(); ++it) names.push_back(it.name());
  if (names.empty()) throw Error(path, "the EXR file has no channels");
  // EXR lists channels alphabetically; put R, G, B first in that order (the optics' channel order).
  std::vector<std::string> ordered;
  for (const char* c : {"R", "G", "B"})
    if (std::find(names.begin(), names.end(), c) != names.end()) ordered.push_back(c);
  for (const auto& n : names)
    if (std::find(ordered.begin(), ordered.end(), n) == ordered.end()) ordered.push_back(n);
  Image img(std::size_t(hgt), std::size_t(w), ordered);
  Imf::FrameBuffer fb;
  for (std::size_t c = 0; c < ordered.size(); ++c) {
    char* base = (char*)(img.channel(c)) - (long(dw.min.x) + long(dw.min.y) * w) * long(sizeof(float));
    fb.insert(ordered[c], Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * std::size_t(w)));
  }
  file.setFrameBuffer(fb);
  file.readPixels(dw.min.y, dw.max.y);
  for (std::size_t c = 0; c < ordered.size(); ++c) {
    const float* p = img.channel(c);
    for (std::size_t i = 0; i < img.pixels(); ++i)
      if (!std::isfinite(p[i]))
        throw Error(path, "channel " + ordered[c] + " has a non-finite value (NaN or Inf) at row " +
                              std::to_string(i / img.cols) + ", column " + std::to_string(i % img.cols));
  }
  if (attributes) {
    for (auto it = h.begin(); it != h.end(); ++it) {
      if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
        attributes->strings[it.name()] = s->value();
      else if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&it.attribute()))
        attributes->floats[it.name()] = f->value();
      else if (auto* v = dynamic_cast<const Imf::FloatVectorAttribute*>(&it.attribute()))
        attributes->float_vectors[it.name()] = v->value();
    }
  }
  return img;
}

// Runs `read` with OpenEXR's and the standard library's exceptions turned into holocl::Error naming the path.
template <class F>
auto guarded(const std::string& path, F&& read) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path, "no such file");
  detail::check_exr_structure(path);  // sizes a damaged header declares, before OpenEXR or we allocate them
  try {
    return read();
  } catch (const Error&) {
    throw;
  } catch (const Iex::BaseExc& e) {
    throw Error(path, std::string("cannot read EXR (truncated or not an EXR file?): ") + e.what());
  } catch (const std::exception& e) {  // OpenEXR lets std::length_error/bad_alloc through on some damaged headers
    throw Error(path, std::string("cannot read EXR (damaged file?): ") + e.what());
  }
}

}  // namespace

Image read_exr(const std::string& path, ExrAttributes* attributes) {
  return guarded(path, [&] {
    Imf::InputFile file(path.c_str());
    return read_part(path, file, attributes);
  });
}

std::vector<std::string> exr_part_names(const std::string& path) {
  return guarded(path, [&] {
    Imf::MultiPartInputFile file(path.c_str());
    std::vector<std::string> names;
    for (int i = 0; i < file.parts(); ++i) names.push_back(file.header(i).hasName() ? file.header(i).name() : "");
    return names;
  });
}

Image read_exr_part(const std::string& path, std::size_t part, ExrAttributes* attributes) {
  return guarded(path, [&] {
    Imf::MultiPartInputFile file(path.c_str());
    if (part >= std::size_t(file.parts()))
      throw Error(path,
                  "has " + std::to_string(file.parts()) + " part(s); part " + std::to_string(part) + " does not exist");
    Imf::InputPart in(file, int(part));
    return read_part(path, in, attributes);
  });
}

}  // namespace holocl

#pragma once
// Host containers as Python holds them: the C++ object plus the EXR attributes that came with its file.
#include <optional>
#include <utility>

#include "common.hpp"

namespace holocl::py {

struct PyImage {
  Image image;
  ExrAttributes attributes;
};

struct PyLightField {
  LightField lf;
  ExrAttributes attributes;
  /// The scene's name as `holocl optimize` gives it (the built-in's name, a file's stem): part of the optimizer's
  /// checkpoint fingerprint, so the same name lets a run resume a CLI checkpoint.
  std::string name = "lightfield";
  /// lightfield.depth_range_mm of the file (kept apart: write_lightfield reserves the lightfield.* names).
  std::optional<std::pair<double, double>> depth_range_mm;
};

nb::dict attributes_to_dict(const ExrAttributes& a);
ExrAttributes dict_to_attributes(nb::handle h, const char* what);
void copy_to_float(const RealArray& a, float* out);
std::vector<std::string> default_channel_names(std::size_t n);
/// The optics `holocl refocus` assumes for a light field read without --optics.
Optics optics_for_lightfield(const PyLightField& lf);

}  // namespace holocl::py

#pragma once
// Host containers as Python holds them: the C++ object plus the EXR attributes that came with its file.
#include "common.hpp"

namespace holocl::py {

struct PyImage {
  Image image;
  ExrAttributes attributes;
};

struct PyLightField {
  LightField lf;
  ExrAttributes attributes;
};

nb::dict attributes_to_dict(const ExrAttributes& a);
ExrAttributes dict_to_attributes(nb::handle h, const char* what);
void copy_to_float(const RealArray& a, float* out);
std::vector<std::string> default_channel_names(std::size_t n);
/// The optics `holocl refocus` assumes for a light field read without --optics.
Optics optics_for_lightfield(const PyLightField& lf);

}  // namespace holocl::py

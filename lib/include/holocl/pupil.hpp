#pragma once
// Eye pupils in the Fourier plane. Units: mm. (x, y) is the centre measured from the optical axis, x along
// image columns, y along image rows; z is the focus in mm of SLM-space propagation (z > 0 propagates away from
// the SLM toward the viewer); d is the diameter. One physical pupil is the same for every colour, and so a
// different disk of bins per wavelength (see optics.hpp). Masks are evaluated on the fly in the kernels.
#include <string>
#include <vector>

#include "holocl/optics.hpp"

namespace holocl {

enum class PupilKind {
  disk,  ///< iris of diameter d: amplitude 1 where ρ ≤ d/2 (soft_mm > 0: raised-cosine edge of that width)
  hann,  ///< separable Hann window of full width d centred at (x, y): the STFT baseline's "pupils"
};

struct Pupil {
  double x = 0, y = 0, z = 0, d = 1;  ///< mm
  PupilKind kind = PupilKind::disk;
  double soft_mm = 0;           ///< edge width of a soft disk, 0 = binary iris
  double filter_radius_mm = 0;  ///< > 0: also multiply by a centred circular Fourier filter of this radius

  /// Throws holocl::Error naming `what` when a value is non-finite, d ≤ 0, or the pupil misses every colour's
  /// eyebox (then no light passes for any colour).
  void validate(const Optics& optics, const std::string& what = "pupil") const;
  /// True when some of the pupil lies inside channel c's eyebox square.
  bool overlaps_eyebox(const Optics& optics, std::size_t c) const;
  std::string to_string() const;
};

/// Parses "x=MM,y=MM,z=MM,d=MM" (any order, each key at most once; missing keys: x = y = z = 0, d required).
/// Optional keys: soft=MM (soft edge), filter=MM (circular filter radius), kind=disk|hann. Unknown keys,
/// repeated keys and non-numbers are errors naming `what` and the key.
Pupil parse_pupil(const std::string& text, const std::string& what = "pupil");

}  // namespace holocl

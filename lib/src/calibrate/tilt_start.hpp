#pragma once
// The fit's starting Zernike terms from the captures' local image shifts (docs/calibration.md, "Registration").
#include <cstddef>
#include <vector>

#include "calibrate/channel_fit.hpp"
#include "holocl/optics.hpp"

namespace holocl::detail {

/// A Shack–Hartmann sensor made of speckle: through a pupil a third of the eyebox wide the display's aberration is
/// nearly a tilt, so each training capture is the model's prediction shifted by the aberration's mean slope over
/// that pupil, s = −E·⟨∇W⟩ pixels (E the colour's Fourier-plane extent in mm, W in waves). The shifts (FFT
/// cross-correlation peaks) of all shots give the Zernike terms up to Noll 10 by least squares, added to `p`.
/// Returns the number of shots whose correlation peak was clear (0: too few, `p` left as it was).
std::size_t speckle_tilt_start(const ChannelFit& fit, const std::vector<Probe>& probes, ChannelParams& p,
                               const Optics& optics, std::size_t c);

}  // namespace holocl::detail

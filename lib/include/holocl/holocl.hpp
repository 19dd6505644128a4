#pragma once
// Umbrella header of holocl.
#include "holocl/coherent.hpp"
#include "holocl/device.hpp"
#include "holocl/error.hpp"
#include "holocl/fft.hpp"
#include "holocl/launch.hpp"
#include "holocl/optics.hpp"
#include "holocl/pupil.hpp"
#include "holocl/precision.hpp"
#include "holocl/programs.hpp"
#include "holocl/version.hpp"
#include "holocl/host_fft.hpp"
#include "holocl/image.hpp"

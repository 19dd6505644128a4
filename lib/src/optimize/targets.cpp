#include "holocl/targets.hpp"

#include "holocl/error.hpp"

namespace bc = boost::compute;

namespace holocl {

namespace {
RefocusOptions with_channels(RefocusOptions o, const Optics& optics) {
  o.channels = optics.channels();
  return o;
}
}  // namespace

LightFieldTargets::LightFieldTargets(Device& device, const LightField& lf, const Optics& optics, Precision precision,
                                     std::string name, RefocusOptions options)
    : refocuser_(device, lf, precision, with_channels(options, optics)), name_(std::move(name)) {
  if (lf.rows() != optics.rows || lf.cols() != optics.cols)
    throw Error("light field '" + name_ + "'", "is " + std::to_string(lf.rows()) + "×" + std::to_string(lf.cols()) +
                                                   " pixels but the SLM is " + std::to_string(optics.rows) + "×" +
                                                   std::to_string(optics.cols) + " (conform it first)");
}

void LightFieldTargets::refocus(const Pupil& pupil, bc::buffer& target) { refocuser_.refocus(pupil, target); }

void LightFieldTargets::view(std::size_t i, std::size_t j, bc::buffer& target) { refocuser_.view(i, j, target); }

TargetFn LightFieldTargets::target_fn() {
  return [this](std::size_t, const Pupil& p, bc::buffer& t) { refocuser_.refocus(p, t); };
}

}  // namespace holocl

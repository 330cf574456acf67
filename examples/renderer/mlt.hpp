// localsigma example renderer — Metropolis light transport with half-vector perturbations
// (docs/renderer.md §5).
#pragma once

#include "image.hpp"
#include "render_options.hpp"
#include "scene.hpp"

namespace lsr {

/// Primary-space-free MLT in the path measure: a bootstrap of independent paths estimates the
/// normalisation and seeds one chain per thread; each step is a large step (an independent path)
/// with probability opt.large_step_prob, else the small step opt.small_step.
Image render_mlt(const Scene& scene, const RenderOptions& opt, RenderStats& stats);

}  // namespace lsr

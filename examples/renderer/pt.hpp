// localsigma example renderer — the path tracer, the reference integrator (docs/renderer.md §4).
#pragma once

#include "image.hpp"
#include "render_options.hpp"
#include "scene.hpp"

namespace lsr {

/// Next-event estimation + BSDF sampling with the power heuristic; opt.spp passes over the image.
Image render_pt(const Scene& scene, const RenderOptions& opt, RenderStats& stats);

}  // namespace lsr

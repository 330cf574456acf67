// localsigma example renderer — the retrace small step of MLT (`--small-step retrace`,
// docs/renderer.md §5.2, §5.7): the eye-side move (film point and half vectors from the camera,
// retrace, reconnect at the first diffuse vertex) and its light-side mirror, the caustic move.
#pragma once

#include "mlt_state.hpp"
#include "sampler.hpp"

namespace lsr {

/// One retrace small step from x: chooses the eye-side or the caustic move (a number drawn on
/// every step), evaluates σ for the forward step, and proposes y. Counts caustic_steps,
/// perturbed_vertices and (with local σ) the σ histograms in stats.
SmallStepResult retrace_small_step(const MltContext& c, State& x, State& y, Rng& rng, MoveScratch& scratch,
                                   RenderStats& stats);

}  // namespace lsr

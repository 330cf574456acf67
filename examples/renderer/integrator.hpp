// localsigma example renderer — everything a caller of the two integrators needs: paths and their
// contribution (path.hpp), the options and statistics (render_options.hpp), the path tracer
// (pt.hpp) and MLT (mlt.hpp). docs/renderer.md §3–§5.
#pragma once

#include "image.hpp"
#include "mlt.hpp"
#include "path.hpp"
#include "pt.hpp"
#include "render_options.hpp"
#include "sampler.hpp"
#include "scene.hpp"

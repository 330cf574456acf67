// localsigma — HSLT step-size helper (half-vector space, step sizes, proposals, manifold walk).
#pragma once

#include "core/config.hpp"
#if LOCALSIGMA_CXX20

#include "hslt/half_vector_space.hpp"
#include "hslt/manifold.hpp"
#include "hslt/proposal.hpp"
#include "hslt/step_size.hpp"

#endif  // LOCALSIGMA_CXX20

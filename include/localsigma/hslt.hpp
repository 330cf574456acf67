// localsigma — HSLT step-size helper (half-vector space, step sizes, proposals, manifold walk).
#pragma once

#include "hslt/half_vector_space.hpp"
#include "hslt/manifold.hpp"
#include "hslt/proposal.hpp"
#include "hslt/step_size.hpp"

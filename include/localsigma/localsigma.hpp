// localsigma — umbrella header. Local Beckmann roughness σ of BSDFs (docs/README).
#pragma once

#include "core/config.hpp"
#if LOCALSIGMA_CXX20

#include "core/dual.hpp"
#include "core/half_vector.hpp"
#include "core/scalar.hpp"
#include "core/slice.hpp"
#include "core/vector.hpp"

#include "bsdf/any.hpp"
#include "bsdf/concepts.hpp"
#include "bsdf/dielectric.hpp"
#include "bsdf/fresnel.hpp"
#include "bsdf/lambert.hpp"
#include "bsdf/microfacet.hpp"
#include "bsdf/microfacet_reflection.hpp"
#include "bsdf/mixture.hpp"
#include "bsdf/ndf_lobe.hpp"

#include "sigma/covariance.hpp"
#include "sigma/global.hpp"
#include "sigma/lobe.hpp"
#include "sigma/lobes.hpp"
#include "sigma/local_sigma.hpp"
#include "sigma/ndf_sigma.hpp"
#include "sigma/options.hpp"

#endif  // LOCALSIGMA_CXX20

// localsigma — σ of a microfacet distribution's normal distribution D alone, in closed form.
//
// D = P22(u_a)/cos⁴θh with u_a = t²·k_φ, k_φ = cos²φh/αx² + sin²φh/αy² (bsdf/microfacet.hpp).
// Along either slice φh is fixed and θh′ = 1, so with u = t², g = ln(D·cos⁴θh) = ln P22(u_a)
// (slope measure) or ln D (bsdf measure):
//   σ² = −u′/g′ = 1/(−(ln P22)′(u_a)·k_φ − [bsdf measure] 2/(1 + t²)),
// i.e. Beckmann ((ln P22)′ = −1): σ² = 1/k_φ (= α² isotropic); GGX ((ln P22)′ = −2/(1 + u_a)):
// σ² = (1/k_φ + t²)/2 (= (α² + t²)/2 isotropic). docs/math.md §5 derives both; this is the σ of
// NdfLobe by every method (tests/sigma/sigma_only_test.cpp), with no derivative taken at all.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <limits>

#include "local_sigma.hpp"

namespace localsigma {

/// σ of D(h) alone at the half vector h (need not be unit; the distribution's frame, h.z > 0),
/// under opt's measure and clamping (its slice does not matter: D depends on h only). At h = n,
/// where the slice azimuth is undefined, φh = 0 is taken (local_sigma takes i's azimuth there,
/// which matters for anisotropic roughness only). Statuses as local_sigma: invalid_direction
/// (NaN, ±∞, zero), below_horizon (h.z ≤ 0), not_decreasing (bsdf measure when
/// k_φ·|(ln P22)′| ≤ 2/(1 + t²)), invalid_options. Never NaN.
template <class Distribution>
LOCALSIGMA_HOST_DEVICE SigmaOnly ndf_sigma(const Distribution& dist, Vec3<double> h, const SigmaOptions& opt = {}) {
    SigmaOnly r;
    r.method = Method::analytic;
    if (!detail::valid_options(opt)) {
        detail::set_fallback(r, Status::invalid_options, opt, false);
        return r;
    }
    const Status s = detail::prepare_direction(h);
    if (s != Status::ok) {
        detail::set_fallback(r, s, opt, true);
        return r;
    }
    const double sh = std::sqrt(h.x * h.x + h.y * h.y);
    const bool tilted = sh > detail::kNormalHalfVectorEpsilon;
    const double c = tilted ? h.x / sh : 1.0, sn = tilted ? h.y / sh : 0.0;
    const double t = tilted ? sh / h.z : 0.0;
    r.t = t;
    const double ax2 = double(dist.alpha_x * dist.alpha_x), ay2 = double(dist.alpha_y * dist.alpha_y);
    const double k_phi = c * c / ax2 + sn * sn / ay2;
    double den = -dist.ln_p22_u1(t * t * k_phi) * k_phi;
    if (opt.measure == Measure::bsdf) den -= 2 / (1 + t * t);
    if (!(den > 0)) {
        r.sigma2_raw = den == 0 ? std::numeric_limits<double>::infinity() : 1 / den;
        detail::set_fallback(r, Status::not_decreasing, opt, true);
        return r;
    }
    r.sigma2_raw = 1 / den;
    detail::set_clamped_sigma(r, r.sigma2_raw, opt);
    return r;
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

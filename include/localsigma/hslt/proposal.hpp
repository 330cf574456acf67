// localsigma — Gaussian half-vector proposals and their exact densities (docs/hslt.md §4).
//
// A perturbation draws h′ = h + L·g, g ~ N(0, I₂), with L = s·I (isotropic) or L = R·diag(s1, s2)
// (anisotropic), from uniform numbers the caller provides (Box–Muller). With a state-dependent
// step the proposal is asymmetric, and Metropolis–Hastings needs the ratio
//   T(y→x)/T(x→y) = q(h_x | h_y; L(y)) / q(h_y | h_x; L(x)),
// which for isotropic steps is (s_x²/s_y²)·exp(−|Δh|²/2·(1/s_y² − 1/s_x²))
// (Kaplanyan, Hanika and Dachsbacher 2014, and the authors' public Mitsuba 0.6 branch). The reverse density uses the step evaluated at the proposed
// state y — this is what keeps a chain that uses local σ unbiased.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <limits>
#include <numbers>
#include <span>

#include "../core/vector.hpp"

namespace localsigma::hslt {

/// A 2×2 step matrix L (h′ = h + L·g), entries by rows: L = [[a, b], [c, d]] acting as
/// (a g1 + b g2, c g1 + d g2).
/// Not glm::dmat2 (which hslt/manifold.hpp uses for its Jacobians, Mat2): the proposal densities
/// below are written with the entries by name, in the row order of the formulas, where GLM indexes
/// m[column][row]; and solve() computes L⁻¹v as (d·v_x − b·v_y)/det, not glm::inverse(L)·v, whose
/// different rounding would change the Metropolis–Hastings acceptance of every HSLT move and so the
/// renderer's (deterministic) chains. The step is double only: no Dual, float or device code uses it.
struct Step2 {
    double a = 0, b = 0, c = 0, d = 0;

    LOCALSIGMA_HOST_DEVICE static Step2 isotropic(double s) { return {s, 0, 0, s}; }
    /// L = R(θ)·diag(s1, s2): principal axes rotated by θ.
    LOCALSIGMA_HOST_DEVICE static Step2 anisotropic(double theta, double s1, double s2) {
        const double ct = std::cos(theta), st = std::sin(theta);
        return {ct * s1, -st * s2, st * s1, ct * s2};
    }
    LOCALSIGMA_HOST_DEVICE double det() const { return a * d - b * c; }
    LOCALSIGMA_HOST_DEVICE Vec2<double> apply(const Vec2<double>& g) const {
        return {a * g.x + b * g.y, c * g.x + d * g.y};
    }
    /// L⁻¹·v (requires det ≠ 0).
    LOCALSIGMA_HOST_DEVICE Vec2<double> solve(const Vec2<double>& v) const {
        const double inv = 1.0 / det();
        return {(d * v.x - b * v.y) * inv, (-c * v.x + a * v.y) * inv};
    }
};

/// Two independent standard normals from two uniforms in [0, 1) (Box & Muller 1958).
LOCALSIGMA_HOST_DEVICE inline Vec2<double> standard_normal2(double u1, double u2) {
    const double r = std::sqrt(-2.0 * std::log1p(-std::min(u1, 1.0 - 1e-16)));  // u1 → 1 − u1 ∈ (0, 1]
    const double phi = 2.0 * std::numbers::pi * u2;
    return {r * std::cos(phi), r * std::sin(phi)};
}

/// h′ = h + L·g with g from (u1, u2).
LOCALSIGMA_HOST_DEVICE inline Vec2<double> perturb(const Vec2<double>& h, const Step2& step, double u1, double u2) {
    return h + step.apply(standard_normal2(u1, u2));
}
LOCALSIGMA_HOST_DEVICE inline Vec2<double> perturb(const Vec2<double>& h, double s, double u1, double u2) {
    return perturb(h, Step2::isotropic(s), u1, u2);
}

/// ln q(to | from; L) = −½|L⁻¹(to − from)|² − ln(2π|det L|). −inf for a singular L.
LOCALSIGMA_HOST_DEVICE inline double log_proposal_density(const Vec2<double>& to, const Vec2<double>& from,
                                                          const Step2& step) {
    const double det = std::abs(step.det());
    if (!(det > 0) || !std::isfinite(det)) return -std::numeric_limits<double>::infinity();
    const Vec2<double> z = step.solve(to - from);
    return -0.5 * (z.x * z.x + z.y * z.y) - std::log(2.0 * std::numbers::pi * det);
}
LOCALSIGMA_HOST_DEVICE inline double log_proposal_density(const Vec2<double>& to, const Vec2<double>& from, double s) {
    return log_proposal_density(to, from, Step2::isotropic(s));
}

/// ln[T(y→x)/T(x→y)] for a move x → y with steps L(x) (forward) and L(y) (reverse, evaluated
/// at the proposed state). Add it to ln f(y) − ln f(x) for the acceptance min(1, e^{…}).
LOCALSIGMA_HOST_DEVICE inline double log_proposal_ratio(const Vec2<double>& h_x, const Vec2<double>& h_y,
                                                        const Step2& step_x, const Step2& step_y) {
    return log_proposal_density(h_x, h_y, step_y) - log_proposal_density(h_y, h_x, step_x);
}
LOCALSIGMA_HOST_DEVICE inline double log_proposal_ratio(const Vec2<double>& h_x, const Vec2<double>& h_y, double s_x,
                                                        double s_y) {
    return log_proposal_ratio(h_x, h_y, Step2::isotropic(s_x), Step2::isotropic(s_y));
}

/// ln q for the defensive mixture of two Gaussian steps from `from`: with probability 1 − ε the
/// step L_a, with probability ε the step L_b (Hesterberg 1995, "Weighted average importance
/// sampling and defensive mixture distributions", Technometrics 37(2)):
/// ln[(1 − ε)·q(to | from; L_a) + ε·q(to | from; L_b)], by log-sum-exp. ε ≤ 0 gives the density
/// of L_a alone, ε ≥ 1 that of L_b alone, a NaN ε −inf. A Metropolis–Hastings ratio of a move
/// drawn from the mixture is log_mixture_density(x, y; L_a(y), L_b(y), ε) −
/// log_mixture_density(y, x; L_a(x), L_b(x), ε): the reverse mixture uses the steps at the
/// proposal, and both components enter whichever one drew the step.
LOCALSIGMA_HOST_DEVICE inline double log_mixture_density(const Vec2<double>& to, const Vec2<double>& from,
                                                         const Step2& step_a, const Step2& step_b, double eps) {
    if (std::isnan(eps)) return -std::numeric_limits<double>::infinity();
    if (eps <= 0) return log_proposal_density(to, from, step_a);
    if (eps >= 1) return log_proposal_density(to, from, step_b);
    const double la = std::log1p(-eps) + log_proposal_density(to, from, step_a);
    const double lb = std::log(eps) + log_proposal_density(to, from, step_b);
    const double hi = std::max(la, lb);
    if (hi == -std::numeric_limits<double>::infinity()) return hi;
    return hi + std::log1p(std::exp(std::min(la, lb) - hi));
}

/// ln q for a defensive mixture whose main component is drifted: with probability 1 − ε
/// N(to; from + mean, L_a), with probability ε N(to; from, L_b) (the curvature rule's proposal
/// with the broad step beside it). ε ≤ 0: the drifted Gaussian alone; ε ≥ 1: L_b alone; NaN ε: −∞.
LOCALSIGMA_HOST_DEVICE inline double log_drift_mixture_density(const Vec2<double>& to, const Vec2<double>& from,
                                                               const Vec2<double>& mean, const Step2& step_a,
                                                               const Step2& step_b, double eps) {
    if (std::isnan(eps)) return -std::numeric_limits<double>::infinity();
    if (eps <= 0) return log_proposal_density(to, from + mean, step_a);
    if (eps >= 1) return log_proposal_density(to, from, step_b);
    const double la = std::log1p(-eps) + log_proposal_density(to, from + mean, step_a);
    const double lb = std::log(eps) + log_proposal_density(to, from, step_b);
    const double m = std::max(la, lb);
    if (m == -std::numeric_limits<double>::infinity()) return m;
    return m + std::log(std::exp(la - m) + std::exp(lb - m));
}

/// ln q for a K-component mixture of Gaussian steps from `from`, Σ_k w_k·q(to | from; L_k), by
/// log-sum-exp: the density of a step whose σ is drawn from a lobe view (sigma/lobes.hpp,
/// `local_lobes`: component k with probability w_k, then the step L_k its σ gives). As for
/// log_mixture_density, the ratio of a move drawn from it evaluates the mixture at both states:
/// log_lobe_mixture_density(x, y; L(y), w(y)) − log_lobe_mixture_density(y, x; L(x), w(x)),
/// every component, whichever drew the step. Weights need not be normalised (they are divided
/// by their sum); negative or NaN weights count as 0; no positive weight, or fewer steps than
/// weights, gives −inf.
LOCALSIGMA_HOST_DEVICE inline double log_lobe_mixture_density(const Vec2<double>& to, const Vec2<double>& from,
                                                              std::span<const Step2> steps,
                                                              std::span<const double> weights) {
    const double ninf = -std::numeric_limits<double>::infinity();
    if (steps.size() < weights.size()) return ninf;
    // one pass of log-sum-exp: hi the largest term so far, sum = Σ exp(term − hi)
    double total = 0, hi = ninf, sum = 0;
    for (std::size_t k = 0; k < weights.size(); ++k) {
        if (!(weights[k] > 0) || !std::isfinite(weights[k])) continue;
        total += weights[k];
        const double term = std::log(weights[k]) + log_proposal_density(to, from, steps[k]);
        if (term == ninf) continue;
        if (term > hi) {
            sum = sum * std::exp(hi - term) + 1;
            hi = term;
        } else {
            sum += std::exp(term - hi);
        }
    }
    if (!(total > 0) || hi == ninf) return ninf;
    return hi + std::log(sum) - std::log(total);
}

/// Metropolis–Hastings acceptance probability min(1, exp(log_ratio)), 0 for NaN or −inf.
LOCALSIGMA_HOST_DEVICE inline double acceptance(double log_ratio) {
    if (std::isnan(log_ratio)) return 0.0;
    return log_ratio >= 0 ? 1.0 : std::exp(log_ratio);
}

}  // namespace localsigma::hslt

#endif  // LOCALSIGMA_CXX20

// localsigma — the exponential power distribution (EPD) of microfacet slopes (Holzschuch &
// Pacanowski 2017, "A two-scale microfacet reflectance model combining reflection and
// diffraction", ACM TOG 36(4), Eq. 34–35; docs/ctd.md §2), its Smith Λ and its sampling.
//
// Slope space, isotropic (the anisotropic form is not needed by the fits and not provided):
//   P22(m̃) = N(p)/β²·exp(−(|m̃|²/β²)^p),   N(p) = p/(π Γ(1/p)),   D(m) = P22(m̃)/cos⁴θm.
// p = 1 is Beckmann with α = β.
//
// Smith Λ has no closed form for p ≠ 1. With a = 1/(β tan θ) (docs/ctd.md §3):
//   g(a) := a·Λ(a) = ∫_a^∞ (r − a) P̂2(r) dr,   C(a) = ∫_a^∞ P̂2(r) dr,   P̂2 the 1-D marginal,
//   g′ = −C, C′ = −P̂2, each a 1-D integral over the slope plane in polar form.
// EpdLambdaTable tabulates ψ(s) = ln g(a) + a^{2p} on a uniform grid in s = ln a, storing ψ, ψ′
// and ψ″ at every node (all three from quadrature: ψ′ and ψ″ are exact functions of g, C, P̂2),
// and interpolates by piecewise quintic Hermite polynomials: C² by construction, local, and
// evaluable on any Scalar (so duals differentiate the same interpolant the analytic method uses).
// Subtracting the leading asymptote −a^{2p} makes ψ slowly varying at both ends. Below
// a_min = 1e-5 the three-term expansion Λ = c1/a − 1/2 + P̂2(0)·a/2 (error O(a^{2+2p})) is used;
// above a_cut = 120^{1/(2p)} Λ < 1e-38 and 0 is returned. Measured accuracy: docs/ctd.md §3.
//
// Sampling: D(m)·cos θm exactly, by w = (tan²θm/β²)^p ~ Gamma(1/p, 1) (Eq. 49–50 of the paper as
// ported by bbm), inverted with the regularised incomplete gamma (gamma_p_inv below).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <vector>

#include "../core/half_vector.hpp"
#include "../core/math.hpp"
#include "../core/slice.hpp"
#include "ndf_lobe.hpp"
#include "sampling.hpp"

namespace localsigma {

namespace detail {

/// z − atan z without cancellation (series for z < 0.1, 10 terms: relative error < 1e-20).
inline double z_minus_atan(double z) {
    if (z < 0.1) {
        const double z2 = z * z;
        double term = z * z2, sum = 0;
        for (int k = 0; k < 10; ++k) {
            sum += (k % 2 == 0 ? 1.0 : -1.0) * term / (2 * k + 3);
            term *= z2;
        }
        return sum;
    }
    return z - std::atan(z);
}

/// x_min: (u/β²)^p is evaluated as (u/β² + x_min)^p, so that pow has finite derivatives of
/// every order at u = 0 (docs/ctd.md §6). Its effect on values is < x_min^p ≤ 1e-20 (p ≥ 0.2).
inline constexpr double kEpdSlopeFloor = 1e-100;
/// kEpdSlopeFloor in B: 0 in float (1e-100 is below half the smallest float denormal and rounds
/// to 0; written out so that no compiler sees a constant that does not fit).
template <class B>
LOCALSIGMA_HOST_DEVICE constexpr B epd_slope_floor() {
    if constexpr (sizeof(B) < sizeof(double))
        return B(0);
    else
        return B(kEpdSlopeFloor);
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Λ_EPD: quadrature and table
// ---------------------------------------------------------------------------------------------
/// The three integrals at one a, scaled by e^{a^{2p}} (so that nothing underflows), and ψ with
/// its s-derivatives (s = ln a). `refine` multiplies the number of panels (for accuracy checks).
struct EpdLambdaNode {
    double a = 0;
    double g = 0;                           ///< e^{A}·a·Λ(a),  A = a^{2p}
    double c = 0;                           ///< e^{A}·C(a) = e^{A}·P(slope_x > a) (1-D, unit β)
    double p2 = 0;                          ///< e^{A}·P̂2(a), the 1-D slope marginal
    double psi = 0, psi_s = 0, psi_ss = 0;  ///< ψ = ln g(a) + A and its derivatives in s = ln a
    double lambda = 0;                      ///< Λ(a) = e^{ψ − A}/a
};

namespace detail {
/// The integrals of EpdLambdaNode by composite 16-point Gauss–Legendre (docs/ctd.md §3):
///  * a ≥ 1/2: w = ρ^{2p} − a^{2p} = v² (ρ the slope radius), so e^{−ρ^{2p}} = e^{−A}e^{−v²};
///    geometric panels near v = 0 (scale √A), then width 0.5 to v = 10.
///  * a < 1/2: ρ = a·cosh τ on [a, 2a] (removes the √(ρ² − a²) endpoint), then η = ln ρ on
///    [2a, 115^{1/(2p)}], with panels of width 0.5 in η, narrowed to 0.5 in ln ρ^{2p} where the
///    exponential falls off (ρ^{2p} ∈ [e^{−4}, 115]).
inline EpdLambdaNode epd_lambda_quadrature(double p, double a, int refine = 1) {
    const auto& gl = gauss_legendre<16>();
    const double n2 = 2.0 * p / (std::numbers::pi * std::tgamma(1.0 / p));  // 2N(p)
    const double A = std::pow(a, 2 * p);
    double G = 0, C = 0, P = 0;
    auto panel = [&](double lo, double hi, auto&& f) {
        const int sub = refine;
        const double w = (hi - lo) / sub;
        for (int s = 0; s < sub; ++s) {
            const double l = lo + s * w, half = 0.5 * w, mid = l + half;
            for (std::size_t k = 0; k < 16; ++k) f(mid + half * gl.x[k], half * gl.w[k]);
        }
    };
    if (a >= 0.5) {
        const double a_pow = std::pow(A, 1.0 / p - 1.0);
        auto f = [&](double v, double wt) {
            const double r = v * v / A;
            const double e = std::expm1(std::log1p(r) / p);  // (ρ/a)² − 1 = (q/a)²
            const double z = std::sqrt(e);                   // q/a
            const double q = a * z;
            const double jac = (v / p) * a_pow * std::pow(1.0 + r, 1.0 / p - 1.0);  // ρ dρ / dv
            const double base = wt * std::exp(-v * v) * jac;
            P += base / q;
            C += base * std::atan(z);
            G += base * a * z_minus_atan(z);
        };
        const double vmax = 10.0;
        double lo = 0.0, width = std::min(0.5, 0.5 * std::sqrt(A));
        while (lo < vmax) {
            const double hi = std::min(vmax, lo + width);
            panel(lo, hi, f);
            lo = hi;
            width = std::min(0.5, 2.0 * width);
        }
    } else {
        // ρ ∈ [a, 2a]: ρ = a cosh τ, q = a sinh τ, ρ dρ = a² cosh τ sinh τ dτ, dρ/q = ... (see P)
        auto f_tau = [&](double tau, double wt) {
            const double ch = std::cosh(tau), sh = std::sinh(tau);
            const double rho = a * ch;
            const double e = std::exp(-std::pow(rho, 2 * p) + A);
            P += wt * e * a * ch;                           // e^{−ρ^{2p}} dq, dq = ρ dρ/q = a cosh τ dτ
            C += wt * e * std::atan(sh) * a * a * ch * sh;  // atan(q/a) ρ dρ
            G += wt * e * a * z_minus_atan(sh) * a * a * ch * sh;
        };
        panel(0.0, std::acosh(2.0) * 0.5, f_tau);
        panel(std::acosh(2.0) * 0.5, std::acosh(2.0), f_tau);
        auto f_eta = [&](double eta, double wt) {
            const double rho = std::exp(eta);
            const double x = std::pow(rho, 2 * p);
            const double e = std::exp(-x + A);
            const double ratio = a / rho;
            const double q = rho * std::sqrt((1.0 - ratio) * (1.0 + ratio));
            const double z = q / a;
            const double r2 = rho * rho;  // ρ dρ = ρ² dη
            P += wt * e * rho / q * rho;
            C += wt * e * std::atan(z) * r2;
            G += wt * e * a * z_minus_atan(z) * r2;
        };
        const double eta0 = std::log(2.0 * a);
        const double eta_cliff = -4.0 / (2 * p);           // ρ^{2p} = e^{−4}
        const double eta_max = std::log(115.0) / (2 * p);  // ρ^{2p} = 115
        const double cliff_width = std::min(0.5, 0.5 / (2 * p));
        double lo = eta0;
        while (lo < eta_max) {
            const double width = lo < eta_cliff ? 0.5 : cliff_width;
            double hi = std::min(eta_max, lo + width);
            if (lo < eta_cliff && hi > eta_cliff) hi = eta_cliff;
            panel(lo, hi, f_eta);
            lo = hi;
        }
    }
    EpdLambdaNode nd;
    nd.a = a;
    nd.g = n2 * G;
    nd.c = n2 * C;
    nd.p2 = n2 * P;
    // φ = ln g (unscaled): φ_s = a g′/g = −aC/g, φ_ss = φ_s + a²P̂2/g − φ_s²; ψ = φ + A.
    const double phi_s = -a * nd.c / nd.g;
    const double phi_ss = phi_s + a * a * nd.p2 / nd.g - phi_s * phi_s;
    nd.psi = std::log(nd.g);
    nd.psi_s = phi_s + 2 * p * A;
    nd.psi_ss = phi_ss + 4 * p * p * A;
    nd.lambda = std::exp(nd.psi - A) / a;
    return nd;
}
}  // namespace detail

/// Smith Λ of the EPD for one shape p, as a function of b² = β²tan²θ (docs/ctd.md §3): the
/// evaluation of an EpdLambdaTable, over coefficients it does not own. Trivially copyable; its
/// functions are host and device functions (LOCALSIGMA_HOST_DEVICE), so a view whose coefficients
/// are in device memory (with_coefficients: a copy of coefficients() the caller made there)
/// evaluates Λ in a CUDA kernel.
class EpdLambdaView {
public:
    static constexpr double kAMin = 1e-5;           ///< below: three-term expansion
    static constexpr double kACutExponent = 120.0;  ///< a_cut^{2p}: above, Λ = 0
    /// One segment of the interpolant: the quintic's coefficients in τ ∈ [0, 1].
    using Segment = std::array<double, 6>;

    LOCALSIGMA_HOST_DEVICE double p() const { return p_; }
    LOCALSIGMA_HOST_DEVICE double a_cut() const { return a_cut_; }
    LOCALSIGMA_HOST_DEVICE double lambda_at_cut() const { return lambda_at_cut_; }  ///< Λ(a_cut) (the jump to 0 there)
    LOCALSIGMA_HOST_DEVICE std::size_t size() const { return segments_ + 1; }

    /// Λ as a function of b² = β²tan²θ, on any Scalar.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S lambda_of_b2(const S& b2) const {
        using B = base_scalar_t<S>;
        const double b2v = double(value_of(b2));
        const double b2_cut = 1.0 / (a_cut_ * a_cut_);
        if (!(b2v > b2_cut)) return S(0);  // a > a_cut (incl. b² = 0: the normal): Λ < 1e-38
        const double b2_big = 1.0 / (kAMin * kAMin);
        if (b2v > b2_big) {
            // a < a_min: Λ = c1/a − 1/2 + P̂2(0)·a/2, 1/a = √b²
            const S r = sqrt(b2);
            return S(B(c1_)) * r - S(B(0.5)) + S(B(0.5 * p0_)) / r;
        }
        const S s = S(B(-0.5)) * log(b2);
        const double sv = double(value_of(s));
        const std::size_t k = segment(sv);
        const S tau = (s - S(B(s_min_ + double(k) * step_))) * S(B(1.0 / step_));
        const auto& c = coef_[k];
        const S psi =
            ((((S(B(c[5])) * tau + S(B(c[4]))) * tau + S(B(c[3]))) * tau + S(B(c[2]))) * tau + S(B(c[1]))) * tau +
            S(B(c[0]));
        return exp(psi - exp(S(B(2 * p_)) * s) - s);
    }

    /// Λ(b²) and its first two b²-derivatives, in closed form from the interpolant:
    /// Λ = e^E, E = ψ(s) − e^{2ps} − s, s = −½ ln b²  (Λ_s = ΛE_s, Λ_ss = Λ(E_ss + E_s²)).
    LOCALSIGMA_HOST_DEVICE void lambda_of_b2_derivs(double b2, double& l0, double& l1, double& l2) const {
        const double b2_cut = 1.0 / (a_cut_ * a_cut_);
        if (!(b2 > b2_cut)) {
            l0 = l1 = l2 = 0;
            return;
        }
        if (b2 > 1.0 / (kAMin * kAMin)) {
            const double r = std::sqrt(b2);
            const double lr = c1_ - 0.5 * p0_ / (r * r), lrr = p0_ / (r * r * r);
            l0 = c1_ * r - 0.5 + 0.5 * p0_ / r;
            l1 = lr / (2 * r);                              // dr/db² = 1/(2r)
            l2 = lrr / (4 * r * r) - lr / (4 * r * r * r);  // d²r/db²² = −1/(4r³)
            return;
        }
        const double s = -0.5 * std::log(b2);
        double psi, psi_s, psi_ss;
        psi_derivs(s, psi, psi_s, psi_ss);
        const double e2ps = std::exp(2 * p_ * s);
        const double E = psi - e2ps - s, Es = psi_s - 2 * p_ * e2ps - 1, Ess = psi_ss - 4 * p_ * p_ * e2ps;
        const double lam = std::exp(E), lam_s = lam * Es, lam_ss = lam * (Ess + Es * Es);
        const double s1 = -0.5 / b2, s2 = 0.5 / (b2 * b2);
        l0 = lam;
        l1 = lam_s * s1;
        l2 = lam_ss * s1 * s1 + lam_s * s2;
    }

    /// Λ(b²) and dΛ/db² only (the first-order closed forms; lambda_of_b2_derivs without Λ″).
    LOCALSIGMA_HOST_DEVICE void lambda_of_b2_d1(double b2, double& l0, double& l1) const {
        const double b2_cut = 1.0 / (a_cut_ * a_cut_);
        if (!(b2 > b2_cut)) {
            l0 = l1 = 0;
            return;
        }
        if (b2 > 1.0 / (kAMin * kAMin)) {
            const double r = std::sqrt(b2);
            l0 = c1_ * r - 0.5 + 0.5 * p0_ / r;
            l1 = (c1_ - 0.5 * p0_ / (r * r)) / (2 * r);
            return;
        }
        const double s = -0.5 * std::log(b2);
        const std::size_t k = segment(s);
        const double tau = (s - (s_min_ + double(k) * step_)) / step_;
        const auto& c = coef_[k];
        const double psi = ((((c[5] * tau + c[4]) * tau + c[3]) * tau + c[2]) * tau + c[1]) * tau + c[0];
        const double psi_s = ((((5 * c[5] * tau + 4 * c[4]) * tau + 3 * c[3]) * tau + 2 * c[2]) * tau + c[1]) / step_;
        const double e2ps = std::exp(2 * p_ * s);
        l0 = std::exp(psi - e2ps - s);
        l1 = l0 * (psi_s - 2 * p_ * e2ps - 1) * (-0.5 / b2);  // Λ_s·ds/db², ds/db² = −1/(2b²)
    }

    /// Λ along a jet of b² (Method::analytic): chain() with the closed-form derivatives.
    template <class J>
    LOCALSIGMA_HOST_DEVICE J lambda_jet(const J& b2) const {
        double l0, l1, l2;
        lambda_of_b2_derivs(double(value_of(b2)), l0, l1, l2);
        return chain(b2, l0, l1, l2);
    }

    /// ψ and its s-derivatives from the interpolant (s inside the table).
    LOCALSIGMA_HOST_DEVICE void psi_derivs(double s, double& psi, double& psi_s, double& psi_ss) const {
        const std::size_t k = segment(s);
        const double tau = (s - (s_min_ + double(k) * step_)) / step_;
        const auto& c = coef_[k];
        psi = ((((c[5] * tau + c[4]) * tau + c[3]) * tau + c[2]) * tau + c[1]) * tau + c[0];
        const double d1 = (((5 * c[5] * tau + 4 * c[4]) * tau + 3 * c[3]) * tau + 2 * c[2]) * tau + c[1];
        const double d2 = ((20 * c[5] * tau + 12 * c[4]) * tau + 6 * c[3]) * tau + 2 * c[2];
        psi_s = d1 / step_;
        psi_ss = d2 / (step_ * step_);
    }

    /// The segments (size() − 1 of them), where this view reads them.
    const Segment* coefficients() const { return coef_; }
    std::size_t segments() const { return segments_; }
    /// The same table reading its segments at `c` (e.g. a device copy of coefficients(), of
    /// segments() elements; the caller owns that memory and keeps it alive while the view is used).
    EpdLambdaView with_coefficients(const Segment* c) const {
        EpdLambdaView v = *this;
        v.coef_ = c;
        return v;
    }

protected:
    LOCALSIGMA_HOST_DEVICE std::size_t segment(double s) const {
        const double f = (s - s_min_) / step_;
        const long k = static_cast<long>(std::floor(f));
        return static_cast<std::size_t>(std::clamp<long>(k, 0, static_cast<long>(segments_) - 1));
    }

    double p_ = 1, step_ = 0.0625, s_min_ = 0, s_max_ = 0, s_cut_ = 0, a_cut_ = 1, c1_ = 0, p0_ = 0, lambda_at_cut_ = 0;
    const Segment* coef_ = nullptr;
    std::size_t segments_ = 0;
};

/// The Λ table of one shape p: builds the quintic Hermite interpolant of ψ (docs/ctd.md §3) and
/// owns its coefficients; evaluation is EpdLambdaView's. Not copyable (held by shared_ptr, get()).
class EpdLambdaTable : public EpdLambdaView {
public:
    /// Grid step in s = ln a: 1/16, narrowed as 1/(8p) for p > 2 (the EPD's edge at a ≈ 1 sharpens
    /// with p; the quintic's error scales as step⁶).
    static double step_for(double p) { return p > 2 ? 0.125 / p : 0.0625; }

    explicit EpdLambdaTable(double p) {
        p_ = p;
        if (!(p >= 0.2 && p <= 5.0)) throw std::invalid_argument("localsigma::EpdLambdaTable: p must be in [0.2, 5]");
        s_min_ = std::log(kAMin);
        a_cut_ = std::pow(kACutExponent, 1.0 / (2 * p));
        s_cut_ = std::log(a_cut_);
        step_ = step_for(p);
        const int n = static_cast<int>(std::ceil((s_cut_ - s_min_) / step_)) + 1;
        std::vector<EpdLambdaNode> nodes;
        nodes.reserve(static_cast<std::size_t>(n));
        for (int k = 0; k < n; ++k) nodes.push_back(detail::epd_lambda_quadrature(p, std::exp(s_min_ + k * step_)));
        storage_.resize(static_cast<std::size_t>(n - 1));
        const double h = step_;
        for (int k = 0; k + 1 < n; ++k) {
            const auto& L = nodes[static_cast<std::size_t>(k)];
            const auto& R = nodes[static_cast<std::size_t>(k + 1)];
            // quintic Hermite on τ ∈ [0, 1] matching value, h·ψ′, h²·ψ″ at both ends
            const double c0 = L.psi, c1 = h * L.psi_s, c2 = 0.5 * h * h * L.psi_ss;
            const double r0 = R.psi - c0 - c1 - c2;
            const double r1 = h * R.psi_s - c1 - 2 * c2;
            const double r2 = h * h * R.psi_ss - 2 * c2;
            storage_[static_cast<std::size_t>(k)] = {
                c0, c1, c2, 10 * r0 - 4 * r1 + 0.5 * r2, -15 * r0 + 7 * r1 - r2, 6 * r0 - 3 * r1 + 0.5 * r2};
        }
        s_max_ = s_min_ + (n - 1) * h;
        // expansion constants: c1 = ∫_0^∞ r P̂2 dr = N Γ(3/(2p))/p, P̂2(0) = N Γ(1/(2p))/p
        const double norm = p / (std::numbers::pi * std::tgamma(1.0 / p));
        c1_ = norm * std::tgamma(1.5 / p) / p;
        p0_ = norm * std::tgamma(0.5 / p) / p;
        lambda_at_cut_ = nodes.back().lambda;
        coef_ = storage_.data();
        segments_ = storage_.size();
    }

    EpdLambdaTable(const EpdLambdaTable&) = delete;
    EpdLambdaTable& operator=(const EpdLambdaTable&) = delete;

    /// The shared table for p, built once per distinct p and kept for the life of the program
    /// (thread-safe): EpdDistribution holds a view of it, not a reference count, so that the
    /// distribution stays trivially copyable (device code; 10–25 KB per distinct p).
    static std::shared_ptr<const EpdLambdaTable> get(double p) {
        static std::mutex mutex;
        static std::map<double, std::shared_ptr<const EpdLambdaTable>> cache;
        std::lock_guard<std::mutex> lock(mutex);
        auto& slot = cache[p];
        if (!slot) slot = std::make_shared<const EpdLambdaTable>(p);
        return slot;
    }

    const EpdLambdaView& view() const { return *this; }

private:
    std::vector<Segment> storage_;
};

// ---------------------------------------------------------------------------------------------
// The distribution
// ---------------------------------------------------------------------------------------------
template <class T = double>
class EpdDistribution {
public:
    static constexpr const char* name = "epd";

    /// β > 0 (slope scale; = Beckmann α at p = 1), p ∈ [0.2, 5] (shape). Throws
    /// std::invalid_argument otherwise. Builds (or reuses) the Λ table for p.
    explicit EpdDistribution(T beta_ = T(0.1), T p_ = T(1)) : beta(beta_), p(p_) {
        if (!(beta > 0) || !std::isfinite(double(beta)))
            throw std::invalid_argument("localsigma::EpdDistribution: beta must be finite and > 0");
        if (!(p >= T(0.2) && p <= T(5)))
            throw std::invalid_argument("localsigma::EpdDistribution: p must be in [0.2, 5]");
        norm_ = double(p) / (std::numbers::pi * std::tgamma(1.0 / double(p)));
        table_ = EpdLambdaTable::get(double(p))->view();
    }

    T beta, p;

    LOCALSIGMA_HOST_DEVICE double normalisation() const { return norm_; }  ///< N(p) = p/(πΓ(1/p))
    /// Λ of p: a view of the shared EpdLambdaTable::get(p) (host memory).
    LOCALSIGMA_HOST_DEVICE const EpdLambdaView& lambda_table() const { return table_; }
    /// The same distribution reading Λ's segments at `c` (e.g. a device copy of
    /// lambda_table().coefficients(), of lambda_table().segments() elements, owned by the caller).
    EpdDistribution with_lambda_coefficients(const EpdLambdaView::Segment* c) const {
        EpdDistribution d = *this;
        d.table_ = table_.with_coefficients(c);
        return d;
    }

    /// (tan²θm/β² + x_min)^p: the exponent, with the floor that keeps pow differentiable at 0.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S exponent_of_x(const S& x) const {
        return pow(x + S(detail::epd_slope_floor<base_scalar_t<S>>()), base_scalar_t<S>(p));
    }

    /// D(m) = N/(β² cos⁴θm)·exp(−(tan²θm/β²)^p), 0 for m_z ≤ 0. Below m_z = 1e-60 the exponential
    /// is exactly 0 in double for every β ≤ 2, p ≥ 0.2 while cos⁴θm underflows: 0 is returned.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S D(const Vec3<S>& m) const {
        if (!(value_of(m.z) > 1e-60)) return S(0);
        const S cos2 = m.z * m.z;
        const S x = (m.x * m.x + m.y * m.y) / (cos2 * S(beta * beta));
        return exp(-exponent_of_x(x)) * S(norm_ / double(beta * beta)) / (cos2 * cos2);
    }

    /// ln P22 as a function of u = tan²θm and its u-derivatives (closed form, x = u/β² + x_min):
    /// ln(N/β²) − x^p,  −(p/β²)x^{p−1},  −(p(p−1)/β⁴)x^{p−2}.
    LOCALSIGMA_HOST_DEVICE double ln_p22_u0(double u) const {
        const double b2 = double(beta * beta), x = u / b2 + detail::kEpdSlopeFloor;
        return std::log(norm_ / b2) - std::pow(x, double(p));
    }
    LOCALSIGMA_HOST_DEVICE double ln_p22_u1(double u) const {
        const double b2 = double(beta * beta), x = u / b2 + detail::kEpdSlopeFloor, pp = double(p);
        return -pp / b2 * std::pow(x, pp - 1);
    }
    LOCALSIGMA_HOST_DEVICE double ln_p22_u2(double u) const {
        const double b2 = double(beta * beta), x = u / b2 + detail::kEpdSlopeFloor, pp = double(p);
        return -pp * (pp - 1) / (b2 * b2) * std::pow(x, pp - 2);
    }

    /// b² = β²tan²θ of a direction v (v_z > 0): Λ depends on a = 1/b only.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S projected_roughness2(const Vec3<S>& v) const {
        return (v.x * v.x + v.y * v.y) * S(beta * beta) / (v.z * v.z);
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S lambda(const Vec3<S>& v) const {
        return table_.lambda_of_b2(projected_roughness2(v));
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S G1(const Vec3<S>& v) const {
        return S(1) / (S(1) + lambda(v));
    }
    /// Λ(v) and its derivative along a tangent v′ of v, in double (the first-order closed form):
    /// Λ′ = dΛ/db²·(b²)′, (b²)′ = 2β²(v_x v_x′ + v_y v_y′)/v_z² − 2b²·v_z′/v_z.
    LOCALSIGMA_HOST_DEVICE void lambda_d1(const Vec3<double>& v, const Vec3<double>& dv, double& l, double& dl) const {
        const double b2 = double(beta * beta), z2 = v.z * v.z, bb = (v.x * v.x + v.y * v.y) * b2 / z2;
        const double dbb = 2 * (v.x * dv.x + v.y * dv.y) * b2 / z2 - 2 * bb * dv.z / v.z;
        table_.lambda_of_b2_d1(bb, l, dl);
        dl *= dbb;
    }

    /// A normal m distributed as D(m)·cos θm: φ = 2πu2, tan²θm = β²·w^{1/p}, w = P⁻¹(1/p, u1).
    Vec3<T> sample_normal(T u1, T u2) const {
        const double w = detail::gamma_p_inv(1.0 / double(p), std::clamp(double(u1), 0.0, 1.0 - 1e-16));
        const double tan_t = double(beta) * std::pow(w, 0.5 / double(p));
        const double phi = 2 * std::numbers::pi * double(u2);
        const double cos_t = 1.0 / std::sqrt(1.0 + tan_t * tan_t), sin_t = tan_t * cos_t;
        return {T(sin_t * std::cos(phi)), T(sin_t * std::sin(phi)), T(cos_t)};
    }
    /// Density of sample_normal per unit solid angle: D(m)·cos θm.
    T pdf_normal(const Vec3<T>& m) const { return D(m) * m.z; }

    /// D(h) along a slice (Method::analytic): D = exp(ln P22(u))/cos⁴θh, u = tan²θh, ln P22 by
    /// its closed-form u-derivatives and the jet's exp. (Beckmann and GGX take P22's value
    /// directly and fold in the anisotropy, detail::ndf_slice_jet of microfacet.hpp; evaluating
    /// the EPD that way would change the last bits of every EPD/CTD σ.)
    template <class J>
    LOCALSIGMA_HOST_DEVICE J slice_d_jet(const SliceJet<J>& j) const {
        const double uv = value_of(j.u);
        const J ln_p22 = chain(j.u, ln_p22_u0(uv), ln_p22_u1(uv), ln_p22_u2(uv));
        const J cos2_h = j.p.h.z * j.p.h.z;
        return exp(ln_p22) / (cos2_h * cos2_h);
    }

private:
    double norm_ = 1 / std::numbers::pi;
    EpdLambdaView table_;
};

/// The bare EPD as a lobe, f(i, o) = D(h): ndf_lobe.hpp's NdfLobe for the EPD, whose eval and
/// analytic jet it uses; it samples D(m)·cos θm instead of visible normals (the EPD has no
/// visible-normal sampler). In the slope measure f·cos⁴θh = P22, so
/// σ² = (β²/p)·(u/β²)^{1−p} exactly (docs/ctd.md §5).
template <class T = double>
class EpdNdfLobe : public NdfLobe<T, EpdDistribution> {
public:
    using NdfLobe<T, EpdDistribution>::distribution;
    using NdfLobe<T, EpdDistribution>::eval;

    explicit EpdNdfLobe(EpdDistribution<T> d = EpdDistribution<T>()) : NdfLobe<T, EpdDistribution>(std::move(d)) {}
    EpdNdfLobe(T beta, T p) : NdfLobe<T, EpdDistribution>(EpdDistribution<T>(beta, p)) {}

    /// Sampling D(m)cos θm and reflecting: pdf = D(h) cos θh/(4 o·h).
    std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T /*u_lobe*/ = T(0)) const {
        if (!(i.z > 0)) return std::nullopt;
        const Vec3<T> m = distribution.sample_normal(u1, u2);
        if (!(dot(i, m) > 0)) return std::nullopt;
        const Vec3<T> o = reflect(i, m);
        if (!(o.z > 0)) return std::nullopt;
        const T pd = pdf(i, o);
        if (!(pd > 0)) return std::nullopt;
        return BsdfSample{o, eval(i, o) * (o.z / pd), pd};
    }
    T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        if (!(i.z > 0 && o.z > 0)) return T(0);
        const Vec3<T> h = normalize(i + o);
        return distribution.D(h) * h.z / (T(4) * dot(o, h));
    }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

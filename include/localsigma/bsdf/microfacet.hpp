// localsigma — microfacet normal distributions (Beckmann and GGX, anisotropic), Smith masking
// and visible-normal sampling.
//
// Slope space (Heitz 2014, "Understanding the masking-shadowing function", JCGT 3(2)):
// D(m) = P22(m̃)/cos⁴θm with m̃ = (−m_x/m_z, −m_y/m_z) and, for anisotropic roughness, the
// stretched squared slope u = m̃_x²/αx² + m̃_y²/αy² (= tan²θm/α² when isotropic):
//   Beckmann  P22 = exp(−u)/(π αx αy)                       (Walter et al. 2007, Eq. 25)
//   GGX       P22 = 1/(π αx αy (1 + u)²)                     (Walter et al. 2007, Eq. 33)
// Smith Λ with b² = α(φ)² tan²θ, α(φ)² = cos²φ αx² + sin²φ αy² (Heitz 2014, Eq. 86 ff.):
//   Beckmann  Λ = (erf(a) − 1)/2 + exp(−a²)/(2a√π), a = 1/b (exact erf form, no rational
//             approximation: its derivative jumps at a = 1.6)
//   GGX       Λ = (√(1 + b²) − 1)/2 = b²/(2(1 + √(1 + b²)))   (the second form is stable at b → 0)
// Visible normals D_v(m) = G1(v)·max(0, v·m)·D(m)/cos θv (Heitz & d'Eon 2014, Eq. 2), sampled for
// GGX as in Heitz 2018 (JCGT 7(4)), for Beckmann by the stretch / sample-α=1 / unstretch scheme of
// Heitz & d'Eon 2014 §4 with the slope-x CDF inverted numerically (continuous in the random
// numbers, as pbrt-v3 and Mitsuba do instead of the paper's fitted inverse).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <cmath>
#include <numbers>

#include "../core/half_vector.hpp"
#include "../core/math.hpp"
#include "../core/slice.hpp"
#include "sampling.hpp"

namespace localsigma {

namespace detail {
/// Beckmann Λ(a) is below 1e-270 for a > 25; we return exactly 0 there (value and derivatives).
inline constexpr double kBeckmannLambdaCutoff = 25.0;

/// D(h) along a slice (Method::analytic) for the anisotropic closed-form distributions below:
/// D = P22(u_a)/cos⁴θh with u_a = tan²θh·(cos²φh/αx² + sin²φh/αy²) (φh is constant along the
/// slice), P22 = exp(ln P22) by the chain rule (e^g)′ = e^g·g′, (e^g)″ = e^g·(g″ + g′²) with the
/// value taken directly (p22_u). Their slice_d_jet (AnisotropicSlopeDistribution).
template <class J, class Distribution>
LOCALSIGMA_HOST_DEVICE J ndf_slice_jet(const Distribution& distribution, const SliceJet<J>& j) {
    const auto ax = distribution.alpha_x, ay = distribution.alpha_y;
    const double k_phi = j.cos_phi_h * j.cos_phi_h / (ax * ax) + j.sin_phi_h * j.sin_phi_h / (ay * ay);
    const J ua = j.u * J(k_phi);
    const double uav = value_of(ua);
    const double p0 = distribution.p22_u(uav), l1 = distribution.ln_p22_u1(uav), l2 = distribution.ln_p22_u2(uav);
    const J p22 = chain(ua, p0, p0 * l1, p0 * (l2 + l1 * l1));
    const J cos2_h = j.p.h.z * j.p.h.z;
    return p22 / (cos2_h * cos2_h);
}

/// D(h) and (ln D)′ at ε = 0 along either slice, in double (the first-order closed form of
/// SliceDerivativeBsdf models): φh is constant and θh′ = 1, so with k_φ = cos²φh/αx² + sin²φh/αy²
/// and u_a = t²k_φ, (ln D)′ = (ln P22)′(u_a)·u_a′ + 4t, u_a′ = 2t(1 + t²)k_φ (the 4t is
/// (−4 ln cos θh)′ = 4 tan θh).
template <class Distribution>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void ndf_d1(const Distribution& dist, const SliceFrame& fr, double& d,
                                                     double& dln) {
    // α² rounded in the parameters' scalar, as D and Λ square them (float models)
    const double ax2 = double(dist.alpha_x * dist.alpha_x), ay2 = double(dist.alpha_y * dist.alpha_y);
    const double k_phi = fr.a.y * fr.a.y / ax2 + fr.a.x * fr.a.x / ay2;  // cos φh = a.y, sin φh = −a.x
    const double t = fr.t, ua = t * t * k_phi;
    d = dist.D(fr.h);
    dln = dist.ln_p22_u1(ua) * (2 * t * (1 + t * t) * k_phi) + 4 * t;
}

/// ln P22 in the slope s = (m_x, m_y)/m_z of the normal, to second order, for the anisotropic
/// closed-form distributions below: with A = diag(1/αx², 1/αy²) and q = sᵀAs (the stretched
/// squared slope), ∇ ln P22 = l₁·2As and ∇² ln P22 = l₁·2A + l₂·(2As)(2As)ᵀ, l₁, l₂ the first two
/// derivatives of ln P22 in q (ln_p22_u1/u2). Beckmann (l₁ = −1, l₂ = 0): ∇² = −2A; GGX
/// (l₁ = −2/(1 + q), l₂ = 2/(1 + q)²): ∇² = −4A/(1 + q) + 8(As)(As)ᵀ/(1 + q)². A distribution
/// without (αx, αy) writes ln P22 in q = |s|² itself (A = I; the exponential-power distribution
/// of bsdf/epd.hpp, whose β is inside its ln_p22_u1/u2).
template <class Distribution>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void ndf_slope_log_hessian(const Distribution& dist, const Vec2<double>& s,
                                                                    Vec2<double>& grad, Mat2& hess) {
    double ax2 = 1, ay2 = 1;
    if constexpr (requires { dist.alpha_x; }) {
        ax2 = double(dist.alpha_x * dist.alpha_x);
        ay2 = double(dist.alpha_y * dist.alpha_y);
    }
    const double gx = 2 * s.x / ax2, gy = 2 * s.y / ay2;  // ∇q = 2As
    const double q = s.x * s.x / ax2 + s.y * s.y / ay2;
    const double l1 = dist.ln_p22_u1(q), l2 = dist.ln_p22_u2(q);
    grad = Vec2<double>(l1 * gx, l1 * gy);
    hess[0][0] = l1 * 2 / ax2 + l2 * gx * gx;
    hess[1][1] = l1 * 2 / ay2 + l2 * gy * gy;
    hess[0][1] = hess[1][0] = l2 * gx * gy;
}

/// The two quadratic forms of an anisotropic slope distribution with roughness (αx, αy)
/// (Heitz 2014, "Understanding the masking-shadowing function", JCGT 3(2), Eq. 73 and 80), shared
/// by every distribution below,
///   u  = (m_x²/αx² + m_y²/αy²)/m_z², the stretched squared slope of a normal m (m_z > 0);
///   b² = (v_x²αx² + v_y²αy²)/v_z² = α(φ)²tan²θ of a direction v (v_z > 0), Smith Λ's argument.
/// They and what follows from them (Smith Λ of a direction from the distribution's Λ(b²), G1, D
/// along a slice) are the members of this base; Derived supplies D, P22, Λ(b²) (lambda_of_b2)
/// and its sampler.
/// An aggregate, so a distribution is still written {αx, αy}.
template <class Derived, class T>
struct AnisotropicSlopeDistribution {
    T alpha_x = T(0.1), alpha_y = T(0.1);

    /// Stretched squared slope u of a normal m (m_z > 0).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S stretched_slope2(const Vec3<S>& m) const {
        return (m.x * m.x / S(alpha_x * alpha_x) + m.y * m.y / S(alpha_y * alpha_y)) / (m.z * m.z);
    }
    /// b² = α(φ)²·tan²θ of a direction v (v_z > 0).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S projected_roughness2(const Vec3<S>& v) const {
        return (v.x * v.x * S(alpha_x * alpha_x) + v.y * v.y * S(alpha_y * alpha_y)) / (v.z * v.z);
    }
    /// Smith Λ(v) = Λ(b²(v)).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S lambda(const Vec3<S>& v) const {
        return Derived::lambda_of_b2(projected_roughness2(v));
    }
    /// Λ(v) and its derivative along a tangent v′ of v, in double (the first-order closed form):
    /// Λ′ = dΛ/db²·(b²)′ with (b²)′ = 2(v_x v_x′αx² + v_y v_y′αy²)/v_z² − 2b²·v_z′/v_z; Λ is the
    /// same number as lambda(v).
    LOCALSIGMA_HOST_DEVICE void lambda_d1(const Vec3<double>& v, const Vec3<double>& dv, double& l, double& dl) const {
        const double ax2 = double(alpha_x * alpha_x), ay2 = double(alpha_y * alpha_y);
        const double z2 = v.z * v.z;
        const double b2 = (v.x * v.x * ax2 + v.y * v.y * ay2) / z2;
        const double db2 = 2 * (v.x * dv.x * ax2 + v.y * dv.y * ay2) / z2 - 2 * b2 * dv.z / v.z;
        double dl_db2;
        Derived::lambda_of_b2_d1(b2, l, dl_db2);
        dl = dl_db2 * db2;
    }
    /// Smith G1(v) = 1/(1 + Λ(v)) (Heitz 2014).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S G1(const Vec3<S>& v) const {
        return S(1) / (S(1) + lambda(v));
    }
    /// D(h) along a slice, for Method::analytic (ndf_slice_jet).
    template <class J>
    LOCALSIGMA_HOST_DEVICE J slice_d_jet(const SliceJet<J>& j) const {
        return ndf_slice_jet(static_cast<const Derived&>(*this), j);
    }
};
}  // namespace detail

template <class T = double>
struct BeckmannDistribution : detail::AnisotropicSlopeDistribution<BeckmannDistribution<T>, T> {
    using Base = detail::AnisotropicSlopeDistribution<BeckmannDistribution<T>, T>;
    using Base::alpha_x, Base::alpha_y, Base::stretched_slope2;

    static constexpr const char* name = "beckmann";

    /// ln P22 as a function of u, with its first two derivatives (closed form: −u + const).
    /// F is the precision of the computation (the estimator's jets use double for any T).
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE F ln_p22_u0(F u) const {
        return -u - std::log(std::numbers::pi_v<F> * F(alpha_x) * F(alpha_y));
    }
    /// P22 as a function of u (= exp(ln_p22_u0(u)), without the logarithm).
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE F p22_u(F u) const {
        return std::exp(-u) / (std::numbers::pi_v<F> * F(alpha_x) * F(alpha_y));
    }
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE static constexpr F ln_p22_u1(F) {
        return F(-1);
    }
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE static constexpr F ln_p22_u2(F) {
        return F(0);
    }

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S D(const Vec3<S>& m) const {
        // Below m_z = 1e-70 exp(−u) is exactly 0 for any α ≤ 4 (u > 1e138), and cos⁴ underflows.
        if (!(value_of(m.z) > 1e-70)) return S(0);
        const S cos2 = m.z * m.z;
        return exp(-stretched_slope2(m)) / (S(pi_v<S> * alpha_x * alpha_y) * cos2 * cos2);
    }

    /// Λ as a function of b² (exact erf form).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE static S lambda_of_b2(const S& b2) {
        using B = base_scalar_t<S>;
        constexpr B cut2 = B(1) / B(detail::kBeckmannLambdaCutoff * detail::kBeckmannLambdaCutoff);
        const bool negligible = value_of(b2) < cut2;
        const S a = S(1) / sqrt(negligible ? S(cut2) : b2);  // guarded: finite on both branches
        const S e = exp(-a * a);                             // shared with erfc′ (for dual S)
        const S lam = (e * S(std::numbers::inv_sqrtpi_v<B>) / a - erfc_with_exp(a, e)) * S(0.5);
        return select(negligible, S(0), lam);
    }
    /// Λ(b²) and dΛ/db², sharing exp(−a²) (a = 1/b): dΛ/db² = Λ′(a)·da/db² = e·a/(4√π), from
    /// Λ′(a) = −e/(2√π a²) and da/db² = −a³/2. Λ is the same number as lambda_of_b2<double>.
    LOCALSIGMA_HOST_DEVICE static void lambda_of_b2_d1(double b2, double& l, double& dl) {
        constexpr double cut2 = 1.0 / (detail::kBeckmannLambdaCutoff * detail::kBeckmannLambdaCutoff);
        if (b2 < cut2) {
            l = dl = 0;
            return;
        }
        const double a = 1.0 / std::sqrt(b2), e = std::exp(-a * a), isp = std::numbers::inv_sqrtpi_v<double>;
        l = (e * isp / a - std::erfc(a)) * 0.5;
        dl = e * a * isp * 0.25;
    }
    /// Λ(a) and its a-derivatives in closed form, a = 1/b:
    /// Λ′(a) = −exp(−a²)/(2√π a²),  Λ″(a) = exp(−a²)(1/a + 1/a³)/√π.
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE static void lambda_of_a_derivs(F a, F& l0, F& l1, F& l2) {
        if (a > F(detail::kBeckmannLambdaCutoff)) {
            l0 = l1 = l2 = 0;
            return;
        }
        const F e = std::exp(-a * a), isp = std::numbers::inv_sqrtpi_v<F>;
        l0 = (e * isp / a - std::erfc(a)) * F(0.5);
        l1 = -e * isp / (F(2) * a * a);
        l2 = e * isp * (F(1) / a + F(1) / (a * a * a));
    }

    /// Sample a visible normal for direction v (v_z > 0).
    LOCALSIGMA_HOST_DEVICE Vec3<T> sample_visible(const Vec3<T>& v, T u1, T u2) const {
        // 1. stretch to the α = 1 configuration
        const Vec3<T> vs = normalize(Vec3<T>(alpha_x * v.x, alpha_y * v.y, v.z));
        // 2. sample slopes of the α = 1 visible distribution for θ = θ(vs), φ = 0
        T sx, sy;
        sample_slopes_unit(vs.z, u1, u2, sx, sy);
        // 3. rotate by φ(vs) and unstretch
        const T r = std::hypot(vs.x, vs.y);
        const T cphi = r > 0 ? vs.x / r : T(1), sphi = r > 0 ? vs.y / r : T(0);
        const T tx = cphi * sx - sphi * sy, ty = sphi * sx + cphi * sy;
        return normal_from_slope(Vec2<T>(alpha_x * tx, alpha_y * ty));
    }

    /// Visible slopes of the α = 1 Beckmann distribution for a direction at cos θ in the xz
    /// plane. The density of slope x̃ is ∝ exp(−x̃²)(1 − x̃ tanθ) on x̃ < cot θ (ỹ is independent,
    /// standard 1-D Beckmann): its CDF is ∝ (1 + erf x̃) + tanθ·exp(−x̃²)/√π, inverted by
    /// bracketed Newton iteration.
    LOCALSIGMA_HOST_DEVICE static void sample_slopes_unit(T cos_theta, T u1, T u2, T& sx, T& sy) {
        using std::numbers::inv_sqrtpi_v;
        using std::numbers::pi_v;
        sy = T(detail::erfinv(2.0 * std::clamp(double(u2), 1e-12, 1.0 - 1e-12) - 1.0));
        if (cos_theta > T(1) - T(1e-9)) {  // normal incidence: radial inversion
            const T rr = std::sqrt(-std::log1p(-std::min(u1, T(1) - T(1e-16))));
            const T phi = T(2) * pi_v<T> * u2;
            sx = rr * std::cos(phi);
            sy = rr * std::sin(phi);
            return;
        }
        const T sin_theta = std::sqrt(std::max(T(0), T(1) - cos_theta * cos_theta));
        const T tan_theta = sin_theta / cos_theta, cot_theta = cos_theta / sin_theta;
        auto cdf = [&](T x) { return (T(1) + std::erf(x)) + tan_theta * std::exp(-x * x) * inv_sqrtpi_v<T>; };
        const T norm = cdf(cot_theta);
        const T target = std::clamp(u1, T(1e-15), T(1) - T(1e-15)) * norm;
        T lo = T(-8), hi = cot_theta, x = std::clamp(T(0), lo, hi);
        for (int it = 0; it < 60; ++it) {
            const T fx = cdf(x) - target;
            if (fx > 0)
                hi = x;
            else
                lo = x;
            const T pdf = T(2) * inv_sqrtpi_v<T> * std::exp(-x * x) * (T(1) - x * tan_theta);
            T next = x - fx / pdf;
            if (!(next > lo && next < hi)) next = T(0.5) * (lo + hi);
            if (std::abs(next - x) < T(1e-13) * (T(1) + std::abs(x))) {
                x = next;
                break;
            }
            x = next;
        }
        sx = x;
    }
};

template <class T = double>
struct GgxDistribution : detail::AnisotropicSlopeDistribution<GgxDistribution<T>, T> {
    using Base = detail::AnisotropicSlopeDistribution<GgxDistribution<T>, T>;
    using Base::alpha_x, Base::alpha_y, Base::stretched_slope2;

    static constexpr const char* name = "ggx";

    /// ln P22 = −2 ln(1 + u) + const; derivatives −2/(1 + u) and 2/(1 + u)².
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE F ln_p22_u0(F u) const {
        return -F(2) * std::log1p(u) - std::log(std::numbers::pi_v<F> * F(alpha_x) * F(alpha_y));
    }
    /// P22 as a function of u (= exp(ln_p22_u0(u)), without the logarithms).
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE F p22_u(F u) const {
        return F(1) / (std::numbers::pi_v<F> * F(alpha_x) * F(alpha_y) * (F(1) + u) * (F(1) + u));
    }
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE static F ln_p22_u1(F u) {
        return -F(2) / (F(1) + u);
    }
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE static F ln_p22_u2(F u) {
        return F(2) / ((F(1) + u) * (F(1) + u));
    }

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S D(const Vec3<S>& m) const {
        if (!(value_of(m.z) > 0)) return S(0);
        // cos⁴θ·(1 + u)² written as (m_x²/αx² + m_y²/αy² + m_z²)², which cannot underflow to 0.
        const S q = m.x * m.x / S(alpha_x * alpha_x) + m.y * m.y / S(alpha_y * alpha_y) + m.z * m.z;
        return S(1) / (S(pi_v<S> * alpha_x * alpha_y) * q * q);
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE static S lambda_of_b2(const S& b2) {
        // Stable at b → 0; the direct form for b² ≥ 1 keeps b² = ∞ (grazing) finite: Λ = ∞, G1 = 0.
        return value_of(b2) < 1 ? S(b2 / (S(2) * (S(1) + sqrt(S(1) + b2)))) : S((sqrt(S(1) + b2) - S(1)) * S(0.5));
    }
    /// Λ(b²) and dΛ/db² = 1/(4√(1 + b²)), sharing the square root; Λ as lambda_of_b2<double>.
    LOCALSIGMA_HOST_DEVICE static void lambda_of_b2_d1(double b2, double& l, double& dl) {
        const double r = std::sqrt(1 + b2);
        l = b2 < 1 ? b2 / (2 * (1 + r)) : (r - 1) * 0.5;
        dl = 0.25 / r;
    }
    /// Λ(b²) and its b²-derivatives in closed form: Λ′ = 1/(4√(1+b²)), Λ″ = −1/(8(1+b²)^{3/2}).
    template <std::floating_point F>
    LOCALSIGMA_HOST_DEVICE static void lambda_of_b2_derivs(F b2, F& l0, F& l1, F& l2) {
        const F r = std::sqrt(F(1) + b2);
        l0 = b2 / (F(2) * (F(1) + r));
        l1 = F(1) / (F(4) * r);
        l2 = -F(1) / (F(8) * r * r * r);
    }

    /// Heitz 2018, "Sampling the GGX distribution of visible normals", JCGT 7(4), Listing 1.
    LOCALSIGMA_HOST_DEVICE Vec3<T> sample_visible(const Vec3<T>& v, T u1, T u2) const {
        const Vec3<T> vh = normalize(Vec3<T>(alpha_x * v.x, alpha_y * v.y, v.z));
        const T len2 = vh.x * vh.x + vh.y * vh.y;
        const Vec3<T> t1 = len2 > 0 ? Vec3<T>(-vh.y, vh.x, T(0)) * (T(1) / std::sqrt(len2)) : Vec3<T>(1, 0, 0);
        const Vec3<T> t2 = cross(vh, t1);
        const T r = std::sqrt(u1), phi = T(2) * std::numbers::pi_v<T> * u2;
        const T p1 = r * std::cos(phi);
        const T s = T(0.5) * (T(1) + vh.z);
        const T p2 = (T(1) - s) * std::sqrt(std::max(T(0), T(1) - p1 * p1)) + s * r * std::sin(phi);
        const Vec3<T> nh = t1 * p1 + t2 * p2 + vh * std::sqrt(std::max(T(0), T(1) - p1 * p1 - p2 * p2));
        return normalize(Vec3<T>(alpha_x * nh.x, alpha_y * nh.y, std::max(T(0), nh.z)));
    }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

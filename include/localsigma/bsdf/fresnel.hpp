// localsigma — Fresnel reflectance.
//
// Exact dielectric (unpolarised average of the s and p Fresnel equations) and exact conductor
// with complex IOR η + iκ (real-arithmetic closed form; see pbrt-v3 book §8.2.1 "Fresnel
// reflectance", Eq. 8.3 ff., and pbrt-v4 §9.3.6), Schlick's approximation
// F0 + (1 − F0)(1 − cos)^5 (Schlick 1994, Eq. 15), or none (F = 1, for white-furnace tests).
// The argument is cos θd = i·h; the incident medium has index 1.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include "../core/vector.hpp"

namespace localsigma {

template <class T = double>
struct Fresnel {
    enum class Kind { none, dielectric, conductor, schlick };
    Kind kind = Kind::none;
    Rgb<T> eta{T(1)};  ///< dielectric: η (all channels equal); conductor: real part per channel
    Rgb<T> k{T(0)};    ///< conductor: extinction κ per channel
    Rgb<T> f0{T(1)};   ///< Schlick: reflectance at normal incidence

    static Fresnel none() { return {}; }
    LOCALSIGMA_HOST_DEVICE static Fresnel dielectric(T eta_) {
        return {Kind::dielectric, Rgb<T>(eta_), Rgb<T>(T(0)), Rgb<T>(T(1))};
    }
    LOCALSIGMA_HOST_DEVICE static Fresnel conductor(Rgb<T> eta_, Rgb<T> k_) {
        return {Kind::conductor, eta_, k_, Rgb<T>(T(1))};
    }
    LOCALSIGMA_HOST_DEVICE static Fresnel schlick(Rgb<T> f0_) {
        return {Kind::schlick, Rgb<T>(T(1)), Rgb<T>(T(0)), f0_};
    }

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const S& cos_theta) const {
        switch (kind) {
            case Kind::none:
                return Rgb<S>(S(1));
            case Kind::dielectric:
                return Rgb<S>(fresnel_dielectric(cos_theta, S(eta.x)));
            case Kind::conductor:
                return {fresnel_conductor_const(cos_theta, eta.x, k.x), fresnel_conductor_const(cos_theta, eta.y, k.y),
                        fresnel_conductor_const(cos_theta, eta.z, k.z)};
            case Kind::schlick: {
                const S m = S(1) - cos_theta;
                const S m5 = m * m * m * m * m;
                return {S(f0.x) + S(1 - f0.x) * m5, S(f0.y) + S(1 - f0.y) * m5, S(f0.z) + S(1 - f0.z) * m5};
            }
        }
        return Rgb<S>(S(1));
    }

    /// Exact unpolarised dielectric reflectance for relative index η = n_t/n_i, cos θ ∈ (0, 1].
    /// Total internal reflection (η < 1, sin θ > η) gives 1.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE static S fresnel_dielectric(const S& c, const S& eta_) {
        const S sin2_t = (S(1) - c * c) / (eta_ * eta_);
        if (value_of(sin2_t) >= 1) return S(1);
        const S ct = sqrt(S(1) - sin2_t);
        const S rs = (c - eta_ * ct) / (c + eta_ * ct);
        const S rp = (eta_ * c - ct) / (eta_ * c + ct);
        return (rs * rs + rp * rp) * S(0.5);
    }

    /// Exact conductor reflectance for η + iκ (incident index 1), cos θ ∈ (0, 1]:
    /// a² + b² = sqrt((η² − κ² − sin²θ)² + 4η²κ²), a = sqrt((a² + b² + η² − κ² − sin²θ)/2),
    /// Rs = (a²+b² − 2a cos θ + cos²θ)/(a²+b² + 2a cos θ + cos²θ),
    /// Rp = Rs·(cos²θ(a²+b²) − 2a cos θ sin²θ + sin⁴θ)/(cos²θ(a²+b²) + 2a cos θ sin²θ + sin⁴θ).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE static S fresnel_conductor(const S& c, const S& eta_, const S& k_) {
        return conductor_from(c, S(eta_ * eta_ - k_ * k_), S(S(4) * eta_ * eta_ * k_ * k_));
    }
    /// fresnel_conductor for a constant η + iκ: the same operations in the same order, with the
    /// constant sub-expressions η² − κ² and 4η²κ² in T instead of S (no dual arithmetic on them).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE static S fresnel_conductor_const(const S& c, T eta_, T k_) {
        return conductor_from(c, S(eta_ * eta_ - k_ * k_), S(T(4) * eta_ * eta_ * k_ * k_));
    }

private:
    /// The conductor formula given e = η² − κ² and q = 4η²κ².
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE static S conductor_from(const S& c, const S& e, const S& q) {
        const S c2 = c * c;
        const S s2 = S(1) - c2;
        const S t0 = e - s2;
        const S a2pb2 = sqrt(t0 * t0 + q);
        const S a = safe_sqrt((a2pb2 + t0) * S(0.5));
        const S t1 = a2pb2 + c2;
        const S t2 = S(2) * a * c;
        const S rs = (t1 - t2) / (t1 + t2);
        const S t3 = c2 * a2pb2 + s2 * s2;
        const S t4 = t2 * s2;
        const S rp = rs * (t3 - t4) / (t3 + t4);
        return (rs + rp) * S(0.5);
    }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

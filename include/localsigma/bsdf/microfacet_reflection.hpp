// localsigma — microfacet reflection (Cook–Torrance form, Walter et al. 2007, Eq. 20):
//   f(i, o) = F(i·h)·D(h)·G2(i, o)/(4 cos θi cos θo),   h = normalize(i + o),
// with D Beckmann or GGX (anisotropic), Smith masking–shadowing G2 height-correlated
// 1/(1 + Λ(i) + Λ(o)) by default (Heitz 2014, Eq. 99; pbrt-v4), or separable G1(i)G1(o)
// (Heitz 2014, Eq. 98; Mitsuba 0.6), or none; Fresnel as in fresnel.hpp.
// Sampling: visible normals for i, then o = reflect(i, m); pdf = D_i(m)/(4 |o·m|) (Heitz &
// d'Eon 2014, Eq. 17).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <optional>

#include "../core/slice.hpp"
#include "concepts.hpp"
#include "fresnel.hpp"
#include "microfacet.hpp"

namespace localsigma {

enum class Masking { height_correlated, separable, none };

/// Smith's masking-shadowing G2 from Λ(i) and Λ(o) (Heitz 2014, "Understanding the
/// masking-shadowing function in microfacet-based BRDFs", §6): height-correlated
/// 1/(1 + Λ(i) + Λ(o)), separable 1/((1 + Λ(i))(1 + Λ(o))), or none (1).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE S smith_g2(Masking m, const S& lambda_i, const S& lambda_o) {
    switch (m) {
        case Masking::height_correlated:
            return S(1) / (S(1) + lambda_i + lambda_o);
        case Masking::separable:
            return S(1) / ((S(1) + lambda_i) * (S(1) + lambda_o));
        case Masking::none:
            return S(1);
    }
    return S(1);
}

/// G2 and (ln G2)′ from Λ and Λ′ of both directions, in double (the first-order closed forms):
/// (ln G2)′ = −(Λi′ + Λo′)·G2 height-correlated, −Λi′/(1 + Λi) − Λo′/(1 + Λo) separable, 0 for none.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void smith_g2_d1(Masking m, double li, double dli, double lo, double dlo,
                                                          double& g, double& dln_g) {
    g = 1;
    dln_g = 0;
    switch (m) {
        case Masking::height_correlated:
            g = 1 / (1 + li + lo);
            dln_g = -(dli + dlo) * g;
            break;
        case Masking::separable:
            g = 1 / ((1 + li) * (1 + lo));
            dln_g = -(dli / (1 + li) + dlo / (1 + lo));
            break;
        case Masking::none:
            break;
    }
}

namespace detail {
/// Λ along the slice from b² with the distribution's closed-form derivatives.
template <class J, class T>
LOCALSIGMA_HOST_DEVICE J lambda_jet(const BeckmannDistribution<T>& /*dist*/, const J& b2) {
    const double b2v = value_of(b2);
    const double cut = 1.0 / kBeckmannLambdaCutoff;
    if (b2v < cut * cut) return J(0);
    // a = b^(−1) = (b²)^(−1/2): a′ = −½(b²)^(−3/2), a″ = ¾(b²)^(−5/2)
    const double r = 1.0 / std::sqrt(b2v);
    const J a = chain(b2, r, -0.5 * r * r * r, 0.75 * r * r * r * r * r);
    double l0, l1, l2;
    BeckmannDistribution<T>::lambda_of_a_derivs(value_of(a), l0, l1, l2);
    return chain(a, l0, l1, l2);
}
template <class J, class T>
LOCALSIGMA_HOST_DEVICE J lambda_jet(const GgxDistribution<T>& /*dist*/, const J& b2) {
    double l0, l1, l2;
    GgxDistribution<T>::lambda_of_b2_derivs(value_of(b2), l0, l1, l2);
    return chain(b2, l0, l1, l2);
}
}  // namespace detail

template <class T, template <class> class Distribution>
class MicrofacetReflection {
public:
    using distribution_type = Distribution<T>;

    Distribution<T> distribution{};
    Fresnel<T> fresnel = Fresnel<T>::none();
    Masking masking = Masking::height_correlated;

    MicrofacetReflection() = default;
    LOCALSIGMA_HOST_DEVICE MicrofacetReflection(Distribution<T> d, Fresnel<T> f, Masking m = Masking::height_correlated)
        : distribution(d), fresnel(f), masking(m) {}
    /// Isotropic convenience constructor.
    LOCALSIGMA_HOST_DEVICE explicit MicrofacetReflection(T alpha, Fresnel<T> f = Fresnel<T>::none(),
                                                         Masking m = Masking::height_correlated)
        : distribution{alpha, alpha}, fresnel(f), masking(m) {}

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S g2(const S& lambda_i, const S& lambda_o) const {
        return smith_g2(masking, lambda_i, lambda_o);
    }

    /// f(i, o), no cosine (docs/conventions.md). 0 when either direction is at or below the horizon.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        const S ci = i.z, co = o.z;
        if (!(value_of(ci) > 0 && value_of(co) > 0)) return Rgb<S>(S(0));
        const Vec3<S> h = normalize(i + o);
        const S d = distribution.D(h);
        const S g = g2(distribution.lambda(i), distribution.lambda(o));
        return fresnel.eval(dot(i, h)) * (d * g / (S(4) * ci) / co);  // (4 ci co would underflow near the horizon)
    }

    /// Analytic jets of f along the slice (sigma/local_sigma.hpp, Method::analytic):
    /// ln P22 and Λ by their closed-form derivatives (microfacet.hpp), the cosines by the
    /// closed-form rotation, F constant on the difference slice (cos θd is fixed there) and by a
    /// 1-D jet of the Fresnel formula on the incident slice.
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        const J& ci = j.p.i.z;
        const J& co = j.p.o.z;
        if (!(value_of(ci) > 0 && value_of(co) > 0)) return Rgb<J>(J(0));
        const J d = distribution.slice_d_jet(j);  // D = P22(u_a)/cos⁴θh
        const J lam_i = detail::lambda_jet(distribution, distribution.projected_roughness2(j.p.i));
        const J lam_o = detail::lambda_jet(distribution, distribution.projected_roughness2(j.p.o));
        const J g = g2(lam_i, lam_o);
        const J scalar = d * g / (J(4) * ci * co);
        if (j.cos_d_constant) {
            const Rgb<double> fr = fresnel.eval(value_of(dot(j.p.i, j.p.h)));
            return {J(fr.x) * scalar, J(fr.y) * scalar, J(fr.z) * scalar};
        }
        return fresnel.eval(dot(j.p.i, j.p.h)) * scalar;
    }

    /// f and df/dε at the frame's configuration (SliceDerivativeBsdf), in double, every factor's
    /// logarithmic derivative in closed form and sharing the eval's intermediate values
    /// (Λ's exp(−a²), GGX's √(1 + b²)):
    ///   (ln f)′ = (ln D)′ + (ln G2)′ − cos θi′/cos θi − cos θo′/cos θo,
    ///   (ln G2)′ = −(Λi′ + Λo′)·G2 (height-correlated), −Λi′/(1 + Λi) − Λo′/(1 + Λo) (separable),
    /// (ln D)′ and Λ′ as in detail::ndf_d1 and lambda_d1, the slice's tangents from
    /// reflection_slice_tangents (core/slice.hpp); F is constant on the difference slice (cos θd
    /// is fixed) and a 1-D jet of the Fresnel formula in cos θd on the incident slice.
    LOCALSIGMA_HOST_DEVICE SliceValue1 eval_d1(const SliceFrame& fr, Slice slice) const {
        SliceValue1 r;
        const double ci = fr.i.z, co = fr.o.z;
        if (!(ci > 0 && co > 0)) return r;
        const SliceTangents tg = reflection_slice_tangents(fr, slice);
        double d, dln;
        detail::ndf_d1(distribution, fr, d, dln);
        double li, dli, lo, dlo, g, dln_g;
        distribution.lambda_d1(fr.i, tg.di, li, dli);
        distribution.lambda_d1(fr.o, tg.d_o, lo, dlo);
        smith_g2_d1(masking, li, dli, lo, dlo, g, dln_g);
        dln += dln_g - (tg.di.z / ci + tg.d_o.z / co);
        const double scalar = d * g / (4 * ci) / co;
        if (slice == Slice::difference) {
            r.f = fresnel.eval(tg.cos_d) * scalar;
            r.df = r.f * dln;
        } else {
            const Rgb<Dual1> fr_j = fresnel.eval(Dual1(tg.cos_d, tg.d_cos_d));
            const Rgb<double> fv(fr_j.x.v, fr_j.y.v, fr_j.z.v), fd(fr_j.x.d, fr_j.y.d, fr_j.z.d);
            r.f = fv * scalar;
            r.df = r.f * dln + fd * scalar;
        }
        return r;
    }

    LOCALSIGMA_HOST_DEVICE std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T /*u_lobe*/ = T(0)) const {
        if (!(i.z > 0)) return std::nullopt;
        const Vec3<T> m = distribution.sample_visible(i, u1, u2);
        const Vec3<T> o = reflect(i, m);
        if (!(o.z > 0)) return std::nullopt;
        const T p = pdf(i, o);
        if (!(p > 0)) return std::nullopt;
        return BsdfSample{o, eval(i, o) * (o.z / p), p};
    }
    /// pdf(o | i) = G1(i)·(i·h)·D(h)/cos θi/(4 o·h) = G1(i) D(h)/(4 cos θi) for reflection.
    LOCALSIGMA_HOST_DEVICE T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        if (!(i.z > 0 && o.z > 0)) return T(0);
        const Vec3<T> h = normalize(i + o);
        return distribution.G1(i) * distribution.D(h) / (T(4) * i.z);
    }
};

template <class T = double>
using Beckmann = MicrofacetReflection<T, BeckmannDistribution>;
template <class T = double>
using Ggx = MicrofacetReflection<T, GgxDistribution>;

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

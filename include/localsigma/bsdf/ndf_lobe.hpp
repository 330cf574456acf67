// localsigma — a bare normal distribution as a lobe, f(i, o) = D(h), h = normalize(i + o).
//
// Not a physical BSDF (no masking, no 1/(4 cos cos), no energy bound): the diagnostic lobe for
// which local σ has closed forms (docs/math.md §5): in the slope measure f·cos⁴θh = P22, so
//   Beckmann: σ² = α² exactly;   GGX: σ² = (α² + t²)/2.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include "../core/slice.hpp"
#include "concepts.hpp"
#include "microfacet.hpp"

namespace localsigma {

template <class T, template <class> class Distribution>
class NdfLobe {
public:
    Distribution<T> distribution{};

    NdfLobe() = default;
    LOCALSIGMA_HOST_DEVICE explicit NdfLobe(Distribution<T> d) : distribution(d) {}
    LOCALSIGMA_HOST_DEVICE explicit NdfLobe(T alpha) : distribution{alpha, alpha} {}

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0)) return Rgb<S>(S(0));
        return Rgb<S>(distribution.D(normalize(i + o)));
    }
    /// Analytic: D along the slice by the distribution's closed form (slice_d_jet).
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        if (!(value_of(j.p.i.z) > 0 && value_of(j.p.o.z) > 0)) return Rgb<J>(J(0));
        return Rgb<J>(distribution.slice_d_jet(j));
    }

    /// f = D and its slice derivative in closed form (SliceDerivativeBsdf; detail::ndf_d1).
    LOCALSIGMA_HOST_DEVICE SliceValue1 eval_d1(const SliceFrame& fr, Slice /*either: D depends on h only*/) const {
        SliceValue1 r;
        if (!(fr.i.z > 0 && fr.o.z > 0)) return r;
        double d, dln;
        detail::ndf_d1(distribution, fr, d, dln);
        r.f = Rgb<double>(d);
        r.df = Rgb<double>(d * dln);
        return r;
    }

    /// ln(f·cos⁴θh) = ln P22(s) in the half vector's slope s, to second order in closed form
    /// (SlopeHessianBsdf; detail::ndf_slope_log_hessian): D depends on h alone, so i does not
    /// enter. f = 0 (and zero derivatives) when o = reflect(i, h(s)) is at or below the horizon.
    LOCALSIGMA_HOST_DEVICE SlopeLogJet2 slope_log_hessian(const Vec3<double>& i, const Vec2<double>& s) const {
        SlopeLogJet2 r;
        const Vec3<double> h = normalize(Vec3<double>(s.x, s.y, 1.0));  // slope s = (h_x, h_y)/h_z
        if (!(i.z > 0) || !(reflect(i, h).z > 0)) return r;
        r.f = Rgb<double>(double(distribution.D(vec_cast<T>(h))));
        detail::ndf_slope_log_hessian(distribution, s, r.grad, r.hess);
        return r;
    }

    /// Sampling by visible normals of i (a valid proposal for any positive f); pdf as for the
    /// microfacet reflection.
    LOCALSIGMA_HOST_DEVICE std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T /*u_lobe*/ = T(0)) const {
        if (!(i.z > 0)) return std::nullopt;
        const Vec3<T> o = reflect(i, distribution.sample_visible(i, u1, u2));
        const T p = pdf(i, o);
        if (!(o.z > 0) || !(p > 0)) return std::nullopt;
        return BsdfSample{o, eval(i, o) * (o.z / p), p};
    }
    LOCALSIGMA_HOST_DEVICE T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        if (!(i.z > 0 && o.z > 0)) return T(0);
        return distribution.G1(i) * distribution.D(normalize(i + o)) / (T(4) * i.z);
    }
};

template <class T = double>
using BeckmannNdf = NdfLobe<T, BeckmannDistribution>;
template <class T = double>
using GgxNdf = NdfLobe<T, GgxDistribution>;

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

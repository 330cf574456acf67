// localsigma — Lambertian reflection f = R/π.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <numbers>

#include "../core/slice.hpp"
#include "sampling.hpp"

namespace localsigma {

template <class T = double>
class Lambert {
public:
    Rgb<T> reflectance{T(0.5)};

    Lambert() = default;
    LOCALSIGMA_HOST_DEVICE explicit Lambert(Rgb<T> r) : reflectance(r) {}

    /// f(i, o) = R/π above the horizon, 0 below (no cosine; docs/conventions.md).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0)) return Rgb<S>(S(0));
        return Rgb<S>(S(reflectance.x / std::numbers::pi_v<T>), S(reflectance.y / std::numbers::pi_v<T>),
                      S(reflectance.z / std::numbers::pi_v<T>));
    }
    /// Analytic jets along the slice: constant.
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        return eval(j.p.i, j.p.o);
    }

    LOCALSIGMA_HOST_DEVICE std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T /*u_lobe*/ = T(0)) const {
        if (!(i.z > 0)) return std::nullopt;
        const Vec3<T> o = sample_cosine_hemisphere(u1, u2);
        if (!(o.z > 0)) return std::nullopt;
        return BsdfSample{o, reflectance, o.z / std::numbers::pi_v<T>};
    }
    LOCALSIGMA_HOST_DEVICE T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        return (i.z > 0 && o.z > 0) ? o.z / std::numbers::pi_v<T> : T(0);
    }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma — a run-time choice among the built-in models (what material descriptions,
// the probe tool and renderers hold). Every alternative supports all three σ methods.
// RoughDielectric transmits (transmission_eta() > 0), and Principled with specular transmission.
// Coats stack: Layered<T, AnyBsdf<T>> may have any AnyBsdf as its base; Blend<T, AnyBsdf<T>> blends
// any two. MERL tables are held by
// shared_ptr, so copies are cheap. Ctd copies share the EPD's Λ table (and carry three 32-term
// L(μ) series).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <optional>
#include <type_traits>
#include <utility>
#include <variant>

#include "blend.hpp"
#include "ctd.hpp"
#include "dielectric.hpp"
#include "lambert.hpp"
#include "layered.hpp"
#include "merl.hpp"
#include "microfacet_reflection.hpp"
#include "mixture.hpp"
#include "ndf_lobe.hpp"
#include "principled.hpp"

namespace localsigma {

template <class T = double>
class AnyBsdf {
public:
    /// Layered holds its base through a shared_ptr, so coats over any AnyBsdf (including other
    /// coats) are representable.
    using Variant =
        std::variant<Lambert<T>, Beckmann<T>, Ggx<T>, BeckmannNdf<T>, GgxNdf<T>, Mixture<T>, Layered<T, AnyBsdf<T>>,
                     MerlBsdf<T>, Ctd<T>, RoughDielectric<T>, Blend<T, AnyBsdf<T>>, Principled<T>>;

    AnyBsdf() = default;
    template <class M>
    requires std::is_constructible_v<Variant, M&&> AnyBsdf(M&& m) : v_(std::forward<M>(m)) {}

    const Variant& variant() const { return v_; }

    // eval, eval_jet and transmission_eta are host and device functions only so that the
    // library's host-and-device templates accept an AnyBsdf from host code compiled by nvcc
    // (bsdf/concepts.hpp, model_call); their device body is a link error
    // (detail::host_only_model_in_device_code): std::visit is host code.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
#if LOCALSIGMA_DEVICE_PASS
        return detail::host_only_model_in_device_code<Rgb<S>>();
#else
        return std::visit([&](const auto& m) { return m.eval(i, o); }, v_);
#endif
    }
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
#if LOCALSIGMA_DEVICE_PASS
        return detail::host_only_model_in_device_code<Rgb<J>>();
#else
        return std::visit([&](const auto& m) { return m.eval_jet(j); }, v_);
#endif
    }
    std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const {
        return std::visit([&](const auto& m) { return m.sample(i, u1, u2, u_lobe); }, v_);
    }
    T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        return std::visit([&](const auto& m) { return T(m.pdf(i, o)); }, v_);
    }
    /// The held model's interface index (RoughDielectric), 0 for the reflection models: the σ
    /// estimators accept directions below the surface only for a transmitting alternative.
    LOCALSIGMA_HOST_DEVICE double transmission_eta() const {
#if LOCALSIGMA_DEVICE_PASS
        return detail::host_only_model_in_device_code<double>();
#else
        return std::visit(
            [](const auto& m) {
                if constexpr (TransmissiveBsdf<std::remove_cvref_t<decltype(m)>>)
                    return double(m.transmission_eta());
                else
                    return 0.0;
            },
            v_);
#endif
    }

private:
    Variant v_;
};

/// A Lambertian AnyBsdf's reflectance (Layered sums its internal reflections exactly over it).
template <class T>
std::optional<Rgb<double>> lambertian_reflectance(const AnyBsdf<T>& m) {
    if (const auto* l = std::get_if<Lambert<T>>(&m.variant())) return lambertian_reflectance(*l);
    return std::nullopt;
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

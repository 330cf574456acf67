// localsigma — the Disney principled BSDF (Burley 2012, "Physically-Based Shading at Disney";
// Burley 2015, "Extending the Disney BRDF to a BSDF with Integrated Subsurface Scattering"), with
// the conventions of pbrt-v3's DisneyMaterial (src/materials/disney.cpp, BSD licence; its
// non-thin path without a BSSRDF). docs/principled.md has every formula, the two places where this
// implementation departs from pbrt-v3 on purpose, and the σ of each lobe. With c the base colour,
// c_tint = c/lum(c), w_d = (1 − metallic)(1 − specular_transmission), F_S(x) = (1 − x)⁵:
//
//   diffuse    w_d·c/π·(1 − F_S(cos θo)/2)(1 − F_S(cos θi)/2)                  (Burley 2015, Eq. 4)
//   retro      w_d·c/π·R_R·(F_S(cos θo) + F_S(cos θi) + F_S(cos θo)F_S(cos θi)(R_R − 1)),
//              R_R = 2·roughness·cos²θd                                          (Burley 2015, Eq. 4)
//   sheen      w_d·sheen·lerp(sheen_tint; 1, c_tint)·F_S(cos θd)
//   specular   D(h)·G1(i)G1(o)·F(cos θd)/(4 cos θi cos θo), anisotropic GGX with
//              αx = max(0.001, r²/a), αy = max(0.001, r²·a), a = √(1 − 0.9·anisotropic),
//              separable Smith masking, F = (1 − m)·F_dielectric(cos θd; η_s) + m·Schlick(C0),
//              C0 = lerp(m; 0.08·specular·lerp(specular_tint; 1, c_tint), c)
//   clearcoat  ¼·clearcoat·Schlick(0.04; cos θd)·D_GTR1(cos θh; α_c)·G1_GGX(i; ¼)G1_GGX(o; ¼)/(4 cos θi cos θo),
//              α_c = lerp(clearcoat_gloss; 0.1, 0.001), D_GTR1 = (α² − 1)/(π ln α²·(1 + (α² − 1)cos²θh))
//   transmission (o on the other side)  specular_transmission·√c·(Walter et al. 2007's BTDF of the
//              specular lobe's GGX, separable masking, index ior)
//
// η_s is the index whose normal-incidence reflectance is 0.08·specular; without `specular` it is
// `ior` (pbrt-v3's DisneyFresnel, which has no separate specular parameter). From inside (both
// directions below the surface) the reflection lobes are mirrored, as pbrt-v3's lobes are (they
// take |cos θ|). The model is not energy-conserving by design (Burley 2012, §5.3).
//
// Sampling (pbrt-v3's BSDF::Sample_f): one of the n active components chosen with probability
// 1/n — diffuse, retro and sheen (each by the cosine), the specular lobe (visible normals), the
// clearcoat (GTR1 half vectors) and the transmission (the rough dielectric's sampler) — and the pdf
// the average of the n components' pdfs.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>

#include "../core/slice.hpp"
#include "concepts.hpp"
#include "dielectric.hpp"
#include "fresnel.hpp"
#include "microfacet.hpp"
#include "microfacet_reflection.hpp"
#include "sampling.hpp"

namespace localsigma {

/// The principled material's parameters, with pbrt-v3's defaults. `specular` < 0 means "from ior"
/// (the normal-incidence reflectance of ior, divided by 0.08: 0.5 at ior 1.5).
template <class T = double>
struct PrincipledParams {
    Rgb<T> base_color{T(0.5)};
    T metallic = T(0);
    T roughness = T(0.5);
    T anisotropic = T(0);
    T specular = T(-1);
    T specular_tint = T(0);
    T sheen = T(0);
    T sheen_tint = T(0.5);
    T clearcoat = T(0);
    T clearcoat_gloss = T(1);
    T specular_transmission = T(0);
    T ior = T(1.5);
};

/// The components of the principled model (bit flags; Principled::only keeps one or several).
enum class PrincipledLobe : std::uint8_t {
    diffuse = 1,  ///< the Burley diffuse and its retro-reflection
    sheen = 2,
    specular = 4,
    clearcoat = 8,
    transmission = 16,
    all = 31,
};

template <class T = double>
class Principled {
public:
    Principled() : Principled(PrincipledParams<T>{}) {}

    /// The parameters are taken as valid (each in [0, 1], base_color in [0, 1]³, ior in (1, 4]; the
    /// JSON reader checks them with messages, io/material_json.hpp).
    explicit Principled(const PrincipledParams<T>& p) : p_(p) {
        // pbrt-v3 normalises the tint by Spectrum::y(), the CIE Y of linear sRGB
        const T lum = T(0.212671) * p.base_color.x + T(0.715160) * p.base_color.y + T(0.072169) * p.base_color.z;
        tint_ = lum > 0 ? p.base_color * (T(1) / lum) : Rgb<T>(T(1));
        diffuse_weight_ = (T(1) - p.metallic) * (T(1) - p.specular_transmission);
        sheen_color_ = (Rgb<T>(T(1)) * (T(1) - p.sheen_tint) + tint_ * p.sheen_tint) * p.sheen;
        const T aspect = std::sqrt(T(1) - T(0.9) * p.anisotropic);
        const T r2 = p.roughness * p.roughness;
        spec_ = Ggx<T>(GgxDistribution<T>{std::max(T(0.001), r2 / aspect), std::max(T(0.001), r2 * aspect)},
                       Fresnel<T>::none(), Masking::separable);
        const T r0_ior = (p.ior - T(1)) * (p.ior - T(1)) / ((p.ior + T(1)) * (p.ior + T(1)));
        const T specular = p.specular < T(0) ? r0_ior / T(0.08) : p.specular;
        p_.specular = specular;
        const T r0 = T(0.08) * specular;
        const T sr0 = std::sqrt(r0);
        eta_spec_ = p.specular < T(0) ? p.ior : (T(1) + sr0) / (T(1) - sr0);
        spec0_ = (Rgb<T>(T(1)) * (T(1) - p.specular_tint) + tint_ * p.specular_tint) * (r0 * (T(1) - p.metallic)) +
                 p.base_color * p.metallic;
        clearcoat_alpha_ = T(0.1) * (T(1) - p.clearcoat_gloss) + T(0.001) * p.clearcoat_gloss;
        const T a2 = clearcoat_alpha_ * clearcoat_alpha_;
        gtr1_norm_ = (a2 - T(1)) / (std::numbers::pi_v<T> * std::log(a2));
        transmission_color_ = Rgb<T>(std::sqrt(p.base_color.x), std::sqrt(p.base_color.y), std::sqrt(p.base_color.z)) *
                              p.specular_transmission;
        if (p.specular_transmission > 0)
            dielectric_ = RoughDielectric<T>(spec_.distribution.alpha_x, spec_.distribution.alpha_y, p.ior,
                                             MicrofacetDistribution::ggx, Masking::separable, MultipleScattering::off);
    }

    /// The parameters, `specular` resolved (never < 0).
    LOCALSIGMA_HOST_DEVICE const PrincipledParams<T>& params() const { return p_; }
    /// The specular lobe's GGX (separable masking, no Fresnel): its α, D, G1 and sampler.
    LOCALSIGMA_HOST_DEVICE const Ggx<T>& specular_lobe() const { return spec_; }
    LOCALSIGMA_HOST_DEVICE T clearcoat_alpha() const { return clearcoat_alpha_; }
    LOCALSIGMA_HOST_DEVICE T specular_eta() const { return eta_spec_; }
    /// Whether the material transmits (specular_transmission > 0): directions on both sides are
    /// valid, and from inside the reflection lobes are mirrored. A property of the material, kept
    /// by only().
    LOCALSIGMA_HOST_DEVICE bool transmits() const { return p_.specular_transmission > 0; }
    /// The transmitting model's index, 0 without specular transmission (TransmissiveBsdf).
    LOCALSIGMA_HOST_DEVICE double transmission_eta() const { return transmits() ? double(p_.ior) : 0.0; }
    /// The same model with only the given components (PrincipledLobe flags or-ed as an integer);
    /// the others evaluate to 0 and are not sampled.
    LOCALSIGMA_HOST_DEVICE Principled only(std::uint8_t lobes) const {
        Principled m = *this;
        m.lobes_ = std::uint8_t(lobes & lobes_);
        return m;
    }
    LOCALSIGMA_HOST_DEVICE Principled only(PrincipledLobe l) const { return only(std::uint8_t(l)); }
    LOCALSIGMA_HOST_DEVICE std::uint8_t lobes() const { return lobes_; }

    /// f(i, o), no cosine. Both above: the reflection lobes; both below: the same, mirrored; on
    /// opposite sides: the transmission (0 without it).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        const double ci = value_of(i.z), co = value_of(o.z);
        if (ci > 0 && co > 0) {
            const Vec3<S> h = normalize(i + o);
            return reflection(i, o, h, distribution_d(h));
        }
        if (transmits()) {
            if (ci < 0 && co < 0) {
                const Vec3<S> im = -i, om = -o, h = normalize(im + om);
                return reflection(im, om, h, distribution_d(h));
            }
            if (ci * co < 0 && has(PrincipledLobe::transmission))
                return transmission_color<S>() * dielectric_.eval(i, o);
        }
        return Rgb<S>(S(0));
    }

    /// Analytic jets along the slice: the GGX D and Λ by their closed-form derivatives (as
    /// MicrofacetReflection), the GTR1 clearcoat in closed form in u = tan²θh (jet_terms), the
    /// polynomial and algebraic factors of cos θi, cos θo, cos θd on the slice's jets, the
    /// transmission by the rough dielectric's own jets.
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        const double ci = value_of(j.p.i.z), co = value_of(j.p.o.z);
        if (ci > 0 && co > 0) return reflection(j.p.i, j.p.o, j.p.h, jet_terms(j));
        if (transmits()) {
            if (ci < 0 && co < 0) {
                const Vec3<J> h = value_of(j.p.h.z) < 0 ? -j.p.h : j.p.h;
                return reflection(-j.p.i, -j.p.o, h, jet_terms(j));
            }
            if (ci * co < 0 && has(PrincipledLobe::transmission))
                return transmission_color<J>() * dielectric_.eval_jet(j);
        }
        return Rgb<J>(J(0));
    }

    /// The components' values at (i, o) (both above the surface, or both below: mirrored); their
    /// sum plus transmission_term is eval.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> diffuse_term(const Vec3<S>& i, const Vec3<S>& o) const {
        return only(std::uint8_t(PrincipledLobe::diffuse) | std::uint8_t(PrincipledLobe::sheen)).eval(i, o);
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> specular_term(const Vec3<S>& i, const Vec3<S>& o) const {
        return only(PrincipledLobe::specular).eval(i, o);
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> clearcoat_term(const Vec3<S>& i, const Vec3<S>& o) const {
        return only(PrincipledLobe::clearcoat).eval(i, o);
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> transmission_term(const Vec3<S>& i, const Vec3<S>& o) const {
        return only(PrincipledLobe::transmission).eval(i, o);
    }

    /// One component chosen with probability 1/n among the n active ones (u_lobe), then sampled;
    /// the weight is f·|cos θo|/pdf with the mixture's pdf.
    LOCALSIGMA_HOST_DEVICE std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const {
        const int n = component_count();
        if (n == 0 || !(i.z != 0) || (i.z < 0 && !transmits())) return std::nullopt;
        const T s = i.z > 0 ? T(1) : T(-1);
        const Vec3<T> iu = i * s;  // the reflection lobes sample on i's side, mirrored from inside
        int k = int(u_lobe * T(n));
        k = k < 0 ? 0 : (k >= n ? n - 1 : k);
        const T u_rest =
            std::min(u_lobe * T(n) - T(k), T(1) - std::numeric_limits<T>::epsilon());  // uniform, independent of k
        const Component c = component(k);
        Vec3<T> o;
        if (c == Component::cosine_diffuse || c == Component::cosine_retro || c == Component::cosine_sheen) {
            o = vec_cast<T>(sample_cosine_hemisphere(double(u1), double(u2))) * s;
        } else if (c == Component::specular) {
            const auto r = spec_.sample(iu, u1, u2);
            if (!r) return std::nullopt;
            o = vec_cast<T>(r->o) * s;
        } else if (c == Component::clearcoat) {
            const T a2 = clearcoat_alpha_ * clearcoat_alpha_;
            const T cos2 = (T(1) - std::pow(a2, T(1) - u1)) / (T(1) - a2);
            const T ct = std::sqrt(std::max(T(0), cos2)), st = std::sqrt(std::max(T(0), T(1) - cos2));
            const T phi = T(2) * std::numbers::pi_v<T> * u2;
            const Vec3<T> m(st * std::cos(phi), st * std::sin(phi), ct);
            o = reflect(iu, m) * s;
        } else {
            const auto r = dielectric_.sample(i, u1, u2, std::max(T(0), u_rest));
            if (!r) return std::nullopt;
            o = vec_cast<T>(r->o);
        }
        // a reflection component's direction must stay on i's side (its pdf is 0 elsewhere)
        const bool reflected = c != Component::transmission;
        if (!(o.z * i.z != 0) || (reflected && !(o.z * i.z > 0))) return std::nullopt;
        const T p = pdf(i, o);
        if (!(p > 0) || !std::isfinite(p)) return std::nullopt;
        const Rgb<T> f = eval(i, o);
        return BsdfSample{vec_cast<double>(o), vec_cast<double>(f * (std::abs(o.z) / p)), double(p)};
    }

    /// The mixture's pdf: the average of the active components' pdfs at o.
    LOCALSIGMA_HOST_DEVICE T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        const int n = component_count();
        if (n == 0 || !(i.z != 0) || (i.z < 0 && !transmits())) return T(0);
        T sum = T(0);
        if (i.z * o.z > 0) {
            const T s = i.z > 0 ? T(1) : T(-1);
            const Vec3<T> iu = i * s, ou = o * s;
            sum += T(cosine_components()) * ou.z / std::numbers::pi_v<T>;
            if (has(PrincipledLobe::specular)) sum += spec_.pdf(iu, ou);
            if (has_clearcoat()) {
                const Vec3<T> h = normalize(iu + ou);
                const T dh = dot(ou, h);
                if (dh > 0) sum += gtr1(h.z) * h.z / (T(4) * dh);
            }
        }
        if (has_transmission()) sum += dielectric_.pdf(i, o);
        return sum / T(n);
    }

private:
    enum class Component { cosine_diffuse, cosine_retro, cosine_sheen, specular, clearcoat, transmission };

    LOCALSIGMA_HOST_DEVICE bool has(PrincipledLobe l) const { return (lobes_ & std::uint8_t(l)) != 0; }
    /// The transmission component is active (the material transmits and only() kept it).
    LOCALSIGMA_HOST_DEVICE bool has_transmission() const { return transmits() && has(PrincipledLobe::transmission); }
    LOCALSIGMA_HOST_DEVICE int cosine_components() const {
        if (!(diffuse_weight_ > 0)) return 0;
        return (has(PrincipledLobe::diffuse) ? 2 : 0) + (has(PrincipledLobe::sheen) && p_.sheen > 0 ? 1 : 0);
    }
    LOCALSIGMA_HOST_DEVICE int component_count() const {
        return cosine_components() + (has(PrincipledLobe::specular) ? 1 : 0) + (has_clearcoat() ? 1 : 0) +
               (has_transmission() ? 1 : 0);
    }
    /// The k-th active component, in the order of Component.
    LOCALSIGMA_HOST_DEVICE Component component(int k) const {
        const bool active[6] = {diffuse_weight_ > 0 && has(PrincipledLobe::diffuse),
                                diffuse_weight_ > 0 && has(PrincipledLobe::diffuse),
                                diffuse_weight_ > 0 && has(PrincipledLobe::sheen) && p_.sheen > 0,
                                has(PrincipledLobe::specular),
                                has_clearcoat(),
                                has_transmission()};
        for (int c = 0; c < 6; ++c)
            if (active[c] && k-- == 0) return Component(c);
        return Component::transmission;
    }

    template <class S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> transmission_color() const {
        return {S(transmission_color_.x), S(transmission_color_.y), S(transmission_color_.z)};
    }

    LOCALSIGMA_HOST_DEVICE bool has_clearcoat() const { return has(PrincipledLobe::clearcoat) && p_.clearcoat > 0; }

    /// The two distributions' values at h: the specular D and the clearcoat's D_GTR1, each only
    /// when its lobe is active (0 otherwise).
    template <class S>
    struct Terms {
        S d_spec, d_clearcoat;
    };
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Terms<S> distribution_d(const Vec3<S>& h) const {
        return {has(PrincipledLobe::specular) ? spec_.distribution.D(h) : S(0), has_clearcoat() ? gtr1(h.z) : S(0)};
    }
    /// The same along a slice: GGX's D by its closed-form jet, D_GTR1 in u = tan²θh:
    /// 1 + (α² − 1)cos²θh = (α² + u)/(1 + u), so D_GTR1 = (α² − 1)(1 + u)/(π ln α²·(α² + u)).
    template <class J>
    LOCALSIGMA_HOST_DEVICE Terms<J> jet_terms(const SliceJet<J>& j) const {
        const double a2 = double(clearcoat_alpha_) * double(clearcoat_alpha_);
        return {has(PrincipledLobe::specular) ? spec_.distribution.slice_d_jet(j) : J(0),
                has_clearcoat() ? (J(1) + j.u) * J(double(gtr1_norm_)) / (J(a2) + j.u) : J(0)};
    }

    /// D_GTR1(cos θh; α_c) = (α² − 1)/(π ln α²·(1 + (α² − 1)cos²θh)) (Burley 2012, Eq. 4 with
    /// γ = 1, normalised: ∫ D cos θh dω = 1); the constant (α² − 1)/(π ln α²) is gtr1_norm_.
    template <class S>
    LOCALSIGMA_HOST_DEVICE S gtr1(const S& cos_h) const {
        const S a2m1 = S(clearcoat_alpha_ * clearcoat_alpha_ - T(1));
        return S(gtr1_norm_) / (S(1) + a2m1 * cos_h * cos_h);
    }
    /// G1 of GGX at α = ¼ divided by 2 cos θ: 1/(cos θ + √(α² + cos²θ − α² cos²θ)) (pbrt-v3's
    /// smithG_GGX, the clearcoat's fixed masking).
    template <class S>
    LOCALSIGMA_HOST_DEVICE static S clearcoat_g(const S& c) {
        using std::sqrt;
        return S(1) / (c + sqrt(S(0.0625) + c * c * S(0.9375)));
    }
    /// (1 − x)⁵, x = cos θ ∈ [0, 1].
    template <class S>
    LOCALSIGMA_HOST_DEVICE static S schlick_weight(const S& x) {
        const S m = S(1) - x;
        const S m2 = m * m;
        return m2 * m2 * m;
    }

    /// The reflection lobes at (i, o) above the surface with half vector h and the distributions'
    /// values d; S a scalar or a jet.
    template <class S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> reflection(const Vec3<S>& i, const Vec3<S>& o, const Vec3<S>& h,
                                             const Terms<S>& d) const {
        const S ci = i.z, co = o.z, cd = dot(i, h);
        const S fi = schlick_weight(ci), fo = schlick_weight(co), fd = schlick_weight(cd);
        Rgb<S> f(S(0));
        if (diffuse_weight_ > 0 && has(PrincipledLobe::diffuse)) {
            const S rr = S(2 * p_.roughness) * cd * cd;
            const S diffuse = (S(1) - fo * S(0.5)) * (S(1) - fi * S(0.5));
            const S retro = rr * (fo + fi + fo * fi * (rr - S(1)));
            const S k = (diffuse + retro) * S(diffuse_weight_ / std::numbers::pi_v<T>);
            f = f + Rgb<S>(k * S(p_.base_color.x), k * S(p_.base_color.y), k * S(p_.base_color.z));
        }
        if (diffuse_weight_ > 0 && has(PrincipledLobe::sheen) && p_.sheen > 0) {
            const S k = fd * S(diffuse_weight_);
            f = f + Rgb<S>(k * S(sheen_color_.x), k * S(sheen_color_.y), k * S(sheen_color_.z));
        }
        const S inv4 = S(1) / (S(4) * ci * co);
        if (has(PrincipledLobe::specular)) {
            const S g = S(1) / ((S(1) + spec_.distribution.lambda(i)) * (S(1) + spec_.distribution.lambda(o)));
            const S fdiel = Fresnel<T>::fresnel_dielectric(cd, S(eta_spec_)) * S(T(1) - p_.metallic);
            const S k = d.d_spec * g * inv4;
            // F = (1 − m)·F_dielectric(cos θd; η_s) + m·(C0 + (1 − C0)·F_S(cos θd))
            const S m = S(p_.metallic);
            f = f + Rgb<S>((fdiel + m * (S(spec0_.x) + S(1 - spec0_.x) * fd)) * k,
                           (fdiel + m * (S(spec0_.y) + S(1 - spec0_.y) * fd)) * k,
                           (fdiel + m * (S(spec0_.z) + S(1 - spec0_.z) * fd)) * k);
        }
        if (has_clearcoat()) {
            const S fr = S(0.04) + S(0.96) * fd;
            const S k = S(0.25 * p_.clearcoat) * fr * d.d_clearcoat * clearcoat_g(ci) * clearcoat_g(co);
            f = f + Rgb<S>(k);
        }
        return f;
    }

    PrincipledParams<T> p_;
    Rgb<T> tint_{T(1)}, sheen_color_{T(0)}, spec0_{T(0)}, transmission_color_{T(0)};
    T diffuse_weight_ = T(1), eta_spec_ = T(1.5), clearcoat_alpha_ = T(0.001), gtr1_norm_ = T(0);
    Ggx<T> spec_{};
    RoughDielectric<T> dielectric_{T(0.1), T(1.5), MicrofacetDistribution::ggx, Masking::separable,
                                   MultipleScattering::off};
    std::uint8_t lobes_ = std::uint8_t(PrincipledLobe::all);
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

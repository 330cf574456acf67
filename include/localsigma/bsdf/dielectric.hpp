// localsigma — a rough dielectric interface: microfacet reflection and transmission through one
// rough boundary between two media (Walter, Marschner, Li, Torrance 2007, "Microfacet models for
// refraction through rough surfaces", EGSR). The library's first BSDF with transmission.
// Derivations, the slice and measured energy: docs/math.md §7.6 and §5.6.
//
// Geometry. The shading normal n = +z points into the outside medium (index 1 relative); the
// medium below the surface (z < 0) has relative index η = n_below/n_above ∈ (1, 4]. For a medium
// less dense than the one above (a bubble), flip the shading normal. i (towards the light) and o
// (towards the viewer) both point away from the surface (docs/conventions.md §1); i may be on
// either side. η_i, η_o are the indices of the media i and o lie in, e = η_o/η_i.
//
//   reflection (i.z·o.z > 0):   h_r = normalize(i + o), oriented so that h_r.z > 0   (Eq. 13)
//     f_r = F(|i·h_r|)·D(h_r)·G2(i, o)/(4|i·n||o·n|)                                   (Eq. 20)
//   transmission (i.z·o.z < 0): h_t = normalize(i + e·o) = ∓normalize(η_i i + η_o o),
//     oriented so that h_t.z > 0                                                       (Eq. 16)
//     f_t = (|i·h_t||o·h_t|)/(|i·n||o·n|)·η_o²(1 − F(|i·h_t|))·D(h_t)·G2(i, o)
//           /(η_i(i·h_t) + η_o(o·h_t))²                                                (Eq. 21)
//       = (|i·h_t||o·h_t|)/(|i·n||o·n|)·e²(1 − F)·D·G2/((i·h_t) + e(o·h_t))²
//     and 0 unless the facet h_t is seen from both sides' fronts: (i·h_t)/(i·n) > 0 and
//     (o·h_t)/(o·n) > 0 (the χ⁺ visibility factors of Walter's G1). Then o is exactly the refraction of i
//     through h_t (Snell's law holds by construction), so there is no total internal reflection
//     inside f_t; F(c) is the exact unpolarised dielectric Fresnel term of fresnel.hpp for the
//     relative index e (total internal reflection, F = 1, for e < 1 past the critical angle).
//   Jacobian of the transmission half vector, |∂ω_h/∂ω_o| = η_o²|o·h_t|/(η_i(i·h_t) + η_o(o·h_t))²
//   (Eq. 17); of the reflection half vector, 1/(4|o·h_r|) (Eq. 14).
// D is the Beckmann or the GGX distribution of microfacet.hpp (anisotropic allowed), G2 the
// Smith masking of microfacet_reflection.hpp: height-correlated 1/(1 + Λ(i) + Λ(o)) (default;
// pbrt-v4 uses this form for transmission too; Heitz 2014, §6, gives the exact height-correlated
// transmission form, a Beta function of 1 + Λ(i), 1 + Λ(o), which is not used here), separable
// G1(i)G1(o) (Walter 2007's Smith form; Mitsuba 0.6) or none. Λ depends on tan²θ only, so it is the
// same from either side.
//
// Convention of f. eval(i, o) returns Walter's f(i → o) for radiance arriving along −i and
// leaving along o, without the cosine (docs/conventions.md §2). It is not symmetric: it obeys
// f(i, o)/η_o² = f(o, i)/η_i² (Veach 1997, Eq. 5.14; tests/bsdf/dielectric_test.cpp), and its
// albedo ∫ f(i, o)|cos θo| dω_o over both hemispheres is R + T ≤ 1. A tracer that follows paths
// from the camera and samples with the camera's direction as `i` gets the adjoint BSDF f(o, i) =
// f(i, o)·(η_i/η_o)²; it must account for the factor (η_i/η_o)² itself.
//
// Sampling (Walter 2007, §5.3, with the visible normals of Heitz & d'Eon 2014 in place of
// D(m)|m·n|): in the frame mirrored so that i is above (z → −z, e → 1/η when i is below, which
// leaves D and Λ unchanged), draw m from the visible normals of i, reflect with probability
// F(i·m), else refract. pdf(o | i) = D_i(m)·F/(4|o·m|) for reflection and
// D_i(m)·(1 − F)·e²|o·m|/((i·m) + e(o·m))² for transmission, D_i(m) = G1(i)|i·m|D(m)/|cos θi|.
// The sample weight is f|cos θo|/pdf = G2(i, o)/G1(i) ≤ 1 on both branches.
//
// Input. Directions must be unit vectors (as for every model; local_sigma normalises them).
// eval, pdf: 0 when a direction lies exactly in the surface plane (z = 0) or has a NaN/inf
// component; sample: std::nullopt there. The σ estimators accept directions on both sides of
// the surface for this model (it satisfies TransmissiveBsdf, bsdf/concepts.hpp) and slice
// along the generalised half vector h_t (docs/conventions.md §3).
//
// CUDA: eval, eval_jet, sample, pdf and the accessors are host and device functions
// (LOCALSIGMA_HOST_DEVICE, docs/conventions.md §8); the model is trivially copyable and holds no
// table, so a kernel takes it by value. The constructors that validate (and throw) are host code.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <optional>
#include <stdexcept>

#include "../core/slice.hpp"
#include "fresnel.hpp"
#include "microfacet.hpp"
#include "microfacet_reflection.hpp"

namespace localsigma {

/// Which microfacet distribution a RoughDielectric uses.
enum class MicrofacetDistribution { beckmann, ggx };

template <class T = double>
class RoughDielectric {
public:
    /// Beckmann α = 0.1, η = 1.5, height-correlated masking.
    RoughDielectric() = default;
    /// Isotropic: α ∈ (0, 4], η = n_below/n_above ∈ (1, 4]; std::invalid_argument otherwise.
    RoughDielectric(T alpha, T eta, MicrofacetDistribution distribution = MicrofacetDistribution::beckmann,
                    Masking masking = Masking::height_correlated)
        : RoughDielectric(alpha, alpha, eta, distribution, masking) {}
    /// Anisotropic roughness (αx, αy), each in (0, 4].
    RoughDielectric(T alpha_x, T alpha_y, T eta, MicrofacetDistribution distribution, Masking masking)
        : alpha_x_(alpha_x), alpha_y_(alpha_y), eta_(eta), distribution_(distribution), masking_(masking) {
        if (!(eta > T(1) && eta <= T(4)))
            throw std::invalid_argument("localsigma::RoughDielectric: eta must be in (1, 4]");
        if (!(alpha_x > T(0) && alpha_x <= T(4) && alpha_y > T(0) && alpha_y <= T(4)))
            throw std::invalid_argument("localsigma::RoughDielectric: alpha must be in (0, 4]");
    }

    LOCALSIGMA_HOST_DEVICE T eta() const { return eta_; }
    LOCALSIGMA_HOST_DEVICE T alpha_x() const { return alpha_x_; }
    LOCALSIGMA_HOST_DEVICE T alpha_y() const { return alpha_y_; }
    LOCALSIGMA_HOST_DEVICE MicrofacetDistribution distribution() const { return distribution_; }
    LOCALSIGMA_HOST_DEVICE Masking masking() const { return masking_; }
    /// The relative index n_below/n_above, for the σ estimators (concept TransmissiveBsdf).
    LOCALSIGMA_HOST_DEVICE double transmission_eta() const { return double(eta_); }
    /// e = η_o/η_i for a direction i on the side given by the sign of i_z (η above, 1/η below).
    LOCALSIGMA_HOST_DEVICE T relative_eta(T i_z) const { return i_z > 0 ? eta_ : T(1) / eta_; }

    /// f(i → o), no cosine; see the header comment for the formulas and the input rules.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!valid_pair(value_of(i.x), value_of(i.y), value_of(i.z), value_of(o.x), value_of(o.y), value_of(o.z)))
            return Rgb<S>(S(0));
        const bool below = value_of(i.z) < 0;
        const Vec3<S> ip = mirror_if(i, below), op = mirror_if(o, below);
        const T e = below ? T(1) / eta_ : eta_;
        Vec3<S> m;
        if (value_of(op.z) > 0) {
            m = normalize(ip + op);
        } else {
            Vec3<S> s = ip + op * S(e);
            if (value_of(s.z) < 0) s = -s;
            if (!(value_of(s.z) > 0)) return Rgb<S>(S(0));
            m = normalize(s);
        }
        return with_distribution([&](const auto& d) {
            const S lam_i = d.lambda(ip), lam_o = d.lambda(op);
            return Rgb<S>(upper_value<S>(ip, op, m, d.D(m), lam_i, lam_o, e, false));
        });
    }

    /// Analytic jets along the slice (sigma/local_sigma.hpp): the slice's half vector j.p.h is the
    /// generalised half vector (core/slice.hpp), D by its closed-form jet in u = tan²θh
    /// (microfacet.hpp), Λ by its closed-form derivatives, the other factors by jet arithmetic;
    /// F constant on the difference slice (i·h and o·h are fixed there).
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        const Vec3<J>& i = j.p.i;
        const Vec3<J>& o = j.p.o;
        if (!valid_pair(value_of(i.x), value_of(i.y), value_of(i.z), value_of(o.x), value_of(o.y), value_of(o.z)))
            return Rgb<J>(J(0));
        const bool below = value_of(i.z) < 0;
        const Vec3<J> ip = mirror_if(i, below), op = mirror_if(o, below);
        // the half vector in the mirrored frame: (−h_x, −h_y, h_z) (h.z > 0 in both frames)
        const Vec3<J> m = below ? Vec3<J>(-j.p.h.x, -j.p.h.y, j.p.h.z) : j.p.h;
        if (!(value_of(m.z) > 0)) return Rgb<J>(J(0));
        const T e = below ? T(1) / eta_ : eta_;
        return with_distribution([&](const auto& d) {
            const J dj = detail::ndf_slice_jet(d, j);  // uses u, φh and h_z only: the same in both frames
            const J lam_i = detail::lambda_jet(d, d.projected_roughness2(ip));
            const J lam_o = detail::lambda_jet(d, d.projected_roughness2(op));
            return Rgb<J>(upper_value<J>(ip, op, m, dj, lam_i, lam_o, e, j.cos_d_constant));
        });
    }

    /// Walter 2007 §5.3 with visible normals (header comment); u_lobe chooses reflection (u_lobe < F).
    LOCALSIGMA_HOST_DEVICE std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const {
        if (!(std::isfinite(i.x) && std::isfinite(i.y) && std::isfinite(i.z)) || !(std::abs(i.z) > T(0)))
            return std::nullopt;
        const bool below = i.z < 0;
        const Vec3<T> ip = mirror_if(i, below);
        const T e = below ? T(1) / eta_ : eta_;
        const Vec3<T> m = with_distribution([&](const auto& d) { return d.sample_visible(ip, u1, u2); });
        const T c = dot(ip, m);
        if (!(c > T(0))) return std::nullopt;
        const T fr = Fresnel<T>::fresnel_dielectric(c, e);
        Vec3<T> op;
        if (u_lobe < fr) {
            op = reflect(ip, m);
            if (!(op.z > T(0))) return std::nullopt;
        } else {
            const T cos2_t = T(1) - (T(1) - c * c) / (e * e);
            if (!(cos2_t > T(0))) return std::nullopt;  // total internal reflection (then F = 1: not reached)
            op = ip * (-T(1) / e) + m * (c / e - std::sqrt(cos2_t));
            if (!(op.z < T(0))) return std::nullopt;
        }
        const Vec3<T> o = mirror_if(op, below);
        const T p = pdf(i, o);
        if (!(p > T(0)) || !std::isfinite(p)) return std::nullopt;
        return BsdfSample{o, eval(i, o) * (std::abs(o.z) / p), p};
    }

    /// pdf(o | i) per unit solid angle of o, consistent with sample (header comment).
    LOCALSIGMA_HOST_DEVICE T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        if (!valid_pair(i.x, i.y, i.z, o.x, o.y, o.z)) return T(0);
        const bool below = i.z < 0;
        const Vec3<T> ip = mirror_if(i, below), op = mirror_if(o, below);
        const T e = below ? T(1) / eta_ : eta_;
        return with_distribution([&](const auto& d) {
            if (op.z > T(0)) {  // reflection: D_i(m)·F/(4 o·m) with o·m = i·m
                const Vec3<T> m = normalize(ip + op);
                const T c = dot(ip, m);
                return Fresnel<T>::fresnel_dielectric(c, e) * d.G1(ip) * d.D(m) / (T(4) * ip.z);
            }
            Vec3<T> s = ip + op * e;
            if (s.z < T(0)) s = -s;
            if (!(s.z > T(0))) return T(0);
            const Vec3<T> m = normalize(s);
            const T c = dot(ip, m), om = dot(op, m);
            if (!(c > T(0) && om < T(0))) return T(0);
            const T den = c + e * om;
            const T visible = d.G1(ip) * c * d.D(m) / ip.z;  // D_i(m)
            return visible * (T(1) - Fresnel<T>::fresnel_dielectric(c, e)) * e * e * (-om) / (den * den);
        });
    }

private:
    T alpha_x_ = T(0.1), alpha_y_ = T(0.1);
    T eta_ = T(1.5);
    MicrofacetDistribution distribution_ = MicrofacetDistribution::beckmann;
    Masking masking_ = Masking::height_correlated;

    template <class F>
    LOCALSIGMA_HOST_DEVICE decltype(auto) with_distribution(F&& f) const {
        if (distribution_ == MicrofacetDistribution::ggx) return f(GgxDistribution<T>{alpha_x_, alpha_y_});
        return f(BeckmannDistribution<T>{alpha_x_, alpha_y_});
    }

    template <class V>
    LOCALSIGMA_HOST_DEVICE static bool valid_pair(V ix, V iy, V iz, V ox, V oy, V oz) {
        return std::isfinite(ix) && std::isfinite(iy) && std::isfinite(iz) && std::isfinite(ox) && std::isfinite(oy) &&
               std::isfinite(oz) && iz != V(0) && oz != V(0);
    }

    /// v mirrored at the surface plane (z → −z) when `mirror`: exact, and it keeps derivatives.
    template <class S>
    LOCALSIGMA_HOST_DEVICE static Vec3<S> mirror_if(const Vec3<S>& v, bool mirror) {
        return mirror ? Vec3<S>(v.x, v.y, -v.z) : v;
    }

    template <class S>
    LOCALSIGMA_HOST_DEVICE S g2(const S& lambda_i, const S& lambda_o) const {
        return smith_g2(masking_, lambda_i, lambda_o);
    }

    /// f in the frame where i is above (i.z > 0), with the oriented half vector m (m.z > 0), the
    /// values of D(m), Λ(i), Λ(o) and e = η_o/η_i. fresnel_constant: F(i·m) is constant along
    /// the jet (only its value is used).
    template <class S>
    LOCALSIGMA_HOST_DEVICE S upper_value(const Vec3<S>& i, const Vec3<S>& o, const Vec3<S>& m, const S& d,
                                         const S& lam_i, const S& lam_o, T e, bool fresnel_constant) const {
        const S c = dot(i, m);
        const S fr = fresnel_constant ? S(Fresnel<T>::fresnel_dielectric(double(value_of(c)), double(e)))
                                      : Fresnel<T>::fresnel_dielectric(c, S(e));
        const S g = g2(lam_i, lam_o);
        if (value_of(o.z) > 0)  // Walter 2007, Eq. 20 (4 ci co would underflow near the horizon)
            return fr * (d * g / (S(4) * i.z) / o.z);
        const S om = dot(o, m);
        if (!(value_of(c) > 0 && value_of(om) < 0)) return S(0);  // the χ⁺ visibility (header comment)
        const S den = c + om * S(e);
        // Walter 2007, Eq. 21 divided by η_i²: (i·m/i·n)(o·m/o·n)·e²(1 − F)·D·G/((i·m) + e(o·m))²
        return (c / i.z) * (om / o.z) * S(e * e) * (S(1) - fr) * d * g / (den * den);
    }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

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
// Multiple scattering (MultipleScattering::compensated, the default). Light a facet sends into
// another facet is not followed by the single-scattering model above, so its albedo
// E_a(μ) = R + T < 1 (a = 1: i outside, a = 2: i inside the medium; docs/math.md §7.6 has the
// measured loss). The compensated model adds the separable, reciprocal energy-compensation lobe of
// Kulla & Conty 2017 ("Revisiting physically based shading at Imageworks", SIGGRAPH course
// "Physically based shading in theory and practice", the dielectric part of the energy
// compensation), for i on side a and o on side b (a, b ∈ {1, 2}, μ = |cos θ|):
//   f_ab(i, o) = c_ab·(1 − E_a(μi))·(1 − E_b(μo)),
// with M_a = ∫ (1 − E_a(μ)) μ dω = π(1 − Ē_a), Ē_a = 2∫₀¹ E_a(μ)μ dμ, and
//   c_aa·M_a + c_ab·M_b = 1         (the albedo from side a is E_a + (1 − E_a) = 1: lossless)
//   c_12 = η²·c_21                  (f(i, o)/η_o² = f(o, i)/η_i², Veach 1997, Eq. 5.14).
// One free parameter remains: τ_1 = c_12·M_2, the fraction of the energy missing from outside that
// the compensation transmits. It is the single-scattering model's own split, τ_1 = T̄_1/Ē_1
// (T̄_1 = 2∫₀¹ T_1(μ)μ dμ); then τ_2 = c_21·M_1 = τ_1·M_1/(η²M_2) from inside. All c ≥ 0 and
// τ_1, τ_2 ≤ 1 need τ_1 ≤ min(1, η²M_2/M_1); τ_1 is capped there (not reached in the measured
// cases, α ≤ 1 at η ≤ 1.7 and α ≤ 0.3 at η ≤ 4, where τ_2 ≤ 0.52: docs/math.md §7.6). A side
// without loss (M_a = 0) gets c_a· = 0.
// E_a(μ) is tabulated at construction (host code): kAlbedoNodes Chebyshev nodes in
// y = (1 + β)μ/(μ + β), β = max(ᾱ, 0.2), ᾱ = (αx + αy)/2, each by the visible-normal estimator
// F·G2/G1 + (1 − F)·G2/G1 on kAlbedoSamples points of Roberts' R2 sequence (anisotropic: the
// mean over the incidence azimuths π/8, 3π/8, exact for E(φ) = Σ_{k<4} a_k cos 2kφ); 1 − E_a is
// evaluated by Clenshaw's recurrence, clamped at 0 by select (C^∞ where it is positive, so the
// analytic jets, the duals and finite differences see the same derivatives). M_a is the integral
// of that same fit, so the compensated albedo is 1 up to the fit's pointwise error.
// Sampling: the compensation lobe with probability P = min(0.9, 1 − E_a(μi)), else Walter's
// sampler; within the lobe the side by τ_a, then μo from a piecewise-constant density in μ² over
// kSampleBins bins of y, proportional to ∫(1 − E_b)μ dμ per bin mixed with 10 % cosine-weighted
// (pdf = the mixture of the exact densities; the weights stay bounded).
// MultipleScattering::off is the single-scattering model alone (values, pdf and samples exactly
// those of the formulas above).
//
// CUDA: eval, eval_jet, sample, pdf and the accessors are host and device functions
// (LOCALSIGMA_HOST_DEVICE, docs/conventions.md §8); the model is trivially copyable (its tables
// are fixed-size arrays), so a kernel takes it by value. The constructors, which validate (and
// throw) and fill the tables, are host code.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <type_traits>

#include "../core/math.hpp"
#include "../core/slice.hpp"
#include "fresnel.hpp"
#include "microfacet.hpp"
#include "microfacet_reflection.hpp"

namespace localsigma {

/// Which microfacet distribution a RoughDielectric uses.
enum class MicrofacetDistribution { beckmann, ggx };

/// Whether a RoughDielectric adds the energy-compensation lobe for the light its single-scattering
/// model loses (header comment; docs/math.md §7.6). off: Walter 2007's single-scattering model.
enum class MultipleScattering { off, compensated };

template <class T = double>
class RoughDielectric {
public:
    static constexpr std::size_t kAlbedoNodes = 16;     ///< Chebyshev nodes of 1 − E_a(μ) per side
    static constexpr std::size_t kAlbedoSamples = 512;  ///< visible normals per node (GGX; Beckmann 2×)
    static constexpr std::size_t kSampleBins = 32;      ///< bins of the compensation lobe's sampler

    /// Beckmann α = 0.1, η = 1.5, height-correlated masking, compensated.
    RoughDielectric() : RoughDielectric(T(0.1), T(1.5)) {}
    /// Isotropic: α ∈ (0, 4], η = n_below/n_above ∈ (1, 4]; std::invalid_argument otherwise.
    RoughDielectric(T alpha, T eta, MicrofacetDistribution distribution = MicrofacetDistribution::beckmann,
                    Masking masking = Masking::height_correlated,
                    MultipleScattering multiple = MultipleScattering::compensated)
        : RoughDielectric(alpha, alpha, eta, distribution, masking, multiple) {}
    /// Anisotropic roughness (αx, αy), each in (0, 4].
    RoughDielectric(T alpha_x, T alpha_y, T eta, MicrofacetDistribution distribution, Masking masking,
                    MultipleScattering multiple = MultipleScattering::compensated)
        : alpha_x_(alpha_x),
          alpha_y_(alpha_y),
          eta_(eta),
          distribution_(distribution),
          masking_(masking),
          multiple_(multiple) {
        if (!(eta > T(1) && eta <= T(4)))
            throw std::invalid_argument("localsigma::RoughDielectric: eta must be in (1, 4]");
        if (!(alpha_x > T(0) && alpha_x <= T(4) && alpha_y > T(0) && alpha_y <= T(4)))
            throw std::invalid_argument("localsigma::RoughDielectric: alpha must be in (0, 4]");
        if (multiple_ == MultipleScattering::compensated) init_compensation();
    }

    LOCALSIGMA_HOST_DEVICE T eta() const { return eta_; }
    LOCALSIGMA_HOST_DEVICE T alpha_x() const { return alpha_x_; }
    LOCALSIGMA_HOST_DEVICE T alpha_y() const { return alpha_y_; }
    LOCALSIGMA_HOST_DEVICE MicrofacetDistribution distribution() const { return distribution_; }
    LOCALSIGMA_HOST_DEVICE Masking masking() const { return masking_; }
    LOCALSIGMA_HOST_DEVICE MultipleScattering multiple_scattering() const { return multiple_; }
    /// The relative index n_below/n_above, for the σ estimators (concept TransmissiveBsdf).
    LOCALSIGMA_HOST_DEVICE double transmission_eta() const { return double(eta_); }
    /// e = η_o/η_i for a direction i on the side given by the sign of i_z (η above, 1/η below).
    LOCALSIGMA_HOST_DEVICE T relative_eta(T i_z) const { return i_z > 0 ? eta_ : T(1) / eta_; }
    /// 1 − E_a(μ) as fitted at construction: the single-scattering loss at |cos θi| = mu from
    /// outside (inside = false) or inside the medium; 0 when multiple scattering is off.
    LOCALSIGMA_HOST_DEVICE T single_scattering_loss(T mu, bool inside) const { return loss(mu, inside ? 1 : 0); }
    /// τ_a: the fraction of the compensation lobe's energy sent to the other side, for i outside
    /// (inside = false) or inside the medium (header comment); 0 when multiple scattering is off.
    LOCALSIGMA_HOST_DEVICE T compensation_transmitted_fraction(bool inside) const { return ms_tau_[inside ? 1 : 0]; }

    /// f(i → o), no cosine; see the header comment for the formulas and the input rules.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!valid_pair(value_of(i.x), value_of(i.y), value_of(i.z), value_of(o.x), value_of(o.y), value_of(o.z)))
            return Rgb<S>(S(0));
        const bool below = value_of(i.z) < 0;
        const Vec3<S> ip = mirror_if(i, below), op = mirror_if(o, below);
        const T e = below ? T(1) / eta_ : eta_;
        const S ms = compensation(ip.z, op.z, below);
        Vec3<S> m;
        if (value_of(op.z) > 0) {
            m = normalize(ip + op);
        } else {
            Vec3<S> s = ip + op * S(e);
            if (value_of(s.z) < 0) s = -s;
            if (!(value_of(s.z) > 0)) return Rgb<S>(ms);
            m = normalize(s);
        }
        return with_distribution([&](const auto& d) {
            const S lam_i = d.lambda(ip), lam_o = d.lambda(op);
            return Rgb<S>(upper_value<S>(ip, op, m, d.D(m), lam_i, lam_o, e, false) + ms);
        });
    }

    /// The compensation lobe's part of eval(i, o): f_ab(i, o) (0 when multiple scattering is off
    /// and for the inputs eval rejects).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval_compensation(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!valid_pair(value_of(i.x), value_of(i.y), value_of(i.z), value_of(o.x), value_of(o.y), value_of(o.z)))
            return Rgb<S>(S(0));
        const bool below = value_of(i.z) < 0;
        return Rgb<S>(compensation(mirror_if(i, below).z, mirror_if(o, below).z, below));
    }

    /// Analytic jets along the slice (sigma/local_sigma.hpp): the slice's half vector j.p.h is the
    /// generalised half vector (core/slice.hpp), D by its closed-form jet in u = tan²θh
    /// (microfacet.hpp), Λ by its closed-form derivatives, the other factors by jet arithmetic;
    /// F constant on the difference slice (i·h and o·h are fixed there). The compensation lobe
    /// by jet arithmetic of its Chebyshev fits in μi = |i_z|, μo = |o_z|, which move on both slices.
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        const Vec3<J>& i = j.p.i;
        const Vec3<J>& o = j.p.o;
        if (!valid_pair(value_of(i.x), value_of(i.y), value_of(i.z), value_of(o.x), value_of(o.y), value_of(o.z)))
            return Rgb<J>(J(0));
        const bool below = value_of(i.z) < 0;
        const Vec3<J> ip = mirror_if(i, below), op = mirror_if(o, below);
        const J ms = compensation(ip.z, op.z, below);
        // the half vector in the mirrored frame: (−h_x, −h_y, h_z) (h.z > 0 in both frames)
        const Vec3<J> m = below ? Vec3<J>(-j.p.h.x, -j.p.h.y, j.p.h.z) : j.p.h;
        if (!(value_of(m.z) > 0)) return Rgb<J>(ms);
        const T e = below ? T(1) / eta_ : eta_;
        return with_distribution([&](const auto& d) {
            const J dj = d.slice_d_jet(j);  // uses u, φh and h_z only: the same in both frames
            const J lam_i = detail::lambda_jet(d, d.projected_roughness2(ip));
            const J lam_o = detail::lambda_jet(d, d.projected_roughness2(op));
            return Rgb<J>(upper_value<J>(ip, op, m, dj, lam_i, lam_o, e, j.cos_d_constant) + ms);
        });
    }

    /// Walter 2007 §5.3 with visible normals (header comment); u_lobe chooses the compensation lobe
    /// (u_lobe < P), then reflection (remapped u_lobe < F).
    LOCALSIGMA_HOST_DEVICE std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const {
        if (!(std::isfinite(i.x) && std::isfinite(i.y) && std::isfinite(i.z)) || !(std::abs(i.z) > T(0)))
            return std::nullopt;
        const bool below = i.z < 0;
        const Vec3<T> ip = mirror_if(i, below);
        const T e = below ? T(1) / eta_ : eta_;
        const T p_ms = compensation_probability(ip.z, below);
        Vec3<T> op;
        if (u_lobe < p_ms) {
            const T v = u_lobe / p_ms;
            const bool transmit = v >= T(1) - ms_tau_[below ? 1 : 0];
            op = sample_compensation(u1, u2, (below ? 1 : 0) ^ (transmit ? 1 : 0));
            if (transmit) op.z = -op.z;
        } else {
            const T u = p_ms > T(0) ? (u_lobe - p_ms) / (T(1) - p_ms) : u_lobe;
            const Vec3<T> m = with_distribution([&](const auto& d) { return d.sample_visible(ip, u1, u2); });
            const T c = dot(ip, m);
            if (!(c > T(0))) return std::nullopt;
            const T fr = Fresnel<T>::fresnel_dielectric(c, e);
            if (u < fr) {
                op = reflect(ip, m);
                if (!(op.z > T(0))) return std::nullopt;
            } else {
                const T cos2_t = T(1) - (T(1) - c * c) / (e * e);
                if (!(cos2_t > T(0))) return std::nullopt;  // total internal reflection (then F = 1: not reached)
                op = ip * (-T(1) / e) + m * (c / e - std::sqrt(cos2_t));
                if (!(op.z < T(0))) return std::nullopt;
            }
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
        const T p_ms = compensation_probability(ip.z, below);
        const T single = single_pdf(ip, op, below ? T(1) / eta_ : eta_);
        if (!(p_ms > T(0))) return single;
        const int a = below ? 1 : 0;
        const bool transmit = op.z < T(0);
        const T side = transmit ? ms_tau_[std::size_t(a)] : T(1) - ms_tau_[std::size_t(a)];
        return (T(1) - p_ms) * single + p_ms * side * compensation_pdf(std::abs(op.z), a ^ (transmit ? 1 : 0));
    }

private:
    T alpha_x_ = T(0.1), alpha_y_ = T(0.1);
    T eta_ = T(1.5);
    MicrofacetDistribution distribution_ = MicrofacetDistribution::beckmann;
    Masking masking_ = Masking::height_correlated;
    MultipleScattering multiple_ = MultipleScattering::off;
    T beta_ = T(0.2);  ///< the scale of the map y = (1 + β)μ/(μ + β)
    /// Chebyshev coefficients of 1 − E_a(μ) in x = 2y − 1 (c_0 halved), a = 0 outside, 1 inside
    std::array<std::array<T, kAlbedoNodes>, 2> loss_cheb_{};
    std::array<T, 4> ms_c_{};    ///< c_ab at index 2a + b (0: outside, 1: inside)
    std::array<T, 2> ms_tau_{};  ///< τ_a
    /// the compensation sampler's cumulative bin probabilities per side (bins uniform in y)
    std::array<std::array<T, kSampleBins + 1>, 2> ms_cdf_{};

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

    /// Walter's pdf in the frame where i is above (header comment).
    LOCALSIGMA_HOST_DEVICE T single_pdf(const Vec3<T>& ip, const Vec3<T>& op, T e) const {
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

    // ---- energy compensation (header comment; docs/math.md §7.6) ------------------------------

    /// y = (1 + β)μ/(μ + β) ∈ [0, 1] for μ ∈ [0, 1], and its inverse μ = βy/(1 + β − y).
    template <class S>
    LOCALSIGMA_HOST_DEVICE S map_y(const S& mu) const {
        return S(T(1) + beta_) * mu / (mu + S(beta_));
    }
    LOCALSIGMA_HOST_DEVICE T map_mu(T y) const { return beta_ * y / (T(1) + beta_ - y); }

    /// 1 − E_a(μ) by Clenshaw's recurrence on its Chebyshev coefficients, 0 where the fit is ≤ 0.
    template <class S>
    LOCALSIGMA_HOST_DEVICE S loss(const S& mu, int a) const {
        if (multiple_ == MultipleScattering::off) return S(0);
        const S r = detail::chebyshev_sum(loss_cheb_[std::size_t(a)], S(2) * map_y(mu) - S(1));
        return select(value_of(r) > 0, r, S(0));
    }

    /// f_ab(i, o) = c_ab·(1 − E_a(μi))·(1 − E_b(μo)) in the frame where i is above (iz > 0);
    /// below: i is inside the medium (a = 2).
    template <class S>
    LOCALSIGMA_HOST_DEVICE S compensation(const S& iz, const S& oz, bool below) const {
        if (multiple_ == MultipleScattering::off) return S(0);
        const int a = below ? 1 : 0;
        const bool transmit = value_of(oz) < 0;
        const int b = a ^ (transmit ? 1 : 0);
        const S mo = transmit ? S(-oz) : oz;
        return S(ms_c_[std::size_t(2 * a + b)]) * loss(iz, a) * loss(mo, b);
    }

    /// P: the probability of sampling the compensation lobe at μi on side a (its energy, ≤ 0.9).
    LOCALSIGMA_HOST_DEVICE T compensation_probability(T mu, bool below) const {
        if (multiple_ == MultipleScattering::off) return T(0);
        return std::min(T(0.9), loss(mu, below ? 1 : 0));
    }

    /// The compensation sampler's density per solid angle on side b at μ: (P_k/Δs_k)·μ/π in the
    /// bin k of y(μ), Δs_k = μ_{k+1}² − μ_k².
    LOCALSIGMA_HOST_DEVICE T compensation_pdf(T mu, int b) const {
        const auto& cdf = ms_cdf_[std::size_t(b)];
        const T y = map_y(mu);
        const std::size_t k = std::min(kSampleBins - 1, std::size_t(std::max(T(0), y * T(kSampleBins))));
        const T m0 = map_mu(T(k) / T(kSampleBins)), m1 = map_mu(T(k + 1) / T(kSampleBins));
        return (cdf[k + 1] - cdf[k]) / (m1 * m1 - m0 * m0) * mu / std::numbers::pi_v<T>;
    }

    /// A direction above the surface from the compensation sampler of side b: the bin of y by u1
    /// (inverse of the piecewise-linear CDF), μ² uniform within it, φ = 2πu2.
    LOCALSIGMA_HOST_DEVICE Vec3<T> sample_compensation(T u1, T u2, int b) const {
        const auto& cdf = ms_cdf_[std::size_t(b)];
        std::size_t k = 0;
        while (k + 1 < kSampleBins && !(u1 < cdf[k + 1])) ++k;
        const T pk = cdf[k + 1] - cdf[k];
        const T t = pk > T(0) ? std::clamp((u1 - cdf[k]) / pk, T(0), T(1)) : T(0.5);
        const T m0 = map_mu(T(k) / T(kSampleBins)), m1 = map_mu(T(k + 1) / T(kSampleBins));
        const T s = m0 * m0 + t * (m1 * m1 - m0 * m0);
        const T r = std::sqrt(std::max(T(0), T(1) - s)), phi = T(2) * std::numbers::pi_v<T> * u2;
        // (μ ≥ a tiny floor: a direction exactly in the plane has no density)
        return {r * std::cos(phi), r * std::sin(phi), std::max(std::sqrt(s), T(1e-7))};
    }

    /// E and T of the single-scattering model at cos θi = mu, incidence azimuth phi, e = η_o/η_i
    /// (i above): the mean of the visible-normal estimator F·G2/G1 + (1 − F)·G2/G1 (the sampler's
    /// weights on both branches) over `count` visible normals. GGX: the sampler on the first
    /// `count` points of Roberts' R2 sequence u_n = frac(½ + n·(1/g, 1/g²)), g³ = g + 1
    /// (M. Roberts, "The unreasonable effectiveness of quasirandom sequences", 2018). Beckmann: its
    /// visible slopes are x̃(u1), ỹ(u2) separately (BeckmannDistribution::sample_slopes_unit, whose
    /// x̃ needs a Newton iteration), so it uses the midpoint grid of count/16 × 16 points in
    /// (u1, u2) and inverts each coordinate once (as accurate as R2 here, ~10× cheaper).
    template <class D>
    void single_albedo(const D& d, double mu, double phi, double e, std::size_t count, double& albedo,
                       double& transmitted) const {
        const double r = std::sqrt(std::max(0.0, 1 - mu * mu));
        const Vec3<T> i(T(r * std::cos(phi)), T(r * std::sin(phi)), T(mu));
        const double lam_i = double(d.lambda(i)), g1 = 1 / (1 + lam_i);
        double s = 0, st = 0;
        auto add = [&](const Vec3<T>& m) {
            const double c = double(dot(i, m));
            if (!(c > 0)) return;
            const double fr = Fresnel<double>::fresnel_dielectric(c, e);
            const Vec3<T> orr = reflect(i, m);
            if (orr.z > T(0)) s += fr * double(smith_g2(masking_, T(lam_i), d.lambda(orr))) / g1;
            const double cos2_t = 1 - (1 - c * c) / (e * e);
            if (fr < 1 && cos2_t > 0) {
                const Vec3<T> ot = i * T(-1 / e) + m * T(c / e - std::sqrt(cos2_t));
                if (ot.z < T(0)) {  // (Λ depends on tan²θ only: the mirror image has the same Λ)
                    const double w =
                        (1 - fr) * double(smith_g2(masking_, T(lam_i), d.lambda(Vec3<T>(ot.x, ot.y, -ot.z)))) / g1;
                    s += w;
                    st += w;
                }
            }
        };
        const Vec3<T> vs = normalize(Vec3<T>(d.alpha_x * i.x, d.alpha_y * i.y, i.z));
        if constexpr (std::is_same_v<D, BeckmannDistribution<T>>) {
            if (vs.z < T(1) - T(1e-6)) {  // (the nodes never reach normal incidence: μ ≤ 0.986)
                constexpr std::size_t n2 = 16;
                const std::size_t n1 = count / n2;
                std::array<T, n2> sy{};
                for (std::size_t l = 0; l < n2; ++l) {
                    T unused;
                    D::sample_slopes_unit(vs.z, T(0.5), T((double(l) + 0.5) / double(n2)), unused, sy[l]);
                }
                const T rr = std::hypot(vs.x, vs.y), cphi = vs.x / rr, sphi = vs.y / rr;
                for (std::size_t k = 0; k < n1; ++k) {
                    T sx, unused;
                    D::sample_slopes_unit(vs.z, T((double(k) + 0.5) / double(n1)), T(0.5), sx, unused);
                    for (std::size_t l = 0; l < n2; ++l) {  // microfacet.hpp's sample_visible, steps 3
                        const T tx = cphi * sx - sphi * sy[l], ty = sphi * sx + cphi * sy[l];
                        add(normal_from_slope(Vec2<T>(d.alpha_x * tx, d.alpha_y * ty)));
                    }
                }
                albedo = s / double(n1 * n2);
                transmitted = st / double(n1 * n2);
                return;
            }
        }
        for (std::size_t n = 0; n < count; ++n) {
            double u1, u2;
            detail::r2_point(n, u1, u2);
            add(d.sample_visible(i, T(u1), T(u2)));
        }
        albedo = s / double(count);
        transmitted = st / double(count);
    }

    /// The tables of the compensation lobe (host, at construction): 1 − E_a and T_a at the
    /// Chebyshev nodes, their coefficients, M_a and T̄_a by Gauss–Legendre on each of the
    /// kSampleBins bins of y (which also gives the sampler's bin masses), then τ_a and c_ab.
    void init_compensation() {
        constexpr std::size_t K = kAlbedoNodes, B = kSampleBins, G = 4;
        constexpr double pi = std::numbers::pi;
        beta_ = std::max(T(0.2), T(0.5) * (alpha_x_ + alpha_y_));
        const bool iso = alpha_x_ == alpha_y_;
        // (Beckmann's grid: twice the points, still ~5× cheaper than its sampler on R2)
        const std::size_t samples =
            distribution_ == MicrofacetDistribution::beckmann ? 2 * kAlbedoSamples : kAlbedoSamples;
        std::array<double, G> gx{}, gw{};
        detail::gauss_legendre01(gx, gw);
        std::array<double, 2> m_int{}, t_int{};       // M_a/π and T̄_a
        std::array<std::array<double, B>, 2> mass{};  // ∫_bin (1 − E_a)·2μ dμ
        for (int a = 0; a < 2; ++a) {
            const double e = a == 0 ? double(eta_) : 1 / double(eta_);
            std::array<double, K> at{}, tt{};
            for (std::size_t k = 0; k < K; ++k) {
                const double y = 0.5 + 0.5 * detail::chebyshev_node(k, K);
                const double mu = double(map_mu(T(y)));
                double albedo = 0, transmitted = 0;
                with_distribution([&](const auto& d) {
                    if (iso) {
                        single_albedo(d, mu, 0.0, e, samples, albedo, transmitted);
                    } else {
                        for (double phi : {pi / 8, 3 * pi / 8}) {
                            double a1 = 0, t1 = 0;
                            single_albedo(d, mu, phi, e, samples / 2, a1, t1);
                            albedo += a1 / 2;
                            transmitted += t1 / 2;
                        }
                    }
                });
                at[k] = 1 - albedo;
                tt[k] = transmitted;
            }
            const std::array<double, K> lc = detail::chebyshev_fit(at), tc = detail::chebyshev_fit(tt);
            for (std::size_t j = 0; j < K; ++j) loss_cheb_[std::size_t(a)][j] = T(lc[j]);
            for (std::size_t bin = 0; bin < B; ++bin)
                for (std::size_t q = 0; q < G; ++q) {
                    const double y = (double(bin) + gx[q]) / double(B);
                    const double mu = double(map_mu(T(y)));
                    const double dmu =
                        double(beta_) * (1 + double(beta_)) / std::pow(1 + double(beta_) - y, 2) / double(B);
                    const double w = gw[q] * dmu * 2 * mu;
                    mass[std::size_t(a)][bin] += double(loss(T(mu), a)) * w;
                    t_int[std::size_t(a)] += detail::chebyshev_sum(tc, 2 * y - 1) * w;
                }
            for (double v : mass[std::size_t(a)]) m_int[std::size_t(a)] += v;
        }
        // the energy split (header comment): M_a = π·m_int[a], τ_1 = T̄_1/Ē_1 capped at η²M_2/M_1
        const double eta2 = double(eta_) * double(eta_);
        const double m1 = pi * m_int[0], m2 = pi * m_int[1];
        constexpr double tiny = 1e-12;
        double tau1 = std::clamp(t_int[0] / (1 - m_int[0]), 0.0, 1.0);
        if (m1 > tiny) tau1 = std::min(tau1, eta2 * m2 / m1);
        const double tau2 = m2 > tiny && m1 > tiny ? std::min(1.0, tau1 * m1 / (eta2 * m2)) : 0.0;
        const double c11 = m1 > tiny ? (1 - tau1) / m1 : 0.0, c22 = m2 > tiny ? (1 - tau2) / m2 : 0.0;
        const double c12 = m1 > tiny && m2 > tiny ? tau1 / m2 : 0.0;
        ms_c_ = {T(c11), T(c12), T(c12 / eta2), T(c22)};
        ms_tau_ = {T(m1 > tiny && m2 > tiny ? tau1 : 0.0), T(tau2)};
        // the sampler: bin masses mixed with 10 % of cosine-weighted sampling (mass Δs_k)
        for (std::size_t a = 0; a < 2; ++a) {
            auto& cdf = ms_cdf_[a];
            cdf[0] = T(0);
            double acc = 0;
            for (std::size_t bin = 0; bin < B; ++bin) {
                const double s0 = std::pow(double(map_mu(T(double(bin) / double(B)))), 2);
                const double s1 = std::pow(double(map_mu(T(double(bin + 1) / double(B)))), 2);
                const double p = m_int[a] > tiny ? 0.9 * mass[a][bin] / m_int[a] + 0.1 * (s1 - s0) : s1 - s0;
                acc += p;
                cdf[bin + 1] = T(acc);
            }
            for (auto& v : cdf) v = T(double(v) / acc);
            cdf[B] = T(1);
        }
    }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

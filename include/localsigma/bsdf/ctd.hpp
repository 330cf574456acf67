// localsigma — the CTD reflectance model of Holzschuch & Pacanowski (Cook–Torrance with an
// exponential-power-distribution NDF + diffraction + diffuse). Every factor, its source
// and its status (confirmed / derived / our choice) is in docs/ctd.md. Per RGB channel c with
// wavelength λ_c (µm), h = normalize(i + o), μd = cos θd = i·h, κ_c = (2πσs/λ_c)²,
// CT = D(h)·G2(i, o)/(4 cos θi cos θo):
//
//   f_c = F_c(μd)·[ (1 − (1 − ξ_c)(1 − A_c))·CT                        specular_term (D-shaped lobe)
//                 + (1 − ξ_c)·W_c·G2·Ŝ_c(f̂) ]                          diffraction_term (halo)
//       + f_d,c                                                        diffuse_term
//
//   D      EPD NDF (bsdf/epd.hpp), β, p                          [HP17 Eq. 34–35; confirmed (bbm)]
//   G2     Smith, height-correlated 1/(1 + Λi + Λo) by default, Λ_EPD from the table of epd.hpp
//          [Λ derived; the paper's joint form unconfirmed]
//   F      exact Fresnel (fresnel.hpp; conductor η + iκ per channel) at ½(i·h + o·h) [confirmed]
//   Ŝ      K-correlation spectrum in f̂ = λf = |(i + o)_xy| (f = 2 sin θh cos θd/λ):
//          b′²(c−1)/(2π)·(1 + b′²f̂²)^{−(c+1)/2}, b′ = b/λ, ∫Ŝ d²f̂ = 1    [HP17 Eq. 9, 16; confirmed]
//   A      exp(−4κ·μd·L(μd)), L(μ) = ∫ cos θo·Ŝ d²f̂ over the propagating disk: the part of the
//          light a facet (m = h, local incidence μd) reflects specularly; 1 − A is its first-order
//          Rayleigh–Rice scattered fraction, exponentiated (→ Davies exp(−(4πσs μd/λ)²) for a
//          narrow spectrum)                                                             [ours]
//   W      1 − exp(−4κρ0 cos θi cos θo): the exponentiated Rayleigh–Rice weight of the halo, with
//          ρ0 = ∫D cos²θm dω the mean facet cosine                                      [ours]
//   ξ      4b′²w_D²cos²θd/(1 + 4b′²w_D²cos²θd): the share of the diffracted light that the facet
//          distribution (rms slope w_D) smears into its own lobe — the stand-in for the paper's
//          convolution of the diffraction lobe with D (ξ → 0: D acts as a Dirac; ξ → 1: the
//          diffracted light follows D)                                                  [ours]
//   f_d    Lambert ρ_d/π, or with a dielectric Fresnel the plastic form
//          (1 − F(cos θi))(1 − F(cos θo))·ρ_d/(π η²(1 − ρ_d F_dr,int))     [appleseed (RR-8964)]
//
// UNCONFIRMED DIFFRACTION PREFACTOR (docs/research/ctd-and-layered-notes.md §1.4 "Diffraction
// lobe" and §1.9: the "simple" lobe G2·ρ_diff, ρ_diff = Q(1 − A)Ŝ/(λ²σ_rel²)): the colour factor is
// Q ≈ F(cos θd) (equal to the Rayleigh–Rice Q at the specular peak), there is no renormalisation
// by σ_rel/T(sin θi) (it would break reciprocity), and A, W, ξ are our reciprocal, energy-balanced
// choices (docs/ctd.md §4: derivation, and the white-furnace numbers that ruled out the notes'
// forms). All of it is isolated in specular_loss(), halo_weight(), d_share(), spectrum().
//
// Sampling: a one-sample mixture (Veach 1997 §9.2.4) of D(m)cos θm sampling of the EPD (specular
// lobe), the spectrum on the f̂ plane (halo; channel chosen uniformly) and cosine-weighted
// directions (diffuse), with lobe probabilities that depend on i only; pdf() is the exact density
// of sample() (rejections excluded).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>

#include "../core/slice.hpp"
#include "concepts.hpp"
#include "epd.hpp"
#include "fresnel.hpp"
#include "microfacet_reflection.hpp"

namespace localsigma {

/// CTD parameters. Lengths in µm. Ranges are checked by the Ctd constructor (docs/ctd.md §7).
template <class T = double>
struct CtdParams {
    // micro-geometry: the Cook–Torrance lobe
    T beta = T(0.1);                               ///< EPD slope scale β, [1e-3, 2] (Beckmann α at p = 1)
    T p = T(1);                                    ///< EPD shape p, [0.2, 5]; < 1 heavy tails (haze), > 1 flat-topped
    Fresnel<T> fresnel = Fresnel<T>::none();       ///< F of the specular lobe and of the halo
    Masking masking = Masking::height_correlated;  ///< Smith G2 form
    // nano-geometry: diffraction by a K-correlation surface spectrum
    T sigma_s = T(0);  ///< rms height σs of the nano-geometry, µm, [0, 0.05]; 0 = no diffraction
    T corr_b = T(1);   ///< correlation length b, µm, [0.1, 1000]
    T corr_c = T(2);   ///< spectrum exponent c, [1.01, 101]
    /// Wavelength per channel, µm, each in [0.3, 1]. Default: 630/532/465 nm, the wavelengths of
    /// the conductor presets (io/material_json.hpp, docs/materials.md). Our choice (notes §1.4: the
    /// paper's RGB wavelengths are unknown).
    Rgb<T> wavelength{T(0.630), T(0.532), T(0.465)};
    // diffuse
    Rgb<T> diffuse{T(0)};  ///< diffuse albedo ρ_d per channel, [0, 1]
};

template <class T = double>
class Ctd {
public:
    /// cos θ at or below this counts as the horizon (f = 0): below it cos θi·cos θo underflows.
    static constexpr double kMinCos = 1e-150;

    /// Throws std::invalid_argument when a parameter is outside its documented range. Builds (or
    /// reuses) the Λ table of p and, with diffraction, the L(μ) tables (≈ 5 ms).
    explicit Ctd(const CtdParams<T>& params = CtdParams<T>())
        : params_(validated(params)), dist_(params.beta, params.p) {
        const double cc = double(params_.corr_c), pp = double(params_.p), bt = double(params_.beta);
        const double wd2 = 0.5 * bt * bt * std::exp(std::lgamma(2 / pp) - std::lgamma(1 / pp));  // w_D²
        spec_norm0_ = (cc - 1) / (2 * std::numbers::pi);
        spec_exp_ = -0.5 * (cc + 1);
        for (int c = 0; c < 3; ++c) {
            const double lam = double(params_.wavelength[c]);
            const double bp = double(params_.corr_b) / lam;
            bprime2_[ch(c)] = bp * bp;
            const double k = 2 * std::numbers::pi * double(params_.sigma_s) / lam;
            kappa_[ch(c)] = k * k;
            share_q_[ch(c)] = 4 * bp * bp * wd2;
        }
        diffraction_on_ = params_.sigma_s > 0;
        if (diffraction_on_) build_l_tables();
        {
            // ρ0 = E[cos θm] = E[(1 + tan²θm)^{−1/2}] under D cos θm, tan²θm = β²w^{1/p} with
            // w ~ Gamma(1/p, 1) (§2 of docs/ctd.md): integrated over u = ln w, where the density
            // w^{1/p}e^{−w}/Γ(1/p) du is smooth and decays doubly exponentially upwards and as
            // e^{u/p} downwards; 16-point panels of width 0.5 on [−60p, 6], normalised by its mass.
            const auto& gl = detail::gauss_legendre<16>();
            const double a = 1 / pp, lg = std::lgamma(a);
            double sum = 0, mass = 0;
            for (double lo = -60 * pp; lo < 6; lo += 0.5)
                for (std::size_t k = 0; k < 16; ++k) {
                    const double u = lo + 0.25 * (1 + gl.x[k]), w = std::exp(u);
                    const double dens = std::exp(a * u - w - lg) * 0.25 * gl.w[k];  // w^a e^{−w}/Γ(a) du
                    mass += dens;
                    sum += dens / std::sqrt(1 + bt * bt * std::pow(w, a));
                }
            mean_facet_cos_ = sum / mass;
        }
        plastic_ = params_.fresnel.kind == Fresnel<T>::Kind::dielectric;
        for (int c = 0; c < 3; ++c) diffuse_scale_[ch(c)] = double(params_.diffuse[c]) / std::numbers::pi;
        if (plastic_) {
            // F_dr,ext = 2∫_0^1 F(μ)μ dμ (cos-weighted hemispherical Fresnel; 4 × 16-point
            // Gauss–Legendre, F is smooth for η > 1), F_dr,int = 1 − (1 − F_dr,ext)/η² (math.md §7.4).
            const double eta = double(params_.fresnel.eta.x);
            const auto& gl = detail::gauss_legendre<16>();
            double fdr = 0;
            for (int panel = 0; panel < 4; ++panel)
                for (std::size_t k = 0; k < 16; ++k) {
                    const double mu = 0.125 * (2 * panel + 1 + gl.x[k]);
                    fdr += 0.125 * gl.w[k] * 2 * mu * Fresnel<double>::fresnel_dielectric(mu, eta);
                }
            fdr_ext_ = fdr;
            const double fdr_int = 1 - (1 - fdr) / (eta * eta);
            for (int c = 0; c < 3; ++c) {
                const double rho = double(params_.diffuse[c]);
                diffuse_scale_[ch(c)] = rho / (std::numbers::pi * eta * eta * (1 - rho * fdr_int));
            }
        }
    }

    /// The simple constructor: EPD (β, p) with Fresnel F, no diffraction, no diffuse.
    Ctd(T beta, T p, Fresnel<T> f = Fresnel<T>::none()) : Ctd(simple_params(beta, p, f)) {}

    LOCALSIGMA_HOST_DEVICE const CtdParams<T>& params() const { return params_; }
    LOCALSIGMA_HOST_DEVICE const EpdDistribution<T>& distribution() const { return dist_; }
    /// The same model reading the EPD's Λ segments at `c`: for device code, a copy of
    /// distribution().lambda_table().coefficients() (segments() elements) that the caller made in
    /// device memory and keeps alive. Ctd is trivially copyable, so the result can be passed to a
    /// kernel by value (docs/conventions.md §8).
    Ctd with_lambda_coefficients(const EpdLambdaView::Segment* c) const {
        Ctd m = *this;
        m.dist_ = dist_.with_lambda_coefficients(c);
        return m;
    }
    /// Cos-weighted hemispherical Fresnel reflectance F_dr,ext of the dielectric (plastic form only).
    double fresnel_diffuse_reflectance() const { return fdr_ext_; }

    // ---- the factors, each on any Scalar (docs/ctd.md §4) -----------------------------------
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S g2(const S& lambda_i, const S& lambda_o) const {
        return smith_g2(params_.masking, lambda_i, lambda_o);
    }

    /// 1 − A_c(μd): the fraction of the light a facet at local incidence μd = cos θd does NOT
    /// reflect specularly, 1 − exp(−4κ_c·μd·L_c(μd)), with L_c(μ) = ∫ cos θo·Ŝ_c d²f̂ over the
    /// propagating disk of a flat surface lit at cos θi = μ (l_of_mu). 4κμL(μ) is the first-order
    /// Rayleigh–Rice fraction such a surface scatters, so the specular pays what the facet
    /// diffracts; for a narrow spectrum L(μ) → μ and A is the Davies factor exp(−(4πσs μd/λ)²) of
    /// the notes (§1.5 "A_h"). Reciprocal (μd is shared by i and o). OUR CHOICE, UNCONFIRMED (the
    /// paper's "Eq. 25", which bbm omits, is unknown).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S specular_loss(const S& cd, int c) const {
        if (!diffraction_on_) return S(0);
        return -expm1(S(-4 * kappa_[ch(c)]) * cd * l_of_mu(cd, c));
    }

    /// W_c = 1 − exp(−4κ_c cos θi cos θo): the weight of the halo. Its linearisation is the
    /// Rayleigh–Rice smooth-surface obliquity 16π²σs² cos θi cos θo/λ² (Stover, "Optical
    /// Scattering", 2nd ed., Ch. 4–5): reciprocal, vanishing at grazing, and ∫W·Ŝ d²f̂ ≤ 1 − A(cos θi)
    /// (Jensen; docs/ctd.md §4). OUR CHOICE: the notes (§1.4) propose the modified Harvey–Shack
    /// 1 − exp(−(2πσs(cos θi + cos θo)/λ)²), which does not vanish at grazing and breaks the white
    /// furnace by up to 9 % (docs/ctd.md §4).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S halo_weight(const S& ci, const S& co, int c) const {
        return -expm1(S(-4 * kappa_[ch(c)] * mean_facet_cos_) * ci * co);
    }
    /// ρ0 = E[cos θm] = ∫ D(m) cos²θm dω, the mean cosine of the micro-facets (visible at normal
    /// incidence): the facets' local incidence sets how much they diffract (two-scale picture,
    /// notes §1.5), so the halo's Rayleigh–Rice exponent carries it (1 for a narrow D).
    LOCALSIGMA_HOST_DEVICE double mean_facet_cos() const { return mean_facet_cos_; }

    /// ξ_c = q/(1 + q), q = 4b′²w_D²·cos²θd (w_D = β√(Γ(2/p)/(2Γ(1/p))), the EPD's rms slope per
    /// axis): the squared width of D over that of D and Ŝ together, in sin θh (f̂ = 2 cos θd sin θh).
    /// This share of the diffracted light follows D (it is added to the specular lobe, where the
    /// paper convolves the diffraction lobe with D, [HP17] §4.2, Eq. 39–41, notes §1.5), the rest
    /// forms the halo. OUR closed-form stand-in for the paper's fitted convolution tables.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S d_share(const S& cd, int c) const {
        const S q = S(share_q_[ch(c)]) * cd * cd;
        return q / (S(1) + q);
    }

    /// The K-correlation spectrum Ŝ_c(f̂²) = b′²(c−1)/(2π)·(1 + b′²f̂²)^{−(c+1)/2} ([HP17] Eq. 16 in
    /// the dimensionless f̂ = λf; unit mass on the f̂ plane, and cos θo dω = d²f̂).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S spectrum(const S& fhat2, int c) const {
        return S(spec_norm0_ * bprime2_[ch(c)]) * exp(S(spec_exp_) * log1p(S(bprime2_[ch(c)]) * fhat2));
    }

    /// L_c(μ) from its Chebyshev interpolant in √μ ∈ [0, 1] (any Scalar; Clenshaw). The variable
    /// √μ resolves the boundary layer of width ≈ 1/b′ at μ → 0 of narrow spectra (L(μ) → μ away
    /// from it); μ > 0 wherever it is called (μ = cos θd ≥ ½·… > 0 above the horizon).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S l_of_mu(const S& mu, int c) const {
        return detail::chebyshev_sum(l_cheb_[static_cast<std::size_t>(c)], S(2) * sqrt(mu) - S(1));
    }

    /// Diffuse term for channel c: ρ_d/π, or the plastic form with a dielectric Fresnel.
    /// Lambert for conductors/Schlick/none is our choice (notes §1.6: the paper's metal diffuse is
    /// unconfirmed).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE S diffuse_lobe(const S& ci, const S& co, int c) const {
        if (!(diffuse_scale_[ch(c)] > 0)) return S(0);
        if (!plastic_) return S(diffuse_scale_[ch(c)]);
        const S eta = S(double(params_.fresnel.eta.x));
        const S ti = S(1) - Fresnel<T>::fresnel_dielectric(ci, eta);
        const S to = S(1) - Fresnel<T>::fresnel_dielectric(co, eta);
        return S(diffuse_scale_[ch(c)]) * ti * to;
    }

    // ---- the terms, RGB, no cosine ---------------------------------------------------------
    /// The D-shaped lobe: F·(1 − (1 − ξ)(1 − A))·D·G2/(4 cos θi cos θo) — specular reflection plus
    /// the share ξ of the diffracted light that the facet distribution smears into its lobe.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> specular_term(const Vec3<S>& i, const Vec3<S>& o) const {
        Parts<S> q;
        if (!parts(i, o, q)) return Rgb<S>(S(0));
        return combine(q, true, false, false);
    }
    /// The diffraction halo about the specular direction: F·(1 − ξ)·W·G2·Ŝ(f̂).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> diffraction_term(const Vec3<S>& i, const Vec3<S>& o) const {
        Parts<S> q;
        if (!parts(i, o, q)) return Rgb<S>(S(0));
        return combine(q, false, true, false);
    }
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> diffuse_term(const Vec3<S>& i, const Vec3<S>& o) const {
        Parts<S> q;
        if (!parts(i, o, q)) return Rgb<S>(S(0));
        return combine(q, false, false, true);
    }

    /// f(i, o), no cosine (docs/conventions.md); 0 when a direction is at or below the horizon
    /// (cos θ ≤ kMinCos).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        Parts<S> q;
        if (!parts(i, o, q)) return Rgb<S>(S(0));
        return combine(q, true, true, true);
    }

    /// Analytic jets along the slice (Method::analytic): ln P22 by its closed-form u-derivatives,
    /// Λ by the table's closed-form derivatives (chain()), the spectrum (1 + x)^m and the factors
    /// −expm1(−k·y), q/(1 + q) by chain() with their hand-derived derivatives, f̂² = 4cos²θd·u/(1 + u)
    /// and cos θi, cos θo from the slice geometry. cos θd — and with it F, L(cos θd), A — is constant
    /// on the difference slice; on the incident slice F is a 1-D jet of its formula (as in
    /// MicrofacetReflection) and the polynomial L is evaluated on the jet.
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        const J& ci = j.p.i.z;
        const J& co = j.p.o.z;
        if (!(value_of(ci) > kMinCos && value_of(co) > kMinCos)) return Rgb<J>(J(0));
        const J d = dist_.slice_d_jet(j);  // D = exp(ln P22(u))/cos⁴θh
        const J lam_i = dist_.lambda_table().lambda_jet(dist_.projected_roughness2(j.p.i));
        const J lam_o = dist_.lambda_table().lambda_jet(dist_.projected_roughness2(j.p.o));
        const J g = g2(lam_i, lam_o);
        const J ct = d * g / (J(4) * ci * co);
        // cos θd is constant on the difference slice, but not on the incident slice nor on the
        // refracted configuration a coat passes to its base (Layered sets cos_d_constant = false).
        const bool diff_slice = j.cos_d_constant;
        const double cdv = value_of(dot(j.p.i, j.p.h));
        const J cd = diff_slice ? J(cdv) : dot(j.p.i, j.p.h);
        Rgb<J> fr;
        if (diff_slice) {
            const Rgb<double> f0 = params_.fresnel.eval(cdv);
            fr = Rgb<J>(J(f0.x), J(f0.y), J(f0.z));
        } else {
            fr = params_.fresnel.eval(cd);
        }
        const J fhat2 = J(4) * cd * cd * j.u / (J(1) + j.u);
        const J cc = ci * co;
        const double ccv = value_of(cc), fh2v = value_of(fhat2);
        Rgb<J> out;
        for (int c = 0; c < 3; ++c) {
            J term = ct;
            if (diffraction_on_) {
                const double k4 = 4 * kappa_[ch(c)];
                // 1 − A = −expm1(−k·y), y = cos θd·L(cos θd): derivatives ke^{−ky}, −k²e^{−ky}
                const J y = cd * l_of_mu(cd, c);
                const double yv = value_of(y), ey = std::exp(-k4 * yv);
                const J loss = chain(y, -std::expm1(-k4 * yv), k4 * ey, -k4 * k4 * ey);
                // W = −expm1(−k′·x), k′ = kρ0, x = cos θi cos θo
                const double kw = k4 * mean_facet_cos_, ex = std::exp(-kw * ccv);
                const J w = chain(cc, -std::expm1(-kw * ccv), kw * ex, -kw * kw * ex);
                // ξ = q/(1 + q), q = Q·cos²θd: constant on the difference slice; d/d(cos²θd):
                // ξ′ = Q/(1 + q)², ξ″ = −2Q²/(1 + q)³
                const double qq = share_q_[ch(c)], q0 = qq * cdv * cdv;
                const J xi = diff_slice ? J(q0 / (1 + q0))
                                        : chain(cd * cd, q0 / (1 + q0), qq / ((1 + q0) * (1 + q0)),
                                                -2 * qq * qq / ((1 + q0) * (1 + q0) * (1 + q0)));
                // Ŝ = K(1 + b′²f̂²)^m: Ŝ′ = m b′²Ŝ/(1 + b′²f̂²), Ŝ″ = m(m − 1)b′⁴Ŝ/(1 + b′²f̂²)²
                const double bq = bprime2_[ch(c)], den = 1 + bq * fh2v, m = spec_exp_;
                const double s0 = spec_norm0_ * bq * std::exp(m * std::log1p(bq * fh2v));
                const J sp = chain(fhat2, s0, m * bq * s0 / den, m * (m - 1) * bq * bq * s0 / (den * den));
                const J one_minus_xi = J(1) - xi;
                term = (J(1) - one_minus_xi * loss) * ct + one_minus_xi * w * g * sp;
            }
            out[c] = fr[c] * term + diffuse_lobe(ci, co, c);
        }
        return out;
    }

    /// f and df/dε at the frame's configuration (SliceDerivativeBsdf): eval_jet's factors at
    /// first order in double, sharing eval's intermediate values (D's x^p for its derivative
    /// (ln P22)′ = −(p/β²)x^{p−1}·u′, e^{−kw·cc} = 1 − W for W′, Ŝ for Ŝ′), with the tangents of
    /// reflection_slice_tangents (core/slice.hpp). On the difference slice cos θd, and with it F, A and ξ, is
    /// constant; on the incident slice cos θd′ = i·h′ and F, L(cos θd) and the plastic diffuse
    /// term's Fresnel transmittances are 1-D jets of their formulas. f̂² = |i_xy + o_xy|² (as eval),
    /// (f̂²)′ = 2(s_x s_x′ + s_y s_y′), s = i + o.
    LOCALSIGMA_HOST_DEVICE SliceValue1 eval_d1(const SliceFrame& fr, Slice slice) const {
        SliceValue1 r;
        const Vec3<double>&i = fr.i, &o = fr.o, &h = fr.h;
        const double ci = i.z, co = o.z;
        if (!(ci > kMinCos && co > kMinCos)) return r;
        const bool diff_slice = slice == Slice::difference;
        const SliceTangents tg = reflection_slice_tangents(fr, slice);
        const Vec3<double>&di = tg.di, &dO = tg.d_o;
        const double cd = tg.cos_d, dcd = tg.d_cos_d;
        // D = N/(β² cos⁴θh)·exp(−x^p), x = t²/β² + floor: (ln D)′ = −p·x^{p−1}·u′/β² + 4t
        const double b2 = double(dist_.beta * dist_.beta), pp = double(dist_.p);
        const double t = fr.t, c2 = h.z * h.z;
        const double x = (h.x * h.x + h.y * h.y) / (c2 * b2) + detail::kEpdSlopeFloor;
        const double xp = std::pow(x, pp);
        const double d = h.z > 1e-60 ? std::exp(-xp) * (dist_.normalisation() / b2) / (c2 * c2) : 0.0;
        const double dln = -pp * (xp / x) / b2 * (2 * t * (1 + t * t)) + 4 * t;
        double li, dli, lo, dlo, g, dlng;
        dist_.lambda_d1(i, di, li, dli);
        dist_.lambda_d1(o, dO, lo, dlo);
        smith_g2_d1(params_.masking, li, dli, lo, dlo, g, dlng);
        const double ct = d * g / (4 * ci * co);
        const double dct = ct * (dln + dlng - di.z / ci - dO.z / co), dg = g * dlng;
        // Fresnel: constant on the difference slice, a 1-D jet on the incident slice
        Rgb<double> fv, fd(0.0);
        if (diff_slice) {
            fv = params_.fresnel.eval(cd);
        } else {
            const Rgb<Dual1> fj = params_.fresnel.eval(Dual1(cd, dcd));
            fv = Rgb<double>(fj.x.v, fj.y.v, fj.z.v);
            fd = Rgb<double>(fj.x.d, fj.y.d, fj.z.d);
        }
        const Vec3<double> sum = i + o, ds = di + dO;
        const double fhat2 = sum.x * sum.x + sum.y * sum.y, dfhat2 = 2 * (sum.x * ds.x + sum.y * ds.y);
        const double cc = ci * co, dcc = di.z * co + ci * dO.z;
        // the plastic diffuse term's (1 − F(cos θi))(1 − F(cos θo)), shared by the channels
        Dual1 trans(1.0);
        if (plastic_) {
            const Dual1 eta(double(params_.fresnel.eta.x));
            trans = (Dual1(1.0) - Fresnel<T>::fresnel_dielectric(Dual1(ci, di.z), eta)) *
                    (Dual1(1.0) - Fresnel<T>::fresnel_dielectric(Dual1(co, dO.z), eta));
        }
        for (int c = 0; c < 3; ++c) {
            double term = ct, dterm = dct;
            if (diffraction_on_) {
                const double k4 = 4 * kappa_[ch(c)];
                // 1 − A = −expm1(−k4·y), y = cos θd·L(cos θd)
                double y, dy = 0;
                if (diff_slice) {
                    y = cd * l_of_mu(cd, c);
                } else {
                    const Dual1 yj = Dual1(cd, dcd) * l_of_mu(Dual1(cd, dcd), c);
                    y = yj.v;
                    dy = yj.d;
                }
                const double em = std::expm1(-k4 * y), loss = -em, dloss = k4 * (1 + em) * dy;
                // W = −expm1(−kw·cc): W′ = kw·(1 − W)·cc′
                const double kw = k4 * mean_facet_cos_, ew = std::expm1(-kw * cc);
                const double w = -ew, dw = kw * (1 + ew) * dcc;
                // ξ = q/(1 + q), q = Q·cos²θd: ξ′ = Q/(1 + q)²·2cos θd·cos θd′
                const double qq = share_q_[ch(c)], q0 = qq * cd * cd;
                const double xi = q0 / (1 + q0), dxi = qq / ((1 + q0) * (1 + q0)) * 2 * cd * dcd;
                // Ŝ = K(1 + b′²f̂²)^m: Ŝ′ = m·b′²·Ŝ/(1 + b′²f̂²)·(f̂²)′
                const double bq = bprime2_[ch(c)], den = 1 + bq * fhat2, m = spec_exp_;
                const double sp = spec_norm0_ * bq * std::exp(m * std::log1p(bq * fhat2));
                const double dsp = m * bq * sp / den * dfhat2;
                const double omx = 1 - xi, domx = -dxi;
                term = (1 - omx * loss) * ct + omx * w * g * sp;
                dterm = -(domx * loss + omx * dloss) * ct + (1 - omx * loss) * dct + (domx * w + omx * dw) * g * sp +
                        omx * w * (dg * sp + g * dsp);
            }
            // diffuse_lobe: ρ_d/π, or ρ·(1 − F(cos θi))(1 − F(cos θo)) (cos θi, cos θo move on both slices)
            const double scale = diffuse_scale_[ch(c)];
            const double dif = scale > 0 ? scale * trans.v : 0.0, ddif = scale > 0 ? scale * trans.d : 0.0;
            r.f[c] = fv[c] * term + dif;
            r.df[c] = fd[c] * term + fv[c] * dterm + ddif;
        }
        return r;
    }

    // ---- sampling ------------------------------------------------------------------------------
    /// Lobe probabilities for incident direction i (specular lobe, halo, diffuse), from the
    /// factors at the specular peak (cos θd = cos θo = cos θi); active lobes get at least 2 %.
    std::array<double, 3> lobe_probabilities(const Vec3<T>& i) const {
        const double ci = std::clamp(double(i.z), 0.0, 1.0);
        const Rgb<double> f = fresnel_rgb(ci);
        double ws = 0, wd = 0, wl = 0;
        for (int c = 0; c < 3; ++c) {
            const double halo = diffraction_on_ ? (1 - d_share(ci, c)) * specular_loss(ci, c) : 0.0;
            ws += f[c] * (1 - halo);
            wd += f[c] * halo;
            const double rho = double(params_.diffuse[c]);
            wl += plastic_ ? rho * (1 - f[c]) : rho;
        }
        const double tot = ws + wd + wl;
        if (!(tot > 0)) return {1.0, 0.0, 0.0};
        std::array<double, 3> w{ws / tot, wd / tot, wl / tot};
        const std::array<bool, 3> active{true, diffraction_on_, wl > 0};
        double sum = 0;
        for (std::size_t k = 0; k < 3; ++k) {
            w[k] = active[k] ? std::max(w[k], 0.02) : 0.0;
            sum += w[k];
        }
        for (auto& x : w) x /= sum;
        return w;
    }

    std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const {
        if (!(double(i.z) > kMinCos)) return std::nullopt;
        const auto w = lobe_probabilities(i);
        const double ul = std::clamp(double(u_lobe), 0.0, 1.0);
        Vec3<double> o;
        if (ul < w[0] || (w[1] == 0 && w[2] == 0)) {
            const Vec3<T> m = dist_.sample_normal(u1, u2);
            if (!(dot(i, m) > 0)) return std::nullopt;
            o = vec_cast<double>(reflect(i, m));
        } else if (ul < w[0] + w[1]) {
            // the channel from the remaining randomness of u_lobe; f̂ radially from the spectrum on
            // the disk |f̂| ≤ 1 + sin θi (which contains every reachable f̂), azimuth uniform
            const double sub = std::clamp((ul - w[0]) / w[1], 0.0, 1.0 - 1e-16);
            const int c = std::min(2, static_cast<int>(sub * 3));
            const double r = sample_fhat_radius(double(i.z), c, double(u1));
            const double phi = 2 * std::numbers::pi * double(u2);
            const double ox = r * std::cos(phi) - double(i.x), oy = r * std::sin(phi) - double(i.y);
            const double rr = ox * ox + oy * oy;
            if (!(rr < 1)) return std::nullopt;
            o = Vec3<double>(ox, oy, std::sqrt(1 - rr));
        } else {
            o = sample_cosine_hemisphere(double(u1), double(u2));
        }
        if (!(o.z > 0)) return std::nullopt;
        const Vec3<T> ot = vec_cast<T>(o);
        const T pd = pdf(i, ot);
        if (!(pd > 0) || !std::isfinite(double(pd))) return std::nullopt;
        return BsdfSample{o, vec_cast<double>(eval(i, ot)) * (o.z / double(pd)), double(pd)};
    }

    /// The exact density of sample() per unit solid angle (the halo proposal's density on the f̂
    /// plane is Ŝ/Z, Z its mass on the disk, and d²f̂ = cos θo dω).
    T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        if (!(double(i.z) > kMinCos && double(o.z) > kMinCos)) return T(0);
        const auto w = lobe_probabilities(i);
        const Vec3<T> h = normalize(i + o);
        double pd = 0;
        if (w[0] > 0) pd += w[0] * double(dist_.D(h) * h.z / (T(4) * dot(o, h)));
        if (w[1] > 0) {
            const double ci = double(i.z);
            const double fx = double(i.x + o.x), fy = double(i.y + o.y);
            const double fh2 = fx * fx + fy * fy;
            double q = 0;
            for (int c = 0; c < 3; ++c) q += spectrum(fh2, c) / fhat_disk_mass(ci, c) / 3.0;
            pd += w[1] * q * double(o.z);
        }
        if (w[2] > 0) pd += w[2] * double(o.z) / std::numbers::pi;
        return T(pd);
    }

    /// ∫ g(o)·Ŝ_c(f̂) d²f̂ over the propagating disk |f̂ − i_xy| < 1 (f̂ = i_xy + o_xy), with the
    /// spectrum of b′ = b/λ_c, for an incident direction in the xz plane with
    /// cos θi = mu and g(ox, oy, oz) given. Polar coordinates about f̂ = 0 (φ ∈ [0, π], doubled by
    /// symmetry); radially in the spectrum's CDF variable t = (1 + b′²r²)^{(1−c)/2}, where
    /// Ŝ r dr = dt/(2π) exactly — heavy tails (c → 1) are then as easy as narrow cores — with
    /// t = t_min + (1 − t_min)·v²(3 − 2v), which removes the √ endpoints of cos θo at the rim and of
    /// r at the centre. 6 φ-panels × 4 v-panels × 16² nodes.
    template <class G>
    double disk_integral(double mu, int c, G&& g) const {
        const auto& gl = detail::gauss_legendre<16>();
        const double si = std::sqrt(std::max(0.0, 1 - mu * mu));
        const double bp2 = bprime2_[ch(c)], cc = double(params_.corr_c);
        constexpr int kPhiPanels = 6, kVPanels = 4;
        double sum = 0;
        for (int pp = 0; pp < kPhiPanels; ++pp)
            for (std::size_t a = 0; a < 16; ++a) {
                const double hw = 0.5 * std::numbers::pi / kPhiPanels;
                const double phi = (2 * pp + 1) * hw + hw * gl.x[a];
                const double wphi = 2 * hw * gl.w[a];  // ×2 for φ ∈ [π, 2π]
                const double cphi = std::cos(phi), sphi = std::sin(phi);
                const double d = si * cphi;
                const double rmax = d + std::sqrt(d * d + mu * mu);
                const double tmin = std::exp(0.5 * (1 - cc) * std::log1p(bp2 * rmax * rmax));
                for (int vp = 0; vp < kVPanels; ++vp)
                    for (std::size_t b = 0; b < 16; ++b) {
                        const double hv = 0.5 / kVPanels;
                        const double v = (2 * vp + 1) * hv + hv * gl.x[b];
                        const double t = tmin + (1 - tmin) * v * v * (3 - 2 * v);
                        const double dtdv = (1 - tmin) * 6 * v * (1 - v);
                        const double r2 = std::max(0.0, std::expm1(2 / (1 - cc) * std::log(t)) / bp2);
                        const double r = std::sqrt(r2);
                        const double ox = r * cphi - si, oy = r * sphi;
                        const double oz2 = 1 - ox * ox - oy * oy;
                        if (!(oz2 > 0)) continue;
                        sum += wphi * hv * gl.w[b] * dtdv / (2 * std::numbers::pi) * g(ox, oy, std::sqrt(oz2));
                    }
            }
        return sum;
    }

private:
    template <class S>
    struct Parts {
        S ci, co, cd, ct, g, fhat2;
        Rgb<S> fr;
    };

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE bool parts(const Vec3<S>& i, const Vec3<S>& o, Parts<S>& q) const {
        q.ci = i.z;
        q.co = o.z;
        if (!(value_of(q.ci) > kMinCos && value_of(q.co) > kMinCos)) return false;
        const Vec3<S> sum = i + o;
        const Vec3<S> h = normalize(sum);
        q.cd = (dot(i, h) + dot(o, h)) * S(0.5);  // symmetric under i ↔ o to the last bit
        q.g = g2(dist_.lambda(i), dist_.lambda(o));
        q.ct = dist_.D(h) * q.g / (S(4) * q.ci * q.co);
        q.fhat2 = sum.x * sum.x + sum.y * sum.y;
        q.fr = params_.fresnel.eval(q.cd);
        return true;
    }

    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> combine(const Parts<S>& q, bool spec, bool halo, bool lamb) const {
        Rgb<S> out;
        for (int c = 0; c < 3; ++c) {
            S v = S(0);
            if (diffraction_on_ && (spec || halo)) {
                const S one_minus_xi = S(1) - d_share(q.cd, c);
                if (spec) v = v + (S(1) - one_minus_xi * specular_loss(q.cd, c)) * q.ct;
                if (halo) v = v + one_minus_xi * halo_weight(q.ci, q.co, c) * q.g * spectrum(q.fhat2, c);
            } else if (spec) {
                v = q.ct;
            }
            v = q.fr[c] * v;
            if (lamb) v = v + diffuse_lobe(q.ci, q.co, c);
            out[c] = v;
        }
        return out;
    }

    Rgb<double> fresnel_rgb(double cos_theta) const {
        const Rgb<T> f = params_.fresnel.eval(T(cos_theta));
        return {double(f.x), double(f.y), double(f.z)};
    }

    /// Mass of the spectrum on the f̂ disk of radius 1 + sin θi: Z = 1 − (1 + b′²F²)^{(1−c)/2}.
    double fhat_disk_mass(double ci, int c) const {
        const double sin_i = std::sqrt(std::max(0.0, 1 - ci * ci));
        const double fmax = 1 + sin_i;
        return -std::expm1(0.5 * (1 - double(params_.corr_c)) * std::log1p(bprime2_[ch(c)] * fmax * fmax));
    }
    /// Radial inverse CDF of the spectrum on that disk (derived in docs/ctd.md §9):
    /// |f̂| = (1/b′)·√((1 − ξZ)^{2/(1−c)} − 1).
    double sample_fhat_radius(double ci, int c, double xi) const {
        const double z = fhat_disk_mass(ci, c);
        const double cc = double(params_.corr_c);
        const double t = std::expm1(2 / (1 - cc) * std::log1p(-std::clamp(xi, 0.0, 1.0) * z));
        return std::sqrt(std::max(0.0, t) / bprime2_[ch(c)]);
    }

    /// L_c(μ) = ∫ cos θo·Ŝ_c d²f̂ over the propagating disk (disk_integral) at kChebN Chebyshev
    /// nodes in √μ, then Chebyshev coefficients by the discrete cosine transform.
    void build_l_tables() {
        constexpr std::size_t n = kChebN;
        for (int c = 0; c < 3; ++c) {
            std::array<double, n> vals{};
            for (std::size_t k = 0; k < n; ++k) {
                const double sq = 0.5 * (1 + detail::chebyshev_node(k, n));
                const double mu = sq * sq;
                vals[k] = disk_integral(mu, c, [](double, double, double oz) { return oz; });
            }
            l_cheb_[static_cast<std::size_t>(c)] = detail::chebyshev_fit(vals);
        }
    }

    static CtdParams<T> simple_params(T beta, T p, Fresnel<T> f) {
        return CtdParams<T>{.beta = beta, .p = p, .fresnel = f};
    }
    static void check(bool ok, const char* what) {
        if (!ok) throw std::invalid_argument(std::string("localsigma::Ctd: ") + what);
    }
    static const CtdParams<T>& validated(const CtdParams<T>& p) {
        auto in = [](T x, double lo, double hi) {
            return std::isfinite(double(x)) && double(x) >= lo && double(x) <= hi;
        };
        check(in(p.beta, 1e-3, 2), "beta must be in [1e-3, 2]");
        check(in(p.p, 0.2, 5), "p must be in [0.2, 5]");
        check(in(p.sigma_s, 0, 0.05), "sigma_s must be in [0, 0.05] um");
        check(in(p.corr_b, 0.1, 1000), "corr_b must be in [0.1, 1000] um");
        check(in(p.corr_c, 1.01, 101), "corr_c must be in [1.01, 101]");
        for (int c = 0; c < 3; ++c) {
            check(in(p.wavelength[c], 0.3, 1.0), "wavelengths must be in [0.3, 1] um");
            check(in(p.diffuse[c], 0, 1), "diffuse albedo must be in [0, 1]");
        }
        if (p.fresnel.kind == Fresnel<T>::Kind::dielectric)
            check(in(p.fresnel.eta.x, 1.0001, 4), "a dielectric CTD needs eta in [1.0001, 4]");
        return p;
    }

    static constexpr std::size_t kChebN = 32;
    CtdParams<T> params_;
    EpdDistribution<T> dist_;
    /// Channel c as an index of the per-channel arrays below.
    LOCALSIGMA_HOST_DEVICE static constexpr std::size_t ch(int c) { return static_cast<std::size_t>(c); }
    std::array<double, 3> bprime2_{}, kappa_{}, share_q_{}, diffuse_scale_{};
    std::array<std::array<double, kChebN>, 3> l_cheb_{};
    double spec_exp_ = -1.5, spec_norm0_ = 0, fdr_ext_ = 0, mean_facet_cos_ = 1;
    bool diffraction_on_ = false, plastic_ = false;
};

// ---------------------------------------------------------------------------------------------
// Presets (docs/ctd.md §8): synthetic parameters inside the documented ranges — the paper's
// MERL fits are not available (notes §1.8). Conductor IORs are the 630/532/465 nm values of the
// presets in io/material_json.hpp (Rakić 1995 Al, Johnson & Christy 1972 Au).
// ---------------------------------------------------------------------------------------------
namespace ctd_presets {

/// Polished aluminium with haze: a sharp, heavy-tailed EPD core (β = 0.02, p = 0.5) plus a narrow
/// diffraction halo (σs = 8 nm, b = 6 µm ⇒ b/λ ≈ 10–13, c = 2.2). Shiny with haze.
template <class T = double>
CtdParams<T> polished_aluminium() {
    return CtdParams<T>{
        .beta = T(0.02),
        .p = T(0.5),
        .fresnel = Fresnel<T>::conductor({T(1.430), T(0.939), T(0.686)}, {T(7.508), T(6.420), T(5.635)}),
        .sigma_s = T(0.008),
        .corr_b = T(6),
        .corr_c = T(2.2)};
}

/// Glossy red plastic: dielectric η = 1.5, β = 0.08, p = 0.8 (slightly heavier tails than
/// Beckmann), weak broad diffraction (σs = 4 nm, b = 1.5 µm, c = 3), diffuse ρ_d = (0.6, 0.08, 0.05).
template <class T = double>
CtdParams<T> glossy_plastic() {
    return CtdParams<T>{.beta = T(0.08),
                        .p = T(0.8),
                        .fresnel = Fresnel<T>::dielectric(T(1.5)),
                        .sigma_s = T(0.004),
                        .corr_b = T(1.5),
                        .corr_c = T(3),
                        .diffuse = Rgb<T>(T(0.6), T(0.08), T(0.05))};
}

/// Satin gold: β = 0.15, p = 1.5 (flat-topped, short-tailed lobe), moderate diffraction
/// (σs = 15 nm, b = 2 µm, c = 1.8).
template <class T = double>
CtdParams<T> satin_gold() {
    return CtdParams<T>{
        .beta = T(0.15),
        .p = T(1.5),
        .fresnel = Fresnel<T>::conductor({T(0.188), T(0.544), T(1.332)}, {T(3.403), T(2.231), T(1.869)}),
        .sigma_s = T(0.015),
        .corr_b = T(2),
        .corr_c = T(1.8)};
}

/// Rough ceramic: dielectric η = 1.5, β = 0.45, p = 1.2, no diffraction, diffuse ρ_d = 0.7.
template <class T = double>
CtdParams<T> rough_ceramic() {
    return CtdParams<T>{.beta = T(0.45),
                        .p = T(1.2),
                        .fresnel = Fresnel<T>::dielectric(T(1.5)),
                        .diffuse = Rgb<T>(T(0.7), T(0.68), T(0.62))};
}

}  // namespace ctd_presets

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma — "lobe" roughness: the roughness parameter of the lobe responsible for f(i, o).
//
// The step-size baseline of renderers that take the Metropolis step from the BSDF's nominal
// roughness (Kaplanyan, Hanika, Dachsbacher 2014, "The natural-constraint representation of the
// path space", §5: the half-vector step of a vertex is sized from the roughness of its BSDF; in
// Mitsuba 0.6 BSDF::getRoughness(its, component) of the sampled component, 1000 for a diffuse
// one). Here the choice is a deterministic function of (model, i, o), so that a Metropolis step
// built on it stays a function of the state: among the model's components c (below), the one with
// the largest contribution f_c(i, o) to f(i, o) (reduced to a scalar by opt.channel_weights) wins,
// and its nominal roughness is returned:
//
//   Lambert (and a CTD's diffuse term)            opt.diffuse (1000: "diffuse", as Mitsuba does)
//   Beckmann, GGX (reflection or NDF lobe)         (αx + αy)/2
//   RoughDielectric: reflection or transmission    (αx + αy)/2; its energy-compensation lobe
//                                                  opt.diffuse
//   Mixture                                        each weighted lobe is a component
//   CTD specular (D-shaped) lobe                   β·√(Γ(2/p)/Γ(1/p)): the Beckmann α with the EPD's
//                                                  second slope moment E[tan²θm] = β²Γ(2/p)/Γ(1/p)
//                                                  (Holzschuch & Pacanowski 2017, Eq. 34; = β at p = 1)
//   CTD diffraction halo                           1/(b′√(2(c + 1))), b′ = b/λ per channel, mean
//                                                  weighted by opt.channel_weights: the Beckmann α
//                                                  with the log-curvature of the K-correlation
//                                                  spectrum (1 + b′²f̂²)^(−(c+1)/2) at its peak in
//                                                  t = tan θh (f̂ ≈ 2t; HP17 Eq. 16)
//   Layered: coat reflection                       the coat's α
//   Layered: a component of the base               its roughness at the refracted pair (i′, o′),
//                                                  seen from outside by the refracted-lobe
//                                                  prediction σ_ext = η·α_b·(cos θi′ + cos θo′)/
//                                                  (cos θi + cos θo) (docs/layered.md §2); diffuse
//                                                  stays opt.diffuse. Coats nest (the factors
//                                                  multiply).
//   MERL table                                     opt.table_sigma, or when that is NaN the
//                                                  table's global_sigma(table, opt.table_fit)
//                                                  (≈ 8000 lookups per call: cache it)
//
// Components of a base are weighed by what they contribute outside: f_base,c(i′, o′) times the
// layer's per-channel transmission (f − f_coat)/f_base at (i, o). Ties go to the first
// component in the order above (coat before base, mixture lobes in order). When no component
// contributes (a direction below the horizon, NaN input, f = 0), the first component's roughness
// is returned. Directions are used as given (as eval uses them).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <limits>
#include <variant>

#include "../bsdf/any.hpp"
#include "../bsdf/epd.hpp"
#include "global.hpp"

namespace localsigma {

struct LobeRoughnessOptions {
    double diffuse = 1000;  ///< the roughness reported for a diffuse component
    /// Roughness of a MERL table; NaN: compute global_sigma(table, table_fit) on every call.
    double table_sigma = std::numeric_limits<double>::quiet_NaN();
    GlobalFitOptions table_fit{};
    Rgb<double> channel_weights{kLuminanceR, kLuminanceG, kLuminanceB};
};

namespace detail {

/// The running choice: the first candidate, and the best one so far.
struct LobeChoice {
    bool have_first = false;
    double first = 0;
    double best_contribution = 0;  ///< strictly positive once a best exists
    double best = 0;
    bool have_best = false;

    void offer(double contribution, double roughness) {
        if (!have_first) {
            have_first = true;
            first = roughness;
        }
        if (std::isfinite(contribution) && contribution > best_contribution) {
            best_contribution = contribution;
            best = roughness;
            have_best = true;
        }
    }
    double result() const { return have_best ? best : first; }
};

/// How a component's own roughness and contribution map to the outside of enclosing coats:
/// contribution scale per channel, roughness factor (diffuse excluded).
struct LobeFrame {
    Rgb<double> scale{1.0, 1.0, 1.0};
    double roughness_factor = 1;
};

inline double lobe_reduce(const Rgb<double>& f, const LobeFrame& fr, const LobeRoughnessOptions& opt) {
    const auto& w = opt.channel_weights;
    return f.x * fr.scale.x * w.x + f.y * fr.scale.y * w.y + f.z * fr.scale.z * w.z;
}

template <class T>
Rgb<double> to_double_rgb(const Rgb<T>& f) {
    return {double(f.x), double(f.y), double(f.z)};
}

template <class T>
void lobe_candidates(const Lambert<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    ch.offer(lobe_reduce(to_double_rgb(m.eval(i, o)), fr, opt), opt.diffuse);
}
template <class T, template <class> class D>
void lobe_candidates(const MicrofacetReflection<T, D>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const double a = 0.5 * double(m.distribution.alpha_x + m.distribution.alpha_y);
    ch.offer(lobe_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.roughness_factor * a);
}
template <class T, template <class> class D>
void lobe_candidates(const NdfLobe<T, D>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const double a = 0.5 * double(m.distribution.alpha_x + m.distribution.alpha_y);
    ch.offer(lobe_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.roughness_factor * a);
}

/// β·√(Γ(2/p)/Γ(1/p)): E[tan²θm] of the EPD is β²Γ(2/p)/Γ(1/p) (tan²θm = β²w^{1/p},
/// w ~ Gamma(1/p, 1), docs/ctd.md §2, so E[w^{1/p}] = Γ(2/p)/Γ(1/p)).
inline double epd_moment_alpha(double beta, double p) {
    return beta * std::exp(0.5 * (std::lgamma(2 / p) - std::lgamma(1 / p)));
}

template <class T>
void lobe_candidates(const EpdNdfLobe<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const double a = epd_moment_alpha(double(m.distribution.beta), double(m.distribution.p));
    ch.offer(lobe_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.roughness_factor * a);
}

/// The Beckmann α of a CTD's diffraction halo at its peak: ln Ŝ ≈ const − ((c + 1)/2)·b′²·f̂²
/// near f̂ = 0, f̂ ≈ 2t, is the Gaussian exp(−t²/σ²) with 1/σ² = 2(c + 1)·b′², b′ = b/λ per
/// channel; the mean over the channels weighted by `w`.
template <class T>
double ctd_halo_alpha(const CtdParams<T>& p, const Rgb<double>& w) {
    double s = 0, ws = 0;
    for (int c = 0; c < 3; ++c) {
        const double bp = double(p.corr_b) / double(p.wavelength[c]);
        s += w[c] / (bp * std::sqrt(2 * (double(p.corr_c) + 1)));
        ws += w[c];
    }
    return s / ws;
}

template <class T>
void lobe_candidates(const Ctd<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const auto& p = m.params();
    ch.offer(lobe_reduce(to_double_rgb(m.specular_term(i, o)), fr, opt),
             fr.roughness_factor * epd_moment_alpha(double(p.beta), double(p.p)));
    if (p.sigma_s > 0)
        ch.offer(lobe_reduce(to_double_rgb(m.diffraction_term(i, o)), fr, opt),
                 fr.roughness_factor * ctd_halo_alpha(p, opt.channel_weights));
    ch.offer(lobe_reduce(to_double_rgb(m.diffuse_term(i, o)), fr, opt), opt.diffuse);
}

template <class T>
void lobe_candidates(const Mixture<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    for (const auto& c : m.components()) {
        LobeFrame f = fr;
        f.scale = f.scale * double(c.weight);
        std::visit([&](const auto& l) { lobe_candidates(l, i, o, f, opt, ch); }, c.lobe);
    }
}

template <class T>
void lobe_candidates(const MerlBsdf<T>& m, const Vec3<double>& i, const Vec3<double>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const double s = std::isnan(opt.table_sigma) ? global_sigma(m, opt.table_fit).sigma : opt.table_sigma;
    ch.offer(lobe_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.roughness_factor * s);
}

template <class T>
void lobe_candidates(const AnyBsdf<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch);

/// Walter's lobe (reflection or transmission, whichever (i, o) is), of the interface's roughness,
/// and the energy-compensation lobe (diffuse: smooth in both directions).
template <class T>
void lobe_candidates(const RoughDielectric<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const Rgb<double> comp = to_double_rgb(m.eval_compensation(i, o));
    ch.offer(lobe_reduce(to_double_rgb(m.eval(i, o)) - comp, fr, opt),
             fr.roughness_factor * 0.5 * double(m.alpha_x() + m.alpha_y()));
    ch.offer(lobe_reduce(comp, fr, opt), opt.diffuse);
}

/// A coat's base seen from outside at (i, o): the refracted pair (i′, o′), the layer's
/// transmission per channel, (f − f_coat)/f_base (Layered::eval: exact, and it needs no access to
/// the layer's absorption), and the refracted-lobe roughness factor
/// η(cos θi′ + cos θo′)/(cos θi + cos θo) (docs/layered.md §2: tan θh′ = tan θh·(cos θi + cos θo)/
/// (η(cos θi′ + cos θo′))); η where that is not finite and positive.
template <class T>
struct SeenThroughCoat {
    Vec3<T> ip, op;
    Rgb<double> transmission{0.0, 0.0, 0.0};
    double roughness_factor = 1;
};
template <class T, class Base>
SeenThroughCoat<T> seen_through_coat(const Layered<T, Base>& m, const Vec3<T>& i, const Vec3<T>& o,
                                     const Rgb<T>& coat) {
    SeenThroughCoat<T> v;
    v.ip = m.refract_in(i);
    v.op = m.refract_in(o);
    const Rgb<double> total = to_double_rgb(m.eval(i, o)), base = to_double_rgb(m.base().eval(v.ip, v.op));
    const Rgb<double> through_coat = total - to_double_rgb(coat);
    for (int c = 0; c < 3; ++c) {
        const double t = base[c] > 0 ? through_coat[c] / base[c] : 0.0;
        v.transmission[c] = std::isfinite(t) && t > 0 ? t : 0.0;
    }
    const double k = double(m.eta()) * double(v.ip.z + v.op.z) / double(i.z + o.z);
    v.roughness_factor = std::isfinite(k) && k > 0 ? k : double(m.eta());
    return v;
}

template <class T, class Base>
void lobe_candidates(const Layered<T, Base>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const Rgb<T> coat = std::visit([&](const auto& c) { return c.eval(i, o); }, m.coat());
    const double coat_alpha = std::visit(
        [](const auto& c) { return 0.5 * double(c.distribution.alpha_x + c.distribution.alpha_y); }, m.coat());
    ch.offer(lobe_reduce(to_double_rgb(coat), fr, opt), fr.roughness_factor * coat_alpha);
    const SeenThroughCoat<T> v = seen_through_coat(m, i, o, coat);
    LobeFrame f = fr;
    for (int c = 0; c < 3; ++c) f.scale[c] = fr.scale[c] * v.transmission[c];
    f.roughness_factor = fr.roughness_factor * v.roughness_factor;
    lobe_candidates(m.base(), v.ip, v.op, f, opt, ch);
}

/// The principled model's components: the Burley diffuse, retro-reflection and sheen together
/// (diffuse), the specular lobe (its mean α), the clearcoat (GTR1's α) and the transmission (the
/// specular lobe's α).
template <class T>
void lobe_candidates(const Principled<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    const auto& d = m.specular_lobe().distribution;
    const double a = 0.5 * double(d.alpha_x + d.alpha_y);
    ch.offer(lobe_reduce(to_double_rgb(m.specular_term(i, o)), fr, opt), fr.roughness_factor * a);
    ch.offer(lobe_reduce(to_double_rgb(m.clearcoat_term(i, o)), fr, opt),
             fr.roughness_factor * double(m.clearcoat_alpha()));
    ch.offer(lobe_reduce(to_double_rgb(m.transmission_term(i, o)), fr, opt), fr.roughness_factor * a);
    ch.offer(lobe_reduce(to_double_rgb(m.diffuse_term(i, o)), fr, opt), opt.diffuse);
}

/// A blend's two models, each with its share of the sum.
template <class T, class M>
void lobe_candidates(const Blend<T, M>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    LobeFrame f = fr;
    f.scale = fr.scale * (1 - double(m.weight()));
    lobe_candidates(m.first(), i, o, f, opt, ch);
    f.scale = fr.scale * double(m.weight());
    lobe_candidates(m.second(), i, o, f, opt, ch);
}

template <class T>
void lobe_candidates(const AnyBsdf<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobeFrame& fr,
                     const LobeRoughnessOptions& opt, LobeChoice& ch) {
    std::visit([&](const auto& x) { lobe_candidates(x, i, o, fr, opt, ch); }, m.variant());
}

}  // namespace detail

/// The roughness of the lobe responsible for f(i, o) (header comment). Overloads for every model
/// of AnyBsdf (Lambert, Beckmann, Ggx, BeckmannNdf, GgxNdf, Mixture, Layered, MerlBsdf, Ctd,
/// RoughDielectric, Blend, Principled), EpdNdfLobe and AnyBsdf itself.
template <class M>
double lobe_roughness(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                      const LobeRoughnessOptions& opt = {}) {
    detail::LobeChoice ch;
    detail::lobe_candidates(model, i, o, detail::LobeFrame{}, opt, ch);
    return ch.result();
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

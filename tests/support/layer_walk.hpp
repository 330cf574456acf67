// localsigma tests — an independent oracle for layered coats: a stochastic random walk through
// the layer stack, the algorithm that Pharr, Jakob & Humphreys, "Physically Based Rendering",
// 4th ed., §14.3 ("Layered BxDFs") describes for pbrt-v4's LayeredBxDF, written here from that
// description (with a purely absorbing, non-scattering layer).
//
// Stack: coats (outermost first), each a dielectric interface of relative index η over a layer
// of thickness d and absorption σa (per channel), over a base BSDF that is sampled with its own
// sample(). Each interface is a rough dielectric (Walter et al. 2007, EGSR, §5: reflection and
// refraction at a microfacet normal m, exact unpolarised Fresnel at i·m; m drawn from the
// visible normals of the side the light arrives from, Heitz & d'Eon 2014; weight G2/G1 with
// Smith height-correlated G2 = 1/(1 + Λ(i) + Λ(o)), Heitz 2014 Eq. 99), from either side (from
// below the relative index is 1/η and total internal reflection is a reflection). Through the
// layer, Beer–Lambert exp(−σa·d/|cos θ|). The walk alternates interface and base hits until it
// leaves through the top interface; Russian roulette on the largest channel after 4 round trips.
//
// It transports flux: a path's exit weight is its contribution to the directional albedo, so the
// albedo is the mean weight and the BSDF averaged over a cone C around o is
// Σ_{exits in C} weight / (N·∫_C cos θ dω).
//
// LayerWalk::model_interface replaces the microfacet transmission by the interface that
// bsdf/layered.hpp assumes, to separate the error of that assumption from the error of the
// inter-reflection sum: from outside, the rough microfacet reflection (a path it does not reflect
// — Fresnel transmission or the single-scattering loss — is refracted through the macro normal);
// from inside, light beyond the critical angle is reflected, other light leaves if the same
// event played from its outside direction is not a reflection, else it is mirrored back down.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <random>
#include <variant>
#include <vector>

#include <localsigma/localsigma.hpp>

#include "test_support.hpp"

namespace lstest {

struct WalkCoat {
    double eta = 1.5;
    double alpha = 0.1;
    bool ggx = false;
    localsigma::Rgb<double> sigma_a{0.0};
    double thickness = 0;
};

struct WalkExit {
    V3 o;
    localsigma::Rgb<double> weight;
};

class LayerWalk {
public:
    using Base = std::function<std::optional<localsigma::BsdfSample>(const V3&, double, double, double)>;

    std::vector<WalkCoat> coats;  ///< outermost first
    Base base;
    bool model_interface = false;
    int max_round_trips = 10000;

    /// One path for light arriving from direction i (z > 0): where it leaves and with what weight,
    /// or nothing (absorbed, lost by the microfacet model's single scattering, or terminated).
    template <class Rng>
    std::optional<WalkExit> sample(const V3& i, Rng& rng) const {
        return walk(0, i, rng);
    }

    /// Unpolarised Fresnel reflectance of a smooth dielectric interface, cosine c > 0 on the
    /// incident side, e = index of the far side over the incident side (Born & Wolf §1.5.2).
    static double fresnel(double c, double e) {
        const double s2 = (1 - c * c) / (e * e);
        if (s2 >= 1) return 1.0;
        const double ct = std::sqrt(1 - s2);
        const double rs = (c - e * ct) / (c + e * ct), rp = (e * c - ct) / (e * c + ct);
        return 0.5 * (rs * rs + rp * rp);
    }

private:
    struct Scatter {
        V3 o;
        double weight;
    };

    template <class Rng>
    static double uniform(Rng& rng) {
        return std::uniform_real_distribution<double>(0, 1)(rng);
    }

    static V3 visible_normal(const WalkCoat& c, const V3& w, double u1, double u2) {
        if (c.ggx) return localsigma::GgxDistribution<double>{c.alpha, c.alpha}.sample_visible(w, u1, u2);
        return localsigma::BeckmannDistribution<double>{c.alpha, c.alpha}.sample_visible(w, u1, u2);
    }
    static double lambda(const WalkCoat& c, const V3& w) {
        if (c.ggx) return localsigma::GgxDistribution<double>{c.alpha, c.alpha}.lambda(w);
        return localsigma::BeckmannDistribution<double>{c.alpha, c.alpha}.lambda(w);
    }

    /// Scattering at the interface of coat c for light arriving from w (pointing away from the
    /// interface; w.z > 0: from above, w.z < 0: from inside the layer). o.z has the sign of the
    /// side the light leaves to; nothing when the sampled direction is on the wrong side of the
    /// macro surface (the energy the single-scattering microfacet model loses).
    template <class Rng>
    std::optional<Scatter> interface(const WalkCoat& c, const V3& w, Rng& rng) const {
        const bool above = w.z > 0;
        const V3 wl(w.x, w.y, std::abs(w.z));  // the frame of the arrival side
        const double e = above ? c.eta : 1.0 / c.eta;
        const double u1 = uniform(rng), u2 = uniform(rng), u3 = uniform(rng);
        std::optional<Scatter> r;
        if (model_interface) {
            // outside direction of the event: w itself from above; from inside, w refracted out
            V3 out = wl;
            bool tir = false;
            if (!above) {
                const double s2 = c.eta * c.eta * (1 - wl.z * wl.z);
                tir = s2 >= 1;
                out = tir ? wl : V3(wl.x * c.eta, wl.y * c.eta, std::sqrt(1 - s2));
            }
            bool reflected = tir;
            if (!tir) {
                const V3 m = visible_normal(c, out, u1, u2);
                const double ci = dot3(out, m);
                const V3 o = m * (2 * ci) - out;
                if (ci > 0 && u3 < fresnel(ci, c.eta) && o.z > 0) {
                    const double li = lambda(c, out), lo = lambda(c, o);
                    if (uniform(rng) < (1 + li) / (1 + li + lo)) reflected = true;
                    if (reflected && above) r = Scatter{o, 1.0};  // the rough lobe itself
                }
            }
            if (!r) {
                if (reflected)  // from inside: mirrored back down
                    r = Scatter{V3(-wl.x, -wl.y, wl.z), 1.0};
                else if (above)  // refracted in through the macro normal
                    r = Scatter{V3(-wl.x / e, -wl.y / e, -std::sqrt(std::max(0.0, 1 - (1 - wl.z * wl.z) / (e * e)))),
                                1.0};
                else  // leaves along its outside direction
                    r = Scatter{V3(-out.x, -out.y, -out.z), 1.0};
            }
        } else {
            const V3 m = visible_normal(c, wl, u1, u2);
            const double ci = dot3(wl, m);
            if (!(ci > 0)) return std::nullopt;
            const double f = fresnel(ci, e);
            V3 o;
            if (u3 < f) {
                o = m * (2 * ci) - wl;
                if (!(o.z > 0)) return std::nullopt;
            } else {
                // refraction: o = −w/e + (cos θi/e − cos θt)·m (Walter et al. 2007, Eq. 40)
                const double ct = std::sqrt(std::max(0.0, 1 - (1 - ci * ci) / (e * e)));
                o = wl * (-1 / e) + m * (ci / e - ct);
                if (!(o.z < 0)) return std::nullopt;
            }
            const double li = lambda(c, wl), lo = lambda(c, o);
            r = Scatter{o, (1 + li) / (1 + li + lo)};
        }
        if (!above) r->o.z = -r->o.z;
        return r;
    }

    static localsigma::Rgb<double> absorb(const WalkCoat& c, double cos_abs) {
        const double path = c.thickness / cos_abs;
        return {std::exp(-c.sigma_a.x * path), std::exp(-c.sigma_a.y * path), std::exp(-c.sigma_a.z * path)};
    }

    template <class Rng>
    std::optional<WalkExit> walk(std::size_t level, const V3& i, Rng& rng) const {
        if (level == coats.size()) {
            const auto s = base(i, uniform(rng), uniform(rng), uniform(rng));
            if (!s || !(s->o.z > 0)) return std::nullopt;
            return WalkExit{s->o, s->weight};
        }
        const WalkCoat& c = coats[level];
        auto r = interface(c, i, rng);
        if (!r) return std::nullopt;
        if (r->o.z > 0) return WalkExit{r->o, localsigma::Rgb<double>(r->weight)};
        localsigma::Rgb<double> beta(r->weight);
        V3 d = r->o;  // travelling down
        for (int trip = 0; trip < max_round_trips; ++trip) {
            beta *= absorb(c, -d.z);
            const auto b = walk(level + 1, -d, rng);  // the stack below, lit from −d
            if (!b) return std::nullopt;
            beta *= b->weight;
            d = b->o;  // travelling up
            beta *= absorb(c, d.z);
            r = interface(c, -d, rng);
            if (!r) return std::nullopt;
            beta *= r->weight;
            if (r->o.z > 0) return WalkExit{r->o, beta};
            d = r->o;
            if (trip >= 4) {
                const double p = std::min(1.0, std::max({beta.x, beta.y, beta.z}));
                if (!(uniform(rng) < p)) return std::nullopt;
                beta /= p;
            }
        }
        return std::nullopt;
    }
};

/// The directional albedo of a coat model M (Layered), deterministic: the coat lobe by half-vector
/// quadrature at its own α, the rest (base, internal reflections) at the scale `wb` of the base
/// lobe seen from outside; `panels` Gauss–Legendre panels per axis (order 16).
template <class M>
localsigma::Rgb<double> coat_albedo(const M& m, const V3& i, double a_coat, double wb, int panels) {
    localsigma::Rgb<double> r(0.0);
    const HalfVectorQuadrature qc{i, a_coat, a_coat, panels, panels, 16}, qb{i, wb, wb, panels, panels, 16};
    for (int c = 0; c < 3; ++c) {
        auto fc = [&](const V3& o) { return std::visit([&](const auto& k) { return k.eval(i, o)[c]; }, m.coat()); };
        r[c] = qc.upper([&](const V3& o) { return fc(o) * o.z; }) +
               qb.upper([&](const V3& o) { return (m.eval(i, o)[c] - fc(o)) * o.z; });
    }
    return r;
}

}  // namespace lstest

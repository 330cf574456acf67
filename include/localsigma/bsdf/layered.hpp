// localsigma — a rough dielectric coat over a base BSDF (coated plastic, coated metal; coats
// stack because the base may itself be Layered).
//
//   f(i, o) = f_coat(i, o)
//           + (1/η²)·T(cos θi)·T(cos θo)·exp(−σa·d·(1/cos θi′ + 1/cos θo′))·f_base(i′, o′)
//
// f_coat: microfacet reflection of the interface (Beckmann or GGX, exact dielectric Fresnel).
// i′, o′: i and o refracted through the macro normal into the layer, i′ = (i_xy/η,
// √(1 − |i_xy|²/η²)); T = 1 − F_dielectric (the smooth-interface transmittance, differentiable);
// 1/η²: radiance compression into the denser layer, dω′/dω = cos θ/(η² cos θ′), which together
// with the base's own cos θi′ makes the sum reciprocal (docs/research/ctd-and-layered-notes.md
// §2; the structure of Mitsuba 0.6's roughcoating and Weidlich & Wilkie 2007). Internal
// reflections at the interface are ignored: energy is lost, never created (white furnace,
// docs/layered.md).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <variant>

#include "../core/slice.hpp"
#include "concepts.hpp"
#include "fresnel.hpp"
#include "microfacet_reflection.hpp"

namespace localsigma {

template <class T, class Base>
class Layered {
public:
    using Coat = std::variant<Beckmann<T>, Ggx<T>>;

    /// η: index of the coat relative to the outside, in (1, 4]; sigma_a: absorption
    /// coefficient (1/length) per channel, ≥ 0; thickness d ≥ 0 in the same length unit.
    Layered(std::shared_ptr<const Base> base, T coat_alpha, T eta, Rgb<T> sigma_a = Rgb<T>(T(0)), T thickness = T(0),
            bool ggx_coat = false)
        : base_(std::move(base)), eta_(eta), sigma_a_(sigma_a), thickness_(thickness) {
        if (!base_) throw std::invalid_argument("localsigma::Layered: base must not be null");
        if (!(eta > T(1) && eta <= T(4))) throw std::invalid_argument("localsigma::Layered: eta must be in (1, 4]");
        if (!(coat_alpha > T(0) && coat_alpha <= T(4)))
            throw std::invalid_argument("localsigma::Layered: coat alpha must be in (0, 4]");
        if (!(sigma_a.x >= 0 && sigma_a.y >= 0 && sigma_a.z >= 0 && std::isfinite(sigma_a.x + sigma_a.y + sigma_a.z)) ||
            !(thickness >= 0 && std::isfinite(thickness)))
            throw std::invalid_argument("localsigma::Layered: absorption and thickness must be finite and >= 0");
        const Fresnel<T> f = Fresnel<T>::dielectric(eta);
        if (ggx_coat)
            coat_ = Ggx<T>(coat_alpha, f);
        else
            coat_ = Beckmann<T>(coat_alpha, f);
    }

    const Base& base() const { return *base_; }
    T eta() const { return eta_; }
    const Coat& coat() const { return coat_; }

    /// The direction inside the layer: (v_xy/η, √(1 − |v_xy|²/η²)).
    template <Scalar S>
    Vec3<S> refract_in(const Vec3<S>& v) const {
        const S inv = S(T(1) / eta_);
        const S x = v.x * inv, y = v.y * inv;
        return {x, y, safe_sqrt(S(1) - x * x - y * y)};
    }

    template <Scalar S>
    requires EvaluableWith<Base, S> Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o)
    const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0)) return Rgb<S>(S(0));
        const Rgb<S> coat = std::visit([&](const auto& c) { return c.eval(i, o); }, coat_);
        const Vec3<S> ip = refract_in(i), op = refract_in(o);
        return coat + base_->eval(ip, op) * through_layer(i.z, o.z, ip.z, op.z);
    }

    /// Analytic jets: the coat's own closed-form jets, and the base's jets on the refracted
    /// configuration. (i′ + o′)_xy = (i + o)_xy/η, so φh′ = φh stays constant along the slice;
    /// u′ = tan²θh′ is carried by jet arithmetic of the refraction formula, and cos θd′ moves.
    template <class J>
    requires JetEvaluableWith<Base, J> Rgb<J> eval_jet(const SliceJet<J>& j)
    const {
        if (!(value_of(j.p.i.z) > 0 && value_of(j.p.o.z) > 0)) return Rgb<J>(J(0));
        const Rgb<J> coat = std::visit([&](const auto& c) { return c.eval_jet(j); }, coat_);
        SliceJet<J> inner;
        inner.slice = j.slice;
        inner.cos_d_constant = false;
        inner.p.i = refract_in(j.p.i);
        inner.p.o = refract_in(j.p.o);
        const Vec3<J> s = inner.p.i + inner.p.o;
        inner.p.h = normalize(s);
        inner.u = (s.x * s.x + s.y * s.y) / (s.z * s.z);
        inner.cos_phi_h = j.cos_phi_h;
        inner.sin_phi_h = j.sin_phi_h;
        return coat + base_->eval_jet(inner) * through_layer(j.p.i.z, j.p.o.z, inner.p.i.z, inner.p.o.z);
    }

    /// Lobe choice: the coat with probability P_c = F/(F + (1 − F)·A), F = F(cos θi), A the
    /// luminance of the absorption along i′ down and back; else the base at i′, refracted out
    /// (no sample when o′ cannot leave the layer: total internal reflection).
    std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const {
        if (!(i.z > 0)) return std::nullopt;
        const T pc = coat_probability(i);
        std::optional<Vec3<T>> o;
        if (u_lobe < pc) {
            const auto s = std::visit([&](const auto& c) { return c.sample(i, u1, u2, T(0)); }, coat_);
            if (s) o = s->o;
        } else {
            const T u_base = std::min((u_lobe - pc) / (T(1) - pc), T(1) - std::numeric_limits<T>::epsilon());
            const auto s = base_->sample(refract_in(i), u1, u2, u_base);
            if (s) o = refract_out(s->o);
        }
        if (!o || !(o->z > 0)) return std::nullopt;
        const T p = pdf(i, *o);
        if (!(p > 0) || !std::isfinite(p)) return std::nullopt;
        return BsdfSample{*o, eval(i, *o) * (o->z / p), p};
    }

    /// P_c·pdf_coat(i, o) + (1 − P_c)·pdf_base(i′, o′)·cos θo/(η² cos θo′)
    /// (dω_o′/dω_o = cos θo/(η² cos θo′) from Snell's law η sin θo′ = sin θo).
    T pdf(const Vec3<T>& i, const Vec3<T>& o) const {
        if (!(i.z > 0 && o.z > 0)) return T(0);
        const T pc = coat_probability(i);
        const T p_coat = std::visit([&](const auto& c) { return c.pdf(i, o); }, coat_);
        const Vec3<T> ip = refract_in(i), op = refract_in(o);
        const T p_base = base_->pdf(ip, op) * o.z / (eta_ * eta_ * op.z);
        return pc * p_coat + (T(1) - pc) * p_base;
    }

private:
    /// (1/η²)·T(cos θi)·T(cos θo)·exp(−σa·d·(1/cos θi′ + 1/cos θo′)), per channel.
    template <Scalar S>
    Rgb<S> through_layer(const S& ci, const S& co, const S& cip, const S& cop) const {
        const S e = S(eta_);
        const S t =
            (S(1) - Fresnel<T>::fresnel_dielectric(ci, e)) * (S(1) - Fresnel<T>::fresnel_dielectric(co, e)) / (e * e);
        const S path = S(thickness_) * (S(1) / cip + S(1) / cop);
        return {t * exp(-S(sigma_a_.x) * path), t * exp(-S(sigma_a_.y) * path), t * exp(-S(sigma_a_.z) * path)};
    }

    T coat_probability(const Vec3<T>& i) const {
        const T f = Fresnel<T>::fresnel_dielectric(i.z, eta_);
        const T cip = refract_in(i).z;
        const Rgb<T> a(std::exp(-sigma_a_.x * thickness_ * T(2) / cip), std::exp(-sigma_a_.y * thickness_ * T(2) / cip),
                       std::exp(-sigma_a_.z * thickness_ * T(2) / cip));
        const T lum = T(kLuminanceR) * a.x + T(kLuminanceG) * a.y + T(kLuminanceB) * a.z;
        const T pc = f / (f + (T(1) - f) * lum);
        return std::clamp(pc, T(0.02), T(0.98));
    }

    /// The direction leaving the layer from o′ inside: (η·o′_xy, √(1 − η²|o′_xy|²)); nullopt
    /// on total internal reflection.
    std::optional<Vec3<T>> refract_out(const Vec3<T>& op) const {
        const T x = op.x * eta_, y = op.y * eta_;
        const T z2 = T(1) - x * x - y * y;
        if (!(z2 > 0) || !(op.z > 0)) return std::nullopt;
        return Vec3<T>(x, y, std::sqrt(z2));
    }

    std::shared_ptr<const Base> base_;
    Coat coat_;
    T eta_;
    Rgb<T> sigma_a_;
    T thickness_;
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma — the local Beckmann roughness estimator.
//
// Near a configuration the chosen measure m (f or f·cos⁴θh) is locally k·exp(−t²/σ²),
// t = tan θh (Holzschuch, Kaplanyan, Hanika, Dachsbacher 2016, Eq. 1–3). With ε the slice
// parameter (θh = θh0 + ε, core/slice.hpp), g(ε) = ln m and u(ε) = tan²θh:
//   σ² = −u′/g′                       (t ≥ t_switch; equals −2t·m/(dm/dt))
//   σ² = −u″/g″                       (t < t_switch; the t → 0 limit −2m/m″ for even g)
// with u′ = 2t(1 + t²), u″ = 2(1 + t²)(1 + 3t²). docs/math.md §4 derives both and the error of
// the switch. k = m·exp(t²/σ²) (clamped σ).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <type_traits>
#include <variant>

#include "../bsdf/concepts.hpp"
#include "options.hpp"

namespace localsigma {

namespace detail {

/// ln m and its first two ε-derivatives (g2 only when `second`).
struct LogJet {
    double g0 = 0, g1 = 0, g2 = 0;
    Status status = Status::ok;
};

LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE double reduce(const Rgb<double>& f, const Rgb<double>& w) {
    return f.x * w.x + f.y * w.y + f.z * w.z;
}
/// A jet times a constant: every part times w (the same as a * J(w), whose products with the
/// constant's zero derivative IEEE arithmetic cannot drop by itself; equal up to the sign of zero).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE constexpr double scale(double a, double w) { return a * w; }
template <class T>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE constexpr Dual<T> scale(const Dual<T>& a, double w) {
    return Dual<T>(scale(a.v, w), scale(a.d, w));
}
template <class J>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE J reduce(const Rgb<J>& f, const Rgb<double>& w) {
    return scale(f.x, w.x) + scale(f.y, w.y) + scale(f.z, w.z);
}

LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE bool finite_all(double a, double b, double c) {
    return std::isfinite(a) && std::isfinite(b) && std::isfinite(c);
}

/// ln(v·c4) for v > DBL_MIN, c4 ∈ (0, 1]: one logarithm unless the product leaves the normal range.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE double log_scaled(double v, double c4) {
    const double p = v * c4;
    return p > std::numeric_limits<double>::min() ? std::log(p) : std::log(v) + std::log(c4);
}

/// From a jet of the reduced f (first or second order) to a LogJet of ln f; g0 = ln(f·c4)
/// (c4 = cos⁴θh for the slope measure, 1 for the bsdf measure); g0 is left 0 unless want_g0 (it
/// serves ln k only).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LogJet log_jet_from(const Dual<double>& f, double c4 = 1,
                                                             bool want_g0 = true) {
    LogJet r;
    if (!std::isfinite(f.v) || !std::isfinite(f.d)) {
        r.status = Status::non_finite;
        return r;
    }
    if (!(f.v > std::numeric_limits<double>::min())) {
        r.status = Status::zero_value;
        return r;
    }
    if (want_g0) r.g0 = log_scaled(f.v, c4);
    r.g1 = f.d / f.v;
    return r;
}
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LogJet log_jet_from(const Dual<Dual<double>>& f, double c4 = 1,
                                                             bool want_g0 = true) {
    LogJet r;
    if (!finite_all(f.v.v, f.v.d, f.d.d)) {
        r.status = Status::non_finite;
        return r;
    }
    if (!(f.v.v > std::numeric_limits<double>::min())) {
        r.status = Status::zero_value;
        return r;
    }
    if (want_g0) r.g0 = log_scaled(f.v.v, c4);
    r.g1 = f.v.d / f.v.v;
    r.g2 = f.d.d / f.v.v - r.g1 * r.g1;  // (ln f)″ = f″/f − (f′/f)²
    return r;
}

/// cos⁴θh for the slope measure (folded into g0 by log_jet_from), 1 for the bsdf measure.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE double measure_scale(Measure measure, const SliceFrame& f) {
    const double c2 = f.cos_h * f.cos_h;
    return measure == Measure::slope ? c2 * c2 : 1.0;
}

/// The measure's own term, added in closed form: ln cos⁴(θh + ε) has derivatives −4 tan θh and
/// −4(1 + tan²θh) (its value, 4 ln cos θh, is already in g0 through measure_scale).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void add_measure(LogJet& g, Measure measure, const SliceFrame& f) {
    if (measure != Measure::slope) return;
    g.g1 -= 4 * f.t;
    g.g2 -= 4 * (1 + f.t * f.t);
}

/// The value part of an RGB jet (f at the configuration), into *out when out is given.
template <class J>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void store_value(const Rgb<J>& f, Rgb<double>* out) {
    if (out) *out = Rgb<double>(value_of(f.x), value_of(f.y), value_of(f.z));
}

template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LogJet log_jet_dual(const M& m, const SliceFrame& f, const SigmaOptions& opt,
                                                             bool second, Rgb<double>* f_out, bool want_g0 = true) {
    LogJet g;
    if (second) {
        const SlicePoint<Dual2> p = seeded_slice_point<Dual2>(f, opt.slice);
        const Rgb<Dual2> fj = model_call::eval(m, p.i, p.o);
        store_value(fj, f_out);
        g = log_jet_from(reduce(fj, opt.channel_weights), measure_scale(opt.measure, f), want_g0);
    } else {
        const SlicePoint<Dual1> p = seeded_slice_point<Dual1>(f, opt.slice);
        const Rgb<Dual1> fj = model_call::eval(m, p.i, p.o);
        store_value(fj, f_out);
        g = log_jet_from(reduce(fj, opt.channel_weights), measure_scale(opt.measure, f), want_g0);
    }
    if (g.status == Status::ok) add_measure(g, opt.measure, f);
    return g;
}

template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LogJet log_jet_analytic(const M& m, const SliceFrame& f,
                                                                 const SigmaOptions& opt, bool second,
                                                                 Rgb<double>* f_out, bool want_g0 = true) {
    const double c4 = measure_scale(opt.measure, f);
    LogJet g;
    if (second) {
        const Rgb<Dual2> fj = model_call::eval_jet(m, make_slice_jet<Dual2>(f, opt.slice));
        store_value(fj, f_out);
        g = log_jet_from(reduce(fj, opt.channel_weights), c4, want_g0);
    } else {
        const Rgb<Dual1> fj = model_call::eval_jet(m, make_slice_jet<Dual1>(f, opt.slice));
        store_value(fj, f_out);
        g = log_jet_from(reduce(fj, opt.channel_weights), c4, want_g0);
    }
    if (g.status == Status::ok) add_measure(g, opt.measure, f);
    return g;
}

/// Finite differences in the ratio form σ² ≈ −Δu/Δg (central; second differences below
/// fd_t_switch). The ratio is exact whenever g is affine in u (a Beckmann lobe in the slope
/// measure), and O(δ²) otherwise. Steps: δ₁ = cbrt(ε_mach) ≈ 6.1e-6, δ₂ = ε_mach^(1/4) ≈ 1.2e-4
/// radians (balance of truncation O(δ²) and rounding O(ε_mach/δ) resp. O(ε_mach/δ²)).
/// Three evaluations (ε = 0, ±δ) and no other transcendental function than one or two logarithms:
///  - the base point is (i, o) itself; the ±δ points use the constant (cos δ, ±sin δ);
///  - the measure's cos⁴(θh ± δ) = cos⁴θh·(cos δ ∓ t sin δ)⁴ (angle addition, no cos/atan);
///  - Δg is the logarithm of a ratio of nearby values (no cancellation of two large ln f);
///  - Δu and Δ²u of u = tan²(θh + ε) in closed form with τ = tan δ (no tan, no cancellation):
///      u(δ) − u(−δ) = 4tτ(1 + t²)(1 + τ²)/(1 − t²τ²)²,
///      u(δ) − 2u(0) + u(−δ) = 2τ²(1 + t²)(1 + 3t² + t²τ²(1 − t²))/(1 − t²τ²)².
/// Returned as an equivalent LogJet: g1 = u′·Δg/Δu, g2 = u″·Δ²g/Δ²u.
template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LogJet log_jet_fd(const M& m, const SliceFrame& f, const SigmaOptions& opt,
                                                           bool second, Rgb<double>* f_out, bool want_g0 = true) {
    const double eps = std::numeric_limits<double>::epsilon();
    double delta, cd, sd;  // δ, cos δ, sin δ (the default steps' folded at compile time)
    if (opt.fd_step > 0) {
        delta = opt.fd_step;
        cd = std::cos(delta);
        sd = std::sin(delta);
    } else if (second) {
        delta = std::sqrt(std::sqrt(eps));
        cd = std::cos(std::sqrt(std::sqrt(eps)));
        sd = std::sin(std::sqrt(std::sqrt(eps)));
    } else {
        delta = std::cbrt(eps);
        cd = std::cos(std::cbrt(eps));
        sd = std::sin(std::cbrt(eps));
    }
    (void)delta;
    LogJet g;
    const Rgb<double> f0 = model_call::eval(m, f.i, f.o);
    if (f_out) *f_out = f0;
    const double m0 = reduce(f0, opt.channel_weights);
    if (!std::isfinite(m0) || !(m0 > std::numeric_limits<double>::min())) {
        g.status = std::isfinite(m0) ? Status::zero_value : Status::non_finite;
        return g;
    }
    const double t = f.t, t2 = t * t;
    const double qp = cd - t * sd, qm = cd + t * sd;  // cos(θh ± δ)/cos θh
    if (!(qp > 0)) {
        g.status = Status::non_finite;
        return g;
    }  // θh + δ past the horizon
    const SlicePoint<double> pp = slice_point(f, opt.slice, cd, sd);
    const double mp = reduce(model_call::eval(m, pp.i, pp.o), opt.channel_weights);
    const SlicePoint<double> pm = slice_point(f, opt.slice, cd, -sd);
    const double mm = reduce(model_call::eval(m, pm.i, pm.o), opt.channel_weights);
    const double tiny = std::numeric_limits<double>::min();
    if (!std::isfinite(mp) || !(mp > tiny) || !std::isfinite(mm) || !(mm > tiny)) {
        g.status = Status::non_finite;
        return g;
    }
    const bool slope = opt.measure == Measure::slope;
    const double c2 = f.cos_h * f.cos_h;
    if (want_g0) g.g0 = log_scaled(m0, slope ? c2 * c2 : 1.0);
    const double tau = sd / cd, tau2 = tau * tau;
    const double w = 1 - t2 * tau2, w2 = w * w;
    if (second) {
        double r = (mp / m0) * (mm / m0);  // exp(g(δ) − 2g(0) + g(−δ)) for the bsdf measure
        if (slope) {
            const double q = qp * qm, q2 = q * q;
            r *= q2 * q2;
        }
        g.g2 = (1 + 3 * t2) * w2 * std::log(r) / (tau2 * (1 + 3 * t2 + t2 * tau2 * (1 - t2)));
    } else {
        double r = mp / mm;  // exp(g(δ) − g(−δ)) for the bsdf measure
        if (slope) {
            const double q = qp / qm, q2 = q * q;
            r *= q2 * q2;
        }
        g.g1 = w2 * std::log(r) / (2 * tau * (1 + tau2));
    }
    return g;
}

/// The first-order log-jet from the model's closed form (SliceDerivativeBsdf): g1 = (w·f′)/(w·f)
/// with w the channel weights, plus the measure's term. The same checks and statuses as
/// log_jet_from.
template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LogJet log_jet_d1(const M& m, const SliceFrame& f, const SigmaOptions& opt,
                                                           Rgb<double>* f_out, bool want_g0) {
    const SliceValue1 v = model_call::eval_d1(m, f, opt.slice);
    if (f_out) *f_out = v.f;
    const double m0 = reduce(v.f, opt.channel_weights), d = reduce(v.df, opt.channel_weights);
    LogJet g;
    if (!std::isfinite(m0) || !std::isfinite(d)) {
        g.status = Status::non_finite;
        return g;
    }
    if (!(m0 > std::numeric_limits<double>::min())) {
        g.status = Status::zero_value;
        return g;
    }
    if (want_g0) g.g0 = log_scaled(m0, measure_scale(opt.measure, f));
    g.g1 = d / m0;
    add_measure(g, opt.measure, f);
    return g;
}

/// Validate and normalise a direction; returns the status it earns. two_sided (a transmitting
/// model): any z ≠ 0 is valid; below_horizon then means z = 0 after normalising.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Status prepare_direction(Vec3<double>& v, bool two_sided = false) {
    // Fast path: |v|² comfortably inside the normal range (every direction a renderer passes).
    // A NaN or infinite component makes len2 NaN or ∞ and fails the test, so the isfinite checks
    // are needed only on the slow path.
    const double len2 = v.x * v.x + v.y * v.y + v.z * v.z;
    if (len2 > 0x1p-900 && len2 < 0x1p900) {
        v = v * (1.0 / std::sqrt(len2));
        return (v.z > 0 || (two_sided && v.z < 0)) ? Status::ok : Status::below_horizon;
    }
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return Status::invalid_direction;
    // Scale by the largest component first, so that neither denormal nor huge vectors
    // under- or overflow in the length.
    const double big = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    if (!(big > 0)) return Status::invalid_direction;
    v = Vec3<double>(v.x / big, v.y / big, v.z / big);  // (not v·(1/big): 1/denormal overflows)
    v = v * (1.0 / std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z));
    if (!(v.z > 0 || (two_sided && v.z < 0))) return Status::below_horizon;
    return Status::ok;
}

/// The unit-direction entry's check (AssumeUnit): the horizon only; the precondition (unit,
/// finite) is asserted in debug builds.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Status check_unit_direction(const Vec3<double>& v, bool two_sided = false) {
    assert(std::abs(v.x * v.x + v.y * v.y + v.z * v.z - 1) <= 1e-6 &&
           "localsigma: assume_unit needs unit, finite directions (sigma/options.hpp, AssumeUnit)");
    return (v.z > 0 || (two_sided && v.z < 0)) ? Status::ok : Status::below_horizon;
}

/// The fallback result for status s (σ = σ_max, or 1 when the options are invalid; k = 0).
template <class R>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void set_fallback(R& r, Status s, const SigmaOptions& opt, bool options_ok) {
    r.status = s;
    r.sigma = options_ok ? opt.sigma_max : 1.0;
    r.sigma2 = r.sigma * r.sigma;
    if constexpr (requires { r.k; }) {
        r.k = 0;
        r.ln_k = -std::numeric_limits<double>::infinity();
    }
}

LOCALSIGMA_HOST_DEVICE inline LocalSigma fallback(LocalSigma r, Status s, const SigmaOptions& opt) {
    set_fallback(r, s, opt, valid_options(opt));
    return r;
}

/// σ = √σ²_raw (σ²_raw > 0) clamped to [σ_min, σ_max] into r, with status ok or the clamp that
/// applied.
template <class R>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void set_clamped_sigma(R& r, double sigma2_raw, const SigmaOptions& opt) {
    double s = std::sqrt(sigma2_raw);
    r.status = Status::ok;
    if (!(s >= opt.sigma_min)) {
        s = opt.sigma_min;
        r.status = Status::clamped_min;
    }
    if (!(s <= opt.sigma_max)) {
        s = opt.sigma_max;
        r.status = Status::clamped_max;
    }
    r.sigma = s;
    r.sigma2 = s * s;
}

/// σ from the log-jet (shared by every method), into r (whose method and t are set);
/// R = LocalSigma (σ, k and ln k) or SigmaOnly (σ alone: no exponential).
template <class R>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void finish(R& r, const LogJet& g, const SliceFrame& f,
                                                     const SigmaOptions& opt, bool second) {
    constexpr bool want_k = requires { r.k; };
    if (g.status != Status::ok) return set_fallback(r, g.status, opt, true);
    const double t = f.t, t2 = t * t;
    const double num = second ? 2 * (1 + t2) * (1 + 3 * t2) : 2 * t * (1 + t2);
    const double den = second ? g.g2 : g.g1;
    if (!std::isfinite(den)) return set_fallback(r, Status::non_finite, opt, true);
    if (!(den < 0)) {
        // m grows with t (or is flat): no local Gaussian here.
        r.sigma2_raw = den == 0 ? std::numeric_limits<double>::infinity() : -num / den;
        set_fallback(r, Status::not_decreasing, opt, true);
        if constexpr (want_k) {
            r.ln_k = g.g0 + t2 / r.sigma2;
            r.k = std::exp(r.ln_k);
        }
        return;
    }
    r.sigma2_raw = -num / den;  // > 0, possibly +inf when den underflows
    set_clamped_sigma(r, r.sigma2_raw, opt);
    if constexpr (want_k) {
        r.ln_k = g.g0 + t2 / r.sigma2;
        r.k = std::exp(r.ln_k);
    }
}

}  // namespace detail

/// The best method a model supports: analytic, else dual, else finite differences.
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE constexpr Method best_method() {
    if constexpr (AnalyticBsdf<M>)
        return Method::analytic;
    else if constexpr (DualDifferentiableBsdf<M>)
        return Method::dual;
    else
        return Method::finite_difference;
}

/// Whether `method` is available for M (the concept it needs is satisfied).
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE constexpr bool supports(Method method) {
    switch (method) {
        case Method::analytic:
            return AnalyticBsdf<M>;
        case Method::dual:
            return DualDifferentiableBsdf<M>;
        case Method::finite_difference:
            return true;
    }
    return false;
}

/// f(i, o) and its local σ from one call (eval_with_sigma). f is the model's value at the
/// normalised directions, taken from the evaluations σ needs (the value part of the jets, or
/// the centre point of the finite differences); 0 where the directions are invalid or below
/// the horizon.
template <class R, class S = LocalSigma>
struct BsdfValueAndSigma {
    Rgb<R> f{R(0)};
    S sigma;
};
/// f and σ alone (eval_with_sigma_only).
template <class R>
using BsdfValueAndSigmaOnly = BsdfValueAndSigma<R, SigmaOnly>;

namespace detail {

/// The compile-time check behind local_sigma<method> and eval_with_sigma<method>: a readable
/// error instead of a failed overload resolution.
template <Method method, class M>
LOCALSIGMA_HOST_DEVICE constexpr void require_method() {
    static_assert(method != Method::analytic || AnalyticBsdf<M>,
                  "localsigma: Method::analytic needs the model's eval_jet(const SliceJet<J>&) -> Rgb<J> for "
                  "J = Dual1 and Dual2 (concept AnalyticBsdf, docs/conventions.md section 5). Use Method::dual, "
                  "Method::finite_difference or best_method<M>(), or the run-time Method argument.");
    static_assert(method != Method::dual || DualDifferentiableBsdf<M>,
                  "localsigma: Method::dual needs eval templated on the scalar: eval(const Vec3<S>&, const "
                  "Vec3<S>&) -> Rgb<S> for S = Dual1 and Dual2 (concept DualDifferentiableBsdf, "
                  "docs/conventions.md section 5). Use Method::finite_difference or best_method<M>().");
}

template <Method method, class M>
inline constexpr bool method_supported = method == Method::finite_difference ||
                                         (method == Method::dual && DualDifferentiableBsdf<M>) ||
                                         (method == Method::analytic && AnalyticBsdf<M>);

/// One estimate with the method fixed at compile time (supported by M), into r (LocalSigma, or
/// SigmaOnly for σ alone). When f_out is given it receives f at the normalised (i, o) from the
/// same evaluations. unit: the directions are taken as unit (AssumeUnit). closed: with
/// Method::analytic, a model's first-order closed form (SliceDerivativeBsdf) replaces its jets
/// wherever the first-order form applies (t ≥ t_switch).
template <Method method, bool unit, bool closed, class M, class R>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void estimate_into(R& r, const M& model, Vec3<double> i, Vec3<double> o,
                                                            const SigmaOptions& opt, bool options_ok,
                                                            Rgb<double>* f_out) {
    constexpr bool want_k = requires { r.k; };
    r.method = method;
    // A transmitting model (bsdf/concepts.hpp) accepts directions on both sides of the surface
    // and is sliced along the generalised half vector (core/slice.hpp); η = 0: reflection only.
    double eta = 0;
    if constexpr (TransmissiveBsdf<M>) eta = model_call::transmission_eta(model);
    const bool two_sided = eta > 0;
    Status si, so;
    if constexpr (unit) {
        si = check_unit_direction(i, two_sided);
        so = check_unit_direction(o, two_sided);
    } else {
        si = prepare_direction(i, two_sided);
        so = prepare_direction(o, two_sided);
    }
    if (!options_ok) {
        if (f_out && si == Status::ok && so == Status::ok) *f_out = model_call::eval(model, i, o);
        set_fallback(r, Status::invalid_options, opt, false);
        return;
    }
    if (si != Status::ok || so != Status::ok) {
        set_fallback(r,
                     si == Status::invalid_direction || so == Status::invalid_direction ? Status::invalid_direction
                                                                                        : Status::below_horizon,
                     opt, true);
        return;
    }
    const SliceFrame f = two_sided ? make_slice_frame(i, o, eta) : make_slice_frame(i, o);
    r.t = f.t;
    const bool second = f.t < (method == Method::finite_difference ? opt.fd_t_switch : opt.t_switch);
    LogJet g;
    if constexpr (method == Method::analytic && closed && SliceDerivativeBsdf<M>) {
        if (second)
            g = log_jet_analytic(model, f, opt, second, f_out, want_k);
        else
            g = log_jet_d1(model, f, opt, f_out, want_k);
    } else if constexpr (method == Method::analytic)
        g = log_jet_analytic(model, f, opt, second, f_out, want_k);
    else if constexpr (method == Method::dual)
        g = log_jet_dual(model, f, opt, second, f_out, want_k);
    else
        g = log_jet_fd(model, f, opt, second, f_out, want_k);
    finish(r, g, f, opt, second);
}

template <Method method, class M>
LOCALSIGMA_HOST_DEVICE LocalSigma estimate(const M& model, Vec3<double> i, Vec3<double> o, const SigmaOptions& opt,
                                           bool options_ok, Rgb<double>* f_out) {
    LocalSigma r;
    estimate_into<method, false, false>(r, model, i, o, opt, options_ok, f_out);
    return r;
}

/// A run-time choice among models (AnyBsdf, bsdf/any.hpp): m.variant() is a std::variant of
/// them. The forms that take checked options with the run-time method, the σ-alone and the unit
/// forms visit it once and run the held model's own estimator (with its closed forms where they
/// apply), instead of one visit per evaluation. Host code only.
template <class M>
concept VisitableBsdf = requires(const M& m) {
    m.variant().index();
};

template <Method method, bool unit, bool closed, class R, class M, class F>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE R checked_estimate(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                            const CheckedSigmaOptions& opt, Rgb<double>* f_out) {
    require_method<method, M>();
    R r;
    if constexpr (VisitableBsdf<M>) {
#if LOCALSIGMA_DEVICE_PASS
        return host_only_model_in_device_code<R>();
#else
        return std::visit(
            [&](const auto& held) {
                using H = std::remove_cvref_t<decltype(held)>;
                R rh;
                if constexpr (method_supported<method, H>) {
                    estimate_into<method, unit, closed>(rh, held, vec_cast<double>(i), vec_cast<double>(o),
                                                        opt.options(), opt.valid(), f_out);
                } else {
                    rh.method = method;
                    set_fallback(rh, opt.valid() ? Status::unsupported_method : Status::invalid_options, opt.options(),
                                 opt.valid());
                }
                return rh;
            },
            model.variant());
#endif
    } else if constexpr (method_supported<method, M>) {
        estimate_into<method, unit, closed>(r, model, vec_cast<double>(i), vec_cast<double>(o), opt.options(),
                                            opt.valid(), f_out);
    }
    return r;
}

template <bool unit, bool closed, class R, class M, class F>
LOCALSIGMA_HOST_DEVICE R runtime_estimate(const M& model, const Vec3<F>& i, const Vec3<F>& o, Method method,
                                          const CheckedSigmaOptions& opt, Rgb<double>* f_out) {
    switch (method) {
        case Method::analytic:
            if constexpr (AnalyticBsdf<M>)
                return checked_estimate<Method::analytic, unit, closed, R>(model, i, o, opt, f_out);
            break;
        case Method::dual:
            if constexpr (DualDifferentiableBsdf<M>)
                return checked_estimate<Method::dual, unit, closed, R>(model, i, o, opt, f_out);
            break;
        case Method::finite_difference:
            return checked_estimate<Method::finite_difference, unit, closed, R>(model, i, o, opt, f_out);
    }
    R r;
    r.method = method;
    set_fallback(r, opt.valid() ? Status::unsupported_method : Status::invalid_options, opt.options(), opt.valid());
    return r;
}

/// f (from the same evaluations, as Rgb<F>) and σ: checked_estimate and runtime_estimate with f.
template <Method method, bool unit, bool closed, class S, class M, class F>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE BsdfValueAndSigma<F, S> checked_value_and_sigma(
    const M& model, const Vec3<F>& i, const Vec3<F>& o, const CheckedSigmaOptions& opt) {
    Rgb<double> f(0.0);
    const S s = checked_estimate<method, unit, closed, S>(model, i, o, opt, &f);
    return {vec_cast<F>(f), s};
}
template <bool unit, bool closed, class S, class M, class F>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE BsdfValueAndSigma<F, S> runtime_value_and_sigma(
    const M& model, const Vec3<F>& i, const Vec3<F>& o, Method method, const CheckedSigmaOptions& opt) {
    Rgb<double> f(0.0);
    const S s = runtime_estimate<unit, closed, S>(model, i, o, method, opt, &f);
    return {vec_cast<F>(f), s};
}

}  // namespace detail

/// Local Beckmann roughness of `model` at (i, o) with the method chosen at compile time
/// (shading frame, both directions pointing away from the surface; need not be unit length).
/// A method the model does not support is a compile error. Never returns NaN; see Status.
template <Method method, Bsdf M>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                              const SigmaOptions& opt = {}) {
    detail::require_method<method, M>();
    if constexpr (detail::method_supported<method, M>)
        return detail::estimate<method>(model, i, o, opt, detail::valid_options(opt), nullptr);
    else
        return LocalSigma{};  // (not reached: require_method failed; no follow-up errors)
}

/// Same, with the best method the model supports (best_method<M>()).
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                              const SigmaOptions& opt = {}) {
    return local_sigma<best_method<M>()>(model, i, o, opt);
}

/// The method chosen at run time (the probe, JSON materials, a renderer's setting): a method
/// the model does not support gives Status::unsupported_method (σ = σ_max, k = 0).
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                              Method method, const SigmaOptions& opt = {}) {
    // one dispatch, below: the checked form gives bit-identical results (tests/sigma/checked_options_test.cpp)
    return local_sigma(model, i, o, method, opt.checked());
}

/// Float directions (a float renderer's), in each of the three forms: converted exactly to
/// double; the estimate is the same.
template <Method method, Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                              const SigmaOptions& opt = {}) {
    return local_sigma<method>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
}
template <Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                              const SigmaOptions& opt = {}) {
    return local_sigma<best_method<M>()>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
}
template <Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o, Method method,
                                              const SigmaOptions& opt = {}) {
    return local_sigma(model, vec_cast<double>(i), vec_cast<double>(o), method, opt);
}

/// f(i, o) and σ together, sharing the work: f comes from the evaluations σ needs, so what a
/// renderer that evaluates f at the vertex anyway pays for σ is the difference
/// (docs/performance.md). The method is fixed at compile time, as for local_sigma<method>.
template <Method method, Bsdf M>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<double> eval_with_sigma(const M& model, const Vec3<double>& i,
                                                                 const Vec3<double>& o, const SigmaOptions& opt = {}) {
    detail::require_method<method, M>();
    BsdfValueAndSigma<double> out;
    if constexpr (detail::method_supported<method, M>)
        out.sigma = detail::estimate<method>(model, i, o, opt, detail::valid_options(opt), &out.f);
    return out;
}
/// Same, with the best method the model supports.
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<double> eval_with_sigma(const M& model, const Vec3<double>& i,
                                                                 const Vec3<double>& o, const SigmaOptions& opt = {}) {
    return eval_with_sigma<best_method<M>()>(model, i, o, opt);
}
/// Float directions: f is returned as Rgb<float> (rounded from the double evaluation).
template <Method method, Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<R> eval_with_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                                            const SigmaOptions& opt = {}) {
    const BsdfValueAndSigma<double> d = eval_with_sigma<method>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
    return {vec_cast<R>(d.f), d.sigma};
}
template <Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<R> eval_with_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                                            const SigmaOptions& opt = {}) {
    return eval_with_sigma<best_method<M>()>(model, i, o, opt);
}

/// The same calls with options validated once (SigmaOptions::checked()): no per-call check of
/// the options, otherwise the same results.
template <Method method, Bsdf M>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                              const CheckedSigmaOptions& opt) {
    detail::require_method<method, M>();
    if constexpr (detail::method_supported<method, M>)
        return detail::estimate<method>(model, i, o, opt.options(), opt.valid(), nullptr);
    else
        return LocalSigma{};
}
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                              const CheckedSigmaOptions& opt) {
    return local_sigma<best_method<M>()>(model, i, o, opt);
}
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                              Method method, const CheckedSigmaOptions& opt) {
    return detail::runtime_estimate<false, false, LocalSigma>(model, i, o, method, opt, nullptr);
}
template <Method method, Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                              const CheckedSigmaOptions& opt) {
    return local_sigma<method>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
}
template <Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                              const CheckedSigmaOptions& opt) {
    return local_sigma<best_method<M>()>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
}
template <Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o, Method method,
                                              const CheckedSigmaOptions& opt) {
    return local_sigma(model, vec_cast<double>(i), vec_cast<double>(o), method, opt);
}
template <Method method, Bsdf M>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<double> eval_with_sigma(const M& model, const Vec3<double>& i,
                                                                 const Vec3<double>& o,
                                                                 const CheckedSigmaOptions& opt) {
    detail::require_method<method, M>();
    BsdfValueAndSigma<double> out;
    if constexpr (detail::method_supported<method, M>)
        out.sigma = detail::estimate<method>(model, i, o, opt.options(), opt.valid(), &out.f);
    return out;
}
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<double> eval_with_sigma(const M& model, const Vec3<double>& i,
                                                                 const Vec3<double>& o,
                                                                 const CheckedSigmaOptions& opt) {
    return eval_with_sigma<best_method<M>()>(model, i, o, opt);
}
template <Method method, Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<R> eval_with_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                                            const CheckedSigmaOptions& opt) {
    const BsdfValueAndSigma<double> d = eval_with_sigma<method>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
    return {vec_cast<R>(d.f), d.sigma};
}
template <Bsdf M, std::same_as<float> R>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<R> eval_with_sigma(const M& model, const Vec3<R>& i, const Vec3<R>& o,
                                                            const CheckedSigmaOptions& opt) {
    return eval_with_sigma<best_method<M>()>(model, i, o, opt);
}

// ---- σ alone, and directions the caller guarantees to be unit -------------------------------
//
// The hot-path forms for a renderer (docs/api.md, "Paying only for what is asked"):
//  - local_sigma_only / eval_with_sigma_only return SigmaOnly: no ln f for ln k, no exp for k.
//    With Method::analytic, a model that has a first-order closed form (SliceDerivativeBsdf:
//    Beckmann, GGX, their NDF lobes and the CTD) uses it instead of its jets wherever the first-order
//    form applies (t ≥ t_switch); σ then equals local_sigma's to rounding
//    (tests/sigma/sigma_only_test.cpp). With the other methods, and for models without a
//    closed form, σ is bit for bit local_sigma's.
//  - `assume_unit` first: i and o are taken as unit, finite and in the local frame (AssumeUnit,
//    sigma/options.hpp): no normalisation. Bit for bit the result of the normalising entry
//    called with the directions it would have normalised to.
// Options are taken checked (SigmaOptions::checked()), as a renderer builds them once. Float
// directions are converted exactly to double. The run-time method: Status::unsupported_method
// as for local_sigma.

/// σ alone, the method fixed at compile time.
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE SigmaOnly local_sigma_only(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                  const CheckedSigmaOptions& opt) {
    return detail::checked_estimate<method, false, true, SigmaOnly>(model, i, o, opt, nullptr);
}
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE SigmaOnly local_sigma_only(AssumeUnit, const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                  const CheckedSigmaOptions& opt) {
    return detail::checked_estimate<method, true, true, SigmaOnly>(model, i, o, opt, nullptr);
}
/// σ alone, the best method of M.
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE SigmaOnly local_sigma_only(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                  const CheckedSigmaOptions& opt) {
    return local_sigma_only<best_method<M>()>(model, i, o, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE SigmaOnly local_sigma_only(AssumeUnit, const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                  const CheckedSigmaOptions& opt) {
    return local_sigma_only<best_method<M>()>(assume_unit, model, i, o, opt);
}
/// σ alone, the method chosen at run time.
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE SigmaOnly local_sigma_only(const M& model, const Vec3<F>& i, const Vec3<F>& o, Method method,
                                                  const CheckedSigmaOptions& opt) {
    return detail::runtime_estimate<false, true, SigmaOnly>(model, i, o, method, opt, nullptr);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE SigmaOnly local_sigma_only(AssumeUnit, const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                  Method method, const CheckedSigmaOptions& opt) {
    return detail::runtime_estimate<true, true, SigmaOnly>(model, i, o, method, opt, nullptr);
}

/// f and σ alone from one call (the fused call of a renderer that needs both).
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigmaOnly<F> eval_with_sigma_only(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                                     const CheckedSigmaOptions& opt) {
    return detail::checked_value_and_sigma<method, false, true, SigmaOnly>(model, i, o, opt);
}
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigmaOnly<F> eval_with_sigma_only(AssumeUnit, const M& model, const Vec3<F>& i,
                                                                     const Vec3<F>& o, const CheckedSigmaOptions& opt) {
    return detail::checked_value_and_sigma<method, true, true, SigmaOnly>(model, i, o, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigmaOnly<F> eval_with_sigma_only(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                                     const CheckedSigmaOptions& opt) {
    return eval_with_sigma_only<best_method<M>()>(model, i, o, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigmaOnly<F> eval_with_sigma_only(AssumeUnit, const M& model, const Vec3<F>& i,
                                                                     const Vec3<F>& o, const CheckedSigmaOptions& opt) {
    return eval_with_sigma_only<best_method<M>()>(assume_unit, model, i, o, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigmaOnly<F> eval_with_sigma_only(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                                     Method method, const CheckedSigmaOptions& opt) {
    return detail::runtime_value_and_sigma<false, true, SigmaOnly>(model, i, o, method, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigmaOnly<F> eval_with_sigma_only(AssumeUnit, const M& model, const Vec3<F>& i,
                                                                     const Vec3<F>& o, Method method,
                                                                     const CheckedSigmaOptions& opt) {
    return detail::runtime_value_and_sigma<true, true, SigmaOnly>(model, i, o, method, opt);
}

/// The full result (LocalSigma with k and ln k) on directions taken as unit: bit for bit
/// local_sigma / eval_with_sigma on the directions they would have normalised to.
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(AssumeUnit, const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                              const CheckedSigmaOptions& opt) {
    return detail::checked_estimate<method, true, false, LocalSigma>(model, i, o, opt, nullptr);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(AssumeUnit, const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                              const CheckedSigmaOptions& opt) {
    return local_sigma<best_method<M>()>(assume_unit, model, i, o, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE LocalSigma local_sigma(AssumeUnit, const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                              Method method, const CheckedSigmaOptions& opt) {
    return detail::runtime_estimate<true, false, LocalSigma>(model, i, o, method, opt, nullptr);
}
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<F> eval_with_sigma(AssumeUnit, const M& model, const Vec3<F>& i,
                                                            const Vec3<F>& o, const CheckedSigmaOptions& opt) {
    return detail::checked_value_and_sigma<method, true, false, LocalSigma>(model, i, o, opt);
}
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE BsdfValueAndSigma<F> eval_with_sigma(AssumeUnit, const M& model, const Vec3<F>& i,
                                                            const Vec3<F>& o, const CheckedSigmaOptions& opt) {
    return eval_with_sigma<best_method<M>()>(assume_unit, model, i, o, opt);
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma — the local 2×2 covariance of a BSDF lobe in the half vector's slope space.
//
// σ describes the lobe along one line (the slice through h); a proposal in half-vector space
// moves h in two dimensions. With i held and o following h (the incident slice of HSLT,
// Kaplanyan et al. 2014), let s = (h_x, h_y)/h_z be the slope of the half vector and m(s) the
// measure of σ (f·cos⁴θh for Measure::slope, f for Measure::bsdf), reduced over the channels
// by the channel weights. Near s the lobe is locally the Gaussian exp(−½(s′ − μ)ᵀP(s′ − μ)) with
// the precision P = −∇² ln m(s); its covariance is Σ = P⁻¹ (docs/math.md §5.8). For a
// Beckmann NDF lobe in the slope measure, m = P22(s) = exp(−sᵀAs)/(π αx αy), A = diag(1/αx²,
// 1/αy²), so P = 2A and Σ = diag(αx², αy²)/2 at every h — the variance of exp(−x²/σ²) is σ²/2,
// and along the radial direction Σ's part equals σ²/2 of the local σ wherever ln m is
// quadratic. The gradient ∇ ln m is returned too: it points to the lobe's peak (the drift of a
// Langevin or Hessian-shaped proposal; Li et al. 2015, Luan et al. 2020).
//
// Methods, as for σ: Method::dual (three second-order dual evaluations of the model's templated
// eval, one per entry of the Hessian), Method::analytic (a model's closed form,
// SlopeHessianBsdf: the NDF lobes), Method::finite_difference (nine evaluations of eval at
// s + δ·(±1, 0, ±1)², for measured tables).
//
// Where P is not positive definite (ln m flat or a saddle along some direction) the result is
// still a covariance: each eigenvalue λ of P gives the variance 1/λ clamped to
// [σ_min²/2, σ_max²/2] along its eigenvector, and λ ≤ 0 gives σ_max²/2 (Status::not_concave).
// Invalid input gives (σ_max²/2)·I and a status, never NaN.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <limits>

#include "local_sigma.hpp"

namespace localsigma {

/// Options of local_covariance. The slice is always the incident one (i held); the measure and
/// the channel reduction are σ's (SigmaOptions); σ_min and σ_max bound the variance along each
/// principal direction to [σ_min²/2, σ_max²/2].
struct CovarianceOptions {
    Measure measure = Measure::slope;
    double sigma_min = 1e-5;
    double sigma_max = 100.0;
    Rgb<double> channel_weights{kLuminanceR, kLuminanceG, kLuminanceB};
    /// Finite-difference step in slope units; 0 picks ε_mach^(1/4)·(1 + |s|) ≈ 1.2e-4·(1 + |s|).
    /// Measured tables want a step of their bins' size (docs/merl.md).
    double fd_step = 0;
};

/// The result of local_covariance.
struct LocalCovariance {
    Mat2 cov{0.0};               ///< Σ in slope space (symmetric, positive definite; fallbacks (σ_max²/2)·I)
    Mat2 precision{0.0};         ///< P = −∇² ln m as estimated (unclamped, possibly indefinite; 0 for errors)
    Vec2<double> gradient{0.0};  ///< ∇ ln m (0 for errors)
    Vec2<double> slope{0.0};     ///< s = (h_x, h_y)/h_z of the configuration
    double t = 0;                ///< tan θh = |s|
    Method method = Method::dual;
    Status status = Status::ok;

    /// True when Σ came from the local fit (possibly clamped), false for not_concave and errors.
    LOCALSIGMA_HOST_DEVICE bool ok() const {
        return status == Status::ok || status == Status::clamped_min || status == Status::clamped_max;
    }
};

/// The best method for the covariance of M: analytic (SlopeHessianBsdf), else dual, else finite
/// differences.
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE constexpr Method best_covariance_method() {
    if constexpr (SlopeHessianBsdf<M>)
        return Method::analytic;
    else if constexpr (DualDifferentiableBsdf<M>)
        return Method::dual;
    else
        return Method::finite_difference;
}

namespace detail {

LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE constexpr bool valid_covariance_options(const CovarianceOptions& o) {
    return valid_bounds(o.sigma_min, o.sigma_max, o.fd_step, o.channel_weights);
}

/// The fallback: Σ = v·I with v = σ_max²/2 (1/2 when the options are invalid), P = 0, ∇ = 0.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void set_covariance_fallback(LocalCovariance& r, Status s,
                                                                      const CovarianceOptions& opt, bool options_ok) {
    const double v = options_ok ? 0.5 * opt.sigma_max * opt.sigma_max : 0.5;
    r.status = s;
    r.cov = Mat2(v, 0.0, 0.0, v);
    r.precision = Mat2(0.0);
    r.gradient = Vec2<double>(0.0);
}

/// The derivatives of ln cos⁴θh = −2 ln(1 + |s|²) in s: gradient −4s/(1 + r²), Hessian
/// −4I/(1 + r²) + 8ssᵀ/(1 + r²)² (the slope measure's own term, added to ln f).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void add_slope_measure(const Vec2<double>& s, double sign, Vec2<double>& grad,
                                                                Mat2& hess) {
    const double w = 1 / (1 + s.x * s.x + s.y * s.y);
    grad += Vec2<double>(-4 * w * s.x, -4 * w * s.y) * sign;
    hess[0][0] += sign * (-4 * w + 8 * w * w * s.x * s.x);
    hess[1][1] += sign * (-4 * w + 8 * w * w * s.y * s.y);
    const double off = sign * 8 * w * w * s.x * s.y;
    hess[0][1] += off;
    hess[1][0] += off;
}

/// o for the half vector of slope (sx, sy) with i held: the reflection of i about
/// h = normalize(sx, sy, 1), or its refraction through h with relative index eta.
template <Scalar S>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Vec3<S> outgoing_of_slope(const Vec3<double>& i, const S& sx, const S& sy,
                                                                   bool refraction, double eta) {
    using std::sqrt;
    const S inv = S(1) / sqrt(S(1) + sx * sx + sy * sy);
    const Vec3<S> h(sx * inv, sy * inv, inv);
    const Vec3<S> is(S(i.x), S(i.y), S(i.z));
    return refraction ? refract_through(is, h, eta) : reflect(is, h);
}

/// The reduced f and its derivatives from one second-order dual evaluation, the outer dual
/// seeded along slope axis a, the inner along b: (m, ∂_a m, ∂_b m, ∂_a∂_b m).
struct DualPass {
    double m = 0, da = 0, db = 0, dab = 0;
};
template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE DualPass covariance_dual_pass(const M& model, const SliceFrame& f,
                                                                       const Vec2<double>& s, int a, int b,
                                                                       const Rgb<double>& w) {
    const Dual2 sx(Dual1(s.x, b == 0 ? 1.0 : 0.0), Dual1(a == 0 ? 1.0 : 0.0, 0.0));
    const Dual2 sy(Dual1(s.y, b == 1 ? 1.0 : 0.0), Dual1(a == 1 ? 1.0 : 0.0, 0.0));
    Vec3<Dual2> o = outgoing_of_slope(f.i, sx, sy, f.refraction, f.eta);
    // The jet sits exactly on the caller's configuration (as slice_point): keep the derivative
    // parts, restore the value.
    set_value(o.x, f.o.x);
    set_value(o.y, f.o.y);
    set_value(o.z, f.o.z);
    const Vec3<Dual2> i(Dual2(f.i.x), Dual2(f.i.y), Dual2(f.i.z));
    const Dual2 m = reduce(model_call::eval(model, i, o), w);
    return {m.v.v, m.d.v, m.v.d, m.d.d};
}

/// The log-jet of the reduced f in slope space: status, ∇ ln m, ∇² ln m, of f·cos⁴θh when
/// slope_measure (a model's closed form), else of f.
struct SlopeLog {
    Status status = Status::ok;
    Vec2<double> grad{0.0};
    Mat2 hess{0.0};
    bool slope_measure = false;
};

LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Status value_status(double m) {
    if (!std::isfinite(m)) return Status::non_finite;
    if (!(m > std::numeric_limits<double>::min())) return Status::zero_value;
    return Status::ok;
}

template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SlopeLog slope_log_dual(const M& model, const SliceFrame& f,
                                                                 const Vec2<double>& s, const CovarianceOptions& opt) {
    SlopeLog g;
    const DualPass xx = covariance_dual_pass(model, f, s, 0, 0, opt.channel_weights);
    g.status = value_status(xx.m);
    if (g.status != Status::ok) return g;
    const DualPass yy = covariance_dual_pass(model, f, s, 1, 1, opt.channel_weights);
    const DualPass xy = covariance_dual_pass(model, f, s, 0, 1, opt.channel_weights);
    const double inv = 1 / xx.m;
    const double lx = xx.da * inv, ly = yy.da * inv;  // (ln m)_a = m_a/m
    g.grad = Vec2<double>(lx, ly);
    // (ln m)_ab = m_ab/m − (m_a/m)(m_b/m)
    g.hess[0][0] = xx.dab * inv - lx * lx;
    g.hess[1][1] = yy.dab * inv - ly * ly;
    g.hess[0][1] = g.hess[1][0] = xy.dab * inv - lx * ly;
    return g;
}

template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SlopeLog slope_log_analytic(const M& model, const SliceFrame& f,
                                                                     const Vec2<double>& s,
                                                                     const CovarianceOptions& opt) {
    SlopeLog g;
    const SlopeLogJet2 j = model_call::slope_log_hessian(model, f.i, s);
    g.status = value_status(reduce(j.f, opt.channel_weights));
    if (g.status != Status::ok) return g;
    g.grad = j.grad;
    g.hess = j.hess;
    g.slope_measure = true;  // the hook gives ln(f·cos⁴θh)
    return g;
}

/// Central differences of ln m in s with step δ: ∂_a ≈ Δ/2δ, ∂_aa ≈ (L₊ − 2L₀ + L₋)/δ²,
/// ∂_xy ≈ (L₊₊ − L₊₋ − L₋₊ + L₋₋)/4δ², each L − L₀ taken as the logarithm of a ratio of values.
template <class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SlopeLog slope_log_fd(const M& model, const SliceFrame& f,
                                                               const Vec2<double>& s, const CovarianceOptions& opt) {
    SlopeLog g;
    const double m0 = reduce(model_call::eval(model, f.i, f.o), opt.channel_weights);
    g.status = value_status(m0);
    if (g.status != Status::ok) return g;
    const double d =
        opt.fd_step > 0 ? opt.fd_step : 1.220703125e-4 * (1 + std::sqrt(s.x * s.x + s.y * s.y));  // ε^(1/4) = 2^-13
    double l[3][3];  // l[a][b] = ln(m(s + δ(a − 1, b − 1))/m0)
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            if (a == 1 && b == 1) {
                l[a][b] = 0;
                continue;
            }
            const Vec3<double> o = outgoing_of_slope(f.i, s.x + d * (a - 1), s.y + d * (b - 1), f.refraction, f.eta);
            const double mp = reduce(model_call::eval(model, f.i, o), opt.channel_weights);
            if (!std::isfinite(mp) || !(mp > std::numeric_limits<double>::min())) {
                g.status = Status::non_finite;  // a stencil point off the lobe's domain (o past the horizon)
                return g;
            }
            l[a][b] = std::log(mp / m0);
        }
    const double inv_d2 = 1 / (d * d);
    g.grad = Vec2<double>((l[2][1] - l[0][1]) / (2 * d), (l[1][2] - l[1][0]) / (2 * d));
    g.hess[0][0] = (l[2][1] + l[0][1]) * inv_d2;
    g.hess[1][1] = (l[1][2] + l[1][0]) * inv_d2;
    g.hess[0][1] = g.hess[1][0] = (l[2][2] - l[2][0] - l[0][2] + l[0][0]) * (0.25 * inv_d2);
    return g;
}

/// The variance 1/λ of a principal direction clamped to [vmin, vmax] (λ ≤ 0: vmax), updating
/// the status: not_concave outranks the clamps, clamped_max outranks clamped_min.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE double clamped_variance(double lambda, double vmin, double vmax,
                                                                 Status& status) {
    if (!(lambda > 0)) {
        status = Status::not_concave;
        return vmax;
    }
    const double var = 1 / lambda;
    if (!(var >= vmin)) {
        if (status == Status::ok) status = Status::clamped_min;
        return vmin;
    }
    if (!(var <= vmax)) {
        if (status != Status::not_concave) status = Status::clamped_max;
        return vmax;
    }
    return var;
}

/// Σ from P = −H: the inverse where both eigenvalues give variances inside the bounds,
/// otherwise the eigen-decomposition with each variance clamped (λ ≤ 0: σ_max²/2).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE void finish_covariance(LocalCovariance& r, const SlopeLog& g,
                                                                const CovarianceOptions& opt) {
    const double a = -g.hess[0][0], c = -g.hess[1][1], b = -0.5 * (g.hess[0][1] + g.hess[1][0]);
    if (!(std::isfinite(a) && std::isfinite(b) && std::isfinite(c) && std::isfinite(g.grad.x) &&
          std::isfinite(g.grad.y))) {
        set_covariance_fallback(r, Status::non_finite, opt, true);
        return;
    }
    r.precision = Mat2(a, b, b, c);
    r.gradient = g.grad;
    const double vmin = 0.5 * opt.sigma_min * opt.sigma_min, vmax = 0.5 * opt.sigma_max * opt.sigma_max;
    const SymmetricEigen2 eig = symmetric_eigen2(r.precision);
    const double det = a * c - b * b;
    if (eig.l2 > 0 && det > 0 && 1 / eig.l1 >= vmin && 1 / eig.l2 <= vmax) {
        const double id = 1 / det;
        r.cov = Mat2(c * id, -b * id, -b * id, a * id);
        r.status = Status::ok;
        return;
    }
    Status status = Status::ok;
    const double v1 = clamped_variance(eig.l1, vmin, vmax, status), v2 = clamped_variance(eig.l2, vmin, vmax, status);
    const Vec2<double> e1 = eig.e1, e2 = eig.e2;
    r.cov[0][0] = v1 * e1.x * e1.x + v2 * e2.x * e2.x;
    r.cov[1][1] = v1 * e1.y * e1.y + v2 * e2.y * e2.y;
    r.cov[0][1] = r.cov[1][0] = v1 * e1.x * e1.y + v2 * e2.x * e2.y;
    r.status = status;
}

/// One estimate with the method fixed at compile time (supported by M).
template <Method method, class M>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE LocalCovariance covariance_estimate(const M& model, Vec3<double> i,
                                                                             Vec3<double> o,
                                                                             const CovarianceOptions& opt) {
    LocalCovariance r;
    r.method = method;
    if (!valid_covariance_options(opt)) {
        set_covariance_fallback(r, Status::invalid_options, opt, false);
        return r;
    }
    double eta = 0;
    if constexpr (TransmissiveBsdf<M>) eta = model_call::transmission_eta(model);
    const bool two_sided = eta > 0;
    const Status si = prepare_direction(i, two_sided), so = prepare_direction(o, two_sided);
    if (si != Status::ok || so != Status::ok) {
        set_covariance_fallback(r,
                                si == Status::invalid_direction || so == Status::invalid_direction
                                    ? Status::invalid_direction
                                    : Status::below_horizon,
                                opt, true);
        return r;
    }
    const SliceFrame f = two_sided ? make_slice_frame(i, o, eta) : make_slice_frame(i, o);
    if (!(f.h.z > 0)) {  // a horizontal generalised half vector: no slope
        set_covariance_fallback(r, Status::non_finite, opt, true);
        return r;
    }
    r.slope = Vec2<double>(f.h.x / f.h.z, f.h.y / f.h.z);
    r.t = f.t;
    SlopeLog g;
    if constexpr (method == Method::analytic)
        g = slope_log_analytic(model, f, r.slope, opt);
    else if constexpr (method == Method::dual)
        g = slope_log_dual(model, f, r.slope, opt);
    else
        g = slope_log_fd(model, f, r.slope, opt);
    if (g.status != Status::ok) {
        set_covariance_fallback(r, g.status, opt, true);
        return r;
    }
    // the measure's own term where g lacks (slope measure) or carries (bsdf measure) it
    if ((opt.measure == Measure::slope) != g.slope_measure)
        add_slope_measure(r.slope, g.slope_measure ? -1.0 : 1.0, g.grad, g.hess);
    finish_covariance(r, g, opt);
    return r;
}

template <Method method, class M>
inline constexpr bool covariance_method_supported = method == Method::finite_difference ||
                                                    (method == Method::dual && DualDifferentiableBsdf<M>) ||
                                                    (method == Method::analytic && SlopeHessianBsdf<M>);

/// The method chosen at run time; an AnyBsdf (VisitableBsdf) is visited once and its held
/// model's own estimator runs (host code only). method_given false: the best method of the held
/// model.
template <class M>
LOCALSIGMA_HOST_DEVICE LocalCovariance covariance_runtime(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                                          Method method, bool method_given,
                                                          const CovarianceOptions& opt) {
    if constexpr (VisitableBsdf<M>) {
#if LOCALSIGMA_DEVICE_PASS
        return host_only_model_in_device_code<LocalCovariance>();
#else
        return std::visit([&](const auto& held) { return covariance_runtime(held, i, o, method, method_given, opt); },
                          model.variant());
#endif
    } else {
        if (!method_given) method = best_covariance_method<M>();
        switch (method) {
            case Method::analytic:
                if constexpr (SlopeHessianBsdf<M>) return covariance_estimate<Method::analytic>(model, i, o, opt);
                break;
            case Method::dual:
                if constexpr (DualDifferentiableBsdf<M>) return covariance_estimate<Method::dual>(model, i, o, opt);
                break;
            case Method::finite_difference:
                return covariance_estimate<Method::finite_difference>(model, i, o, opt);
        }
        LocalCovariance r;
        r.method = method;
        const bool ok = valid_covariance_options(opt);
        set_covariance_fallback(r, ok ? Status::unsupported_method : Status::invalid_options, opt, ok);
        return r;
    }
}

}  // namespace detail

/// The local covariance of `model` at (i, o) in the half vector's slope space, the method fixed
/// at compile time (a method M lacks is a compile error). Directions in the shading frame, both
/// pointing away from the surface, need not be unit; float or double. Never NaN; see Status.
template <Method method, Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE LocalCovariance local_covariance(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                        const CovarianceOptions& opt = {}) {
    static_assert(detail::covariance_method_supported<method, M> || detail::VisitableBsdf<M>,
                  "localsigma: local_covariance<Method::analytic> needs the model's slope_log_hessian (concept "
                  "SlopeHessianBsdf); Method::dual needs eval templated on the scalar (DualDifferentiableBsdf). "
                  "Use best_covariance_method<M>() or the run-time Method argument.");
    if constexpr (detail::VisitableBsdf<M>)
        return detail::covariance_runtime(model, vec_cast<double>(i), vec_cast<double>(o), method, true, opt);
    else if constexpr (detail::covariance_method_supported<method, M>)
        return detail::covariance_estimate<method>(model, vec_cast<double>(i), vec_cast<double>(o), opt);
    else
        return LocalCovariance{};
}

/// Same, with the best method the model supports (for an AnyBsdf: the held model's best).
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE LocalCovariance local_covariance(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                        const CovarianceOptions& opt = {}) {
    return detail::covariance_runtime(model, vec_cast<double>(i), vec_cast<double>(o), Method::dual, false, opt);
}

/// The method chosen at run time: a method the model does not support gives
/// Status::unsupported_method (Σ = (σ_max²/2)·I).
template <Bsdf M, std::floating_point F>
LOCALSIGMA_HOST_DEVICE LocalCovariance local_covariance(const M& model, const Vec3<F>& i, const Vec3<F>& o,
                                                        Method method, const CovarianceOptions& opt = {}) {
    return detail::covariance_runtime(model, vec_cast<double>(i), vec_cast<double>(o), method, true, opt);
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

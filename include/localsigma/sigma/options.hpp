// localsigma — options, result and status of the local σ estimators.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <limits>
#include <string_view>

#include "../core/slice.hpp"

namespace localsigma {

/// How the derivative along the slice is obtained.
enum class Method {
    analytic,           ///< the model's closed-form jets (AnalyticBsdf)
    dual,               ///< forward-mode Dual<T> through the model's templated eval
    finite_difference,  ///< central differences of ln f (any Bsdf, incl. measured data)
};

/// Which quantity is fitted by the local Gaussian k·exp(−t²/σ²).
enum class Measure {
    slope,  ///< f·cos⁴θh: the density in slope space (default; a Beckmann NDF gives σ = α exactly)
    bsdf,   ///< f itself (the paper's Eq. 3)
};

enum class Status {
    ok,                  ///< σ estimated and inside [σ_min, σ_max]
    clamped_min,         ///< estimate below σ_min, σ = σ_min
    clamped_max,         ///< estimate above σ_max, σ = σ_max
    not_decreasing,      ///< f grows with t or is flat: no local Gaussian; σ = σ_max (fallback)
    invalid_direction,   ///< NaN/inf component or zero-length direction; σ = σ_max, k = 0
    below_horizon,       ///< a direction at or below the horizon (z ≤ 0 after normalising); σ = σ_max, k = 0
    zero_value,          ///< f = 0 (or not representable) at the configuration; σ = σ_max, k = 0
    non_finite,          ///< the model returned NaN/inf value or derivative; σ = σ_max, k = 0
    unsupported_method,  ///< Method::analytic/dual requested for a model that lacks it; σ = σ_max, k = 0
    invalid_options,     ///< σ_min/σ_max/weights/step not finite, not positive or not ordered; σ = σ_max or 1
    not_concave,         ///< local_covariance: ln m does not fall off along some direction (flat or a saddle);
                         ///< that direction's variance is σ_max²/2 (sigma/covariance.hpp)
};

struct SigmaOptions {
    Slice slice = Slice::difference;
    Measure measure = Measure::slope;
    double sigma_min = 1e-5;
    double sigma_max = 100.0;
    /// RGB → scalar reduction of f before fitting (default: Rec. 709 luminance).
    Rgb<double> channel_weights{kLuminanceR, kLuminanceG, kLuminanceB};
    /// Below this t the curvature form σ² = −u″/g″ replaces −u′/g′ (docs/math.md §4), for the
    /// analytic and dual methods. The first-order form stays exact to rounding down to t ≈ 1e-12
    /// (the jets are consistent with the configuration), so only t ≈ 0 needs the limit.
    double t_switch = 1e-9;
    /// The same for finite differences, whose first-order ratio loses ~ε_mach·|ln f|/(δ·t)
    /// relative accuracy as t → 0.
    double fd_t_switch = 1e-4;
    /// Finite-difference step in ε (radians of θh); 0 picks cbrt(ε_mach) for first and
    /// ε_mach^(1/4) for second differences.
    double fd_step = 0;

    /// These options validated once, for the estimators' hot path: local_sigma and
    /// eval_with_sigma called with the result skip the per-call check of every field (the
    /// result's `valid()` says what that check gave; invalid options still give
    /// Status::invalid_options). Build it once, outside the loop over vertices.
    LOCALSIGMA_HOST_DEVICE constexpr class CheckedSigmaOptions checked() const;
};

namespace detail {
/// The checks every estimator's options share: 0 < σ_min ≤ σ_max < ∞, the finite-difference step
/// finite and ≥ 0, the weights finite, ≥ 0 and not all 0.
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE constexpr bool valid_bounds(double sigma_min, double sigma_max, double fd_step,
                                                                     const Rgb<double>& w) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    return (sigma_min > 0) & (sigma_max >= sigma_min) & (sigma_max < inf) & (fd_step >= 0) & (fd_step < inf) &
           (w.x >= 0) & (w.x < inf) & (w.y >= 0) & (w.y < inf) & (w.z >= 0) & (w.z < inf) & ((w.x + w.y + w.z) > 0);
}
/// Whether the options are usable: σ_min > 0, σ_min ≤ σ_max < ∞, t_switch, fd_t_switch, fd_step
/// finite and ≥ 0, weights finite, ≥ 0 and not all 0. Branch-free: `x >= 0 & x < ∞` is false for
/// NaN and ±∞, so no separate isfinite is needed (σ_min is finite by σ_min ≤ σ_max < ∞).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE constexpr bool valid_options(const SigmaOptions& o) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    return valid_bounds(o.sigma_min, o.sigma_max, o.fd_step, o.channel_weights) & (o.t_switch >= 0) &
           (o.t_switch < inf) & (o.fd_t_switch >= 0) & (o.fd_t_switch < inf);
}
}  // namespace detail

/// SigmaOptions with the result of their validation, made by SigmaOptions::checked(). Immutable,
/// so the check cannot go stale.
class CheckedSigmaOptions {
public:
    LOCALSIGMA_HOST_DEVICE constexpr const SigmaOptions& options() const { return opt_; }
    /// Whether the options passed the check (otherwise every estimate is Status::invalid_options).
    LOCALSIGMA_HOST_DEVICE constexpr bool valid() const { return valid_; }

private:
    friend struct SigmaOptions;
    LOCALSIGMA_HOST_DEVICE constexpr explicit CheckedSigmaOptions(const SigmaOptions& o)
        : opt_(o), valid_(detail::valid_options(o)) {}
    SigmaOptions opt_;
    bool valid_;
};

LOCALSIGMA_HOST_DEVICE constexpr CheckedSigmaOptions SigmaOptions::checked() const {
    return CheckedSigmaOptions(*this);
}

struct LocalSigma {
    double sigma = 0;       ///< clamped local Beckmann roughness
    double sigma2 = 0;      ///< sigma²
    double sigma2_raw = 0;  ///< unclamped estimate −u′/g′ (or −u″/g″); may be ≤ 0 or ±inf, never NaN
    double k = 0;           ///< amplitude of the local Gaussian in the chosen measure (may overflow to +inf)
    double ln_k = -std::numeric_limits<double>::infinity();  ///< ln k (finite when status is ok/clamped)
    double t = 0;                                            ///< tan θh of the configuration
    Method method = Method::dual;
    Status status = Status::ok;

    /// True when σ came from the local fit (possibly clamped), false for fallbacks and errors.
    LOCALSIGMA_HOST_DEVICE bool ok() const {
        return status == Status::ok || status == Status::clamped_min || status == Status::clamped_max;
    }
};

/// σ alone (local_sigma_only, eval_with_sigma_only): the fields of LocalSigma that do not need
/// k. What is not asked is not computed: no logarithm of f for ln k, no exponential for k.
struct SigmaOnly {
    double sigma = 0;       ///< clamped local Beckmann roughness (σ_max for fallbacks, as LocalSigma)
    double sigma2 = 0;      ///< sigma²
    double sigma2_raw = 0;  ///< unclamped estimate; may be ≤ 0 or ±inf, never NaN
    double t = 0;           ///< tan θh of the configuration
    Method method = Method::dual;
    Status status = Status::ok;
    LOCALSIGMA_HOST_DEVICE bool ok() const {
        return status == Status::ok || status == Status::clamped_min || status == Status::clamped_max;
    }
};

/// The tag of the unit-direction entries (local_sigma, local_sigma_only, eval_with_sigma,
/// eval_with_sigma_only called with `assume_unit` first). Precondition: i and o are unit length
/// to rounding (|‖v‖² − 1| ≤ 1e-6), finite, and in the model's local shading frame. The entry
/// skips the normalisation and the finiteness checks; it still rejects directions at or below
/// the horizon (Status::below_horizon). The precondition is checked in debug builds (assert); a
/// violated one in a release build gives a σ for the directions as given, or Status::non_finite
/// for NaN components — never NaN.
struct AssumeUnit {
    explicit AssumeUnit() = default;
};
inline constexpr AssumeUnit assume_unit{};

constexpr std::string_view to_string(Status s) {
    switch (s) {
        case Status::ok:
            return "ok";
        case Status::clamped_min:
            return "clamped_min";
        case Status::clamped_max:
            return "clamped_max";
        case Status::not_decreasing:
            return "not_decreasing";
        case Status::invalid_direction:
            return "invalid_direction";
        case Status::below_horizon:
            return "below_horizon";
        case Status::zero_value:
            return "zero_value";
        case Status::non_finite:
            return "non_finite";
        case Status::unsupported_method:
            return "unsupported_method";
        case Status::invalid_options:
            return "invalid_options";
        case Status::not_concave:
            return "not_concave";
    }
    return "unknown";
}
constexpr std::string_view to_string(Method m) {
    switch (m) {
        case Method::analytic:
            return "analytic";
        case Method::dual:
            return "dual";
        case Method::finite_difference:
            return "finite_difference";
    }
    return "unknown";
}
constexpr std::string_view to_string(Slice s) { return s == Slice::difference ? "difference" : "incident"; }
constexpr std::string_view to_string(Measure m) { return m == Measure::slope ? "slope" : "bsdf"; }

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

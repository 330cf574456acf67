// localsigma — the scalar concept and the math vocabulary every model is written in.
//
// Models are written once, for any Scalar S: float, double, Dual<double>, Dual<Dual<double>>.
// Inside namespace localsigma an unqualified call such as sqrt(x) finds the std function for
// built-in types (the using-declarations below) and the Dual rule by argument-dependent lookup.
#pragma once

#include "config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <concepts>
#include <numbers>

#include "dual.hpp"

namespace localsigma {

/// A type the models can be evaluated with.
template <class S>
concept Scalar = std::floating_point<S> ||(is_dual_v<S>&& std::floating_point<base_scalar_t<S>>);

using std::abs;
using std::acos;
using std::asin;
using std::atan;
using std::atan2;
using std::cbrt;
using std::cos;
using std::erf;
using std::erfc;
using std::exp;
using std::expm1;
using std::fabs;
using std::fmax;
using std::fmin;
using std::isfinite;
using std::isnan;
using std::log;
using std::log1p;
using std::pow;
using std::sin;
using std::sqrt;
using std::tan;

/// Branch-free selection that keeps the derivative of the chosen branch. Both branches are
/// evaluated (they must be finite: guard their inputs), exactly as Mitsuba's dr::select.
template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr S select(bool condition, const S& if_true, const S& if_false) {
    return condition ? if_true : if_false;
}

/// max(x, lo) on values, derivative of the chosen side (0 when clamped).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr S clamp_below(const S& x, base_scalar_t<S> lo) {
    return value_of(x) < lo ? S(lo) : x;
}

/// sqrt(max(x, 0)): for quantities that are ≥ 0 mathematically but may round below 0.
/// Where clamped the result is the constant 0 (sqrt of a clamped dual would be 0/0 in its
/// derivative).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr S safe_sqrt(const S& x) {
    return value_of(x) > 0 ? S(sqrt(x)) : S(0);
}

template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr S sqr(const S& x) {
    return x * x;
}

template <Scalar S>
inline constexpr base_scalar_t<S> pi_v = std::numbers::pi_v<base_scalar_t<S>>;

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma — forward-mode dual numbers.
//
// Dual<T> = v + d·ε with ε² = 0 carries a value and one directional derivative. Nesting,
// Dual<Dual<double>>, carries a second derivative: seeding x = ((x0, 1), (1, 0)) gives
// f(x) = ((f, f'), (f', f'')).
//
// Every rule is a free function found by argument-dependent lookup, with its derivation in a
// one-line comment (the pattern of Ceres' jet.h). Awkward points are handled case by case:
// sqrt and pow at 0 have an infinite derivative; we return it as the IEEE result of the
// formula, and the callers (localsigma's estimators) never evaluate there (see docs/math.md §2).
#pragma once

#include "config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <concepts>
#include <limits>
#include <numbers>
#include <type_traits>

namespace localsigma {

template <class T>
struct Dual;

namespace detail {
template <class T>
struct is_dual : std::false_type {};
template <class T>
struct is_dual<Dual<T>> : std::true_type {};

// The innermost built-in floating-point type of a (possibly nested) dual.
template <class T>
struct base_scalar {
    using type = T;
};
template <class T>
struct base_scalar<Dual<T>> {
    using type = typename base_scalar<T>::type;
};
}  // namespace detail

template <class T>
inline constexpr bool is_dual_v = detail::is_dual<T>::value;

template <class T>
using base_scalar_t = typename detail::base_scalar<T>::type;

/// A forward-mode dual number v + d·ε (ε² = 0). T is float, double or another Dual.
template <class T>
struct Dual {
    using value_type = T;
    T v;  ///< value
    T d;  ///< derivative along the seeded direction

    /// Trivial (uninitialised, like double) so that Dual can live in GLM's vector unions;
    /// `Dual<T>{}` value-initialises to zero.
    Dual() = default;
    /// A constant: derivative 0. Implicit so that `Dual<T>(2) * x` and mixed arithmetic read
    /// like the scalar code they replace.
    template <class U>
    requires std::is_arithmetic_v<U> || std::same_as<U, T> LOCALSIGMA_HOST_DEVICE constexpr Dual(U value)
        : v(static_cast<T>(value)), d(0) {}
    LOCALSIGMA_HOST_DEVICE constexpr Dual(T value, T derivative) : v(value), d(derivative) {}

    constexpr Dual& operator+=(const Dual& b) {
        v += b.v;
        d += b.d;
        return *this;
    }
    constexpr Dual& operator-=(const Dual& b) {
        v -= b.v;
        d -= b.d;
        return *this;
    }
    constexpr Dual& operator*=(const Dual& b) {
        *this = *this * b;
        return *this;
    }
    constexpr Dual& operator/=(const Dual& b) {
        *this = *this / b;
        return *this;
    }

    // Arithmetic (each a one-line rule).
    // (a + b)' = a' + b'
    LOCALSIGMA_HOST_DEVICE friend constexpr Dual operator+(const Dual& a, const Dual& b) {
        return {a.v + b.v, a.d + b.d};
    }
    // (a − b)' = a' − b'
    LOCALSIGMA_HOST_DEVICE friend constexpr Dual operator-(const Dual& a, const Dual& b) {
        return {a.v - b.v, a.d - b.d};
    }
    LOCALSIGMA_HOST_DEVICE friend constexpr Dual operator-(const Dual& a) { return {-a.v, -a.d}; }
    LOCALSIGMA_HOST_DEVICE friend constexpr Dual operator+(const Dual& a) { return a; }
    // (ab)' = a'b + ab'
    LOCALSIGMA_HOST_DEVICE friend constexpr Dual operator*(const Dual& a, const Dual& b) {
        return {a.v * b.v, a.d * b.v + a.v * b.d};
    }
    // (a/b)' = (a' − (a/b)·b')/b
    LOCALSIGMA_HOST_DEVICE friend constexpr Dual operator/(const Dual& a, const Dual& b) {
        const T q = a.v / b.v;
        return {q, (a.d - q * b.d) / b.v};
    }
    // Comparisons look at values only. A comparison selects a branch; it never carries a
    // derivative, so branch-dependent code must use select() on both branches (core/scalar.hpp).
    friend constexpr bool operator==(const Dual& a, const Dual& b) { return a.v == b.v; }
    friend constexpr auto operator<=>(const Dual& a, const Dual& b) { return a.v <=> b.v; }
};

/// The value part, recursively: value_of(Dual<Dual<double>>) is a double.
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr base_scalar_t<T> value_of(const T& x) {
    if constexpr (is_dual_v<T>)
        return value_of(x.v);
    else
        return x;
}

/// Replace the innermost value of x, keeping every derivative part.
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr void set_value(T& x, base_scalar_t<T> value) {
    if constexpr (is_dual_v<T>)
        set_value(x.v, value);
    else
        x = value;
}

// ---- elementary functions: f(a + a'ε) = f(a) + f'(a)·a'ε --------------------------------
// sqrt(a)' = a'/(2 sqrt a)    (infinite at a = 0: IEEE result, see header comment)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> sqrt(const Dual<T>& a) {
    using std::sqrt;
    const T s = sqrt(a.v);
    return {s, a.d / (T(2) * s)};
}
// cbrt(a)' = a'/(3 cbrt(a)²)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> cbrt(const Dual<T>& a) {
    using std::cbrt;
    const T s = cbrt(a.v);
    return {s, a.d / (T(3) * s * s)};
}
// exp(a)' = exp(a)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> exp(const Dual<T>& a) {
    using std::exp;
    const T e = exp(a.v);
    return {e, e * a.d};
}
// expm1(a)' = exp(a)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> expm1(const Dual<T>& a) {
    using std::exp;
    using std::expm1;
    return {expm1(a.v), exp(a.v) * a.d};
}
// log(a)' = a'/a
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> log(const Dual<T>& a) {
    using std::log;
    return {log(a.v), a.d / a.v};
}
// log1p(a)' = a'/(1 + a)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> log1p(const Dual<T>& a) {
    using std::log1p;
    return {log1p(a.v), a.d / (T(1) + a.v)};
}
// sin(a)' = cos(a)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> sin(const Dual<T>& a) {
    using std::cos;
    using std::sin;
    return {sin(a.v), cos(a.v) * a.d};
}
// cos(a)' = −sin(a)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> cos(const Dual<T>& a) {
    using std::cos;
    using std::sin;
    return {cos(a.v), -sin(a.v) * a.d};
}
// tan(a)' = (1 + tan²a)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> tan(const Dual<T>& a) {
    using std::tan;
    const T t = tan(a.v);
    return {t, (T(1) + t * t) * a.d};
}
// asin(a)' = a'/sqrt(1 − a²)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> asin(const Dual<T>& a) {
    using std::asin;
    using std::sqrt;
    return {asin(a.v), a.d / sqrt(T(1) - a.v * a.v)};
}
// acos(a)' = −a'/sqrt(1 − a²)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> acos(const Dual<T>& a) {
    using std::acos;
    using std::sqrt;
    return {acos(a.v), -a.d / sqrt(T(1) - a.v * a.v)};
}
// atan(a)' = a'/(1 + a²)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> atan(const Dual<T>& a) {
    using std::atan;
    return {atan(a.v), a.d / (T(1) + a.v * a.v)};
}
// atan2(y, x)' = (x·y' − y·x')/(x² + y²)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> atan2(const Dual<T>& y, const Dual<T>& x) {
    using std::atan2;
    return {atan2(y.v, x.v), (x.v * y.d - y.v * x.d) / (x.v * x.v + y.v * y.v)};
}
// erf(a)' = 2/√π·exp(−a²)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> erf(const Dual<T>& a) {
    using std::erf;
    using std::exp;
    return {erf(a.v), T(2 * std::numbers::inv_sqrtpi_v<base_scalar_t<T>>) * exp(-a.v * a.v) * a.d};
}
// erfc(a)' = −2/√π·exp(−a²)·a'
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> erfc(const Dual<T>& a) {
    using std::erfc;
    using std::exp;
    return {erfc(a.v), T(-2 * std::numbers::inv_sqrtpi_v<base_scalar_t<T>>) * exp(-a.v * a.v) * a.d};
}
// erfc(a) when e = exp(−a·a) is already known at the same nesting level: erfc′ reuses it
// (bit for bit the numbers of erfc(a), one exponential fewer per nesting level).
template <class S>
LOCALSIGMA_HOST_DEVICE constexpr S erfc_with_exp(const S& a, const S& e) {
    if constexpr (is_dual_v<S>) {
        using T = typename S::value_type;
        return {erfc_with_exp(a.v, e.v), T(-2 * std::numbers::inv_sqrtpi_v<base_scalar_t<T>>) * e.v * a.d};
    } else {
        using std::erfc;
        return erfc(a);
    }
}
// |a|' = sign(a)·a'   (at a = 0 we take the right derivative +a', a documented convention)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> abs(const Dual<T>& a) {
    return a.v < T(0) ? -a : a;
}
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> fabs(const Dual<T>& a) {
    return abs(a);
}
// (a^b)' for a constant exponent b: b·a^(b−1)·a'   (a = 0: value 0, derivative 0 for b > 1,
// the IEEE result otherwise)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> pow(const Dual<T>& a, base_scalar_t<T> b) {
    using std::pow;
    // The exponent stays a plain number at every nesting level (pow(a.v, b), not pow(a.v, T(b)),
    // which would take the dual-exponent rule exp(b·ln a) and fail for a ≤ 0).
    const T p = pow(a.v, b);
    const T dp = (b == base_scalar_t<T>(1))                 ? T(1)
                 : (a.v == T(0) && b > base_scalar_t<T>(1)) ? T(0)
                                                            : T(b) * pow(a.v, b - 1);
    return {p, dp * a.d};
}
// (a^b)' for a dual exponent: a^b·(b'·ln a + b·a'/a)   (a > 0 required)
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> pow(const Dual<T>& a, const Dual<T>& b) {
    return exp(b * log(a));
}
// fmin/fmax pick the branch by value and carry the chosen branch's derivative; like std::fmin
// and std::fmax a NaN argument is ignored when the other is a number.
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> fmin(const Dual<T>& a, const Dual<T>& b) {
    return (b.v < a.v || value_of(a) != value_of(a)) ? b : a;
}
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> fmax(const Dual<T>& a, const Dual<T>& b) {
    return (b.v > a.v || value_of(a) != value_of(a)) ? b : a;
}
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr bool isfinite(const Dual<T>& a) {
    using std::isfinite;
    return isfinite(a.v) && isfinite(a.d);
}
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr bool isnan(const Dual<T>& a) {
    using std::isnan;
    return isnan(a.v) || isnan(a.d);
}

}  // namespace localsigma

// GLM's geometric functions (length, normalize, dot, cross) static_assert is_iec559 and call
// sqrt unqualified; with this specialisation they accept Dual<T> and find our sqrt by ADL.
template <class T>
class std::numeric_limits<localsigma::Dual<T>> : public std::numeric_limits<T> {
public:
    LOCALSIGMA_HOST_DEVICE static constexpr localsigma::Dual<T> min() noexcept { return std::numeric_limits<T>::min(); }
    LOCALSIGMA_HOST_DEVICE static constexpr localsigma::Dual<T> max() noexcept { return std::numeric_limits<T>::max(); }
    LOCALSIGMA_HOST_DEVICE static constexpr localsigma::Dual<T> lowest() noexcept {
        return std::numeric_limits<T>::lowest();
    }
    LOCALSIGMA_HOST_DEVICE static constexpr localsigma::Dual<T> epsilon() noexcept {
        return std::numeric_limits<T>::epsilon();
    }
    LOCALSIGMA_HOST_DEVICE static constexpr localsigma::Dual<T> infinity() noexcept {
        return std::numeric_limits<T>::infinity();
    }
    LOCALSIGMA_HOST_DEVICE static constexpr localsigma::Dual<T> quiet_NaN() noexcept {
        return std::numeric_limits<T>::quiet_NaN();
    }
};

namespace localsigma {
/// Jet of a 1-D function: given f, f′, f″ at value_of(x), return f(x) carrying x's
/// derivatives (chain rule; the second-order form is f(x)″ = f″·x′² + f′·x″). This is how the
/// analytic σ method applies hand-derived derivatives of a model's factors.
template <std::floating_point T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<T> chain(const Dual<T>& x, T f0, T f1, T /*f2*/ = T(0)) {
    return {f0, f1 * x.d};
}
template <std::floating_point T>
LOCALSIGMA_HOST_DEVICE constexpr Dual<Dual<T>> chain(const Dual<Dual<T>>& x, T f0, T f1, T f2) {
    // x = (p, q) with p = (p0, p1): f(x) = (f(p), f′(p)·q), f(p) = (f0, f1 p1), f′(p) = (f1, f2 p1)
    return {Dual<T>(f0, f1 * x.v.d), Dual<T>(f1, f2 * x.v.d) * x.d};
}
}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

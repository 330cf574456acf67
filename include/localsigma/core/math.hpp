// localsigma — general numerical maths shared by the models: special functions and quadrature.
//
// Everything here is on double (these are set-up and sampling tools, not part of a derivative
// chain) except chebyshev_sum, which takes any Scalar so that derivatives flow through a fitted
// table; it lives in namespace localsigma::detail: it is not a public API, but it is the one
// implementation the models (bsdf/) and the tests use.
//   * erfinv                          — inverse error function (Giles 2010 + Newton)
//   * gamma_p, gamma_q, gamma_p_inv   — regularised incomplete gamma and the Gamma(a, 1) quantile
//   * gauss_legendre<N>, gauss_legendre01 — N-point Gauss–Legendre rules on [−1, 1] and [0, 1]
//   * chebyshev_node, chebyshev_fit   — Chebyshev interpolation of a tabulated function
//   * chebyshev_sum                   — a Chebyshev series by Clenshaw's recurrence
//   * r2_point                        — Roberts' R2 low-discrepancy sequence on [0, 1)²
#pragma once

#include "config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

namespace localsigma {
namespace detail {

// ---------------------------------------------------------------------------------------------
// Inverse error function
// ---------------------------------------------------------------------------------------------
/// Inverse error function to full double precision: Giles' single-precision approximation
/// ("Approximating the erfinv function", GPU Computing Gems, 2010) refined by two Newton steps
/// on erf(x) − y (erf′ = 2/√π·exp(−x²)).
LOCALSIGMA_HOST_DEVICE inline double erfinv(double y) {
    if (!(y > -1.0)) return -INFINITY;
    if (!(y < 1.0)) return INFINITY;
    double w = -std::log((1.0 - y) * (1.0 + y)), p;
    if (w < 5.0) {
        w -= 2.5;
        p = 2.81022636e-08;
        p = 3.43273939e-07 + p * w;
        p = -3.5233877e-06 + p * w;
        p = -4.39150654e-06 + p * w;
        p = 0.00021858087 + p * w;
        p = -0.00125372503 + p * w;
        p = -0.00417768164 + p * w;
        p = 0.246640727 + p * w;
        p = 1.50140941 + p * w;
    } else {
        w = std::sqrt(w) - 3.0;
        p = -0.000200214257;
        p = 0.000100950558 + p * w;
        p = 0.00134934322 + p * w;
        p = -0.00367342844 + p * w;
        p = 0.00573950773 + p * w;
        p = -0.0076224613 + p * w;
        p = 0.00943887047 + p * w;
        p = 1.00167406 + p * w;
        p = 2.83297682 + p * w;
    }
    double x = p * y;
    for (int k = 0; k < 2; ++k) {
        const double err = std::erf(x) - y;
        x -= err / (2.0 * std::numbers::inv_sqrtpi * std::exp(-x * x));
    }
    return x;
}

// ---------------------------------------------------------------------------------------------
// Regularised incomplete gamma P(a, x), Q(a, x) and the inverse of P
// ---------------------------------------------------------------------------------------------
/// ln(x^a e^{−x}/Γ(a)): the common prefactor of the series and the continued fraction.
inline double gamma_log_prefactor(double a, double x) { return a * std::log(x) - x - std::lgamma(a); }

/// P(a, x) = γ(a, x)/Γ(a) by its power series (x < a + 1; DLMF 8.11.4, Numerical Recipes §6.2):
/// P = x^a e^{−x}/Γ(a) · Σ_{n≥0} x^n/(a(a+1)…(a+n)).
inline double gamma_p_series(double a, double x) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 100000; ++n) {
        term *= x / (a + n);
        sum += term;
        if (std::abs(term) < std::abs(sum) * 1e-17) break;
    }
    return sum * std::exp(gamma_log_prefactor(a, x));
}
/// Q(a, x) = Γ(a, x)/Γ(a) by Legendre's continued fraction (x ≥ a + 1), evaluated by the modified
/// Lentz method (Press et al., Numerical Recipes, 3rd ed. 2007, §6.2 and §5.2; DLMF 8.9.2).
inline double gamma_q_cf(double a, double x) {
    constexpr double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int n = 1; n < 100000; ++n) {
        const double an = -n * (n - a);
        b += 2.0;
        d = an * d + b;
        if (std::abs(d) < tiny) d = tiny;
        c = b + an / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1.0 / d;
        const double delta = d * c;
        h *= delta;
        if (std::abs(delta - 1.0) < 1e-16) break;
    }
    return std::exp(gamma_log_prefactor(a, x)) * h;
}
/// Regularised lower incomplete gamma P(a, x), a > 0, x ≥ 0.
inline double gamma_p(double a, double x) {
    if (!(x > 0)) return 0.0;
    if (std::isinf(x)) return 1.0;
    return x < a + 1.0 ? gamma_p_series(a, x) : 1.0 - gamma_q_cf(a, x);
}
/// Regularised upper incomplete gamma Q(a, x) = 1 − P(a, x).
inline double gamma_q(double a, double x) {
    if (!(x > 0)) return 1.0;
    if (std::isinf(x)) return 0.0;
    return x < a + 1.0 ? 1.0 - gamma_p_series(a, x) : gamma_q_cf(a, x);
}

/// x with P(a, x) = xi (the quantile of the Gamma(a, 1) distribution), for a > 0, xi ∈ [0, 1).
/// Newton's method on the function that is accurate on each side — P(a, x) − xi for xi ≤ 1/2,
/// (1 − xi) − Q(a, x) above (1 − xi is exact there) — with dP/dx = x^{a−1}e^{−x}/Γ(a), inside a
/// bracket [lo, hi] that every step shrinks; a step leaving the bracket is replaced by bisection
/// (geometric bisection while lo = 0 or hi/lo is large, so that tiny quantiles are reached fast).
/// Start: x0 = (xi·Γ(a + 1))^{1/a} (the small-x asymptote) when that is below a, otherwise the
/// Wilson–Hilferty approximation. Converges to ≈ 1e-15 relative in < 10 steps typically; for
/// x0 < e^{−600} x0 itself is returned (exact to relative e^{−600}/a).
inline double gamma_p_inv(double a, double xi) {
    if (!(xi > 0)) return 0.0;
    if (!(xi < 1)) return std::numeric_limits<double>::infinity();
    const bool upper = xi > 0.5;
    const double target = upper ? 1.0 - xi : xi;
    auto residual = [&](double x) { return upper ? target - gamma_q(a, x) : gamma_p(a, x) - target; };
    // initial guess; deep in the small-x regime the asymptote P ≈ x^a/Γ(a + 1) is exact to relative
    // O(x/a) — return it there (it may underflow to a denormal or 0: the quantile is not representable)
    const double lx0 = (std::log(xi) + std::lgamma(a + 1.0)) / a;
    if (lx0 < -600.0) return std::exp(lx0);
    double x = std::exp(lx0);
    if (!(x < a) || !std::isfinite(x)) {
        // Wilson–Hilferty: x ≈ a(1 − 1/(9a) + z/(3√a))³ with z the normal quantile of xi.
        const double z = std::numbers::sqrt2 * erfinv(2.0 * xi - 1.0);
        const double t = 1.0 - 1.0 / (9.0 * a) + z / (3.0 * std::sqrt(a));
        x = t > 0 ? a * t * t * t : 0.5 * a;
    }
    double lo = 0.0, hi = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 200; ++it) {
        const double r = residual(x);  // increasing in x
        if (r == 0) return x;
        if (r > 0)
            hi = x;
        else
            lo = x;
        const double dens = std::exp(gamma_log_prefactor(a, x)) / x;  // dP/dx
        double next = x - r / dens;
        if (!(next > lo && next < hi) || !std::isfinite(next)) {
            if (std::isinf(hi))
                next = std::max(2.0 * x, 1.0);
            else if (lo == 0.0)
                next = hi * 1e-3 > 0 ? std::max(hi * 1e-3, std::min(0.5 * hi, x * 0.5)) : 0.5 * hi;
            else
                next = (hi / lo > 4.0) ? std::sqrt(lo * hi) : 0.5 * (lo + hi);
        }
        if (std::abs(next - x) <= 4e-16 * x) return next;
        if (std::isfinite(hi) && hi - lo <= 4e-16 * hi) return 0.5 * (lo + hi);
        x = next;
    }
    return x;
}

// ---------------------------------------------------------------------------------------------
// Chebyshev series
// ---------------------------------------------------------------------------------------------
/// Σ_{k<N} c_k·T_k(x) by Clenshaw's recurrence b_k = c_k + 2x·b_{k+1} − b_{k+2}, sum
/// c_0 + x·b_1 − b_2 (Clenshaw 1955); S any Scalar (a dual x carries its derivative through).
template <class S, class C, std::size_t N>
LOCALSIGMA_HOST_DEVICE S chebyshev_sum(const std::array<C, N>& c, const S& x) {
    S b1(0), b2(0);
    for (std::size_t k = N - 1; k >= 1; --k) {
        const S b0 = S(c[k]) + S(2) * x * b1 - b2;
        b2 = b1;
        b1 = b0;
    }
    return S(c[0]) + x * b1 - b2;
}

/// x_k = cos(π(k + ½)/n), the k-th of the n Chebyshev nodes on [−1, 1] (the zeros of T_n).
inline double chebyshev_node(std::size_t k, std::size_t n) {
    return std::cos(std::numbers::pi * (double(k) + 0.5) / double(n));
}
/// The coefficients of the Chebyshev interpolant Σ_j c_j·T_j(x) through the values f_k at the
/// N nodes x_k = chebyshev_node(k, N), by the discrete cosine transform
/// c_j = (2 − δ_j0)/N · Σ_k f_k·cos(πj(k + ½)/N) (Press et al., Numerical Recipes, §5.8; c_0 is
/// halved here, so chebyshev_sum takes the result as it is).
template <std::size_t N>
std::array<double, N> chebyshev_fit(const std::array<double, N>& f) {
    std::array<double, N> c{};
    for (std::size_t j = 0; j < N; ++j) {
        double s = 0;
        for (std::size_t k = 0; k < N; ++k)
            s += f[k] * std::cos(std::numbers::pi * double(j) * (double(k) + 0.5) / double(N));
        c[j] = (j == 0 ? 1.0 : 2.0) * s / double(N);
    }
    return c;
}

// ---------------------------------------------------------------------------------------------
// Quasi-random points
// ---------------------------------------------------------------------------------------------
/// The n-th point of Roberts' R2 sequence, u = frac(½ + n·(1/g, 1/g²)) with g the plastic number
/// (the real root of g³ = g + 1): Roberts 2018, "The unreasonable effectiveness of quasirandom
/// sequences". Used where a model integrates its own lobe at construction (deterministic, and
/// more uniform than pseudo-random points for the same count).
inline void r2_point(std::size_t n, double& u1, double& u2) {
    constexpr double g = 1.32471795724474602596, a1 = 1 / g, a2 = a1 / g;
    u1 = std::fmod(0.5 + a1 * double(n), 1.0);
    u2 = std::fmod(0.5 + a2 * double(n), 1.0);
}

// ---------------------------------------------------------------------------------------------
// Gauss–Legendre quadrature
// ---------------------------------------------------------------------------------------------
/// The N-point Gauss–Legendre rule on [−1, 1]: nodes are the roots of P_N, found by Newton's
/// method from cos(π(k + 3/4)/(N + 1/2)) with P_N by the three-term recurrence
/// (j+1)P_{j+1} = (2j+1)x P_j − j P_{j−1}; weights 2/((1 − x²)P_N′(x)²) (Abramowitz & Stegun
/// 1964, 25.4.29). Nodes in decreasing order.
template <std::size_t N>
struct GaussLegendre {
    std::array<double, N> x{}, w{};
    GaussLegendre() {
        constexpr int n = int(N);
        // P_N′(z) = N(z P_N − P_{N−1})/(z² − 1) (Abramowitz & Stegun 1964, ch. 22); P_N(z) in p_n.
        const auto legendre_derivative = [](double z, double& p_n) {
            constexpr int order = int(N);
            double p0 = 1, p1 = z;
            for (int j = 1; j < order; ++j) {
                const double p2 = ((2 * j + 1) * z * p1 - j * p0) / (j + 1);
                p0 = p1;
                p1 = p2;
            }
            p_n = p1;
            return order * (z * p1 - p0) / (z * z - 1);
        };
        for (int k = 0; k < n; ++k) {
            double z = std::cos(std::numbers::pi * (k + 0.75) / (n + 0.5)), p_n = 0;
            for (int it = 0; it < 100; ++it) {
                const double dp = legendre_derivative(z, p_n), dz = p_n / dp;
                z -= dz;
                if (std::abs(dz) < 1e-16) break;
            }
            const double dp = legendre_derivative(z, p_n);
            x[static_cast<std::size_t>(k)] = z;
            w[static_cast<std::size_t>(k)] = 2.0 / ((1 - z * z) * dp * dp);
        }
    }
};
/// The N-point rule, computed once.
template <std::size_t N>
inline const GaussLegendre<N>& gauss_legendre() {
    static const GaussLegendre<N> rule;
    return rule;
}
/// The N-point rule mapped to [0, 1]: x01 = (x + 1)/2, w01 = w/2 (both exact in floating point).
template <class T, std::size_t N>
void gauss_legendre01(std::array<T, N>& x01, std::array<T, N>& w01) {
    const auto& gl = gauss_legendre<N>();
    for (std::size_t k = 0; k < N; ++k) {
        x01[k] = T(0.5 * (gl.x[k] + 1));
        w01[k] = T(0.5 * gl.w[k]);
    }
}

}  // namespace detail
}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

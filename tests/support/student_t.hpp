// Student's t for the renderer's statistical tests (examples/renderer/tests/unbiased_test.cpp,
// refraction_test.cpp): the two-sided p-value of Welch's t, and the χ²₁ value with the same tail,
// so that per-block t statistics add up to a χ² over the blocks.
#pragma once

#include <cmath>

namespace lstest {

// Regularised incomplete beta I_x(a, b) by Lentz's continued fraction (Numerical Recipes §6.4).
inline double beta_cf(double a, double b, double x) {
    const double tiny = 1e-300;
    double c = 1, d = 1 - (a + b) * x / (a + 1);
    if (std::abs(d) < tiny) d = tiny;
    d = 1 / d;
    double h = d;
    for (int m = 1; m < 1000; ++m) {
        const double m2 = 2.0 * m;
        double aa = m * (b - m) * x / ((a - 1 + m2) * (a + m2));
        d = 1 + aa * d;
        if (std::abs(d) < tiny) d = tiny;
        c = 1 + aa / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1 / d;
        h *= d * c;
        aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1 + m2));
        d = 1 + aa * d;
        if (std::abs(d) < tiny) d = tiny;
        c = 1 + aa / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (std::abs(del - 1) < 1e-15) break;
    }
    return h;
}
inline double incomplete_beta(double a, double b, double x) {
    if (x <= 0) return 0;
    if (x >= 1) return 1;
    const double lbt = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
    if (x < (a + 1) / (a + b + 2)) return std::exp(lbt) * beta_cf(a, b, x) / a;
    return 1 - std::exp(lbt) * beta_cf(b, a, 1 - x) / b;
}
/// Two-sided p-value of Student's t with ν degrees of freedom: I_{ν/(ν+t²)}(ν/2, 1/2).
inline double student_two_sided(double t, double nu) { return incomplete_beta(0.5 * nu, 0.5, nu / (nu + t * t)); }
/// The χ²₁ value with the same upper tail as a two-sided p: (Φ⁻¹(1 − p/2))², by bisection on erfc.
inline double chi2_1_of_p(double p) {
    if (!(p > 0)) return 1e6;
    double lo = 0, hi = 40;
    for (int k = 0; k < 200; ++k) {
        const double mid = 0.5 * (lo + hi);
        (std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
    }
    const double z = 0.5 * (lo + hi);
    return z * z;
}

}  // namespace lstest

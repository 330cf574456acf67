// localsigma — sampling helpers shared by the models.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <numbers>
#include <optional>

#include "../core/vector.hpp"

namespace localsigma {

/// A sampled direction: o, the weight f·cos θo/pdf (RGB) and the pdf (solid angle).
struct BsdfSample {
    Vec3<double> o;
    Rgb<double> weight;
    double pdf = 0;
};

namespace detail {

/// Inverse error function to full double precision: Giles' single-precision approximation
/// ("Approximating the erfinv function", GPU Computing Gems, 2010) refined by two Newton steps
/// on erf(x) − y (erf′ = 2/√π·exp(−x²)).
inline double erfinv(double y) {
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

/// Cosine-weighted hemisphere sample (Malley's method on Shirley–Chiu's concentric disk map).
inline Vec3<double> sample_cosine_hemisphere(double u1, double u2) {
    const double a = 2 * u1 - 1, b = 2 * u2 - 1;
    double r = 0, phi = 0;
    if (a == 0 && b == 0) return {0, 0, 1};
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = std::numbers::pi / 4 * (b / a);
    } else {
        r = b;
        phi = std::numbers::pi / 2 - std::numbers::pi / 4 * (a / b);
    }
    const double x = r * std::cos(phi), y = r * std::sin(phi);
    return {x, y, std::sqrt(std::max(0.0, 1 - x * x - y * y))};
}

inline bool is_upper(const Vec3<double>& v) { return v.z > 0 && std::isfinite(v.x) && std::isfinite(v.y); }

}  // namespace detail
}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

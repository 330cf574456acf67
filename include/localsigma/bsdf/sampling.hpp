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

/// A cosine-weighted direction on the upper hemisphere from two uniforms u1, u2 in [0, 1): unit
/// length, z ≥ 0, pdf cos θ/π per unit solid angle (Malley's method on Shirley–Chiu's concentric
/// disk map; (0.5, 0.5) gives the normal (0, 0, 1)). The diffuse sampler of Lambert, Ctd, Layered
/// and MerlBsdf, and a valid proposal for a model of your own (docs/custom_bsdf.md).
LOCALSIGMA_HOST_DEVICE inline Vec3<double> sample_cosine_hemisphere(double u1, double u2) {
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

namespace detail {

LOCALSIGMA_HOST_DEVICE inline bool is_upper(const Vec3<double>& v) {
    return v.z > 0 && std::isfinite(v.x) && std::isfinite(v.y);
}

}  // namespace detail
}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma — vectors, colours and the shading frame.
//
// Convention (docs/conventions.md): directions are unit vectors in the local shading frame,
// pointing away from the surface; the normal is +z. Both i (towards the light/previous vertex)
// and o (towards the viewer/next vertex) are outgoing directions in this sense.
#pragma once

#include "config.hpp"
#if LOCALSIGMA_CXX20

LOCALSIGMA_BEGIN_GLM_INCLUDES
#include <glm/geometric.hpp>
#include <glm/mat2x2.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
LOCALSIGMA_END_GLM_INCLUDES

#include <cmath>

#include "scalar.hpp"

namespace localsigma {

template <Scalar S>
using Vec2 = glm::vec<2, S, glm::defaultp>;
template <Scalar S>
using Vec3 = glm::vec<3, S, glm::defaultp>;
/// Linear RGB triple (the colour space of the inputs: sRGB primaries unless documented).
template <Scalar S>
using Rgb = glm::vec<3, S, glm::defaultp>;
/// A 2×2 matrix of doubles (GLM's dmat2, column-major: m[column][row]): the local covariance in
/// slope space (sigma/covariance.hpp) and the HSLT helper's Jacobian blocks and film maps.
using Mat2 = glm::mat<2, 2, double, glm::defaultp>;

namespace detail {
/// The eigen-decomposition of the symmetric part [[a, b], [b, c]] of m (b = ½(m[0][1] + m[1][0])):
/// unit eigenvectors e1 ⟂ e2 with eigenvalues l1 ≥ l2. θ = ½·atan2(2b, a − c), e1 = (cos θ, sin θ),
/// l1,2 = (a + c)/2 ± √(((a − c)/2)² + b²); e1 = x̂ when m ∝ I. NaN entries give NaN results.
struct SymmetricEigen2 {
    Vec2<double> e1{1.0, 0.0}, e2{0.0, 1.0};
    double l1 = 0, l2 = 0;
};
LOCALSIGMA_HOST_DEVICE inline SymmetricEigen2 symmetric_eigen2(const Mat2& m) {
    const double a = m[0][0], c = m[1][1], b = 0.5 * (m[0][1] + m[1][0]);
    const double theta = 0.5 * std::atan2(2.0 * b, a - c);
    const double half_tr = 0.5 * (a + c), disc = std::hypot(0.5 * (a - c), b);
    SymmetricEigen2 r;
    r.e1 = Vec2<double>(std::cos(theta), std::sin(theta));
    r.e2 = Vec2<double>(-r.e1.y, r.e1.x);
    r.l1 = half_tr + disc;
    r.l2 = half_tr - disc;
    return r;
}
}  // namespace detail

// GLM's dot/cross/length/normalize work for Dual<T> (numeric_limits is specialised in dual.hpp);
// these thin wrappers exist so that model code reads the same for every scalar and so that
// conversions between scalars have one home.
template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr S dot(const Vec3<S>& a, const Vec3<S>& b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr Vec3<S> cross(const Vec3<S>& a, const Vec3<S>& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <Scalar S>
LOCALSIGMA_HOST_DEVICE S length(const Vec3<S>& a) {
    return sqrt(dot(a, a));
}
template <Scalar S>
LOCALSIGMA_HOST_DEVICE Vec3<S> normalize(const Vec3<S>& a) {
    return a * (S(1) / length(a));
}
/// Mirror reflection of the outgoing direction v about the unit normal n: 2(v·n)n − v.
template <Scalar S>
LOCALSIGMA_HOST_DEVICE constexpr Vec3<S> reflect(const Vec3<S>& v, const Vec3<S>& n) {
    return n * (S(2) * dot(v, n)) - v;
}

/// Convert a vector to another scalar type (value only: derivatives are zero).
template <Scalar To, Scalar From>
LOCALSIGMA_HOST_DEVICE constexpr Vec3<To> vec_cast(const Vec3<From>& v) {
    return {To(value_of(v.x)), To(value_of(v.y)), To(value_of(v.z))};
}

/// Rec. 709 / sRGB luminance weights (ITU-R BT.709), used as the default channel reduction.
inline constexpr double kLuminanceR = 0.2126, kLuminanceG = 0.7152, kLuminanceB = 0.0722;

/// A right-handed orthonormal frame (s, t, n); to_local/to_world change coordinates.
template <Scalar S>
struct Frame {
    Vec3<S> s, t, n;

    /// Frame around a unit normal (Duff et al. 2017, "Building an orthonormal basis, revisited").
    LOCALSIGMA_HOST_DEVICE static Frame from_normal(const Vec3<S>& n) {
        const S sign = value_of(n.z) >= 0 ? S(1) : S(-1);
        const S a = S(-1) / (sign + n.z);
        const S b = n.x * n.y * a;
        return {Vec3<S>(S(1) + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3<S>(b, sign + n.y * n.y * a, -n.y), n};
    }
    LOCALSIGMA_HOST_DEVICE Vec3<S> to_local(const Vec3<S>& v) const { return {dot(v, s), dot(v, t), dot(v, n)}; }
    LOCALSIGMA_HOST_DEVICE Vec3<S> to_world(const Vec3<S>& v) const { return s * v.x + t * v.y + n * v.z; }
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

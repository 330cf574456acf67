// localsigma — half vector, slope space and Rusinkiewicz coordinates.
//
// Rusinkiewicz 1998, "A new change of variables for efficient BRDF representation" (EGWR):
// h = normalize(i + o) with angles (θh, φh); the difference vector d = R_y(−θh)·R_z(−φh)·i with
// angles (θd, φd). Slope space (Heitz 2014, JCGT 3(2), §2): a normal m has slope
// m̃ = (−m_x/m_z, −m_y/m_z) and |m̃| = tan θm.
#pragma once

#include "config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>

#include "vector.hpp"

namespace localsigma {

/// Half vector of a reflection configuration (both directions leave the surface).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE Vec3<S> half_vector(const Vec3<S>& i, const Vec3<S>& o) {
    return normalize(i + o);
}

/// Slope of a normal (Heitz 2014, Eq. 2): m̃ = (−m_x/m_z, −m_y/m_z). Undefined for m_z ≤ 0.
template <Scalar S>
LOCALSIGMA_HOST_DEVICE Vec2<S> slope_of(const Vec3<S>& m) {
    return {-m.x / m.z, -m.y / m.z};
}

/// The unit normal with slope m̃: normalize(−m̃_x, −m̃_y, 1).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE Vec3<S> normal_from_slope(const Vec2<S>& slope) {
    return normalize(Vec3<S>(-slope.x, -slope.y, S(1)));
}

/// tan²θ of a direction in the shading frame, (x² + y²)/z².
template <Scalar S>
LOCALSIGMA_HOST_DEVICE S tan2_theta(const Vec3<S>& v) {
    return (v.x * v.x + v.y * v.y) / (v.z * v.z);
}

/// Rusinkiewicz's half/difference angles (double precision, for tables and tools).
struct HalfDiff {
    double theta_h = 0, phi_h = 0, theta_d = 0, phi_d = 0;
};

namespace detail {
LOCALSIGMA_HOST_DEVICE inline Vec3<double> rotate_z(const Vec3<double>& v, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    return {c * v.x - s * v.y, s * v.x + c * v.y, v.z};
}
LOCALSIGMA_HOST_DEVICE inline Vec3<double> rotate_y(const Vec3<double>& v, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}
LOCALSIGMA_HOST_DEVICE inline double safe_acos(double x) { return std::acos(std::clamp(x, -1.0, 1.0)); }
}  // namespace detail

/// (i, o) → (θh, φh, θd, φd). At h = n, φh = 0 (the convention of the MERL reference code).
LOCALSIGMA_HOST_DEVICE inline HalfDiff to_half_diff(const Vec3<double>& i, const Vec3<double>& o) {
    const Vec3<double> h = half_vector(i, o);
    HalfDiff r;
    r.theta_h = detail::safe_acos(h.z);
    r.phi_h = std::atan2(h.y, h.x);
    const Vec3<double> d = detail::rotate_y(detail::rotate_z(i, -r.phi_h), -r.theta_h);
    r.theta_d = detail::safe_acos(d.z);
    r.phi_d = std::atan2(d.y, d.x);
    return r;
}

/// (θh, φh, θd, φd) → (i, o): i = R_z(φh)·R_y(θh)·d, o = R_z(φh)·R_y(θh)·(−d_x, −d_y, d_z).
LOCALSIGMA_HOST_DEVICE inline void from_half_diff(const HalfDiff& a, Vec3<double>& i, Vec3<double>& o) {
    const Vec3<double> d{std::sin(a.theta_d) * std::cos(a.phi_d), std::sin(a.theta_d) * std::sin(a.phi_d),
                         std::cos(a.theta_d)};
    const Vec3<double> dr{-d.x, -d.y, d.z};
    i = detail::rotate_z(detail::rotate_y(d, a.theta_h), a.phi_h);
    o = detail::rotate_z(detail::rotate_y(dr, a.theta_h), a.phi_h);
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

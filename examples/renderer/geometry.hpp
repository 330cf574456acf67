// localsigma example renderer — analytic shapes: exact ray intersection and uniform area sampling.
//
// Shapes: sphere, quad (parallelogram o + a·u + b·v, a, b ∈ [0, 1]), disk, open cylinder band.
// Every intersection returns the geometric normal on the shape's "outside" (sphere/cylinder:
// radial; quad: normalize(u × v); disk: its normal); the renderer flips it towards the incoming
// ray for two-sided materials. Area lights emit on the outside only.
#pragma once

#include <glm/glm.hpp>

#include <cmath>
#include <numbers>
#include <optional>
#include <variant>

namespace lsr {

using V3 = glm::dvec3;

struct Ray {
    V3 o, d;  ///< origin, unit direction
};

struct SurfaceHit {
    double t = 0;
    V3 n{0, 0, 1};  ///< unit geometric normal (outside)
};

struct Sphere {
    V3 center{0};
    double radius = 1;
};
struct Quad {
    V3 origin{0}, edge_u{1, 0, 0}, edge_v{0, 1, 0};
};
struct Disk {
    V3 center{0}, normal{0, 0, 1};
    double radius = 1;
};
/// Open cylinder band: points base + s·axis + radius·(radial), s ∈ [0, height]; axis unit.
struct Cylinder {
    V3 base{0}, axis{0, 0, 1};
    double radius = 1, height = 1;
};

using Geometry = std::variant<Sphere, Quad, Disk, Cylinder>;

/// Relative ray epsilon: hits closer than this (scaled by the scene size) are ignored.
inline constexpr double kRayEpsilon = 1e-7;

inline std::optional<SurfaceHit> intersect(const Sphere& s, const Ray& r, double tmin, double tmax) {
    const V3 oc = r.o - s.center;
    const double b = glm::dot(oc, r.d);
    const double c = glm::dot(oc, oc) - s.radius * s.radius;
    // Numerically stable form: distance² from the centre to the ray line, not b² − c.
    const V3 perp = oc - r.d * b;
    const double disc = s.radius * s.radius - glm::dot(perp, perp);
    if (!(disc >= 0)) return std::nullopt;
    const double sq = std::sqrt(disc);
    const double q = b > 0 ? -(b + sq) : -(b - sq);  // one root as q, the other as c/q
    double t0 = q, t1 = q != 0 ? c / q : q;
    if (t0 > t1) std::swap(t0, t1);
    double t = t0;
    if (!(t > tmin)) t = t1;
    if (!(t > tmin && t < tmax)) return std::nullopt;
    const V3 p = r.o + r.d * t;
    return SurfaceHit{t, (p - s.center) / s.radius};
}

inline std::optional<SurfaceHit> intersect(const Quad& q, const Ray& r, double tmin, double tmax) {
    const V3 n = glm::cross(q.edge_u, q.edge_v);
    const double denom = glm::dot(n, r.d);
    if (!(std::abs(denom) > 0)) return std::nullopt;
    const double t = glm::dot(n, q.origin - r.o) / denom;
    if (!(t > tmin && t < tmax)) return std::nullopt;
    const V3 d = r.o + r.d * t - q.origin;
    // Coordinates in the (u, v) basis via the dual basis (works for parallelograms).
    const double nn = glm::dot(n, n);
    const double a = glm::dot(glm::cross(d, q.edge_v), n) / nn;
    const double b = glm::dot(glm::cross(q.edge_u, d), n) / nn;
    if (!(a >= 0 && a <= 1 && b >= 0 && b <= 1)) return std::nullopt;
    return SurfaceHit{t, n / std::sqrt(nn)};
}

inline std::optional<SurfaceHit> intersect(const Disk& k, const Ray& r, double tmin, double tmax) {
    const double denom = glm::dot(k.normal, r.d);
    if (!(std::abs(denom) > 0)) return std::nullopt;
    const double t = glm::dot(k.normal, k.center - r.o) / denom;
    if (!(t > tmin && t < tmax)) return std::nullopt;
    const V3 d = r.o + r.d * t - k.center;
    if (!(glm::dot(d, d) <= k.radius * k.radius)) return std::nullopt;
    return SurfaceHit{t, k.normal};
}

inline std::optional<SurfaceHit> intersect(const Cylinder& c, const Ray& r, double tmin, double tmax) {
    // Project onto the plane orthogonal to the axis: |oc⊥ + t·d⊥|² = R².
    const V3 oc = r.o - c.base;
    const V3 dp = r.d - c.axis * glm::dot(r.d, c.axis);
    const V3 op = oc - c.axis * glm::dot(oc, c.axis);
    const double A = glm::dot(dp, dp);
    if (!(A > 0)) return std::nullopt;
    const double B = glm::dot(op, dp);
    const double C = glm::dot(op, op) - c.radius * c.radius;
    // Stable discriminant: distance² of the projected line from the axis.
    const V3 perp = op - dp * (B / A);
    const double disc = A * (c.radius * c.radius - glm::dot(perp, perp));
    if (!(disc >= 0)) return std::nullopt;
    const double sq = std::sqrt(disc);
    const double q = B > 0 ? -(B + sq) : -(B - sq);
    double t0 = q / A, t1 = q != 0 ? C / q : t0;
    if (t0 > t1) std::swap(t0, t1);
    for (double t : {t0, t1}) {
        if (!(t > tmin && t < tmax)) continue;
        const V3 p = oc + r.d * t;
        const double s = glm::dot(p, c.axis);
        if (!(s >= 0 && s <= c.height)) continue;
        const V3 radial = p - c.axis * s;
        return SurfaceHit{t, radial / c.radius};
    }
    return std::nullopt;
}

inline std::optional<SurfaceHit> intersect(const Geometry& g, const Ray& r, double tmin, double tmax) {
    return std::visit([&](const auto& s) { return intersect(s, r, tmin, tmax); }, g);
}

inline double area(const Sphere& s) { return 4 * std::numbers::pi * s.radius * s.radius; }
inline double area(const Quad& q) { return glm::length(glm::cross(q.edge_u, q.edge_v)); }
inline double area(const Disk& k) { return std::numbers::pi * k.radius * k.radius; }
inline double area(const Cylinder& c) { return 2 * std::numbers::pi * c.radius * c.height; }
inline double area(const Geometry& g) {
    return std::visit([](const auto& s) { return area(s); }, g);
}

struct AreaSample {
    V3 p, n;
};

/// Orthonormal tangents of a unit vector (Duff et al. 2017).
inline void tangents(const V3& n, V3& s, V3& t) {
    const double sign = n.z >= 0 ? 1.0 : -1.0;
    const double a = -1.0 / (sign + n.z);
    const double b = n.x * n.y * a;
    s = V3(1 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    t = V3(b, sign + n.y * n.y * a, -n.y);
}

/// Uniform points by area (density 1/area) for (u1, u2) ∈ [0, 1)².
inline AreaSample sample_area(const Sphere& s, double u1, double u2) {
    const double z = 1 - 2 * u1, r = std::sqrt(std::max(0.0, 1 - z * z)), phi = 2 * std::numbers::pi * u2;
    const V3 n(r * std::cos(phi), r * std::sin(phi), z);
    return {s.center + n * s.radius, n};
}
inline AreaSample sample_area(const Quad& q, double u1, double u2) {
    return {q.origin + q.edge_u * u1 + q.edge_v * u2, glm::normalize(glm::cross(q.edge_u, q.edge_v))};
}
inline AreaSample sample_area(const Disk& k, double u1, double u2) {
    V3 s, t;
    tangents(k.normal, s, t);
    const double r = k.radius * std::sqrt(u1), phi = 2 * std::numbers::pi * u2;
    return {k.center + s * (r * std::cos(phi)) + t * (r * std::sin(phi)), k.normal};
}
inline AreaSample sample_area(const Cylinder& c, double u1, double u2) {
    V3 s, t;
    tangents(c.axis, s, t);
    const double phi = 2 * std::numbers::pi * u2;
    const V3 radial = s * std::cos(phi) + t * std::sin(phi);
    return {c.base + c.axis * (u1 * c.height) + radial * c.radius, radial};
}
inline AreaSample sample_area(const Geometry& g, double u1, double u2) {
    return std::visit([&](const auto& s) { return sample_area(s, u1, u2); }, g);
}

}  // namespace lsr

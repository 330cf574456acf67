// localsigma example renderer — parametrisations and differential geometry of the analytic shapes
// (docs/renderer.md §5.8), for the manifold walk of the HSLT move.
//
// Every shape has a global parametrisation p(u, v), its inverse (u, v)(p), a domain test and the
// differential quantities at (u, v): ∂p/∂u, ∂p/∂v, the unit outside normal n and ∂n/∂u, ∂n/∂v, and
// the second derivatives ∂²p/∂u², ∂²p/∂u∂v, ∂²p/∂v² (do Carmo 1976, "Differential geometry of
// curves and surfaces", §2–3: n_u, n_v by the Weingarten equations). The parametrisation is a
// fixed function of the point (not a chart centred at the current vertex): the HSLT half vector
// is measured in the tangent frame built from ∂p/∂u, so that frame must be a function of the point
// alone for the move to be reversible.
//
//   quad      p = origin + u·edge_u + v·edge_v,            (u, v) ∈ [0, 1]²       (planar)
//   disk      p = centre + u·s + v·t, (s, t, normal) the frame of tangents(normal),
//             u² + v² ≤ R²                                  (Cartesian: no singular centre)
//   cylinder  p = base + v·axis + R·(cos u·s + sin u·t), (s, t, axis) the frame of
//             tangents(axis), u = azimuth (periodic), v ∈ [0, height]
//   sphere    p = centre + R·(cos v·X + sin v·(cos u·Y + sin u·Z)), v = polar angle from the
//             world X axis ∈ (0, π), u = azimuth about X (periodic). The two poles (the only
//             singular points of any smooth frame on a sphere) sit on the world ±X axis, where the
//             built-in scenes (y up, cameras along −z) see their spheres only at grazing angles.
#pragma once

#include "geometry.hpp"

#include <cmath>
#include <numbers>

namespace lsr {

using V2 = glm::dvec2;

/// Differential geometry at a point of a shape (outside normal; the HSLT move flips it to the side
/// the path arrives from).
struct SurfaceDifferential {
    V3 p{0}, dpdu{0}, dpdv{0};
    V3 n{0, 0, 1}, dndu{0}, dndv{0};
    V3 d2pdu2{0}, d2pdudv{0}, d2pdv2{0};
};

// ---- quad ------------------------------------------------------------------------------------
inline V3 surface_point(const Quad& q, V2 uv) { return q.origin + q.edge_u * uv.x + q.edge_v * uv.y; }
inline V2 surface_uv(const Quad& q, const V3& p) {
    // dual basis of (edge_u, edge_v) in the plane (as in intersect(Quad))
    const V3 n = glm::cross(q.edge_u, q.edge_v);
    const double nn = glm::dot(n, n);
    const V3 d = p - q.origin;
    return {glm::dot(glm::cross(d, q.edge_v), n) / nn, glm::dot(glm::cross(q.edge_u, d), n) / nn};
}
inline bool in_domain(const Quad&, V2 uv) { return uv.x >= 0 && uv.x <= 1 && uv.y >= 0 && uv.y <= 1; }
inline SurfaceDifferential surface_differential(const Quad& q, V2 uv) {
    SurfaceDifferential d;
    d.p = surface_point(q, uv);
    d.dpdu = q.edge_u;
    d.dpdv = q.edge_v;
    d.n = glm::normalize(glm::cross(q.edge_u, q.edge_v));
    return d;
}

// ---- disk ------------------------------------------------------------------------------------
inline void disk_axes(const Disk& k, V3& s, V3& t) { tangents(k.normal, s, t); }
inline V3 surface_point(const Disk& k, V2 uv) {
    V3 s, t;
    disk_axes(k, s, t);
    return k.center + s * uv.x + t * uv.y;
}
inline V2 surface_uv(const Disk& k, const V3& p) {
    V3 s, t;
    disk_axes(k, s, t);
    return {glm::dot(p - k.center, s), glm::dot(p - k.center, t)};
}
inline bool in_domain(const Disk& k, V2 uv) { return glm::dot(uv, uv) <= k.radius * k.radius; }
inline SurfaceDifferential surface_differential(const Disk& k, V2 uv) {
    SurfaceDifferential d;
    disk_axes(k, d.dpdu, d.dpdv);
    d.p = k.center + d.dpdu * uv.x + d.dpdv * uv.y;
    d.n = k.normal;
    return d;
}

// ---- cylinder band ---------------------------------------------------------------------------
inline void cylinder_axes(const Cylinder& c, V3& s, V3& t) { tangents(c.axis, s, t); }
inline V3 surface_point(const Cylinder& c, V2 uv) {
    V3 s, t;
    cylinder_axes(c, s, t);
    return c.base + c.axis * uv.y + (s * std::cos(uv.x) + t * std::sin(uv.x)) * c.radius;
}
inline V2 surface_uv(const Cylinder& c, const V3& p) {
    V3 s, t;
    cylinder_axes(c, s, t);
    const V3 d = p - c.base;
    return {std::atan2(glm::dot(d, t), glm::dot(d, s)), glm::dot(d, c.axis)};
}
inline bool in_domain(const Cylinder& c, V2 uv) { return uv.y >= 0 && uv.y <= c.height; }
inline SurfaceDifferential surface_differential(const Cylinder& c, V2 uv) {
    V3 s, t;
    cylinder_axes(c, s, t);
    const double cu = std::cos(uv.x), su = std::sin(uv.x);
    const V3 radial = s * cu + t * su, tangent = t * cu - s * su;
    SurfaceDifferential d;
    d.p = c.base + c.axis * uv.y + radial * c.radius;
    d.dpdu = tangent * c.radius;
    d.dpdv = c.axis;
    d.n = radial;
    d.dndu = tangent;  // n = radial: ∂n/∂u = ∂p/∂u / R, ∂n/∂v = 0
    d.d2pdu2 = -radial * c.radius;
    return d;
}

// ---- sphere ----------------------------------------------------------------------------------
inline V3 surface_point(const Sphere& s, V2 uv) {
    const double sv = std::sin(uv.y);
    return s.center + V3(std::cos(uv.y), sv * std::cos(uv.x), sv * std::sin(uv.x)) * s.radius;
}
inline V2 surface_uv(const Sphere& s, const V3& p) {
    const V3 d = (p - s.center) / s.radius;
    return {std::atan2(d.z, d.y), std::atan2(std::sqrt(d.y * d.y + d.z * d.z), d.x)};
}
inline bool in_domain(const Sphere&, V2 uv) { return uv.y > 0 && uv.y < std::numbers::pi; }
inline SurfaceDifferential surface_differential(const Sphere& s, V2 uv) {
    const double cu = std::cos(uv.x), su = std::sin(uv.x), cv = std::cos(uv.y), sv = std::sin(uv.y);
    const double R = s.radius;
    SurfaceDifferential d;
    d.n = V3(cv, sv * cu, sv * su);
    d.p = s.center + d.n * R;
    d.dpdu = V3(0, -sv * su, sv * cu) * R;
    d.dpdv = V3(-sv, cv * cu, cv * su) * R;
    d.dndu = d.dpdu / R;  // n = (p − c)/R
    d.dndv = d.dpdv / R;
    d.d2pdu2 = V3(0, -sv * cu, -sv * su) * R;
    d.d2pdudv = V3(0, -cv * su, cv * cu) * R;
    d.d2pdv2 = -d.n * R;
    return d;
}

// ---- any shape -------------------------------------------------------------------------------
inline V3 surface_point(const Geometry& g, V2 uv) {
    return std::visit([&](const auto& s) { return surface_point(s, uv); }, g);
}
inline V2 surface_uv(const Geometry& g, const V3& p) {
    return std::visit([&](const auto& s) { return surface_uv(s, p); }, g);
}
inline bool in_domain(const Geometry& g, V2 uv) {
    return std::visit([&](const auto& s) { return in_domain(s, uv); }, g);
}
inline SurfaceDifferential surface_differential(const Geometry& g, V2 uv) {
    return std::visit([&](const auto& s) { return surface_differential(s, uv); }, g);
}

}  // namespace lsr

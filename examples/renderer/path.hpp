// localsigma example renderer — paths, their contribution, and the local geometry at a vertex
// (docs/renderer.md §4).
//
// Path measure (the same for both integrators): a path x = (u; x1, …, xk) is a film point u
// (pixels, measure du) followed by k surface points (area measure dA); x1 is the first hit of the
// camera ray through u, xk lies on a light. Its contribution in that measure is
//   f(x) = Le(xk → xk−1) · Π_{j=1}^{k−1} fs(xj) · G(xj, xj+1),   G = |cos θj||cos θj+1|/d²,
// and pixel p measures I_p = ∫ 1_p(u) f(x) dμ(x): the radiance averaged over the pixel's area.
#pragma once

#include "scene.hpp"

#include <localsigma/core/vector.hpp>
#include <localsigma/hslt/half_vector_space.hpp>

#include <cmath>
#include <functional>

#include <vector>

namespace lsr {

struct Vertex {
    V3 p;           ///< position
    V3 n;           ///< geometric normal (outside)
    int shape;      ///< index into Scene::shapes
    V3 ns{0};       ///< shading normal (outside), used on mesh shapes (prim ≥ 0) only
    int prim = -1;  ///< triangle of a mesh shape; −1 on analytic shapes (shading normal = n)
};

/// The vertex of a ray hit.
inline Vertex vertex_of(const Scene::Hit& h) { return {h.p, h.n, h.shape, h.ns, h.prim}; }
/// The shading normal of a vertex (outside): the interpolated one on a mesh, else n.
inline const V3& shading_normal(const Vertex& v) { return v.prim >= 0 ? v.ns : v.n; }

struct Path {
    double x = 0, y = 0;    ///< film point (pixels)
    std::vector<Vertex> v;  ///< x1 … xk (v.back() on a light)
    int k() const { return int(v.size()); }
};

/// Luminance f of a path (0 if invalid); the RGB contribution in `rgb`.
double path_contribution(const Scene& s, const Path& p, Rgb& rgb);

/// f and the step's σ at one vertex from one call (the HSLT move's fused evaluation), for
/// directions in the vertex frame of vertex_local.
struct FusedVertex {
    Rgb f{0.0};
    double sigma = 0;
};
using FusedVertexFn = std::function<FusedVertex(const Material&, const V3& i, const V3& o)>;

/// The same contribution with f at every glossy vertex of a reflecting material taken from
/// `fused`, whose σ goes to sigma[j − 1] (NaN at the other vertices, and past a vertex where the
/// path fails). The directions are vertex_local's, the frame σ is defined in (hslt_prepare).
double path_contribution(const Scene& s, const Path& p, Rgb& rgb, const FusedVertexFn& fused,
                         std::vector<double>& sigma);

using Frame = localsigma::Frame<double>;

/// The shading frame at a point with geometric normal n, seen from direction wi (unit, away
/// from the surface): the normal is flipped to wi's side (two-sided materials).
inline Frame facing_frame(const V3& n, const V3& wi) { return Frame::from_normal(glm::dot(n, wi) >= 0 ? n : -n); }
/// The shading frame of a surface with geometric normal ng and shading normal ns (both outside),
/// seen from wi: ns turned to the side of wi as the geometric normal sees it.
inline Frame facing_frame(const V3& ng, const V3& ns, const V3& wi) {
    return Frame::from_normal(glm::dot(ng, wi) >= 0 ? ns : -ns);
}
inline Frame facing_frame(const Vertex& v, const V3& wi) { return facing_frame(v.n, shading_normal(v), wi); }
/// A reflection as the geometry sees it: wi and wo on the same side of the geometric normal.
/// With shading normals (meshes) a direction can be above the shading horizon and below the
/// surface; such a scattering contributes nothing, in pt as in path_contribution (Veach 1997,
/// §5.3: shading normals are a change of the BSDF, the geometry decides the side).
inline bool geometric_reflection(const V3& ng, const V3& wi, const V3& wo) {
    return glm::dot(ng, wi) * glm::dot(ng, wo) > 0;
}
/// A transmission as the geometry sees it: wi and wo on opposite sides of the geometric normal.
inline bool geometric_transmission(const V3& ng, const V3& wi, const V3& wo) {
    return glm::dot(ng, wi) * glm::dot(ng, wo) < 0;
}

/// Whether the scattering wi → wo (world, away from the surface) at a vertex with geometric normal
/// ng and material m can carry light, with iz, oz the directions' z in the shading frame facing wi:
/// wi above the shading horizon, and either a reflection (oz > 0, wi and wo on one side of ng) or,
/// for a transmitting material only, a transmission (oz < 0, wi and wo on opposite sides of ng).
/// The geometry decides the side, the shading normal only changes the BSDF (Veach 1997, §5.3).
inline bool scattering_ok(const Material& m, const V3& ng, const V3& wi, const V3& wo, double iz, double oz) {
    if (!(iz > 0)) return false;
    if (oz > 0) return geometric_reflection(ng, wi, wo);
    return m.transmissive() && oz < 0 && geometric_transmission(ng, wi, wo);
}
/// Whether wi lies on the inside of a transmitting material (its side of ng opposite the outside
/// normal); false for a reflecting material. The `inside` of Material::eval/pdf/sample.
inline bool seen_from_inside(const Material& m, const V3& ng, const V3& wi) {
    return m.transmissive() && glm::dot(ng, wi) < 0;
}
/// The half-vector type of the scattering wi → wo (localsigma::hslt::VertexType): reflection,
/// or, when wi and wo lie on opposite sides of ng (transmission), refraction with
/// η = η_o/η_i, η_i the index of wi's side (Walter et al. 2007, Eq. 16: the generalised half vector
/// ∝ wi + η·wo).
inline localsigma::hslt::VertexType scattering_type(const Material& m, const V3& ng, const V3& wi, const V3& wo) {
    if (!m.transmissive() || !geometric_transmission(ng, wi, wo)) return localsigma::hslt::VertexType::reflect();
    return localsigma::hslt::VertexType::refract(seen_from_inside(m, ng, wi) ? 1 / m.eta : m.eta);
}
/// Equal vertex types (interaction and η).
inline bool same_type(const localsigma::hslt::VertexType& a, const localsigma::hslt::VertexType& b) {
    return a.interaction == b.interaction && a.effective_eta() == b.effective_eta();
}

/// v / |v|, or 0 for the zero vector.
inline V3 unit_or_zero(const V3& v) {
    const double l = glm::length(v);
    return l > 0 ? v / l : V3(0);
}

inline bool finite3(const Rgb& c) { return std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z); }

/// The material of a shape; nullptr for a light.
inline const Material* material_of(const Scene& s, int shape) {
    const Shape& sh = s.shapes[std::size_t(shape)];
    return sh.is_light() ? nullptr : &s.materials[std::size_t(sh.material)];
}

/// Local directions at an inner vertex, seen from the camera side.
struct VertexLocal {
    Frame frame;
    V3 i, o;        ///< local directions
    double d2 = 0;  ///< squared distance to the next vertex
    V3 wo;          ///< world direction to the next vertex
};

/// Local directions at inner vertex j (1-based, 1 ≤ j ≤ k−1) of path p: i towards x_{j−1} (the
/// camera for j = 1), o towards x_{j+1}, in the frame facing i.
VertexLocal vertex_local(const Scene& s, const Path& p, int j);

/// Local directions at vertex j seen from the light side (the caustic move): i is held (towards
/// x_{j+1}), o points to x_{j−1}, both in the frame facing i; wo is o in world space.
void light_side_local(const Path& p, int j, V3& i, V3& o, V3& wo);

}  // namespace lsr

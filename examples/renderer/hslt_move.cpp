// localsigma example renderer — the HSLT small step (docs/renderer.md §5.8).
//
// State space: a path x = (u; x_1 … x_k) in the renderer's measure du·dA(x_2)…dA(x_k) (x_1 is the
// first hit of the camera ray through u). The move holds the camera x_0 and the light vertex x_k,
// perturbs the slope-space half vector h_j of every inner vertex x_1 … x_{k−1} (Kaplanyan et al.
// 2014, §4–5) and finds the path with those half vectors by a Newton walk on the constraint
// manifold (Jakob & Marschner 2012, §4). The film point follows x_1 (no separate lens
// perturbation: the "pure HSLT" variant). With T(x→y) = q(h(y) | h(x); L(x))·|∂h/∂(u, x_2…x_{k−1})|(y)
//   ln a = ln f(y) − ln f(x) + ln|∂(u, x_2…)/∂h|(y) − ln|∂(u, x_2…)/∂h|(x)
//          + ln q(h(x) | h(y); L(y)) − ln q(h(y) | h(x); L(x)),
// |∂(u, x_2…x_{k−1})/∂h| = |det ∂u/∂x_1| / |det ∂h/∂(x_1…x_{k−1})| (the map (x_1, x_2…) → (u, x_2…)
// is block-triangular). The step L is a deterministic function of the state (σ per vertex, cap
// √(2/π)·σ, the image-space budget through ∂u/∂h_j), evaluated at y for the reverse density.
#include "hslt_move.hpp"

#include "mesh_accel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace lsr {

namespace ls = localsigma;
namespace hs = localsigma::hslt;
using Vec2 = ls::Vec2<double>;

void HsltStats::add(const HsltStats& o) {
    steps += o.steps;
    film_only += o.film_only;
    accepted += o.accepted;
    newton_failures += o.newton_failures;
    domain_failures += o.domain_failures;
    singular_failures += o.singular_failures;
    reverse_failures += o.reverse_failures;
    occlusion_failures += o.occlusion_failures;
    side_failures += o.side_failures;
    film_failures += o.film_failures;
    zero_contribution += o.zero_contribution;
    state_failures += o.state_failures;
    walks += o.walks;
    iterations += o.iterations;
    reprojections += o.reprojections;
    refraction_vertices += o.refraction_vertices;
    breakup.whole += o.breakup.whole;
    breakup.whole_accepted += o.breakup.whole_accepted;
    for (std::size_t i = 0; i < Breakup::bins; ++i) {
        breakup.lens[i] += o.breakup.lens[i];
        breakup.lens_accepted[i] += o.breakup.lens_accepted[i];
        breakup.sub[i] += o.breakup.sub[i];
        breakup.sub_accepted[i] += o.breakup.sub_accepted[i];
    }
    breakup.lens_failures += o.breakup.lens_failures;
    breakup.light_failures += o.breakup.light_failures;
    breakup.light_fixed += o.breakup.light_fixed;
    for (auto [a, b] :
         {std::pair{&glossy, &o.glossy}, std::pair{&diffuse, &o.diffuse}, std::pair{&breakup.glossy, &o.breakup.glossy},
          std::pair{&breakup.diffuse, &o.breakup.diffuse}}) {
        a->vertices += b->vertices;
        a->capped += b->capped;
        a->share += b->share;
    }
}

bool hslt_cache_matches(const HsltCache& c, const Path& p) {
    if (p.x != c.key_x || p.y != c.key_y || c.key.size() != p.v.size()) return false;
    for (std::size_t j = 0; j < c.key.size(); ++j)
        if (c.key[j] != p.v[j].p) return false;
    return true;
}

hs::SurfaceVertex surface_vertex(const Geometry& g, V2 uv, double orient) {
    const SurfaceDifferential d = surface_differential(g, uv);
    hs::SurfaceVertex v;
    v.p = d.p;
    v.dpdu = d.dpdu;
    v.dpdv = d.dpdv;
    v.n = d.n * orient;
    v.dndu = d.dndu * orient;
    v.dndv = d.dndv * orient;
    v.d2pdu2 = d.d2pdu2;
    v.d2pdudv = d.d2pdudv;
    v.type = hs::VertexType::reflect();  // the caller sets a refraction (WalkSurface::type)
    return v;
}

hs::SurfaceVertex mesh_surface_vertex(const MeshInstance& m, std::uint32_t prim, V2 uv, double orient) {
    const MeshPoint q = mesh_point(m, prim, uv);
    hs::SurfaceVertex v;
    v.p = q.d.p;
    v.dpdu = q.d.dpdu;
    v.dpdv = q.d.dpdv;
    v.n = q.d.n * orient;
    v.dndu = q.d.dndu * orient;
    v.dndv = q.d.dndv * orient;  // ∂²p = 0 on a triangle
    v.type = hs::VertexType::reflect();
    return v;
}

WalkSurface walk_surface(const Scene& s, const Vertex& v) {
    const Shape& sh = s.shapes[std::size_t(v.shape)];
    if (sh.mesh >= 0) return WalkSurface{nullptr, &s, sh.mesh};
    return WalkSurface{&sh.geometry, nullptr, -1};
}

void step_singular_values(const hs::Step2& L, double& l1, double& l2) {
    const double f2 = L.a * L.a + L.b * L.b + L.c * L.c + L.d * L.d, det = std::abs(L.det());
    const double disc = std::sqrt(std::max(0.0, f2 * f2 - 4 * det * det));
    l1 = std::sqrt(0.5 * (f2 + disc));
    l2 = l1 > 0 ? det / l1 : 0.0;
}

bool sides_kept(const Scene& s, const HsltCache& cx, const Path& y, std::size_t from) {
    const std::size_t n = cx.sv.size();
    for (std::size_t j = from; j < n; ++j) {
        const V3 prev = j == 0 ? s.camera.position : y.v[j - 1].p, p = y.v[j].p, next = y.v[j + 1].p;
        const V3 ns = shading_normal(y.v[j]) * cx.orient[j], ng = y.v[j].n * cx.orient[j];
        // the path arrives from the same side (n was oriented by x)
        if (!(glm::dot(ns, prev - p) > 0) || !(glm::dot(ng, prev - p) > 0)) return false;
        // at a transmitting material it also leaves to the same side as in x: a reflection stays
        // one and a refraction stays one (the constraint's type is x's; the reverse walk uses y's,
        // so the pair is rejected in both directions)
        const Material* m = material_of(s, y.v[j].shape);
        if (m && m->transmissive()) {
            const double sg = glm::dot(ng, next - p), ss = glm::dot(ns, next - p);
            const bool through = cx.sv[j].type.interaction == hs::Interaction::refraction;
            if (!(through ? sg < 0 && ss < 0 : sg > 0 && ss > 0)) return false;
        }
    }
    return true;
}

hs::Mat2 tangent_chart_map(const hs::SurfaceVertex& v) {
    const auto F = hs::tangent_frame(v);
    return hs::Mat2(glm::dot(F.s, v.dpdu), glm::dot(F.t, v.dpdu), glm::dot(F.s, v.dpdv), glm::dot(F.t, v.dpdv));
}

double footprint_px(const HsltContext& c) {
    return c.opt.footprint * double(std::max(c.s.camera.width, c.s.camera.height));
}

hs::Mat2 film_map(const Camera& cam, const V3& p, const V3& s, const V3& t) {
    // film point (Camera::film_point): X = W/2 + F·(e·r)/(e·f), Y = H/2 − F·(e·up)/(e·f), e = p − c
    const V3 e = p - cam.position;
    const double c = glm::dot(e, cam.forward);
    const double F = cam.focal_px;
    const V3 dX = (cam.right * c - cam.forward * glm::dot(e, cam.right)) * (F / (c * c));
    const V3 dY = (cam.up * c - cam.forward * glm::dot(e, cam.up)) * (-F / (c * c));
    return hs::Mat2(glm::dot(dX, s), glm::dot(dY, s), glm::dot(dX, t), glm::dot(dY, t));
}

namespace {

const Material* material_at(const Scene& s, int shape) {
    const Shape& sh = s.shapes[std::size_t(shape)];
    return sh.is_light() ? nullptr : &s.materials[std::size_t(sh.material)];
}

double max_error(const std::vector<Vec2>& h, const std::vector<Vec2>& target) {
    double e = 0;
    for (std::size_t i = 0; i < h.size(); ++i) e = std::max(e, glm::length(h[i] - target[i]));
    return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

}  // namespace

namespace {

/// A walk step on a mesh (docs/renderer.md §5.8): the point at chart coordinates uv of triangle
/// prim if it lies in that triangle; else its re-projection by ray, as in the HSLT authors' code:
/// the first hit on the same mesh instance of the ray from the previous vertex through that point,
/// in the chart of the triangle hit. false if that ray misses the mesh.
bool mesh_step(const WalkSurface& w, const V3& prev, V2& uv, int& prim, std::uint64_t* reprojections) {
    const MeshInstance& mi = w.scene->meshes[std::size_t(w.mesh)];
    if (prim < 0 || std::size_t(prim) >= mi.mesh->tri.size()) return false;
    const TriangleFrame f = triangle_frame(mi, std::uint32_t(prim));
    const V3 q = chart_point(f, uv);
    if (inside_triangle(barycentric(f, q), 0)) return true;
    const V3 d = q - prev;
    const double len = glm::length(d);
    if (!(len > 0) || !w.scene->accel) return false;
    const Ray r{prev, d / len};
    const auto hit = w.scene->accel->intersect_instance(w.mesh, r, w.scene->epsilon, 1e300);
    if (!hit) return false;
    prim = int(hit->prim);
    uv = chart_uv(triangle_frame(mi, hit->prim), r.o + r.d * hit->t);
    if (reprojections) ++*reprojections;
    return true;
}

}  // namespace

WalkResult manifold_walk(const HsltOptions& o, const V3& first, const V3& last, const std::vector<const Geometry*>& geo,
                         const std::vector<double>& orient, std::vector<hs::SurfaceVertex>& sv, std::vector<V2>& uv,
                         const std::vector<Vec2>& target, std::vector<Vec2>& h, int& iterations) {
    std::vector<WalkSurface> surf(geo.size());
    for (std::size_t i = 0; i < geo.size(); ++i) surf[i].geometry = geo[i];
    std::vector<int> prim(geo.size(), -1);
    return manifold_walk(o, first, last, surf, orient, sv, uv, prim, target, h, iterations);
}

WalkResult manifold_walk(const HsltOptions& o, const V3& first, const V3& last, const std::vector<WalkSurface>& surf,
                         const std::vector<double>& orient, std::vector<hs::SurfaceVertex>& sv, std::vector<V2>& uv,
                         std::vector<int>& prim, const std::vector<Vec2>& target, std::vector<Vec2>& h, int& iterations,
                         std::uint64_t* reprojections) {
    const std::size_t n = sv.size();
    hs::ChainJacobian J;
    h.resize(n);
    iterations = 0;
    if (!hs::evaluate_chain(first, sv, last, h, &J)) return WalkResult::singular;
    double err = max_error(h, target);
    double tau = 1;
    bool left = false;
    hs::BlockTridiagonalLU lu;
    std::vector<Vec2> rhs(n), delta(n), h_new(n);
    std::vector<hs::SurfaceVertex> sv_new(n);
    std::vector<V2> uv_new(n);
    std::vector<int> prim_new(n);
    hs::ChainJacobian J_new;
    bool factored = false;
    while (err > o.tolerance) {
        if (iterations >= o.max_iterations) return left ? WalkResult::left_domain : WalkResult::not_converged;
        ++iterations;
        if (!factored) {
            if (!lu.factor(J)) return WalkResult::singular;
            factored = true;
        }
        for (std::size_t i = 0; i < n; ++i) rhs[i] = (target[i] - h[i]) * tau;
        lu.solve(rhs, delta);
        bool inside = true;
        for (std::size_t i = 0; i < n && inside; ++i) {
            // tangent displacement (a, b) along the frame (s, t) → (du, dv) by D⁻¹, then
            // re-evaluate p(u, v) on the same shape (the re-projection)
            const hs::Mat2 D = tangent_chart_map(sv[i]);
            const double det = glm::determinant(D);
            if (!(std::abs(det) > 0)) return WalkResult::singular;
            const Vec2 duv = glm::inverse(D) * delta[i];
            uv_new[i] = uv[i] + V2(duv.x, duv.y);
            prim_new[i] = prim[i];
            inside = std::isfinite(uv_new[i].x) && std::isfinite(uv_new[i].y);
            if (surf[i].geometry) {
                inside = inside && in_domain(*surf[i].geometry, uv_new[i]);
                if (inside) sv_new[i] = surface_vertex(*surf[i].geometry, uv_new[i], orient[i]);
                sv_new[i].type = surf[i].type;
            } else {
                inside = inside &&
                         mesh_step(surf[i], i == 0 ? first : sv_new[i - 1].p, uv_new[i], prim_new[i], reprojections);
                if (inside)
                    sv_new[i] = mesh_surface_vertex(surf[i].scene->meshes[std::size_t(surf[i].mesh)],
                                                    std::uint32_t(prim_new[i]), uv_new[i], orient[i]);
                sv_new[i].type = surf[i].type;
            }
        }
        left = left || !inside;
        // h first; the Jacobian only where the walk goes on from the new point
        const bool ok = inside && hs::evaluate_chain(first, sv_new, last, h_new, nullptr);
        const double err_new = ok ? max_error(h_new, target) : std::numeric_limits<double>::infinity();
        if (!(err_new < err) || (err_new > o.tolerance && !hs::evaluate_chain(first, sv_new, last, h_new, &J_new))) {
            tau *= 0.5;  // failure or growth of the error: a shorter step from the same point
            continue;
        }
        std::swap(sv, sv_new);
        std::swap(uv, uv_new);
        std::swap(prim, prim_new);
        std::swap(h, h_new);
        std::swap(J, J_new);
        factored = false;
        err = err_new;
        tau = std::min(1.0, 2 * tau);
    }
    return WalkResult::converged;
}

bool hslt_prepare(const HsltContext& c, const Path& p, HsltCache& cache, const std::vector<double>* sigma_hint) {
    const Scene& s = c.s;
    cache.key_x = p.x;
    cache.key_y = p.y;
    cache.key.resize(p.v.size());
    for (std::size_t j = 0; j < p.v.size(); ++j) cache.key[j] = p.v[j].p;
    cache.ok = false;
    const std::size_t n = p.v.size() >= 1 ? p.v.size() - 1 : 0;
    cache.sv.resize(n);
    cache.uv.resize(n);
    cache.prim.assign(n, -1);
    cache.orient.resize(n);
    cache.h.resize(n);
    cache.L.resize(n);
    cache.steps.resize(n);
    cache.diffuse.resize(n);
    cache.log_c.assign(n, 0.0);
    cache.log_det = 0;
    if (n == 0) {
        cache.ok = p.v.size() == 1;
        return cache.ok;
    }
    const V3 cam = s.camera.position;
    double log_shading = 0;  // Σ_{j ≥ 2} ln|n_s·n_g| over mesh vertices (below)
    for (std::size_t j = 0; j < n; ++j) {
        const Shape& sh = s.shapes[std::size_t(p.v[j].shape)];
        const V3 prev = j == 0 ? cam : p.v[j - 1].p;
        cache.orient[j] = glm::dot(p.v[j].n, prev - p.v[j].p) >= 0 ? 1.0 : -1.0;
        if (sh.mesh >= 0) {
            const MeshInstance& mi = s.meshes[std::size_t(sh.mesh)];
            if (p.v[j].prim < 0 || std::size_t(p.v[j].prim) >= mi.mesh->tri.size()) return false;
            cache.prim[j] = p.v[j].prim;
            cache.uv[j] = chart_uv(triangle_frame(mi, std::uint32_t(p.v[j].prim)), p.v[j].p);
            cache.sv[j] = mesh_surface_vertex(mi, std::uint32_t(p.v[j].prim), cache.uv[j], cache.orient[j]);
            cache.log_c[j] = std::log(std::abs(glm::dot(cache.sv[j].n, p.v[j].n)));
            if (j > 0) log_shading += cache.log_c[j];
        } else {
            const Geometry& g = sh.geometry;
            cache.uv[j] = surface_uv(g, p.v[j].p);
            if (!in_domain(g, cache.uv[j])) return false;
            cache.sv[j] = surface_vertex(g, cache.uv[j], cache.orient[j]);
        }
        // reflection or refraction (η_o/η_i) as the path does it at this vertex (a light: no material)
        if (const Material* m = material_at(s, p.v[j].shape))
            cache.sv[j].type = scattering_type(*m, p.v[j].n, prev - p.v[j].p, p.v[j + 1].p - p.v[j].p);
    }
    hs::ChainJacobian J;
    if (!hs::evaluate_chain(cam, cache.sv, p.v.back().p, cache.h, &J)) return false;
    hs::BlockTridiagonalLU lu;
    if (!lu.factor(J)) return false;
    // ∂u/∂(a, b) of x_1: along the frame (s, t) on analytic shapes; on a mesh the tangent
    // coordinates (a, b) move the point by (e_a, e_b) in the triangle's plane (hs::TangentBasis),
    // which differ from (s, t) where the shading normal is not the geometric one
    hs::Mat2 M;
    if (cache.prim[0] >= 0) {
        const auto B = hs::tangent_basis(cache.sv[0]);
        if (!B) return false;
        M = film_map(s.camera, cache.sv[0].p, B->ea, B->eb);
    } else {
        const auto F1 = hs::tangent_frame(cache.sv[0]);
        M = film_map(s.camera, cache.sv[0].p, F1.s, F1.t);
    }
    const double det_m = std::abs(glm::determinant(M));
    if (!(det_m > 0) || !std::isfinite(det_m)) return false;
    // J is ∂h/∂(a, b) and da db = |n_s·n_g| dA at a vertex with shading normals
    // (include/localsigma/hslt/manifold.hpp, ChainJacobian): in area measure
    // |∂(u, x_2 … x_{k−1})/∂h| = |det ∂u/∂(a, b)_1|·c_1 / (|det J|·Π_j c_j), c_j = |n_s·n_g|; c_1 cancels
    cache.log_det = std::log(det_m) - lu.log_abs_det();
    if (log_shading != 0) cache.log_det -= log_shading;
    if (!std::isfinite(cache.log_det)) return false;
    // σ per vertex: the material's σ source (local or global), the authors' large effective
    // roughness at a diffuse vertex; the cap s_j = √(2/π)·σ_j (step_from_sigma)
    // (the defensive mixture's broad component: the same with every glossy σ its global value;
    // tempering moves the mode's σ towards that value)
    const bool mixture = c.opt.defensive > 0;
    thread_local std::vector<hs::VertexStep> broad;
    broad.resize(n);
    if (c.opt.lobes) cache.lobes.resize(n);
    // the covariance shape of the lobe and curvature rules: Σ_j (or the precision and gradient)
    // from the BSDF's local covariance, rotated from the BSDF frame Frame::from_normal(n) into the
    // walk's tangent frame (both share n, so slopes map by the 2×2 rotation R_ab = e_a(walk)·e_b(BSDF),
    // a gradient by R and Σ and a precision by R·Σ·Rᵀ)
    const bool curvature = c.opt.rule == StepRule::curvature;
    const bool shaped = c.opt.rule != StepRule::budget && c.opt.shape == StepShape::covariance && c.covariance;
    if (shaped && !curvature)
        cache.cov.resize(n);
    else
        cache.cov.clear();
    if (curvature) {
        cache.prec.resize(n);
        cache.grad.resize(n);
        cache.drift.resize(n);
    } else {
        cache.prec.clear();
        cache.grad.clear();
        cache.drift.clear();
    }
    for (std::size_t j = 0; j < n; ++j) {
        const Material* m = material_at(s, p.v[j].shape);
        if (!m) return false;
        double sigma = c.opt.diffuse_sigma, sigma_broad = c.opt.diffuse_sigma;
        cache.diffuse[j] = m->kind == localsigma::hslt::VertexClass::diffuse;
        ls::LocalCovariance lc;  // the covariance shape's local lobe (a glossy reflecting vertex)
        lc.status = ls::Status::unsupported_method;
        const bool covariance = shaped && !m->transmissive();
        if (!cache.diffuse[j]) {
            // the walk's local directions in the BSDF's frame: a transmitting material seen from
            // inside is mirrored (Material::eval)
            const auto walk_local = [&](V3& wi, V3& wo) {
                const V3 prev = j == 0 ? cam : p.v[j - 1].p;
                const ls::Frame<double> fr = ls::Frame<double>::from_normal(cache.sv[j].n);
                const bool in = seen_from_inside(*m, p.v[j].n, prev - p.v[j].p);
                wi = Material::mirror_if(fr.to_local(glm::normalize(prev - cache.sv[j].p)), in);
                wo = Material::mirror_if(fr.to_local(glm::normalize(p.v[j + 1].p - cache.sv[j].p)), in);
            };
            V3 wi, wo;
            if (c.fused && !m->transmissive()) {
                // σ where path_contribution evaluates f (vertex_local's frame), so that the fused
                // evaluation of a proposal and this one of any state give the same σ bit for bit
                const bool hinted = sigma_hint && j < sigma_hint->size() && !std::isnan((*sigma_hint)[j]);
                if (hinted) {
                    sigma = (*sigma_hint)[j];
                } else {
                    const VertexLocal L = vertex_local(s, p, int(j) + 1);
                    sigma = c.sigma(*m, L.i, L.o);
                }
                if (c.opt.lobes || covariance) walk_local(wi, wo);
            } else {
                walk_local(wi, wo);
                sigma = c.sigma(*m, wi, wo);
            }
            if (c.opt.lobes) cache.lobes[j] = c.lobes(*m, wi, wo);
            if (covariance) lc = c.covariance(*m, wi, wo);
            if (mixture || c.opt.temper != 1) sigma_broad = c.global_sigma(*m);
            if (c.opt.temper != 1) sigma = hs::tempered_sigma(sigma, sigma_broad, c.opt.temper);
        }
        cache.steps[j] = hs::step_from_sigma(sigma, c.step);
        broad[j] = hs::step_from_sigma(sigma_broad, c.step);
        if (curvature) {
            // σ's lobe: precision 2/σ²·I and gradient −(2/σ²)·h (a Gaussian in slope centred on the
            // normal), unless the covariance shape's local lobe holds
            const double w = 2 / (sigma * sigma);
            cache.prec[j] = hs::Mat2(w, 0.0, 0.0, w);
            cache.grad[j] = cache.h[j] * (-w);
        }
        if (shaped) {
            const double v = 0.5 * sigma * sigma;
            if (!curvature) cache.cov[j] = hs::Mat2(v, 0.0, 0.0, v);  // σ's isotropic Σ unless the covariance holds
            if (lc.ok() || lc.status == ls::Status::not_concave) {
                // walk_local's BSDF frame G, the walk's tangent frame F
                const ls::Frame<double> G = ls::Frame<double>::from_normal(cache.sv[j].n);
                const ls::Frame<double> F = hs::tangent_frame(cache.sv[j]);
                hs::Mat2 R;  // column-major: R[b][a] = e_a(walk)·e_b(BSDF)
                R[0][0] = glm::dot(F.s, G.s);
                R[0][1] = glm::dot(F.t, G.s);
                R[1][0] = glm::dot(F.s, G.t);
                R[1][1] = glm::dot(F.t, G.t);
                if (curvature) {
                    cache.prec[j] = R * lc.precision * glm::transpose(R);
                    cache.grad[j] = R * lc.gradient;
                } else {
                    cache.cov[j] = R * lc.cov * glm::transpose(R);
                }
            }
        }
        if (c.opt.lobes && cache.diffuse[j]) {  // a diffuse vertex: one lobe, its own σ
            cache.lobes[j] = ls::LocalLobes{};
            cache.lobes[j].add(1, sigma);
            cache.lobes[j].normalise(sigma);
        }
        // the material decides the class (the renderer's StepOptions classify nothing by σ)
        if (cache.diffuse[j]) cache.steps[j].kind = broad[j].kind = hs::VertexClass::diffuse;
    }
    // the image-space budget: film[j] = ∂u/∂h_j = (∂u/∂x_1)·[J⁻¹]_{1,j}
    std::vector<hs::Mat2> row(n);
    std::vector<hs::Mat2>& film = cache.film;
    film.resize(n);
    lu.inverse_row(0, row);
    for (std::size_t j = 0; j < n; ++j) film[j] = M * row[j];
    if (curvature) {
        const double footprint = footprint_px(c);
        for (std::size_t j = 0; j < n; ++j) {
            if (!(cache.steps[j].s > 0)) {  // specular: no step, as under the budget
                cache.L[j] = hs::Step2{};
                cache.drift[j] = Vec2(0.0);
                continue;
            }
            const hs::CurvatureStep cs =
                hs::curvature_step(cache.prec[j], cache.grad[j], film[j], footprint, c.step.s_max);
            cache.L[j] = scaled_step(cs.L, c.step.scale);
            cache.drift[j] = cs.mean;
        }
    } else {
        rule_steps(c, cache.steps, cache.cov, film, cache.L);
    }
    if (c.opt.lobes && !lobe_steps(c, cache.steps, cache.lobes, film, cache.L_lobes)) return false;
    if (c.opt.chain == HsltChain::breakup && !breakup_prepare(c, p, broad, cache)) return false;
    for (const auto& L : cache.L)
        if (!(std::abs(L.det()) > 0) || !std::isfinite(L.det())) return false;
    if (mixture) {
        cache.L_broad.resize(n);
        rule_steps(c, broad, {}, film, cache.L_broad);
        for (const auto& L : cache.L_broad)
            if (!(std::abs(L.det()) > 0) || !std::isfinite(L.det())) return false;
    }
    cache.ok = true;
    return true;
}

bool hslt_step(const HsltContext& c, const Path& x, double fx, HsltCache& cx, Path& y, double& fy, Rgb& rgb_y,
               HsltCache& cy, Rng& rng, double& log_ratio, HsltStats& st) {
    const Scene& s = c.s;
    const std::size_t n = x.v.size() >= 1 ? x.v.size() - 1 : 0;
    // every random number up front: the stream does not depend on where a proposal fails
    thread_local std::vector<Vec2> g;
    g.resize(std::max<std::size_t>(n, 1));
    for (auto& gj : g) gj = hs::standard_normal2(rng.uniform(), rng.uniform());
    // the defensive mixture's component per vertex (no draw without it: the same stream as before)
    const double eps = c.opt.defensive;
    thread_local std::vector<char> wide;
    wide.assign(n, 0);
    if (eps > 0)
        for (auto& w : wide) w = rng.uniform() < eps;
    // the lobe draw's uniform per vertex (none without it)
    thread_local std::vector<double> lobe_u;
    lobe_u.assign(n, 0.0);
    if (c.opt.lobes)
        for (auto& u : lobe_u) u = rng.uniform();
    // break-up chains: the cut, the film and the light steps (no draw without them)
    const bool breakup = c.opt.chain == HsltChain::breakup && n > 0;
    double u_cut = 0;
    BreakupDraws dr{g, wide, lobe_u};
    if (breakup) {
        u_cut = rng.uniform();
        dr.film = hs::standard_normal2(rng.uniform(), rng.uniform());
        dr.light = hs::standard_normal2(rng.uniform(), rng.uniform());
    }
    y.v = x.v;
    if (n == 0) {
        // k = 1 (camera → light): a symmetric film-point perturbation, the ray retraced
        ++st.film_only;
        y.x = x.x + c.pixel_sigma * g[0].x;
        y.y = x.y + c.pixel_sigma * g[0].y;
        if (!(y.x >= 0 && y.x < s.camera.width && y.y >= 0 && y.y < s.camera.height)) return false;
        const auto hit = s.intersect(Ray{s.camera.position, s.camera.direction(y.x, y.y)});
        if (!hit || x.v.empty() || hit->shape != x.v[0].shape) return false;
        y.v[0] = vertex_of(*hit);
        fy = path_contribution(s, y, rgb_y);
        if (!(fy > 0)) return false;
        log_ratio = std::log(fy) - std::log(fx);
        return true;
    }
    ++st.steps;
    st.last_lens = st.last_sub = -2;
    if (!hslt_cache_matches(cx, x)) hslt_prepare(c, x, cx);
    if (!cx.ok) {
        ++st.state_failures;
        return false;
    }
    if (breakup) {
        const std::size_t cut = sample_breakup(cx.pmf, u_cut);
        if (cut < n) {  // a cut at x_b, b = cut + 1
            const auto bin = [](std::size_t v) { return std::min(v, HsltStats::Breakup::bins - 1); };
            st.last_lens = int(bin(cut));
            st.last_sub = int(bin(n - 1 - cut));
            ++st.breakup.lens[bin(cut)];
            ++st.breakup.sub[bin(n - 1 - cut)];
            return hslt_breakup_step(c, x, fx, cx, cut + 1, dr, y, fy, rgb_y, cy, log_ratio, st);
        }
        ++st.breakup.whole;
        st.last_lens = st.last_sub = -1;
    }
    for (std::size_t j = 0; j < n; ++j) {
        auto& pc = cx.diffuse[j] ? st.diffuse : st.glossy;
        ++pc.vertices;
        if (cx.sv[j].type.interaction == hs::Interaction::refraction) ++st.refraction_vertices;
        double total = 0;
        for (const auto& v : cx.steps) total += v.sigma;
        pc.share += cx.steps[j].sigma / total;
        double l1 = 0, l2 = 0;
        step_singular_values(cx.L[j], l1, l2);
        if (l2 < cx.steps[j].s * (1 - 1e-9)) ++pc.capped;
    }
    // proposal h′_j = h_j + L_j·g_j (the defensive mixture: L_broad,j with probability ε), then
    // the walk from x
    // (the lobe draw: lobe k of x_j with probability w_k, unless the broad step was drawn)
    std::vector<Vec2> target(n), h(n);
    thread_local std::vector<int> drawn;
    drawn.assign(n, -1);
    for (std::size_t j = 0; j < n; ++j) {
        const hs::Step2* L = wide[j] ? &cx.L_broad[j] : &cx.L[j];
        if (c.opt.lobes && !wide[j]) {
            drawn[j] = int(pick_lobe(cx.lobes[j], lobe_u[j]));
            L = &cx.L_lobes[j * ls::LocalLobes::capacity + std::size_t(drawn[j])];
        }
        target[j] = cx.h[j] + scaled_step(*L, c.scale).apply(g[j]);
        if (!wide[j] && !cx.drift.empty()) target[j] += cx.drift[j];  // the curvature rule's mean
    }
    std::vector<WalkSurface> geo(n);
    for (std::size_t j = 0; j < n; ++j) {
        geo[j] = walk_surface(s, x.v[j]);
        geo[j].type = cx.sv[j].type;
    }
    const V3 cam = s.camera.position, last = x.v.back().p;
    std::vector<hs::SurfaceVertex> sv = cx.sv;
    std::vector<V2> uv = cx.uv;
    std::vector<int> prim = cx.prim;
    int it = 0;
    const WalkResult wr =
        manifold_walk(c.opt, cam, last, geo, cx.orient, sv, uv, prim, target, h, it, &st.reprojections);
    if (!walk_converged(wr, it, st)) return false;
    // the new path; the film point follows x_1
    for (std::size_t j = 0; j < n; ++j) {
        y.v[j].p = sv[j].p;
        if (geo[j].geometry) {
            y.v[j].n = sv[j].n * cx.orient[j];
        } else {  // a mesh vertex: geometric normal of its triangle, shading normal of the walk
            y.v[j].prim = prim[j];
            y.v[j].n = triangle_frame(s.meshes[std::size_t(geo[j].mesh)], std::uint32_t(prim[j])).ng;
            y.v[j].ns = sv[j].n * cx.orient[j];
        }
    }
    if (!s.camera.film_point(glm::normalize(sv[0].p - cam), y.x, y.y) ||
        !(y.x >= 0 && y.x < s.camera.width && y.y >= 0 && y.y < s.camera.height)) {
        ++st.film_failures;
        return false;
    }
    // the same side of arrival, and of departure at a transmitting material, at every vertex
    if (!sides_kept(s, cx, y, 0)) {
        ++st.side_failures;
        return false;
    }
    thread_local std::vector<double> sigma_y;  // σ from the fused evaluation, for hslt_prepare
    fy = c.fused ? path_contribution(s, y, rgb_y, c.fused, sigma_y) : path_contribution(s, y, rgb_y);
    if (!(fy > 0)) {
        ++st.zero_contribution;
        return false;
    }
    // every segment of the new path unoccluded (camera → y_1 also makes y_1 the first hit)
    for (std::size_t j = 0; j <= n; ++j) {
        const V3 a = j == 0 ? cam : sv[j - 1].p, b = j == n ? last : sv[j].p;
        if (!s.visible(a, b)) {
            ++st.occlusion_failures;
            return false;
        }
    }
    // reversibility (Kaplanyan et al. 2014, §5): the walk from y back to h(x) must land on x
    if (!c.opt.skip_reverse_walk && !walks_back(c.opt, cam, last, geo, cx.orient, sv, uv, prim, cx.h, cx.sv)) {
        ++st.reverse_failures;
        return false;
    }
    // the reverse step, σ and the determinant at the proposal
    if (!hslt_prepare(c, y, cy, c.fused ? &sigma_y : nullptr)) {
        ++st.state_failures;
        return false;
    }
    log_ratio = std::log(fy) - std::log(fx);
    if (!c.opt.drop_determinant) log_ratio += cy.log_det - cx.log_det;
    if (breakup && !c.opt.drop_breakup_pmf) {  // the whole-path entry of the break-up pmf at y and at x
        if (!(cy.pmf[n] > 0)) {
            ++st.state_failures;
            return false;
        }
        log_ratio += std::log(cy.pmf[n]) - std::log(cx.pmf[n]);
    }
    const double k = c.scale;
    constexpr std::size_t K = ls::LocalLobes::capacity;
    for (std::size_t j = 0; j < n; ++j) {
        const bool mix = eps > 0;
        if (c.opt.lobes) {
            log_ratio += lobe_step_log_ratio(
                cx.h[j], cy.h[j], cx.lobes[j], &cx.L_lobes[j * K], mix ? cx.L_broad[j] : cx.L[j], cy.lobes[j],
                &cy.L_lobes[j * K], mix ? cy.L_broad[j] : cy.L[j], eps, k, drawn[j], c.opt.drop_mixture_density);
            continue;
        }
        if (c.opt.rule == StepRule::curvature) {
            log_ratio += curvature_step_log_ratio(cx.h[j], cy.h[j], cx.L[j], cx.drift[j], mix ? cx.L_broad[j] : cx.L[j],
                                                  cy.L[j], cy.drift[j], mix ? cy.L_broad[j] : cy.L[j], eps, k,
                                                  c.opt.drop_reverse_density);
            continue;
        }
        log_ratio += vertex_step_log_ratio(cx.h[j], cy.h[j], cx.L[j], mix ? cx.L_broad[j] : cx.L[j], cy.L[j],
                                           mix ? cy.L_broad[j] : cy.L[j], eps, k, c.opt.drop_mixture_density);
    }
    return std::isfinite(log_ratio) || log_ratio == -std::numeric_limits<double>::infinity();
}

SmallStepResult hslt_small_step(const MltContext& c, State& x, State& y, Rng& rng, MoveScratch& scratch,
                                RenderStats& stats) {
    // the run's σ source at glossy vertices (mlt_state.hpp); the steps as the driver set them up
    HsltContext hc{c.s,
                   c.opt.hslt,
                   c.step,
                   c.pixel_sigma,
                   [&c](const Material& m, const V3& i, const V3& o) { return vertex_sigma(c, m, i, o); },
                   [&c](const Material& m) { return c.sigma_table.global[std::size_t(&m - c.s.materials.data())]; },
                   [&c](const Material& m, const V3& i, const V3& o) {
                       return mode_lobes(c.sigma_table, c.opt, c.s, int(&m - c.s.materials.data()), i, o);
                   },
                   [&c](const Material& m, const V3& i, const V3& o) {
                       FusedVertex r;
                       r.sigma = vertex_sigma_with_f(c, m, i, o, r.f);
                       return r;
                   },
                   scratch.hslt_scale};
    if (c.opt.hslt.rule != StepRule::budget && c.opt.hslt.shape == StepShape::covariance)
        hc.covariance = [&c](const Material& m, const V3& i, const V3& o) {
            // σ's measure, bounds and channel weights; the best method of the held model
            ls::CovarianceOptions co;
            co.measure = c.opt.sigma_options.measure;
            co.sigma_min = c.opt.sigma_options.sigma_min;
            co.sigma_max = c.opt.sigma_options.sigma_max;
            co.channel_weights = c.opt.sigma_options.channel_weights;
            return ls::local_covariance(m.bsdf, i, o, co);
        };
    SmallStepResult r;
    r.valid = hslt_step(hc, x.path, x.f, x.hslt, y.path, y.f, y.rgb, y.hslt, rng, r.log_ratio, stats.hslt);
    // every mode: the σ the forward step used at the glossy inner vertices (as the retrace move)
    if (x.hslt.ok)
        for (std::size_t j = 0; j < x.hslt.steps.size(); ++j)
            if (!x.hslt.diffuse[j]) record_vertex_sigma(c.s, x.path.v[j].shape, x.hslt.steps[j].sigma, stats);
    return r;
}

bool walk_converged(WalkResult wr, int iterations, HsltStats& st) {
    ++st.walks;
    st.iterations += std::uint64_t(iterations);
    if (wr == WalkResult::converged) return true;
    ++st.newton_failures;
    if (wr == WalkResult::left_domain) ++st.domain_failures;
    if (wr == WalkResult::singular) ++st.singular_failures;
    return false;
}

bool walks_back(const HsltOptions& o, const V3& first, const V3& last, const std::vector<WalkSurface>& surf,
                const std::vector<double>& orient, const std::vector<hs::SurfaceVertex>& sv, const std::vector<V2>& uv,
                const std::vector<int>& prim, const std::vector<Vec2>& h_x,
                const std::vector<hs::SurfaceVertex>& home) {
    thread_local std::vector<hs::SurfaceVertex> sv_back;
    thread_local std::vector<V2> uv_back;
    thread_local std::vector<int> prim_back;
    thread_local std::vector<Vec2> h_back;
    sv_back = sv;
    uv_back = uv;
    prim_back = prim;
    h_back.resize(sv.size());
    int it = 0;
    if (manifold_walk(o, first, last, surf, orient, sv_back, uv_back, prim_back, h_x, h_back, it) !=
        WalkResult::converged)
        return false;
    for (std::size_t j = 0; j < sv.size(); ++j) {
        const V3 prev = j == 0 ? first : home[j - 1].p;
        if (!(glm::length(sv_back[j].p - home[j].p) <= o.reverse_tolerance * glm::length(home[j].p - prev)))
            return false;
    }
    return true;
}

double vertex_step_log_ratio(const Vec2& h_x, const Vec2& h_y, const hs::Step2& L_x, const hs::Step2& Lb_x,
                             const hs::Step2& L_y, const hs::Step2& Lb_y, double eps, double k, bool drop_mixture) {
    if (eps > 0 && !drop_mixture)
        return hs::log_mixture_density(h_x, h_y, scaled_step(L_y, k), scaled_step(Lb_y, k), eps) -
               hs::log_mixture_density(h_y, h_x, scaled_step(L_x, k), scaled_step(Lb_x, k), eps);
    return hs::log_proposal_ratio(h_x, h_y, scaled_step(L_x, k), scaled_step(L_y, k));
}

double curvature_step_log_ratio(const Vec2& h_x, const Vec2& h_y, const hs::Step2& L_x, const Vec2& mu_x,
                                const hs::Step2& Lb_x, const hs::Step2& L_y, const Vec2& mu_y, const hs::Step2& Lb_y,
                                double eps, double k, bool drop_reverse) {
    const double forward =
        hs::log_drift_mixture_density(h_y, h_x, mu_x, scaled_step(L_x, k), scaled_step(Lb_x, k), eps);
    if (drop_reverse) return -forward;
    return hs::log_drift_mixture_density(h_x, h_y, mu_y, scaled_step(L_y, k), scaled_step(Lb_y, k), eps) - forward;
}

bool lobe_steps(const HsltContext& c, std::span<const hs::VertexStep> steps, std::span<const ls::LocalLobes> lobes,
                std::span<const hs::Mat2> film, std::vector<hs::Step2>& out) {
    constexpr std::size_t K = ls::LocalLobes::capacity;
    const double footprint = footprint_px(c);
    out.assign(steps.size() * K, hs::Step2{});
    for (std::size_t q = 0; q < steps.size(); ++q)
        for (std::size_t k = 0; k < lobes[q].size(); ++k) {
            hs::VertexStep own = steps[q];
            if (own.kind != hs::VertexClass::diffuse) {
                own = hs::step_from_sigma(lobes[q][k].sigma, c.step);
                own.kind = steps[q].kind;  // the material decides the class, as for the σ-mode step
            }
            hs::Step2& L = out[q * K + k];
            L = hs::budget_step(steps, q, own, film[q], footprint, c.opt.split);
            if (!(std::abs(L.det()) > 0) || !std::isfinite(L.det())) return false;
        }
    return true;
}

void rule_steps(const HsltContext& c, std::span<const hs::VertexStep> steps, std::span<const hs::Mat2> cov,
                std::span<const hs::Mat2> film, std::span<hs::Step2> out) {
    const double footprint = footprint_px(c);
    if (c.opt.rule == StepRule::budget) {
        hs::budget_steps(steps, film, footprint, out, c.opt.split);
        return;
    }
    // Σ scales with the step factor squared, as the budget's cap s = scale·√(2/π)·σ does
    const double k2 = c.step.scale * c.step.scale;
    for (std::size_t j = 0; j < steps.size(); ++j) {
        if (!(steps[j].s > 0)) {  // specular: no step, as under the budget
            out[j] = hs::Step2{};
            continue;
        }
        const double v = 0.5 * steps[j].sigma * steps[j].sigma * k2;
        const hs::Mat2 S = j < cov.size() ? cov[j] * k2 : hs::Mat2(v, 0.0, 0.0, v);
        out[j] = hs::lobe_rule_step(S, film[j], footprint, c.step.s_max);
    }
}

std::size_t pick_lobe(const ls::LocalLobes& l, double u) {
    double acc = 0;
    for (std::size_t k = 0; k + 1 < l.size(); ++k) {
        acc += l[k].weight;
        if (u < acc) return k;
    }
    return l.size() - 1;
}

double lobe_step_log_ratio(const Vec2& h_x, const Vec2& h_y, const ls::LocalLobes& w_x, const hs::Step2* L_x,
                           const hs::Step2& Lb_x, const ls::LocalLobes& w_y, const hs::Step2* L_y,
                           const hs::Step2& Lb_y, double eps, double k, int drawn, bool drop_mixture) {
    if (drop_mixture) {  // the drawn component's Gaussian at both states (biased on purpose)
        if (drawn < 0) return hs::log_proposal_ratio(h_x, h_y, scaled_step(Lb_x, k), scaled_step(Lb_y, k));
        const std::size_t kx = std::size_t(drawn), ky = std::min(kx, w_y.size() - 1);
        return hs::log_proposal_ratio(h_x, h_y, scaled_step(L_x[kx], k), scaled_step(L_y[ky], k));
    }
    // ln Σ_k W_k·N(to − from; S_k) with the lobes' (1 − ε)·w_k and the broad step's ε
    const auto log_q = [&](const Vec2& to, const Vec2& from, const ls::LocalLobes& w, const hs::Step2* L,
                           const hs::Step2& Lb) {
        std::array<hs::Step2, ls::LocalLobes::capacity + 1> S{};
        std::array<double, ls::LocalLobes::capacity + 1> W{};
        for (std::size_t q = 0; q < w.size(); ++q) {
            S[q] = scaled_step(L[q], k);
            W[q] = (1 - eps) * w[q].weight;
        }
        S[w.size()] = scaled_step(Lb, k);
        W[w.size()] = eps;
        return hs::log_lobe_mixture_density(to, from, std::span<const hs::Step2>(S.data(), w.size() + 1),
                                            std::span<const double>(W.data(), w.size() + 1));
    };
    return log_q(h_x, h_y, w_y, L_y, Lb_y) - log_q(h_y, h_x, w_x, L_x, Lb_x);
}

nlohmann::json hslt_stats_json(const HsltStats& st) {
    const auto per = [](double a, double b) { return b > 0 ? a / b : 0.0; };
    nlohmann::json j;
    j["steps"] = st.steps;
    j["accepted"] = st.accepted;
    j["acceptance"] = per(double(st.accepted), double(st.steps));
    j["film_only_steps"] = st.film_only;
    j["newton_failures"] = st.newton_failures;
    j["newton_failures_domain"] = st.domain_failures;
    j["newton_failures_singular"] = st.singular_failures;
    j["reverse_walk_failures"] = st.reverse_failures;
    j["occlusion_failures"] = st.occlusion_failures;
    j["side_failures"] = st.side_failures;
    j["film_failures"] = st.film_failures;
    j["zero_contribution"] = st.zero_contribution;
    j["state_failures"] = st.state_failures;
    j["mean_iterations"] = per(double(st.iterations), double(st.walks));
    j["mesh_reprojections"] = st.reprojections;
    j["refraction_vertices"] = st.refraction_vertices;
    const auto per_class = [&](const HsltStats::PerClass& pc) {
        return nlohmann::json{{"vertices", pc.vertices},
                              {"mean_budget_share", per(pc.share, double(pc.vertices))},
                              {"budget_capped_fraction", per(double(pc.capped), double(pc.vertices))}};
    };
    j["glossy"] = per_class(st.glossy);
    j["diffuse"] = per_class(st.diffuse);
    const auto& b = st.breakup;
    std::uint64_t cuts = 0;
    for (const auto v : b.lens) cuts += v;
    if (cuts + b.whole > 0) {
        nlohmann::json bj;
        bj["whole_path"] = {{"steps", b.whole},
                            {"share", per(double(b.whole), double(cuts + b.whole))},
                            {"acceptance", per(double(b.whole_accepted), double(b.whole))}};
        const auto hist = [&](const auto& steps, const auto& acc) {
            nlohmann::json h = nlohmann::json::array();
            for (std::size_t i = 0; i < HsltStats::Breakup::bins; ++i)
                h.push_back({{"length", i},
                             {"steps", steps[i]},
                             {"share", per(double(steps[i]), double(cuts + b.whole))},
                             {"acceptance", per(double(acc[i]), double(steps[i]))}});
            return h;
        };
        bj["lens_length"] = hist(b.lens, b.lens_accepted);
        bj["sub_chain_length"] = hist(b.sub, b.sub_accepted);
        bj["lens_failures"] = b.lens_failures;
        bj["light_failures"] = b.light_failures;
        bj["light_held"] = b.light_fixed;
        bj["sub_chain_glossy"] = per_class(b.glossy);
        bj["sub_chain_diffuse"] = per_class(b.diffuse);
        j["breakup"] = bj;
    }
    return j;
}

}  // namespace lsr

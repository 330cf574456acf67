// localsigma example renderer — break-up chains of the HSLT move (docs/renderer.md §5.11).
//
// A cut at inner vertex x_b (1 ≤ b ≤ k−1, drawn from the break-up pmf of the state) splits the
// path (u; x_1 … x_k) into
//   - the lens sub-path camera … x_b: the film point moves by an isotropic Gaussian, the camera
//     ray and the vertices x_1 … x_{b−1} are re-traced with each one's half vector kept (the
//     incoming direction is the new one, the slope in the frame facing it is x's), to x_b;
//   - the light vertex x_k: an isotropic tangent-plane Gaussian on its emitter, mapped onto the
//     shape through its parametrisation (surface_param.hpp);
//   - the sub-chain x_b … x_k: the interior x_{b+1} … x_{k−1} walked on the manifold to perturbed
//     half vectors with both (new) ends held, the image budget split over that interior only.
// In the coordinates Φ_b = (u, h_1 … h_{b−1}, h_{b+1} … h_{k−1}, x_k) the move is a product of
// kernels: a symmetric Gaussian on u, the identity on the kept half vectors, the Gaussian step on
// the walked ones, the light kernel on x_k. The path density in Φ_b is f·|∂X/∂Φ_b| with
// X = (u, x_2 … x_k); ∂X/∂Φ_b is block-triangular, so
//   |∂X/∂Φ_b| = Π_{j<b} |∂x_{j+1}/∂h_j| · |∂(x_{b+1} … x_{k−1})/∂(h_{b+1} … h_{k−1})|_{x_b, x_k held}
// and, with P_b the pmf,
//   ln a = ln f(y) − ln f(x) + ln P_b(y) − ln P_b(x) + Σ_{j<b} [ln J_j(y) − ln J_j(x)]
//          + ln|∂x_sub/∂h_sub|(y) − ln|∂x_sub/∂h_sub|(x) + Σ_sub [ln q(h_x | h_y; L(y)) − ln q(h_y | h_x; L(x))]
//          + ln q_light(x_k | y_k) − ln q_light(y_k | x_k).
#include "hslt_move.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace lsr {

namespace ls = localsigma;
namespace hs = localsigma::hslt;
using Vec2 = ls::Vec2<double>;

namespace {

/// ln of the isotropic 2-D Gaussian density N(δ; 0, σ²I).
double log_gauss2(const Vec2& d, double sigma) {
    return -glm::dot(d, d) / (2 * sigma * sigma) - std::log(2 * std::numbers::pi * sigma * sigma);
}

/// An analytic shape at parameters uv: the point, its outside normal, the map D from (u, v) to
/// the tangent coordinates along the frame (s, t) of ∂p/∂u (as in the manifold walk), and
/// |∂p/∂u × ∂p/∂v| (area per unit parameter area).
struct ChartPoint {
    V3 p{0}, n{0};
    hs::Mat2 D{1.0};
    double area_jacobian = 0;
};
ChartPoint chart_point_at(const Geometry& g, V2 uv) {
    const hs::SurfaceVertex sv = surface_vertex(g, uv, 1.0);
    ChartPoint c;
    c.p = sv.p;
    c.n = sv.n;
    c.D = tangent_chart_map(sv);
    c.area_jacobian = glm::length(glm::cross(sv.dpdu, sv.dpdv));
    return c;
}

/// ln|∂(x_{b+1} … x_{k−1})/∂(h_{b+1} … h_{k−1})| in area measure with x_b and x_k held:
/// −ln|det J_sub| − Σ ln|n_s·n_g| (ChainJacobian is per tangent coordinates; hslt_prepare). 0 for
/// an empty sub-chain; NaN where the chain is not regular.
double sub_log_det(const HsltCache& c, std::size_t b, const V3& first, const V3& last) {
    const std::size_t n = c.sv.size();
    if (b >= n) return 0;
    thread_local std::vector<hs::SurfaceVertex> sv;
    thread_local std::vector<Vec2> h;
    sv.assign(c.sv.begin() + std::ptrdiff_t(b), c.sv.end());
    h.resize(sv.size());
    hs::ChainJacobian J;
    hs::BlockTridiagonalLU lu;
    if (!hs::evaluate_chain(first, sv, last, h, &J) || !lu.factor(J)) return std::numeric_limits<double>::quiet_NaN();
    double r = -lu.log_abs_det();
    for (std::size_t j = b; j < n; ++j) r -= c.log_c[j];
    return r;
}

}  // namespace

LightStep light_step(const Geometry& g, const V3& x, const Vec2& z, double lambda) {
    LightStep r;
    const V2 uvx = surface_uv(g, x);
    const ChartPoint px = chart_point_at(g, uvx);
    const double sl = std::sqrt(area(g) / (2 * std::numbers::pi)) / lambda;
    const Vec2 delta = z * sl;
    const double det_x = glm::determinant(px.D);
    if (!(std::abs(det_x) > 0) || !(px.area_jacobian > 0)) return r;
    r.du = glm::inverse(px.D) * delta;
    const V2 uvy = uvx + V2(r.du.x, r.du.y);
    if (!(std::abs(r.du.x) <= std::numbers::pi / 2 && std::abs(r.du.y) <= std::numbers::pi / 2) || !in_domain(g, uvy))
        return r;
    const ChartPoint py = chart_point_at(g, uvy);
    const double det_y = glm::determinant(py.D);
    if (!(std::abs(det_y) > 0) || !(py.area_jacobian > 0)) return r;
    r.p = py.p;
    r.n = py.n;
    r.log_forward = log_gauss2(delta, sl) + std::log(std::abs(det_x)) - std::log(py.area_jacobian);
    r.log_reverse = log_gauss2(py.D * (-r.du), sl) + std::log(std::abs(det_y)) - std::log(px.area_jacobian);
    r.ok = std::isfinite(r.log_forward) && std::isfinite(r.log_reverse);
    return r;
}

bool breakup_prepare(const HsltContext& c, const Path& p, const std::vector<hs::VertexStep>& broad, HsltCache& cache) {
    const Scene& s = c.s;
    const std::size_t n = cache.sv.size();
    if (c.opt.defensive > 0)
        cache.steps_broad.assign(broad.begin(), broad.begin() + std::ptrdiff_t(n));
    else
        cache.steps_broad.clear();
    cache.lens_h.assign(n, Vec2(0.0));
    cache.lens_type.assign(n, hs::VertexType::reflect());
    cache.lens_log_jac.assign(n, 0.0);
    // the lens data of x_1 … x_{k−2} (a cut at x_b re-traces x_1 … x_{b−1}); where it fails at
    // x_j, no cut beyond x_j
    std::size_t traceable = n;
    for (std::size_t j = 1; j < n; ++j) {
        if (!material_of(s, p.v[j - 1].shape)) return false;
        const auto rv = retrace_vertex(s, p, int(j));
        if (!rv) {
            traceable = j;
            break;
        }
        cache.lens_h[j - 1] = rv->h;
        cache.lens_type[j - 1] = rv->type;
        cache.lens_log_jac[j - 1] = std::log(rv->jacobian);
    }
    // the pmf: a weight per inner vertex (localsigma::hslt::breakup_weight), σ_j the mode's (a
    // diffuse vertex: the large effective σ), t_j = |h_j|, film_j = ∂u/∂h_j; then breakup_pmf
    thread_local std::vector<double> w;
    w.assign(n, 0.0);
    const double footprint = footprint_px(c);
    const double image_area = double(s.camera.width) * double(s.camera.height);
    for (std::size_t q = 0; q < n && q + 1 <= traceable; ++q)
        w[q] = hs::breakup_weight(glm::length(cache.h[q]), cache.steps[q].sigma, cache.film[q], footprint, image_area);
    cache.pmf.resize(n + 1);
    hs::breakup_pmf(w, cache.pmf);
    return true;
}

std::size_t sample_breakup(const std::vector<double>& pmf, double u) {
    double acc = 0;
    std::size_t last = pmf.size() - 1;
    for (std::size_t j = 0; j < pmf.size(); ++j) {
        if (!(pmf[j] > 0)) continue;
        acc += pmf[j];
        last = j;
        if (u < acc) return j;
    }
    return last;  // u within rounding of 1
}

bool hslt_breakup_step(const HsltContext& c, const Path& x, double fx, HsltCache& cx, std::size_t b,
                       const BreakupDraws& dr, Path& y, double& fy, Rgb& rgb_y, HsltCache& cy, double& log_ratio,
                       HsltStats& st) {
    const Scene& s = c.s;
    const std::size_t n = cx.sv.size();  // inner vertices x_1 … x_n, the light x_{n+1} = x.v[n]
    auto& bs = st.breakup;
    const V3 cam = s.camera.position;
    y.v = x.v;
    // the lens sub-path: film point, camera ray, x_1 … x_{b−1} with their half vectors kept
    const double sf =
        std::sqrt(double(s.camera.width) * double(s.camera.height) / (2 * std::numbers::pi)) / c.opt.lambda;
    y.x = x.x + sf * dr.film.x;
    y.y = x.y + sf * dr.film.y;
    if (!s.camera.on_film(y.x, y.y)) {
        ++bs.lens_failures;
        return false;
    }
    Ray r{cam, s.camera.direction(y.x, y.y)};
    for (std::size_t j = 1; j <= b; ++j) {
        const auto hit = s.intersect(r);
        if (!hit || hit->shape != x.v[j - 1].shape) {
            ++bs.lens_failures;
            return false;
        }
        y.v[j - 1] = vertex_of(*hit);
        if (j == b) break;
        const Frame fr = facing_frame(y.v[j - 1], -r.d);
        const hs::VertexType ty = cx.lens_type[j - 1];
        const auto inv = hs::outgoing_from_slope(fr.to_local(-r.d), cx.lens_h[j - 1], ty);
        if (!inv.ok() || !(ty.interaction == hs::Interaction::reflection ? inv.o.z > 0 : inv.o.z < 0)) {
            ++bs.lens_failures;
            return false;
        }
        r = Ray{hit->p, fr.to_world(inv.o)};
    }
    // the light vertex on its emitter (held on a mesh emitter). The parameter step du = D⁻¹·δ is
    // kept below π/2 per axis (a symmetric rule: the reverse step is −du), so that on periodic
    // parameters (sphere, cylinder) no other preimage of y contributes to the density.
    double log_light = 0;  // ln q_light(x_k | y_k) − ln q_light(y_k | x_k)
    const Shape& lsh = s.shapes[std::size_t(x.v[n].shape)];
    if (lsh.mesh >= 0) {
        ++bs.light_fixed;
    } else {
        const LightStep ls_ = light_step(lsh.geometry, x.v[n].p, dr.light, c.opt.lambda);
        if (!ls_.ok) {
            ++bs.light_failures;
            return false;
        }
        y.v[n].p = ls_.p;
        y.v[n].n = ls_.n;
        log_light = ls_.log_reverse - ls_.log_forward;
    }
    // the walked sub-chain x_{b+1} … x_n between the new x_b and the new light vertex
    const std::size_t m = n - b;
    const double footprint = footprint_px(c);
    const bool mixture = c.opt.defensive > 0;
    thread_local std::vector<hs::Step2> Lx, Lbx, Ly, Lby, LLx, LLy;
    const auto sub_steps = [&](const HsltCache& h, std::vector<hs::Step2>& L, std::vector<hs::Step2>& Lb,
                               std::vector<hs::Step2>& LL) {
        L.resize(m);
        // the lobe and curvature rules share nothing: the sub-chain's steps are the whole path's
        if (c.opt.rule != StepRule::budget)
            std::copy(h.L.begin() + std::ptrdiff_t(b), h.L.end(), L.begin());
        else
            hs::budget_steps(std::span(h.steps).subspan(b), std::span(h.film).subspan(b), footprint, L, c.opt.split);
        if (c.opt.lobes && !lobe_steps(c, std::span(h.steps).subspan(b), std::span(h.lobes).subspan(b),
                                       std::span(h.film).subspan(b), LL))
            return false;
        if (mixture) {
            Lb.resize(m);
            if (c.opt.rule != StepRule::budget)
                std::copy(h.L_broad.begin() + std::ptrdiff_t(b), h.L_broad.end(), Lb.begin());
            else
                hs::budget_steps(std::span(h.steps_broad).subspan(b), std::span(h.film).subspan(b), footprint, Lb,
                                 c.opt.split);
        }
        for (std::size_t q = 0; q < m; ++q)
            if (!(std::abs(L[q].det()) > 0) || (mixture && !(std::abs(Lb[q].det()) > 0))) return false;
        return true;
    };
    if (!sub_steps(cx, Lx, Lbx, LLx)) {
        ++st.state_failures;
        return false;
    }
    double total = 0;
    for (std::size_t j = b; j < n; ++j) total += cx.steps[j].sigma;
    for (std::size_t q = 0; q < m; ++q) {
        const std::size_t j = b + q;
        auto& pc = cx.diffuse[j] ? bs.diffuse : bs.glossy;
        ++pc.vertices;
        pc.share += cx.steps[j].sigma / total;
        double l1 = 0, l2 = 0;
        step_singular_values(Lx[q], l1, l2);
        if (l2 < cx.steps[j].s * (1 - 1e-9)) ++pc.capped;
    }
    thread_local std::vector<WalkSurface> geo;
    thread_local std::vector<hs::SurfaceVertex> sv;
    thread_local std::vector<V2> uv;
    thread_local std::vector<int> prim;
    thread_local std::vector<double> orient;
    thread_local std::vector<Vec2> target, h, h_x;
    geo.resize(m);
    target.resize(m);
    h.resize(m);
    sv.assign(cx.sv.begin() + std::ptrdiff_t(b), cx.sv.end());
    uv.assign(cx.uv.begin() + std::ptrdiff_t(b), cx.uv.end());
    prim.assign(cx.prim.begin() + std::ptrdiff_t(b), cx.prim.end());
    orient.assign(cx.orient.begin() + std::ptrdiff_t(b), cx.orient.end());
    h_x.assign(cx.h.begin() + std::ptrdiff_t(b), cx.h.end());
    constexpr std::size_t K = ls::LocalLobes::capacity;
    thread_local std::vector<int> drawn;
    drawn.assign(m, -1);
    for (std::size_t q = 0; q < m; ++q) {
        const std::size_t j = b + q;
        geo[q] = walk_surface(s, x.v[j]);
        geo[q].type = cx.sv[j].type;
        const hs::Step2* L = dr.wide[j] ? &Lbx[q] : &Lx[q];
        if (c.opt.lobes && !dr.wide[j]) {  // the lobe draw: lobe k of x_j with probability w_k
            drawn[q] = int(pick_lobe(cx.lobes[j], dr.lobe_u[j]));
            L = &LLx[q * K + std::size_t(drawn[q])];
        }
        target[q] = cx.h[j] + scaled_step(*L, c.scale).apply(dr.g[j]);
        if (!dr.wide[j] && !cx.drift.empty()) target[q] += cx.drift[j];  // the curvature rule's mean
    }
    const V3 first_y = y.v[b - 1].p, last_y = y.v[n].p;
    if (m > 0) {
        int it = 0;
        const WalkResult wr =
            manifold_walk(c.opt, first_y, last_y, geo, orient, sv, uv, prim, target, h, it, &st.reprojections);
        if (!walk_converged(wr, it, st)) return false;
        for (std::size_t q = 0; q < m; ++q) {
            const std::size_t j = b + q;
            y.v[j].p = sv[q].p;
            if (geo[q].geometry) {
                y.v[j].n = sv[q].n * orient[q];
            } else {
                y.v[j].prim = prim[q];
                y.v[j].n = triangle_frame(s.meshes[std::size_t(geo[q].mesh)], std::uint32_t(prim[q])).ng;
                y.v[j].ns = sv[q].n * orient[q];
            }
        }
        if (!sides_kept(s, cx, y, b)) {
            ++st.side_failures;
            return false;
        }
    }
    thread_local std::vector<double> sigma_y;  // σ from the fused evaluation, for hslt_prepare
    fy = c.fused ? path_contribution(s, y, rgb_y, c.fused, sigma_y) : path_contribution(s, y, rgb_y);
    if (!(fy > 0)) {
        ++st.zero_contribution;
        return false;
    }
    // the lens segments are first hits; the walked ones and the one to the light are tested
    for (std::size_t j = b; j <= n; ++j)
        if (!s.visible(y.v[j - 1].p, y.v[j].p)) {
            ++st.occlusion_failures;
            return false;
        }
    // reversibility of the walk: from y, with x's ends, back to h(x) must land on x
    if (m > 0 && !c.opt.skip_reverse_walk) {
        thread_local std::vector<hs::SurfaceVertex> home;
        home.assign(cx.sv.begin() + std::ptrdiff_t(b), cx.sv.end());
        if (!walks_back(c.opt, x.v[b - 1].p, x.v[n].p, geo, orient, sv, uv, prim, h_x, home)) {
            ++st.reverse_failures;
            return false;
        }
    }
    // the proposal's cache: σ, budget, lens data and pmf at y; the same shape of path, side and
    // type at every vertex, else the reverse move could not return to x
    if (!hslt_prepare(c, y, cy, c.fused ? &sigma_y : nullptr)) {
        ++st.state_failures;
        return false;
    }
    for (std::size_t j = 0; j < n; ++j)
        if (cy.orient[j] != cx.orient[j] || !same_type(cy.sv[j].type, cx.sv[j].type) ||
            (j + 1 < b && !same_type(cy.lens_type[j], cx.lens_type[j]))) {
            ++bs.lens_failures;
            return false;
        }
    const double pb_x = cx.pmf[b - 1], pb_y = cy.pmf[b - 1];
    if (!(pb_y > 0)) {
        ++st.state_failures;
        return false;
    }
    if (!sub_steps(cy, Ly, Lby, LLy)) {
        ++st.state_failures;
        return false;
    }
    log_ratio = std::log(fy) - std::log(fx);
    if (!c.opt.drop_breakup_pmf) log_ratio += std::log(pb_y) - std::log(pb_x);
    if (!c.opt.drop_lens_density)
        for (std::size_t j = 0; j + 1 < b; ++j) log_ratio += cy.lens_log_jac[j] - cx.lens_log_jac[j];
    if (!c.opt.drop_light_density) log_ratio += log_light;
    if (!c.opt.drop_determinant)
        log_ratio += sub_log_det(cy, b, first_y, last_y) - sub_log_det(cx, b, x.v[b - 1].p, x.v[n].p);
    const double k = c.scale, eps = c.opt.defensive;
    for (std::size_t q = 0; q < m; ++q) {
        if (c.opt.lobes) {
            log_ratio += lobe_step_log_ratio(cx.h[b + q], cy.h[b + q], cx.lobes[b + q], &LLx[q * K],
                                             mixture ? Lbx[q] : Lx[q], cy.lobes[b + q], &LLy[q * K],
                                             mixture ? Lby[q] : Ly[q], eps, k, drawn[q], c.opt.drop_mixture_density);
            continue;
        }
        if (c.opt.rule == StepRule::curvature) {
            log_ratio += curvature_step_log_ratio(cx.h[b + q], cy.h[b + q], Lx[q], cx.drift[b + q],
                                                  mixture ? Lbx[q] : Lx[q], Ly[q], cy.drift[b + q],
                                                  mixture ? Lby[q] : Ly[q], eps, k, c.opt.drop_reverse_density);
            continue;
        }
        log_ratio += vertex_step_log_ratio(cx.h[b + q], cy.h[b + q], Lx[q], mixture ? Lbx[q] : Lx[q], Ly[q],
                                           mixture ? Lby[q] : Ly[q], eps, k, c.opt.drop_mixture_density);
    }
    return std::isfinite(log_ratio) || log_ratio == -std::numeric_limits<double>::infinity();
}

}  // namespace lsr

// localsigma example renderer — the retrace small step and the caustic move (docs/renderer.md
// §5.2, §5.7).
#include "retrace_move.hpp"

#include <algorithm>
#include <cmath>

namespace lsr {

namespace ls = localsigma;
namespace hs = localsigma::hslt;

namespace {

/// Probability that a small step from st is the eye-side move.
double eye_move_prob(const MltContext& c, const State& st) { return st.c > 0 ? 1.0 - c.opt.caustic_prob : 1.0; }

/// The eye-side move (docs/renderer.md §5.2): film-point perturbation, half-vector perturbation at
/// the glossy vertices 1 … b−1 with the incoming direction kept, retrace, deterministic
/// reconnection of x_b to the unchanged x_{b+1}. Returns false if the proposal is invalid.
bool eye_step(const MltContext& c, const State& x, State& y, Rng& rng, double& log_ratio,
              std::vector<ls::Vec2<double>>& g) {
    const Scene& s = c.s;
    const auto g0 = gaussian2(rng);
    y.path.x = x.path.x + c.pixel_sigma * g0.x;
    y.path.y = x.path.y + c.pixel_sigma * g0.y;
    y.path.v = x.path.v;
    // the vertices' random numbers are drawn up front: the stream does not depend on failures
    g.resize(std::size_t(std::max(0, x.b - 1)));
    for (auto& gj : g) gj = gaussian2(rng);
    if (!s.camera.on_film(y.path.x, y.path.y)) return false;
    Ray r{s.camera.position, s.camera.direction(y.path.x, y.path.y)};
    for (int j = 1; j <= x.b; ++j) {
        const auto hit = s.intersect(r);
        if (!hit || hit->shape != x.path.v[std::size_t(j - 1)].shape) return false;
        y.path.v[std::size_t(j - 1)] = vertex_of(*hit);
        if (j == x.b) break;
        const Frame fr = facing_frame(hit->n, hit->ns, -r.d);
        const V3 i = fr.to_local(-r.d);
        const ls::Vec2<double> hx(x.h[std::size_t(j - 1)].x, x.h[std::size_t(j - 1)].y);
        const auto hp = hx + g[std::size_t(j - 1)] * x.s[std::size_t(j - 1)];
        // x's type at this vertex: reflect, or refract with x's η (y's types are compared below)
        const hs::VertexType ty = x.ht[std::size_t(j - 1)];
        const auto inv = hs::outgoing_from_slope(i, hp, ty);
        if (!inv.ok() || !(ty.interaction == hs::Interaction::reflection ? inv.o.z > 0 : inv.o.z < 0)) return false;
        r = Ray{hit->p, fr.to_world(inv.o)};
    }
    if (x.b < x.path.k() && !s.visible(y.path.v[std::size_t(x.b - 1)].p, y.path.v[std::size_t(x.b)].p)) return false;
    y.f = path_contribution(s, y.path, y.rgb);
    if (!(y.f > 0)) return false;
    // the reverse move uses y's types: it can return to x only if they are x's (a vertex that
    // reflected in x and refracts in y, or is reached from the other side, is rejected both ways)
    if (!annotate(c, y) || y.b != x.b || !same_types(y.ht, x.ht)) return false;
    ensure_sigma(c, y, false);  // the reverse step
    log_ratio = std::log(y.f) - std::log(x.f) + y.log_jacobian - x.log_jacobian;
    if (!c.opt.drop_proposal_ratio) {
        log_ratio += chain_proposal_ratio(x.h, y.h, x.s, y.s);
        // the move's selection probability at y (reverse) over that at x (forward)
        log_ratio += std::log(eye_move_prob(c, y)) - std::log(eye_move_prob(c, x));
    }
    return true;
}

/// The caustic move (docs/renderer.md §5.7), the light-side mirror of the eye-side move: x_k and
/// x_{k−1} stay, the half vector at each glossy vertex x_{k−1} … x_{c+1} is perturbed with the
/// direction towards the light held, the path is retraced to x_c, and x_c is reconnected to the
/// unchanged x_{c−1} (c > 1) or to the camera, which moves the film point (c = 1).
bool caustic_step(const MltContext& c, const State& x, State& y, Rng& rng, double& log_ratio,
                  std::vector<ls::Vec2<double>>& g) {
    const Scene& s = c.s;
    const int k = x.path.k();
    g.resize(x.hl.size());
    for (auto& gj : g) gj = gaussian2(rng);
    y.path = x.path;
    V3 held = unit_or_zero(x.path.v[std::size_t(k - 1)].p - x.path.v[std::size_t(k - 2)].p);
    for (std::size_t q = 0; q < x.hl.size(); ++q) {
        const int j = k - 1 - int(q);
        const Vertex& xv = y.path.v[std::size_t(j - 1)];
        const Frame fr = facing_frame(xv, held);
        const V3 i = fr.to_local(held);
        const auto hp = ls::Vec2<double>(x.hl[q].x, x.hl[q].y) + g[q] * x.sl[q];
        const hs::VertexType ty = x.hlt[q];
        const auto inv = hs::outgoing_from_slope(i, hp, ty);
        if (!inv.ok() || !(ty.interaction == hs::Interaction::reflection ? inv.o.z > 0 : inv.o.z < 0)) return false;
        const V3 dir = fr.to_world(inv.o);
        const auto hit = s.intersect(Ray{xv.p, dir});
        if (!hit || hit->shape != x.path.v[std::size_t(j - 2)].shape) return false;
        y.path.v[std::size_t(j - 2)] = vertex_of(*hit);
        held = -dir;
    }
    const V3 xc = y.path.v[std::size_t(x.c - 1)].p;
    if (x.c == 1) {
        const V3 e = xc - s.camera.position;
        if (!s.camera.film_point(unit_or_zero(e), y.path.x, y.path.y)) return false;
        if (!s.camera.on_film(y.path.x, y.path.y)) return false;
        if (!s.visible(s.camera.position, xc)) return false;
    } else if (!s.visible(y.path.v[std::size_t(x.c - 2)].p, xc)) {
        return false;
    }
    y.f = path_contribution(s, y.path, y.rgb);
    if (!(y.f > 0)) return false;
    if (!annotate(c, y) || y.b != x.b || y.c != x.c || !same_types(y.hlt, x.hlt)) return false;
    ensure_sigma(c, y, true);  // the reverse step
    log_ratio = std::log(y.f) - std::log(x.f) + y.log_jacobian_light - x.log_jacobian_light;
    if (!c.opt.drop_proposal_ratio) log_ratio += chain_proposal_ratio(x.hl, y.hl, x.sl, y.sl);
    return true;
}

}  // namespace

SmallStepResult retrace_small_step(const MltContext& c, State& x, State& y, Rng& rng, MoveScratch& scratch,
                                   RenderStats& stats) {
    SmallStepResult r;
    // the move is chosen by a number drawn on every small step (a stable stream)
    r.caustic = rng.uniform() >= eye_move_prob(c, x);
    if (r.caustic) ++stats.caustic_steps;
    stats.perturbed_vertices += r.caustic ? std::uint64_t(x.hl.size()) : std::uint64_t(x.b - 1);
    ensure_sigma(c, x, r.caustic);           // the forward step
    record_sigma(c.s, x, r.caustic, stats);  // every mode: the σ the step used
    r.valid = r.caustic ? caustic_step(c, x, y, rng, r.log_ratio, scratch.normals)
                        : eye_step(c, x, y, rng, r.log_ratio, scratch.normals);
    return r;
}

}  // namespace lsr

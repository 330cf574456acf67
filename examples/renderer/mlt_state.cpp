// localsigma example renderer — the MLT chain state (docs/renderer.md §5).
#include "mlt_state.hpp"

#include <localsigma/sigma/local_sigma.hpp>

#include <algorithm>
#include <cmath>

namespace lsr {

namespace ls = localsigma;
namespace hs = localsigma::hslt;

int first_break(const Scene& s, const Path& p) {
    for (int j = 1; j < p.k(); ++j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m || m->kind == localsigma::hslt::VertexClass::diffuse) return j;
    }
    return p.k();
}

int last_break(const Scene& s, const Path& p) {
    for (int j = p.k() - 1; j >= 1; --j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m) return 0;
        if (m->kind == localsigma::hslt::VertexClass::diffuse) return j < p.k() - 1 ? j : 0;
    }
    return 0;
}

double vertex_sigma(const MltContext& c, const Material& m, const V3& i, const V3& o) {
    return mode_sigma(c.sigma_table, c.opt, c.s, int(&m - c.s.materials.data()), i, o);
}
double vertex_sigma_with_f(const MltContext& c, const Material& m, const V3& i, const V3& o, Rgb& f) {
    return mode_sigma_with_f(c.sigma_table, c.opt, c.s, int(&m - c.s.materials.data()), i, o, f);
}

namespace {

/// The light-side chain of a state: c, hl and the Jacobian (σ and the steps come from
/// ensure_sigma). A chain whose geometry is degenerate is dropped (c = 0): the move is then not
/// offered, and the selection ratio accounts for it.
void annotate_light(const MltContext& c, State& st) {
    const Scene& s = c.s;
    const Path& p = st.path;
    st.hl.clear();
    st.hlt.clear();
    st.log_jacobian_light = 0;
    st.sigma_light = false;
    st.c = c.opt.caustic_prob > 0 ? last_break(s, p) : 0;
    if (st.c == 0) return;
    const int k = p.k();
    for (int j = k - 1; j > st.c; --j) {
        const Vertex& x = p.v[std::size_t(j - 1)];
        const Vertex& xp = p.v[std::size_t(j - 2)];  // x_{j−1}, traced to by the move
        V3 i, o, wo;
        light_side_local(p, j, i, o, wo);
        const double d2 = glm::dot(xp.p - x.p, xp.p - x.p);
        // the held direction (towards the light) is this move's i: the type's η is η_o/η_i for it
        const hs::VertexType ty =
            scattering_type(*material_of(s, x.shape), x.n, unit_or_zero(p.v[std::size_t(j)].p - x.p), wo);
        const bool through = ty.interaction == hs::Interaction::refraction;
        const auto hslope = hs::half_vector_slope(i, o, ty);
        double jac = hs::jacobian_solid_angle(i, o, ty) * d2 / std::abs(glm::dot(xp.n, wo));
        if (j - 1 == 1) {  // x1 is fixed by the film point: the density is in du
            const V3 e = s.camera.position - xp.p;
            const double e2 = glm::dot(e, e);
            jac *=
                s.camera.film_per_solid_angle(-e / std::sqrt(e2)) * std::abs(glm::dot(xp.n, e)) / (e2 * std::sqrt(e2));
        }
        if (!hslope || !(jac > 0) || !std::isfinite(jac) || !(i.z > 0 && (through ? o.z < 0 : o.z > 0))) {
            st.c = 0;
            st.hl.clear();
            st.hlt.clear();
            st.log_jacobian_light = 0;
            return;
        }
        st.hl.push_back(V3(hslope->x, hslope->y, 0));
        st.hlt.push_back(ty);
        st.log_jacobian_light += std::log(jac);
    }
}

}  // namespace

std::optional<RetraceVertex> retrace_vertex(const Scene& s, const Path& p, int j) {
    const Vertex& x = p.v[std::size_t(j - 1)];
    const Material* m = material_of(s, x.shape);
    if (!m) return std::nullopt;
    const VertexLocal L = vertex_local(s, p, j);
    RetraceVertex r;
    r.type = scattering_type(*m, x.n, L.frame.to_world(L.i), L.wo);
    const auto slope = hs::half_vector_slope(L.i, L.o, r.type);
    if (!slope) return std::nullopt;
    r.h = *slope;
    r.jacobian = hs::jacobian_solid_angle(L.i, L.o, r.type) * L.d2 / std::abs(glm::dot(p.v[std::size_t(j)].n, L.wo));
    if (!(r.jacobian > 0) || !std::isfinite(r.jacobian)) return std::nullopt;
    return r;
}

bool annotate(const MltContext& c, State& st) {
    const Scene& s = c.s;
    st.b = first_break(s, st.path);
    st.h.clear();
    st.ht.clear();
    st.log_jacobian = 0;
    st.sigma_eye = false;
    for (int j = 1; j < st.b; ++j) {
        const auto rv = retrace_vertex(s, st.path, j);
        if (!rv) return false;
        st.h.push_back(V3(rv->h.x, rv->h.y, 0));
        st.ht.push_back(rv->type);
        st.log_jacobian += std::log(rv->jacobian);
    }
    annotate_light(c, st);
    return true;
}

void ensure_sigma(const MltContext& c, State& st, bool light_side) {
    bool& ready = light_side ? st.sigma_light : st.sigma_eye;
    if (ready) return;
    ready = true;
    std::vector<double>& sig = light_side ? st.sigmal : st.sigma;
    std::vector<double>& step = light_side ? st.sl : st.s;
    sig.clear();
    step.clear();
    const int n = light_side ? int(st.hl.size()) : st.b - 1;
    for (int q = 0; q < n; ++q) {
        const int j = light_side ? st.path.k() - 1 - q : q + 1;
        const Material& m = *material_of(c.s, st.path.v[std::size_t(j - 1)].shape);
        V3 i, o, wo, wi;
        const Vertex& x = st.path.v[std::size_t(j - 1)];
        if (light_side) {
            light_side_local(st.path, j, i, o, wo);
            wi = unit_or_zero(st.path.v[std::size_t(j)].p - x.p);
        } else {
            const VertexLocal L = vertex_local(c.s, st.path, j);
            i = L.i;
            o = L.o;
            wi = L.frame.to_world(L.i);
        }
        // σ in the BSDF's own frame (a transmitting material seen from inside: mirrored)
        const bool inside = seen_from_inside(m, x.n, wi);
        sig.push_back(vertex_sigma(c, m, Material::mirror_if(i, inside), Material::mirror_if(o, inside)));
        step.push_back(hs::step_from_sigma(sig.back(), c.step).s);
    }
}

bool same_types(const std::vector<hs::VertexType>& a, const std::vector<hs::VertexType>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t j = 0; j < a.size(); ++j)
        if (!same_type(a[j], b[j])) return false;
    return true;
}

double chain_proposal_ratio(const std::vector<V3>& hx, const std::vector<V3>& hy, const std::vector<double>& sx,
                            const std::vector<double>& sy) {
    double r = 0;
    for (std::size_t j = 0; j < hx.size(); ++j)
        r += hs::log_proposal_ratio(ls::Vec2<double>(hx[j].x, hx[j].y), ls::Vec2<double>(hy[j].x, hy[j].y), sx[j],
                                    sy[j]);
    return r;
}

void record_vertex_sigma(const Scene& s, int shape, double sigma, RenderStats& rs) {
    const int mat = s.shapes[std::size_t(shape)].material;
    if (mat < 0) return;
    SigmaStats& ss = rs.sigma[std::size_t(mat)];
    const double lg = std::log10(std::max(sigma, 1e-5));
    const auto bin =
        std::size_t(std::clamp((lg + 5.0) / 7.0 * double(ss.log_hist.size()), 0.0, double(ss.log_hist.size() - 1)));
    ++ss.log_hist[bin];
    ++ss.count;
    ss.min = std::min(ss.min, sigma);
    ss.max = std::max(ss.max, sigma);
}

void record_sigma(const Scene& s, const State& st, bool light_side, RenderStats& rs) {
    const auto record = [&](int j, double sigma) {
        record_vertex_sigma(s, st.path.v[std::size_t(j - 1)].shape, sigma, rs);
    };
    if (light_side)
        for (std::size_t q = 0; q < st.sigmal.size(); ++q) record(st.path.k() - 1 - int(q), st.sigmal[q]);
    else
        for (int j = 1; j < st.b; ++j) record(j, st.sigma[std::size_t(j - 1)]);
}

}  // namespace lsr

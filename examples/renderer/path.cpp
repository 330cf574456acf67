// localsigma example renderer — path contribution and vertex-local geometry (docs/renderer.md §4).
#include "path.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lsr {

VertexLocal vertex_local(const Scene& s, const Path& p, int j) {
    const Vertex& x = p.v[std::size_t(j - 1)];
    const V3 prev = j == 1 ? s.camera.position : p.v[std::size_t(j - 2)].p;
    const V3 wi = unit_or_zero(prev - x.p);
    const V3 d = p.v[std::size_t(j)].p - x.p;
    VertexLocal r;
    r.d2 = glm::dot(d, d);
    r.wo = r.d2 > 0 ? d / std::sqrt(r.d2) : V3(0);
    r.frame = facing_frame(x, wi);
    r.i = r.frame.to_local(wi);
    r.o = r.frame.to_local(r.wo);
    return r;
}

void light_side_local(const Path& p, int j, V3& i, V3& o, V3& wo) {
    const Vertex& x = p.v[std::size_t(j - 1)];
    const V3 held = unit_or_zero(p.v[std::size_t(j)].p - x.p);
    wo = unit_or_zero(p.v[std::size_t(j - 2)].p - x.p);
    const Frame fr = facing_frame(x, held);
    i = fr.to_local(held);
    o = fr.to_local(wo);
}

namespace {

double contribution(const Scene& s, const Path& p, Rgb& rgb, const FusedVertexFn* fused, std::vector<double>* sigma) {
    rgb = Rgb(0);
    const int k = p.k();
    if (sigma) sigma->assign(std::size_t(std::max(k - 1, 0)), std::numeric_limits<double>::quiet_NaN());
    if (k < 1) return 0;
    Rgb f(1);
    for (int j = 1; j < k; ++j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m) return 0;
        const VertexLocal L = vertex_local(s, p, j);
        if (!(L.d2 > 0)) return 0;
        const V3& ng = p.v[std::size_t(j - 1)].n;
        const V3 wi = L.frame.to_world(L.i);
        if (!scattering_ok(*m, ng, wi, L.wo, L.i.z, L.o.z)) return 0;
        const double cos_next = std::abs(glm::dot(p.v[std::size_t(j)].n, L.wo));
        Rgb fj;
        if (fused && m->kind != localsigma::hslt::VertexClass::diffuse && !m->transmissive()) {
            const FusedVertex r = (*fused)(*m, L.i, L.o);  // = m->eval(L.i, L.o) and the step's σ
            fj = r.f;
            (*sigma)[std::size_t(j - 1)] = r.sigma;
        } else {
            fj = m->eval(L.i, L.o, seen_from_inside(*m, ng, wi));
        }
        f *= fj * (std::abs(L.o.z) * cos_next / L.d2);
    }
    const Vertex& xl = p.v.back();
    const Shape& light = s.shapes[std::size_t(xl.shape)];
    if (!light.is_light()) return 0;
    const V3 prev = k == 1 ? s.camera.position : p.v[std::size_t(k - 2)].p;
    if (!(glm::dot(xl.n, prev - xl.p) > 0)) return 0;
    f *= light.emission;
    if (!finite3(f)) return 0;
    rgb = f;
    return std::max(0.0, luminance(f));
}

}  // namespace

double path_contribution(const Scene& s, const Path& p, Rgb& rgb) { return contribution(s, p, rgb, nullptr, nullptr); }

double path_contribution(const Scene& s, const Path& p, Rgb& rgb, const FusedVertexFn& fused,
                         std::vector<double>& sigma) {
    return contribution(s, p, rgb, &fused, &sigma);
}

}  // namespace lsr

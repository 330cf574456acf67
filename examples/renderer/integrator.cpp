// localsigma example renderer — path contribution, path tracer (reference) and Metropolis light
// transport with half-vector perturbations (docs/renderer.md §4–§5).
#include "integrator.hpp"

#include "hslt_move.hpp"

#include <localsigma/sigma/local_sigma.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>
#include <thread>

namespace lsr {

namespace ls = localsigma;
namespace hs = localsigma::hslt;

// ---------------------------------------------------------------------------------------------
// Random numbers
// ---------------------------------------------------------------------------------------------
namespace {
std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

Rng::Rng(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t x = seed * 0xd1342543de82ef95ULL + stream;
    std::uint64_t y = splitmix64(x) ^ stream * 0x9e3779b97f4a7c15ULL;
    for (auto& s : s_) s = splitmix64(y);
}
std::uint64_t Rng::next() {
    const std::uint64_t r = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return r;
}

double SigmaStats::quantile(double q) const {
    if (count == 0) return 0;
    const double target = q * double(count);
    double acc = 0;
    for (std::size_t b = 0; b < log_hist.size(); ++b) {
        acc += double(log_hist[b]);
        if (acc >= target) return std::pow(10.0, -5.0 + 7.0 * (double(b) + 0.5) / double(log_hist.size()));
    }
    return std::pow(10.0, 2.0);
}

// ---------------------------------------------------------------------------------------------
// Local geometry at a vertex
// ---------------------------------------------------------------------------------------------
namespace {

using Frame = ls::Frame<double>;

/// The shading frame at a point with geometric normal n, seen from direction wi (unit, away
/// from the surface): the normal is flipped to wi's side (two-sided materials).
Frame facing_frame(const V3& n, const V3& wi) { return Frame::from_normal(glm::dot(n, wi) >= 0 ? n : -n); }

V3 unit_or_zero(const V3& v) {
    const double l = glm::length(v);
    return l > 0 ? v / l : V3(0);
}

struct VertexLocal {
    Frame frame;
    V3 i, o;        ///< local directions
    double d2 = 0;  ///< squared distance to the next vertex
    V3 wo;          ///< world direction to the next vertex
};

/// Local directions at inner vertex j (1-based, 1 ≤ j ≤ k−1) of path p.
VertexLocal vertex_local(const Scene& s, const Path& p, int j) {
    const Vertex& x = p.v[std::size_t(j - 1)];
    const V3 prev = j == 1 ? s.camera.position : p.v[std::size_t(j - 2)].p;
    const V3 wi = unit_or_zero(prev - x.p);
    const V3 d = p.v[std::size_t(j)].p - x.p;
    VertexLocal r;
    r.d2 = glm::dot(d, d);
    r.wo = r.d2 > 0 ? d / std::sqrt(r.d2) : V3(0);
    r.frame = facing_frame(x.n, wi);
    r.i = r.frame.to_local(wi);
    r.o = r.frame.to_local(r.wo);
    return r;
}

const Material* material_of(const Scene& s, int shape) {
    const Shape& sh = s.shapes[std::size_t(shape)];
    return sh.is_light() ? nullptr : &s.materials[std::size_t(sh.material)];
}

bool finite3(const Rgb& c) { return std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z); }

}  // namespace

double path_contribution(const Scene& s, const Path& p, Rgb& rgb) {
    rgb = Rgb(0);
    const int k = p.k();
    if (k < 1) return 0;
    Rgb f(1);
    for (int j = 1; j < k; ++j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m) return 0;
        const VertexLocal L = vertex_local(s, p, j);
        if (!(L.i.z > 0 && L.o.z > 0 && L.d2 > 0)) return 0;
        const double cos_next = std::abs(glm::dot(p.v[std::size_t(j)].n, L.wo));
        f *= m->eval(L.i, L.o) * (L.o.z * cos_next / L.d2);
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

// ---------------------------------------------------------------------------------------------
// Shared machinery
// ---------------------------------------------------------------------------------------------
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

int resolve_threads(int t) {
    if (t > 0) return t;
    const unsigned h = std::thread::hardware_concurrency();
    return h ? int(h) : 1;
}

struct DepthRange {
    int k_min, k_max;  ///< path lengths (vertices after the camera) counted
};
DepthRange depth_range(const Scene& s, const RenderOptions& opt) {
    const int depth = opt.max_depth > 0 ? opt.max_depth : s.max_depth;
    return {opt.indirect_only ? 3 : 1, depth + 1};
}

bool stop_requested(const RenderOptions& opt) {
    return opt.interrupt && opt.interrupt->load(std::memory_order_relaxed);
}

/// Runs f(t) for t = 0 … n − 1 on n threads (t = 0 on the calling thread) and joins them.
template <class F>
void run_threads(int n, F&& f) {
    std::vector<std::thread> pool;
    for (int t = 1; t < n; ++t) pool.emplace_back([&f, t] { f(t); });
    f(0);
    for (auto& th : pool) th.join();
}

double power_heuristic(double a, double b) {
    const double a2 = a * a, b2 = b * b;
    return a2 + b2 > 0 ? a2 / (a2 + b2) : 0;
}

void to_image(const std::vector<double>& acc, double scale, const std::vector<double>* per_pixel, Image& img) {
    const std::size_t n = std::size_t(img.width) * std::size_t(img.height);
    for (std::size_t q = 0; q < n; ++q) {
        const double w = per_pixel ? ((*per_pixel)[q] > 0 ? 1.0 / (*per_pixel)[q] : 0.0) : scale;
        for (int c = 0; c < 3; ++c) img.rgb[3 * q + std::size_t(c)] = float(acc[3 * q + std::size_t(c)] * w);
    }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Path tracer: next-event estimation + BSDF sampling, power-heuristic MIS (Veach 1997, §9.2).
// ---------------------------------------------------------------------------------------------
namespace {

Rgb trace_pt(const Scene& s, const Ray& camera_ray, Rng& rng, const DepthRange& dr) {
    Rgb L(0), beta(1);
    auto hit = s.intersect(camera_ray);
    if (!hit) return L;
    V3 wi = -camera_ray.d;
    if (s.shapes[std::size_t(hit->shape)].is_light()) {
        if (dr.k_min <= 1 && glm::dot(hit->n, wi) > 0) L += s.shapes[std::size_t(hit->shape)].emission;
        return L;
    }
    for (int j = 1; j < dr.k_max; ++j) {  // hit = x_j, a surface
        const Material& m = *material_of(s, hit->shape);
        const Frame fr = facing_frame(hit->n, wi);
        const V3 i = fr.to_local(wi);
        if (!(i.z > 0)) break;
        // next-event estimation: the path of length j + 1 ending on a light point (the three
        // numbers are drawn either way, so the stream layout does not depend on --indirect-only)
        const double ul0 = rng.uniform(), ul1 = rng.uniform(), ul2 = rng.uniform();
        if (j + 1 >= dr.k_min) {
            if (const auto ls_ = s.sample_light(ul0, ul1, ul2)) {
                const V3 d = ls_->p - hit->p;
                const double d2 = glm::dot(d, d);
                const V3 wo = d / std::sqrt(d2);
                const double cos_l = -glm::dot(ls_->n, wo);
                const V3 o = fr.to_local(wo);
                if (cos_l > 0 && o.z > 0 && s.visible(hit->p, ls_->p)) {
                    const Rgb f = m.eval(i, o);
                    const double p_light = ls_->pdf_area * d2 / cos_l;  // solid angle
                    const double p_bsdf = m.pdf(i, o);
                    const Rgb c = beta * f * s.shapes[std::size_t(ls_->shape)].emission * (o.z / p_light) *
                                  power_heuristic(p_light, p_bsdf);
                    if (finite3(c)) L += c;
                }
            }
        }
        // BSDF sampling
        const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
        const auto smp = m.sample(i, u0, u1, u2);
        if (!smp || !(smp->pdf > 0) || !(smp->o.z > 0)) break;
        beta *= smp->weight;
        if (!finite3(beta) || !(luminance(beta) > 0)) break;
        const V3 wo = fr.to_world(smp->o);
        const Ray r{hit->p, wo};
        const auto next = s.intersect(r);
        if (!next) break;
        wi = -wo;
        const Shape& sh = s.shapes[std::size_t(next->shape)];
        if (sh.is_light()) {
            const double cos_l = glm::dot(next->n, wi);
            if (j + 1 >= dr.k_min && cos_l > 0) {
                const double p_light = s.light_pdf_area(next->shape) * next->t * next->t / cos_l;
                const Rgb c = beta * sh.emission * power_heuristic(smp->pdf, p_light);
                if (finite3(c)) L += c;
            }
            break;
        }
        hit = next;
    }
    return L;
}

}  // namespace

Image render_pt(const Scene& scene, const RenderOptions& opt, RenderStats& stats) {
    const auto t0 = Clock::now();
    const int W = scene.camera.width, H = scene.camera.height;
    const std::size_t npix = std::size_t(W) * std::size_t(H);
    const int threads = resolve_threads(opt.threads);
    const DepthRange dr = depth_range(scene, opt);
    const long long passes = std::max<long long>(1, (long long)std::ceil(opt.spp));
    std::vector<double> acc(3 * npix, 0.0), count(npix, 0.0);
    Progress progress("pt", double(passes) * double(npix), opt.progress);
    std::atomic<long long> next_row{0};
    std::atomic<bool> out_of_time{false};
    std::atomic<std::uint64_t> done{0};
    for (long long pass = 0; pass < passes && !out_of_time && !stop_requested(opt); ++pass) {
        next_row = 0;
        auto worker = [&] {
            for (;;) {
                const long long y = next_row.fetch_add(1);
                if (y >= H) return;
                if (stop_requested(opt) || (opt.time_budget > 0 && seconds_since(t0) > opt.time_budget)) {
                    out_of_time = true;
                    return;
                }
                for (int x = 0; x < W; ++x) {
                    const std::size_t q = std::size_t(y) * std::size_t(W) + std::size_t(x);
                    Rng rng(opt.seed, (std::uint64_t(pass) << 32) ^ q);
                    const double fx = x + rng.uniform(), fy = double(y) + rng.uniform();
                    const Rgb L = trace_pt(scene, Ray{scene.camera.position, scene.camera.direction(fx, fy)}, rng, dr);
                    acc[3 * q] += L.x;
                    acc[3 * q + 1] += L.y;
                    acc[3 * q + 2] += L.z;
                    count[q] += 1;
                }
                done += std::uint64_t(W);
                progress.update(double(done.load()));
            }
        };
        run_threads(threads, [&](int) { worker(); });
    }
    progress.finish();
    Image img(W, H);
    to_image(acc, 0, &count, img);
    stats.seconds = seconds_since(t0);
    stats.samples = std::accumulate(count.begin(), count.end(), 0.0);
    stats.interrupted = stop_requested(opt);
    return img;
}

// ---------------------------------------------------------------------------------------------
// Metropolis light transport (docs/renderer.md §5)
// ---------------------------------------------------------------------------------------------
namespace {

struct MltContext {
    const Scene& s;
    const RenderOptions& opt;
    DepthRange dr;
    double pixel_sigma;  ///< film step (pixels)
    hs::StepOptions step;
};

/// Density of the independent sampler (large step) at path p, in the path measure:
/// q_k · (1/(W·H)) · Π_{j=1}^{k−2} p_A(x_{j+1}) · (½ p_A^bsdf(x_k) + ½ p_A^light(x_k)).
double independent_pdf(const MltContext& c, const Path& p) {
    const Scene& s = c.s;
    const int k = p.k();
    if (k < c.dr.k_min || k > c.dr.k_max) return 0;
    double pdf = 1.0 / double(c.dr.k_max - c.dr.k_min + 1) / (double(s.camera.width) * double(s.camera.height));
    if (k == 1) return pdf;
    auto bsdf_area = [&](int j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m) return 0.0;
        const VertexLocal L = vertex_local(s, p, j);
        if (!(L.i.z > 0 && L.o.z > 0 && L.d2 > 0)) return 0.0;
        return m->pdf(L.i, L.o) * std::abs(glm::dot(p.v[std::size_t(j)].n, L.wo)) / L.d2;
    };
    for (int j = 1; j <= k - 2; ++j) pdf *= bsdf_area(j);
    pdf *= 0.5 * bsdf_area(k - 1) + 0.5 * s.light_pdf_area(p.v.back().shape);
    return std::isfinite(pdf) ? pdf : 0.0;
}

/// One independent path (the large step); the returned path may be invalid (f = 0).
Path independent_path(const MltContext& c, Rng& rng) {
    const Scene& s = c.s;
    Path p;
    const int nk = c.dr.k_max - c.dr.k_min + 1;
    const int k = c.dr.k_min + std::min(nk - 1, int(rng.uniform() * nk));
    p.x = rng.uniform() * s.camera.width;
    p.y = rng.uniform() * s.camera.height;
    Ray r{s.camera.position, s.camera.direction(p.x, p.y)};
    auto hit = s.intersect(r);
    if (!hit) return p;
    p.v.push_back({hit->p, hit->n, hit->shape});
    if (k == 1) return p;
    V3 wi = -r.d;
    for (int j = 1; j <= k - 1; ++j) {
        const Material* m = material_of(s, hit->shape);
        if (!m) {
            p.v.clear();
            return p;
        }
        const Frame fr = facing_frame(hit->n, wi);
        const V3 i = fr.to_local(wi);
        const bool last = j == k - 1;
        if (last && rng.uniform() >= 0.5) {  // light-sampling technique
            const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
            const auto ls_ = s.sample_light(u0, u1, u2);
            if (!ls_ || !s.visible(hit->p, ls_->p)) {
                p.v.clear();
                return p;
            }
            p.v.push_back({ls_->p, ls_->n, ls_->shape});
            return p;
        }
        const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
        const auto smp = m->sample(i, u0, u1, u2);
        if (!smp || !(smp->o.z > 0)) {
            p.v.clear();
            return p;
        }
        const V3 wo = fr.to_world(smp->o);
        r = Ray{hit->p, wo};
        hit = s.intersect(r);
        if (!hit) {
            p.v.clear();
            return p;
        }
        p.v.push_back({hit->p, hit->n, hit->shape});
        const bool is_light = s.shapes[std::size_t(hit->shape)].is_light();
        if (is_light != last) {
            p.v.clear();
            return p;
        }
        wi = -wo;
    }
    return p;
}

/// The chain's state: a path and what the moves need of it.
struct State {
    Path path;
    Rgb rgb{0};
    double f = 0;               ///< luminance of the contribution
    double pdf_ind = 0;         ///< independent-sampler density (large-step acceptance)
    int b = 0;                  ///< first non-glossy vertex (diffuse or the light), 1-based
    std::vector<V3> h;          ///< slope of the half vector at glossy vertices 1 … b−1 (xy used)
    std::vector<double> s;      ///< step at those vertices (valid once sigma_eye is set)
    std::vector<double> sigma;  ///< σ at those vertices (valid once sigma_eye is set)
    double log_jacobian = 0;    ///< Σ ln |∂x_{j+1}/∂h_j| over the glossy vertices
    // light-side chain (the caustic move, docs/renderer.md §5.7): x_c is the last diffuse vertex,
    // x_{c+1} … x_{k−1} are glossy; entry q belongs to vertex k−1−q (the order of the move).
    int c = 0;           ///< 0: the path has no light-side chain
    std::vector<V3> hl;  ///< slope of the half vector, held direction towards the light
    std::vector<double> sl, sigmal;
    double log_jacobian_light = 0;  ///< Σ ln |∂x_{j−1}/∂h_j|, the last factor in film measure if c = 1
    // σ is a deterministic function of the path, so it is evaluated only when a move needs it
    // (the forward step of the chain being perturbed, the reverse step at the proposal); the
    // chain is bit-identical to evaluating it for every state, at a fraction of the σ cost.
    bool sigma_eye = false, sigma_light = false;
    HsltCache hslt;  ///< what the HSLT move needs of this state (keyed by the path)
};

int first_break(const Scene& s, const Path& p) {
    for (int j = 1; j < p.k(); ++j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m || m->kind == VertexKind::diffuse) return j;
    }
    return p.k();
}

/// The last diffuse vertex c if x_{c+1} … x_{k−1} are glossy and there is at least one; else 0.
int last_break(const Scene& s, const Path& p) {
    for (int j = p.k() - 1; j >= 1; --j) {
        const Material* m = material_of(s, p.v[std::size_t(j - 1)].shape);
        if (!m) return 0;
        if (m->kind == VertexKind::diffuse) return j < p.k() - 1 ? j : 0;
    }
    return 0;
}

double vertex_sigma(const MltContext& c, const Material& m, const V3& i, const V3& o) {
    return c.opt.sigma == SigmaSource::global
               ? m.global_sigma
               : ls::local_sigma(m.bsdf, i, o, c.opt.sigma_method, c.opt.sigma_options).sigma;
}

/// Local directions at vertex j for the caustic move: i is held (towards x_{j+1}), o points to
/// x_{j−1}, both in the frame facing i; wo is o in world space.
void light_side_local(const Path& p, int j, V3& i, V3& o, V3& wo) {
    const Vertex& x = p.v[std::size_t(j - 1)];
    const V3 held = unit_or_zero(p.v[std::size_t(j)].p - x.p);
    wo = unit_or_zero(p.v[std::size_t(j - 2)].p - x.p);
    const Frame fr = facing_frame(x.n, held);
    i = fr.to_local(held);
    o = fr.to_local(wo);
}

/// The light-side chain of a state: c, hl and the Jacobian (σ and the steps come from
/// ensure_sigma). A chain whose geometry is degenerate is dropped (c = 0): the move is then not
/// offered, and the selection ratio accounts for it.
void annotate_light(const MltContext& c, State& st) {
    const Scene& s = c.s;
    const Path& p = st.path;
    st.hl.clear();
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
        const auto hslope = hs::half_vector_slope(i, o, hs::VertexType{});
        double jac = hs::jacobian_solid_angle(i, o, hs::VertexType{}) * d2 / std::abs(glm::dot(xp.n, wo));
        if (j - 1 == 1) {  // x1 is fixed by the film point: the density is in du
            const V3 e = s.camera.position - xp.p;
            const double e2 = glm::dot(e, e);
            jac *=
                s.camera.film_per_solid_angle(-e / std::sqrt(e2)) * std::abs(glm::dot(xp.n, e)) / (e2 * std::sqrt(e2));
        }
        if (!hslope || !(jac > 0) || !std::isfinite(jac) || !(i.z > 0 && o.z > 0)) {
            st.c = 0;
            st.hl.clear();
            st.log_jacobian_light = 0;
            return;
        }
        st.hl.push_back(V3(hslope->x, hslope->y, 0));
        st.log_jacobian_light += std::log(jac);
    }
}

/// Fills b, h and the Jacobians of both chains of a state whose path and f are set (σ and the
/// steps come from ensure_sigma, when a move needs them); false if invalid.
bool annotate(const MltContext& c, State& st) {
    const Scene& s = c.s;
    st.b = first_break(s, st.path);
    st.h.clear();
    st.log_jacobian = 0;
    st.sigma_eye = false;
    for (int j = 1; j < st.b; ++j) {
        const Vertex& xn = st.path.v[std::size_t(j)];
        const VertexLocal L = vertex_local(s, st.path, j);
        const auto hslope = hs::half_vector_slope(L.i, L.o, hs::VertexType{});
        if (!hslope) return false;
        const double jac = hs::jacobian_solid_angle(L.i, L.o, hs::VertexType{}) * L.d2 / std::abs(glm::dot(xn.n, L.wo));
        if (!(jac > 0) || !std::isfinite(jac)) return false;
        st.h.push_back(V3(hslope->x, hslope->y, 0));
        st.log_jacobian += std::log(jac);
    }
    annotate_light(c, st);
    return true;
}

/// σ and the step (step_from_sigma clamps it to [s_min, s_max], so it is always > 0) at the
/// vertices of one chain of an annotated state: the eye side (light_side = false) or the light side.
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
        V3 i, o, wo;
        if (light_side) {
            light_side_local(st.path, j, i, o, wo);
        } else {
            const VertexLocal L = vertex_local(c.s, st.path, j);
            i = L.i;
            o = L.o;
        }
        sig.push_back(vertex_sigma(c, m, i, o));
        step.push_back(hs::step_from_sigma(sig.back(), c.step).s);
    }
}

/// Σ_j ln[q(h_j(x) | h_j(y); s_j(y)) / q(h_j(y) | h_j(x); s_j(x))] over one perturbed chain
/// (hslt::log_proposal_ratio: the reverse density uses the step at the proposal).
double chain_proposal_ratio(const std::vector<V3>& hx, const std::vector<V3>& hy, const std::vector<double>& sx,
                            const std::vector<double>& sy) {
    double r = 0;
    for (std::size_t j = 0; j < hx.size(); ++j)
        r += hs::log_proposal_ratio(ls::Vec2<double>(hx[j].x, hx[j].y), ls::Vec2<double>(hy[j].x, hy[j].y), sx[j],
                                    sy[j]);
    return r;
}

/// Probability that a small step from st is the eye-side move.
double eye_move_prob(const MltContext& c, const State& st) { return st.c > 0 ? 1.0 - c.opt.caustic_prob : 1.0; }

struct ChainResult {
    std::vector<double> acc;
    std::uint64_t steps = 0;
    RenderStats stats;
};

/// The small step (docs/renderer.md §5.2): film-point perturbation, half-vector perturbation at
/// the glossy vertices 1 … b−1 with the incoming direction kept, retrace, deterministic
/// reconnection of x_b to the unchanged x_{b+1}. Returns false if the proposal is invalid.
bool small_step(const MltContext& c, const State& x, State& y, Rng& rng, double& log_ratio,
                std::vector<ls::Vec2<double>>& g) {
    const Scene& s = c.s;
    const auto g0 = hs::standard_normal2(rng.uniform(), rng.uniform());
    y.path.x = x.path.x + c.pixel_sigma * g0.x;
    y.path.y = x.path.y + c.pixel_sigma * g0.y;
    y.path.v = x.path.v;
    // the vertices' random numbers are drawn up front: the stream does not depend on failures
    g.resize(std::size_t(std::max(0, x.b - 1)));  // the chain's scratch buffer: no allocation per step
    for (auto& gj : g) gj = hs::standard_normal2(rng.uniform(), rng.uniform());
    if (!(y.path.x >= 0 && y.path.x < s.camera.width && y.path.y >= 0 && y.path.y < s.camera.height)) return false;
    Ray r{s.camera.position, s.camera.direction(y.path.x, y.path.y)};
    for (int j = 1; j <= x.b; ++j) {
        const auto hit = s.intersect(r);
        if (!hit || hit->shape != x.path.v[std::size_t(j - 1)].shape) return false;
        y.path.v[std::size_t(j - 1)] = {hit->p, hit->n, hit->shape};
        if (j == x.b) break;
        const Frame fr = facing_frame(hit->n, -r.d);
        const V3 i = fr.to_local(-r.d);
        const ls::Vec2<double> hx(x.h[std::size_t(j - 1)].x, x.h[std::size_t(j - 1)].y);
        const auto hp = hx + g[std::size_t(j - 1)] * x.s[std::size_t(j - 1)];
        const auto inv = hs::outgoing_from_slope(i, hp, hs::VertexType{});
        if (inv.failure != hs::InverseFailure::none || !(inv.o.z > 0)) return false;
        r = Ray{hit->p, fr.to_world(inv.o)};
    }
    if (x.b < x.path.k() && !s.visible(y.path.v[std::size_t(x.b - 1)].p, y.path.v[std::size_t(x.b)].p)) return false;
    y.f = path_contribution(s, y.path, y.rgb);
    if (!(y.f > 0)) return false;
    if (!annotate(c, y) || y.b != x.b) return false;
    ensure_sigma(c, y, false);  // the reverse step
    log_ratio = std::log(y.f) - std::log(x.f) + y.log_jacobian - x.log_jacobian;
    if (!c.opt.drop_proposal_ratio) {
        log_ratio += chain_proposal_ratio(x.h, y.h, x.s, y.s);
        // the move's selection probability at y (reverse) over that at x (forward)
        log_ratio += std::log(eye_move_prob(c, y)) - std::log(eye_move_prob(c, x));
    }
    return true;
}

/// The caustic move (docs/renderer.md §5.7), the light-side mirror of the small step: x_k and
/// x_{k−1} stay, the half vector at each glossy vertex x_{k−1} … x_{c+1} is perturbed with the
/// direction towards the light held, the path is retraced to x_c, and x_c is reconnected to the
/// unchanged x_{c−1} (c > 1) or to the camera, which moves the film point (c = 1).
bool caustic_step(const MltContext& c, const State& x, State& y, Rng& rng, double& log_ratio,
                  std::vector<ls::Vec2<double>>& g) {
    const Scene& s = c.s;
    const int k = x.path.k();
    g.resize(x.hl.size());
    for (auto& gj : g) gj = hs::standard_normal2(rng.uniform(), rng.uniform());
    y.path = x.path;
    V3 held = unit_or_zero(x.path.v[std::size_t(k - 1)].p - x.path.v[std::size_t(k - 2)].p);
    for (std::size_t q = 0; q < x.hl.size(); ++q) {
        const int j = k - 1 - int(q);
        const Vertex& xv = y.path.v[std::size_t(j - 1)];
        const Frame fr = facing_frame(xv.n, held);
        const V3 i = fr.to_local(held);
        const auto hp = ls::Vec2<double>(x.hl[q].x, x.hl[q].y) + g[q] * x.sl[q];
        const auto inv = hs::outgoing_from_slope(i, hp, hs::VertexType{});
        if (inv.failure != hs::InverseFailure::none || !(inv.o.z > 0)) return false;
        const V3 dir = fr.to_world(inv.o);
        const auto hit = s.intersect(Ray{xv.p, dir});
        if (!hit || hit->shape != x.path.v[std::size_t(j - 2)].shape) return false;
        y.path.v[std::size_t(j - 2)] = {hit->p, hit->n, hit->shape};
        held = -dir;
    }
    const V3 xc = y.path.v[std::size_t(x.c - 1)].p;
    if (x.c == 1) {
        const V3 e = xc - s.camera.position;
        if (!s.camera.film_point(unit_or_zero(e), y.path.x, y.path.y)) return false;
        if (!(y.path.x >= 0 && y.path.x < s.camera.width && y.path.y >= 0 && y.path.y < s.camera.height)) return false;
        if (!s.visible(s.camera.position, xc)) return false;
    } else if (!s.visible(y.path.v[std::size_t(x.c - 2)].p, xc)) {
        return false;
    }
    y.f = path_contribution(s, y.path, y.rgb);
    if (!(y.f > 0)) return false;
    if (!annotate(c, y) || y.b != x.b || y.c != x.c) return false;
    ensure_sigma(c, y, true);  // the reverse step
    log_ratio = std::log(y.f) - std::log(x.f) + y.log_jacobian_light - x.log_jacobian_light;
    if (!c.opt.drop_proposal_ratio) log_ratio += chain_proposal_ratio(x.hl, y.hl, x.sl, y.sl);
    return true;
}

void splat(const Scene& s, std::vector<double>& acc, const State& st, double w) {
    if (!(w > 0) || !(st.f > 0)) return;
    const int px = std::min(s.camera.width - 1, std::max(0, int(st.path.x)));
    const int py = std::min(s.camera.height - 1, std::max(0, int(st.path.y)));
    const std::size_t q = std::size_t(py) * std::size_t(s.camera.width) + std::size_t(px);
    const double k = w / st.f;
    acc[3 * q] += st.rgb.x * k;
    acc[3 * q + 1] += st.rgb.y * k;
    acc[3 * q + 2] += st.rgb.z * k;
}

void record_sigma(const Scene& s, const State& st, bool light_side, RenderStats& rs) {
    const auto record = [&](int j, double sigma) {
        const int mat = s.shapes[std::size_t(st.path.v[std::size_t(j - 1)].shape)].material;
        SigmaStats& ss = rs.sigma[std::size_t(mat)];
        const double lg = std::log10(std::max(sigma, 1e-5));
        const auto bin =
            std::size_t(std::clamp((lg + 5.0) / 7.0 * double(ss.log_hist.size()), 0.0, double(ss.log_hist.size() - 1)));
        ++ss.log_hist[bin];
        ++ss.count;
    };
    if (light_side)
        for (std::size_t q = 0; q < st.sigmal.size(); ++q) record(st.path.k() - 1 - int(q), st.sigmal[q]);
    else
        for (int j = 1; j < st.b; ++j) record(j, st.sigma[std::size_t(j - 1)]);
}

}  // namespace

Image render_mlt(const Scene& scene, const RenderOptions& opt, RenderStats& stats) {
    const auto t0 = Clock::now();
    const int W = scene.camera.width, H = scene.camera.height;
    const std::size_t npix = std::size_t(W) * std::size_t(H);
    const int threads = resolve_threads(opt.threads);
    MltContext ctx{scene, opt, depth_range(scene, opt), opt.pixel_step * std::max(W, H), opt.step};
    // Steps are used as given: no specular/diffuse classification by σ (the material decides).
    ctx.step.sigma_specular = 0;
    ctx.step.sigma_diffuse = std::numeric_limits<double>::infinity();

    // ---- bootstrap: independent samples estimate b = E[f/p]; chains are seeded from them ----
    const std::size_t nb = std::max<std::size_t>(opt.bootstrap, 1);
    std::vector<double> weights(nb, 0.0);
    {
        std::atomic<std::size_t> next{0};
        auto worker = [&] {
            for (;;) {
                const std::size_t i0 = next.fetch_add(4096);
                if (i0 >= nb) return;
                for (std::size_t i = i0; i < std::min(nb, i0 + 4096); ++i) {
                    Rng rng(opt.seed, 0x8000000000000000ULL | i);
                    const Path p = independent_path(ctx, rng);
                    Rgb rgb;
                    const double f = path_contribution(scene, p, rgb);
                    const double pdf = f > 0 ? independent_pdf(ctx, p) : 0;
                    weights[i] = pdf > 0 ? f / pdf : 0;
                }
            }
        };
        run_threads(threads, [&](int) { worker(); });
    }
    std::vector<double> cdf(nb);
    std::partial_sum(weights.begin(), weights.end(), cdf.begin());
    const double b = cdf.back() / double(nb);
    stats.normalisation = b;
    stats.bootstrap_seconds = seconds_since(t0);
    Image img(W, H);
    if (!(b > 0)) return img;  // no light reaches the camera with these options

    // ---- chains: one per thread ----
    const double total = std::max(1.0, std::round(opt.mutations_per_pixel * double(npix)));
    std::vector<ChainResult> results(static_cast<std::size_t>(threads));
    std::atomic<std::uint64_t> done{0};
    Progress progress("mlt", total, opt.progress);
    auto chain = [&](int t) {
        ChainResult& res = results[std::size_t(t)];
        res.acc.assign(3 * npix, 0.0);
        res.stats.sigma.resize(scene.materials.size());
        for (std::size_t m = 0; m < scene.materials.size(); ++m) {
            res.stats.sigma[m].material = scene.materials[m].name;
            res.stats.sigma[m].global_sigma = scene.materials[m].global_sigma;
            res.stats.sigma[m].log_hist.assign(200, 0);
        }
        Rng rng(opt.seed, std::uint64_t(t) + 1);
        const HsltContext hctx{scene, opt.hslt, ctx.step, ctx.pixel_sigma,
                               [&](const Material& m, const V3& i, const V3& o) { return vertex_sigma(ctx, m, i, o); }};
        const bool hslt = opt.small_step == SmallStep::hslt;
        // seed: resample the bootstrap pool ∝ weight, regenerate that path from its stream
        State x;
        for (int attempt = 0; attempt < 64 && !(x.f > 0); ++attempt) {
            const double u = rng.uniform() * cdf.back();
            const std::size_t i =
                std::min<std::size_t>(nb - 1, std::size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()));
            Rng r0(opt.seed, 0x8000000000000000ULL | i);
            x.path = independent_path(ctx, r0);
            x.f = path_contribution(scene, x.path, x.rgb);
            x.pdf_ind = independent_pdf(ctx, x.path);
            if (!hslt && !annotate(ctx, x)) x.f = 0;
        }
        if (!(x.f > 0)) return;
        const std::uint64_t quota = std::uint64_t(total) / std::uint64_t(threads) +
                                    (std::uint64_t(t) < std::uint64_t(total) % std::uint64_t(threads) ? 1 : 0);
        State y;
        std::vector<ls::Vec2<double>> normals;  // small_step's Gaussian draws, reused
        for (std::uint64_t n = 0; n < quota; ++n) {
            if ((n & 255) == 0) {
                if (stop_requested(opt) || (opt.time_budget > 0 && seconds_since(t0) > opt.time_budget)) break;
                if (t == 0) progress.update(double(done.load()));
            }
            const bool large = rng.uniform() < opt.large_step_prob;
            double a = 0;
            bool valid = false, caustic = false;
            if (large) {
                ++res.stats.large_steps;
                y.path = independent_path(ctx, rng);
                y.f = path_contribution(scene, y.path, y.rgb);
                if (y.f > 0) {
                    y.pdf_ind = independent_pdf(ctx, y.path);
                    // (the retrace move's annotations; the HSLT move keeps its own, per state)
                    valid = y.pdf_ind > 0 && (hslt || annotate(ctx, y));
                    if (valid) {
                        // independence sampler: a = min(1, f(y)·p(x) / (f(x)·p(y)))
                        a = std::min(1.0, (y.f * x.pdf_ind) / (x.f * y.pdf_ind));
                    }
                }
            } else if (hslt) {
                ++res.stats.small_steps;
                double lr = 0;
                valid = hslt_step(hctx, x.path, x.f, x.hslt, y.path, y.f, y.rgb, y.hslt, rng, lr, res.stats.hslt);
                if (valid)
                    a = hs::acceptance(lr);
                else
                    ++res.stats.small_invalid;
            } else {
                ++res.stats.small_steps;
                // the move is chosen by a number drawn on every small step (a stable stream)
                caustic = rng.uniform() >= eye_move_prob(ctx, x);
                if (caustic) ++res.stats.caustic_steps;
                res.stats.perturbed_vertices += caustic ? std::uint64_t(x.hl.size()) : std::uint64_t(x.b - 1);
                ensure_sigma(ctx, x, caustic);  // the forward step
                if (opt.sigma == SigmaSource::local) record_sigma(scene, x, caustic, res.stats);
                double lr = 0;
                valid = caustic ? caustic_step(ctx, x, y, rng, lr, normals) : small_step(ctx, x, y, rng, lr, normals);
                if (valid)
                    a = hs::acceptance(lr);
                else
                    ++res.stats.small_invalid;
            }
            // expected-value splatting (Veach 1997, §11.5): current with 1 − a, proposal with a
            splat(scene, res.acc, x, 1.0 - a);
            if (valid) splat(scene, res.acc, y, a);
            if (valid && rng.uniform() < a) {
                if (!large) y.pdf_ind = independent_pdf(ctx, y.path);
                std::swap(x, y);
                ++(large ? res.stats.large_accepted : res.stats.small_accepted);
                if (caustic) ++res.stats.caustic_accepted;
                if (hslt && !large && x.path.k() >= 2) ++res.stats.hslt.accepted;
            }
            ++res.steps;
            if ((n & 255) == 255) done += 256;
        }
    };
    run_threads(threads, chain);
    progress.finish();

    std::vector<double> acc(3 * npix, 0.0);
    std::uint64_t steps = 0;
    stats.sigma.clear();
    for (auto& r : results) {
        for (std::size_t q = 0; q < acc.size(); ++q) acc[q] += r.acc[q];
        steps += r.steps;
        stats.large_steps += r.stats.large_steps;
        stats.large_accepted += r.stats.large_accepted;
        stats.small_steps += r.stats.small_steps;
        stats.small_accepted += r.stats.small_accepted;
        stats.small_invalid += r.stats.small_invalid;
        stats.caustic_steps += r.stats.caustic_steps;
        stats.caustic_accepted += r.stats.caustic_accepted;
        stats.perturbed_vertices += r.stats.perturbed_vertices;
        stats.hslt.add(r.stats.hslt);
        if (stats.sigma.empty())
            stats.sigma = r.stats.sigma;
        else
            for (std::size_t m = 0; m < stats.sigma.size() && m < r.stats.sigma.size(); ++m) {
                stats.sigma[m].count += r.stats.sigma[m].count;
                for (std::size_t k = 0; k < stats.sigma[m].log_hist.size(); ++k)
                    stats.sigma[m].log_hist[k] += r.stats.sigma[m].log_hist[k];
            }
    }
    to_image(acc, steps > 0 ? b / double(steps) : 0.0, nullptr, img);
    stats.samples = double(steps);
    stats.seconds = seconds_since(t0);
    stats.interrupted = stop_requested(opt);
    return img;
}

}  // namespace lsr

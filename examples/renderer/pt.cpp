// localsigma example renderer — path tracer: next-event estimation + BSDF sampling, power-heuristic
// MIS (Veach 1997, §9.2; docs/renderer.md §4).
#include "pt.hpp"

#include "film.hpp"
#include "path.hpp"
#include "run_control.hpp"
#include "sampler.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace lsr {

using namespace detail;

namespace {

/// Veach 1997, Eq. 9.13 (β = 2).
double power_heuristic(double a, double b) {
    const double a2 = a * a, b2 = b * b;
    return a2 + b2 > 0 ? a2 / (a2 + b2) : 0;
}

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
        const Frame fr = facing_frame(hit->n, hit->ns, wi);
        const V3 i = fr.to_local(wi);
        if (!(i.z > 0)) break;
        const bool inside = seen_from_inside(m, hit->n, wi);  // transmitting materials (docs/renderer.md §3)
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
                // a transmission at this vertex is connected like a reflection; a shadow ray through
                // another (or this) dielectric surface is occluded (the light reaches such paths by
                // BSDF sampling only)
                if (cos_l > 0 && scattering_ok(m, hit->n, wi, wo, i.z, o.z) && s.visible(hit->p, ls_->p)) {
                    const Rgb f = m.eval(i, o, inside);
                    const double p_light = ls_->pdf_area * d2 / cos_l;  // solid angle
                    const double p_bsdf = m.pdf(i, o, inside);
                    const Rgb c = beta * f * s.shapes[std::size_t(ls_->shape)].emission * (std::abs(o.z) / p_light) *
                                  power_heuristic(p_light, p_bsdf);
                    if (finite3(c)) L += c;
                }
            }
        }
        // BSDF sampling
        const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
        const auto smp = m.sample(i, u0, u1, u2, inside);
        if (!smp || !(smp->pdf > 0)) break;
        const V3 wo = fr.to_world(smp->o);
        if (!scattering_ok(m, hit->n, wi, wo, i.z, smp->o.z)) break;
        beta *= smp->weight;  // includes (η_i/η_o)² on a transmission (Material::sample)
        if (!finite3(beta) || !(luminance(beta) > 0)) break;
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
    const RenderSetup run = render_setup(scene, opt);
    const int W = run.width, H = run.height;
    const DepthRange dr = depth_range(scene, opt);
    const long long passes = std::max<long long>(1, (long long)std::ceil(opt.spp));
    Film film(W, H);
    std::vector<double> count(run.pixels, 0.0);
    Progress progress("pt", double(passes) * double(run.pixels), opt.progress);
    std::atomic<long long> next_row{0};
    std::atomic<bool> stopped{false};
    std::atomic<std::uint64_t> done{0};
    for (long long pass = 0; pass < passes && !stopped && !stop_requested(opt); ++pass) {
        next_row = 0;
        auto worker = [&] {
            for (;;) {
                const long long y = next_row.fetch_add(1);
                if (y >= H) return;
                if (out_of_time(opt, run.t0)) {
                    stopped = true;
                    return;
                }
                for (int x = 0; x < W; ++x) {
                    const std::size_t q = std::size_t(y) * std::size_t(W) + std::size_t(x);
                    Rng rng(opt.seed, (std::uint64_t(pass) << 32) ^ q);
                    const double fx = x + rng.uniform(), fy = double(y) + rng.uniform();
                    film.add(q, trace_pt(scene, Ray{scene.camera.position, scene.camera.direction(fx, fy)}, rng, dr));
                    count[q] += 1;
                }
                done += std::uint64_t(W);
                progress.update(double(done.load()));
            }
        };
        run_threads(run.threads, [&](int) { worker(); });
    }
    progress.finish();
    stats.seconds = seconds_since(run.t0);
    stats.samples = std::accumulate(count.begin(), count.end(), 0.0);
    stats.interrupted = stop_requested(opt);
    return film.to_image(count);
}

}  // namespace lsr

// localsigma example renderer — the MLT driver: bootstrap, chains, the large step, acceptance and
// expected-value splatting (docs/renderer.md §5).
#include "mlt.hpp"

#include "film.hpp"
#include "hslt_move.hpp"
#include "mlt_state.hpp"
#include "retrace_move.hpp"
#include "run_control.hpp"
#include "sampler.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace lsr {

namespace hs = localsigma::hslt;
using namespace detail;

namespace {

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
        const V3& ng = p.v[std::size_t(j - 1)].n;
        const V3 wi = L.frame.to_world(L.i);
        if (!(L.d2 > 0) || !scattering_ok(*m, ng, wi, L.wo, L.i.z, L.o.z)) return 0.0;
        return m->pdf(L.i, L.o, seen_from_inside(*m, ng, wi)) * std::abs(glm::dot(p.v[std::size_t(j)].n, L.wo)) / L.d2;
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
    p.v.push_back(vertex_of(*hit));
    if (k == 1) return p;
    V3 wi = -r.d;
    for (int j = 1; j <= k - 1; ++j) {
        const Material* m = material_of(s, hit->shape);
        if (!m) {
            p.v.clear();
            return p;
        }
        const Frame fr = facing_frame(hit->n, hit->ns, wi);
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
        const auto smp = m->sample(i, u0, u1, u2, seen_from_inside(*m, hit->n, wi));
        // o.z < 0: a transmission (transmitting materials only; path_contribution checks the sides)
        if (!smp || !(smp->o.z > 0 || (m->transmissive() && smp->o.z < 0))) {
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
        p.v.push_back(vertex_of(*hit));
        const bool is_light = s.shapes[std::size_t(hit->shape)].is_light();
        if (is_light != last) {
            p.v.clear();
            return p;
        }
        wi = -wo;
    }
    return p;
}

/// Adds w·rgb/f of st to its pixel: the chain visits states ∝ f, so rgb/f, scaled by b/N at the
/// end, estimates the pixel (Veach 1997, §11.3).
void splat(Film& film, const State& st, double w) {
    if (!(w > 0) || !(st.f > 0)) return;
    film.splat(st.path.x, st.path.y, st.rgb, w / st.f);
}

/// The small step opt.small_step from x (the single place a move is chosen).
SmallStepResult small_step(const MltContext& c, State& x, State& y, Rng& rng, MoveScratch& scratch,
                           RenderStats& stats) {
    switch (c.opt.small_step) {
        case SmallStep::retrace:
            return retrace_small_step(c, x, y, rng, scratch, stats);
        case SmallStep::hslt:
            return hslt_small_step(c, x, y, rng, scratch, stats);
    }
    return {};
}

/// What one thread's chains produced.
struct ChainResult {
    Film film;
    std::uint64_t steps = 0;
    RenderStats stats;
    std::vector<MixingStats> mixing;  ///< one per chain
};

/// |u(y) − u(x)|², the squared film-point jump (pixels²).
double film_jump2(const State& x, const State& y) {
    const double dx = y.path.x - x.path.x, dy = y.path.y - x.path.y;
    return dx * dx + dy * dy;
}

/// The mixing counters of one small step x → y with acceptance probability a (0 if invalid):
/// the expected squared jumps of the film point and, for the HSLT move, of every inner half
/// vector by vertex class; and the step's acceptance, jump and time in the bin of the smallest
/// σ the step used at a glossy inner vertex of x (mixing.hpp); `seconds` < 0: the step was not timed.
void record_small_step(MixingStats& mx, const State& x, const State& y, bool valid, double a, bool hslt,
                       double seconds) {
    ++mx.small_steps;
    const double jf = valid ? a * film_jump2(x, y) : 0.0;
    mx.jump_film += jf;
    double sigma_min = std::numeric_limits<double>::infinity();
    if (hslt && x.hslt.ok && x.path.k() >= 2) {
        const std::size_t n = x.hslt.steps.size();
        const bool moved = valid && y.hslt.ok && y.hslt.h.size() == n;
        for (std::size_t j = 0; j < n; ++j) {
            const bool diffuse = x.hslt.diffuse[j] != 0;
            MixingStats::PerClass& pc = diffuse ? mx.diffuse : mx.glossy;
            ++pc.vertices;
            const double sigma = x.hslt.steps[j].sigma;
            if (!diffuse) sigma_min = std::min(sigma_min, sigma);
            if (!moved) continue;
            const localsigma::Vec2<double> d = y.hslt.h[j] - x.hslt.h[j];
            const double d2 = d.x * d.x + d.y * d.y;
            pc.jump_h += a * d2;
            if (!diffuse && sigma > 0) pc.jump_h_rel += a * d2 / (sigma * sigma);
        }
    }
    if (std::isfinite(sigma_min) && valid && y.hslt.ok && y.hslt.steps.size() == x.hslt.steps.size()) {
        double sigma_y = std::numeric_limits<double>::infinity();
        for (std::size_t j = 0; j < y.hslt.steps.size(); ++j)
            if (!y.hslt.diffuse[j]) sigma_y = std::min(sigma_y, y.hslt.steps[j].sigma);
        const auto k = std::size_t(MixingStats::ratio_class(sigma_y / sigma_min));
        ++mx.ratio_proposals[k];
        mx.ratio_accept[k] += a;
    }
    const auto bin = std::size_t(SigmaBinStats::bin_of(sigma_min));
    ++mx.by_sigma.steps[bin];
    if (seconds >= 0) {
        mx.by_sigma.seconds[bin] += seconds;
        ++mx.by_sigma.timed[bin];
    }
    mx.by_sigma.accept[bin] += a;
    mx.by_sigma.jump_film[bin] += jf;
}

/// --sigma median: the local σ at the glossy vertices whose σ a small step uses (the eye-side
/// chain 1 … b−1 and the light-side chain of the caustic move), on opt.median_probe_paths paths
/// resampled from the bootstrap pool ∝ weight, i.e. the way the chains pick their start paths, with
/// their own random stream; per material, in probe order (deterministic for any thread count).
std::vector<std::vector<double>> median_probe(const MltContext& c, const std::vector<double>& cdf, int threads) {
    RenderOptions lopt = c.opt;
    lopt.sigma = SigmaSource::local;
    const MltContext lc{c.s, lopt, c.dr, c.pixel_sigma, c.step, c.sigma_table};
    const std::size_t np = c.opt.median_probe_paths, nb = cdf.size();
    std::vector<std::vector<std::pair<int, double>>> per(np);
    std::atomic<std::size_t> next{0};
    auto worker = [&] {
        for (;;) {
            const std::size_t q = next.fetch_add(64);
            if (q >= np) return;
            for (std::size_t p = q; p < std::min(np, q + 64); ++p) {
                Rng rng(c.opt.seed, 0x4000000000000000ULL | p);
                const double u = rng.uniform() * cdf.back();
                const std::size_t i = std::min<std::size_t>(
                    nb - 1, std::size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()));
                Rng r0(c.opt.seed, 0x8000000000000000ULL | i);
                State st;
                st.path = independent_path(lc, r0);
                st.f = path_contribution(c.s, st.path, st.rgb);
                if (!(st.f > 0) || !annotate(lc, st)) continue;
                ensure_sigma(lc, st, false);
                for (int j = 1; j < st.b; ++j)
                    per[p].emplace_back(c.s.shapes[std::size_t(st.path.v[std::size_t(j - 1)].shape)].material,
                                        st.sigma[std::size_t(j - 1)]);
                if (st.c > 0) {
                    ensure_sigma(lc, st, true);
                    for (std::size_t k = 0; k < st.sigmal.size(); ++k)
                        per[p].emplace_back(
                            c.s.shapes[std::size_t(st.path.v[std::size_t(st.path.k() - 2 - int(k))].shape)].material,
                            st.sigmal[k]);
                }
            }
        }
    };
    run_threads(threads, [&](int) { worker(); });
    std::vector<std::vector<double>> samples(c.s.materials.size());
    for (const auto& v : per)
        for (const auto& [m, sigma] : v) samples[std::size_t(m)].push_back(sigma);
    return samples;
}

}  // namespace

Image render_mlt(const Scene& scene, const RenderOptions& opt, RenderStats& stats) {
    const RenderSetup run = render_setup(scene, opt);
    const int W = run.width, H = run.height;
    MltContext ctx{scene,
                   opt,
                   depth_range(scene, opt),
                   opt.pixel_step * std::max(W, H),
                   opt.step,
                   resolve_sigma_modes(scene, opt.global_fit)};
    ctx.sigma_table.checked = opt.sigma_options.checked();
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
        run_threads(run.threads, [&](int) { worker(); });
    }
    std::vector<double> cdf(nb);
    std::partial_sum(weights.begin(), weights.end(), cdf.begin());
    const double b = cdf.back() / double(nb);
    stats.normalisation = b;
    if (opt.sigma == SigmaSource::median) {
        const auto tp = Clock::now();
        set_medians(ctx.sigma_table, b > 0 ? median_probe(ctx, cdf, run.threads) : std::vector<std::vector<double>>{});
        stats.median_probe_seconds = seconds_since(tp);
    }
    stats.bootstrap_seconds = seconds_since(run.t0);
    if (!(b > 0)) return Image(W, H);  // no light reaches the camera with these options

    // ---- chains: one per thread, or (opt.chain_mutations > 0) chains of that many mutations,
    // chain c on thread c mod T, each seeded from the bootstrap with its own stream ----
    const double total = std::max(1.0, std::round(opt.mutations_per_pixel * double(run.pixels)));
    const auto T = std::uint64_t(run.threads);
    const std::uint64_t L = opt.chain_mutations;
    const std::uint64_t n_chains = L > 0 ? (std::uint64_t(total) + L - 1) / L : T;
    // the mutations of chain c: the per-thread split, or L (the last chain the remainder)
    const auto chain_quota = [&](std::uint64_t c) -> std::uint64_t {
        const auto all = std::uint64_t(total);
        if (L == 0) return all / T + (c < all % T ? 1 : 0);
        return c * L >= all ? 0 : std::min(L, all - c * L);
    };
    std::vector<ChainResult> results(static_cast<std::size_t>(run.threads), ChainResult{Film(W, H), 0, {}, {}});
    std::atomic<std::uint64_t> done{0};
    Progress progress("mlt", total, opt.progress);
    auto chain = [&](int t, std::uint64_t chain_index) {
        ChainResult& res = results[std::size_t(t)];
        res.mixing.emplace_back();
        Rng rng(opt.seed, chain_index + 1);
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
        ++res.stats.chains;
        const std::uint64_t quota = chain_quota(chain_index);
        State y;
        MoveScratch scratch;
        MixingStats& mx = res.mixing.back();
        const auto t_chain = Clock::now();
        // burn-in: opt.adapt_steps small steps in which the HSLT step factor k adapts
        // (Robbins–Monro on ln k towards opt.adapt_target), nothing is splatted or counted; then k
        // stays fixed, so the chain that is splatted has one kernel (docs/renderer.md §5.10)
        std::uint64_t burn = hslt ? opt.adapt_steps : 0, adapted = 0;
        double log_k = 0;
        for (std::uint64_t n = 0, it = 0; n < quota; ++it) {
            if ((it & 255) == 0) {
                if (out_of_time(opt, run.t0)) break;
                if (t == 0) progress.update(double(done.load()));
            }
            const bool burning = burn > 0;
            const bool large = rng.uniform() < opt.large_step_prob;
            double a = 0;
            bool valid = false, caustic = false;
            if (large) {
                ++res.stats.large_steps;
                y.path = independent_path(ctx, rng);
                y.f = path_contribution(scene, y.path, y.rgb);
                if (y.f > 0) {
                    y.pdf_ind = independent_pdf(ctx, y.path);
                    // (annotate: the retrace move's data; the HSLT move keeps its own cache per state)
                    valid = y.pdf_ind > 0 && (hslt || annotate(ctx, y));
                    if (valid) {
                        // independence sampler: a = min(1, f(y)·p(x) / (f(x)·p(y)))
                        a = std::min(1.0, (y.f * x.pdf_ind) / (x.f * y.pdf_ind));
                    }
                }
            } else {
                ++res.stats.small_steps;
                // every 16th small step is timed (mixing.hpp: a clock read is not free)
                const bool timed = !burning && mx.small_steps % SigmaBinStats::time_every == 0;
                const auto t_step = timed ? Clock::now() : Clock::time_point{};
                const SmallStepResult r = small_step(ctx, x, y, rng, scratch, res.stats);
                valid = r.valid;
                caustic = r.caustic;
                if (valid)
                    a = hs::acceptance(r.log_ratio);
                else
                    ++res.stats.small_invalid;
                if (burning) {
                    ++adapted;
                    --burn;
                    log_k = std::clamp(log_k + std::pow(double(adapted), -0.6) * (a - opt.adapt_target), -12.0, 12.0);
                    scratch.hslt_scale = std::exp(log_k);
                } else {
                    record_small_step(mx, x, y, valid, a, hslt, timed ? seconds_since(t_step) : -1.0);
                }
            }
            if (!burning) {
                if (valid) mx.jump_film_all += a * film_jump2(x, y);
                // expected-value splatting (Veach 1997, §11.5): current with 1 − a, proposal with a
                splat(res.film, x, 1.0 - a);
                if (valid) splat(res.film, y, a);
            }
            if (valid && rng.uniform() < a) {
                if (!large) y.pdf_ind = independent_pdf(ctx, y.path);
                std::swap(x, y);
                if (!burning) mx.end_hold();
                ++(large ? res.stats.large_accepted : res.stats.small_accepted);
                if (caustic) ++res.stats.caustic_accepted;
                if (hslt && !large && x.path.k() >= 2) {
                    HsltStats& hst = res.stats.hslt;
                    ++hst.accepted;
                    if (hst.last_lens == -1) ++hst.breakup.whole_accepted;
                    if (hst.last_lens >= 0) {
                        ++hst.breakup.lens_accepted[std::size_t(hst.last_lens)];
                        ++hst.breakup.sub_accepted[std::size_t(hst.last_sub)];
                    }
                }
            }
            if (burning) continue;
            ++res.steps;
            ++mx.iterations;
            ++mx.current_hold;
            mx.film_x.add(x.path.x);
            mx.film_y.add(x.path.y);
            mx.luminance.add(x.f);
            if ((n & 255) == 255) done += 256;
            ++n;
        }
        done += res.mixing.back().iterations & 255;  // the rest of the chain's progress
        mx.end_hold();
        mx.step_scale = scratch.hslt_scale;
        mx.seconds = seconds_since(t_chain);
    };
    run_threads(run.threads, [&](int t) {
        ChainResult& res = results[std::size_t(t)];
        res.stats.sigma.resize(scene.materials.size());
        for (std::size_t m = 0; m < scene.materials.size(); ++m) {
            res.stats.sigma[m].material = scene.materials[m].name;
            res.stats.sigma[m].global_sigma = ctx.sigma_table.global[m];
            res.stats.sigma[m].median_sigma = ctx.sigma_table.median[m];
            res.stats.sigma[m].median_samples = ctx.sigma_table.median_samples[m];
            res.stats.sigma[m].log_hist.assign(200, 0);
        }
        for (std::uint64_t c = std::uint64_t(t); c < n_chains && !out_of_time(opt, run.t0); c += T) chain(t, c);
    });
    progress.finish();

    Film film(W, H);
    std::uint64_t steps = 0;
    stats.sigma.clear();
    stats.mixing.clear();
    for (auto& r : results) {
        film.add(r.film);
        stats.mixing.insert(stats.mixing.end(), r.mixing.begin(), r.mixing.end());
        stats.chains += r.stats.chains;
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
                stats.sigma[m].min = std::min(stats.sigma[m].min, r.stats.sigma[m].min);
                stats.sigma[m].max = std::max(stats.sigma[m].max, r.stats.sigma[m].max);
                for (std::size_t k = 0; k < stats.sigma[m].log_hist.size(); ++k)
                    stats.sigma[m].log_hist[k] += r.stats.sigma[m].log_hist[k];
            }
    }
    stats.samples = double(steps);
    stats.seconds = seconds_since(run.t0);
    stats.interrupted = stop_requested(opt);
    return film.to_image(steps > 0 ? b / double(steps) : 0.0);
}

}  // namespace lsr

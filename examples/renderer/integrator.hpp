// localsigma example renderer — paths, their contribution and densities, and the two integrators
// (docs/renderer.md §4–§5).
//
// Path measure (the same for both integrators): a path x = (u; x1, …, xk) is a film point u
// (pixels, measure du) followed by k surface points (area measure dA); x1 is the first hit of the
// camera ray through u, xk lies on a light. Its contribution in that measure is
//   f(x) = Le(xk → xk−1) · Π_{j=1}^{k−1} fs(xj) · G(xj, xj+1),   G = |cos θj||cos θj+1|/d²,
// and pixel p measures I_p = ∫ 1_p(u) f(x) dμ(x): the radiance averaged over the pixel's area.
#pragma once

#include "hslt_options.hpp"
#include "image.hpp"
#include "scene.hpp"

#include <localsigma/hslt.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace lsr {

/// xoshiro256++ (Blackman & Vigna 2019) seeded through splitmix64: the same stream everywhere.
class Rng {
public:
    explicit Rng(std::uint64_t seed, std::uint64_t stream = 0);
    std::uint64_t next();
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)

private:
    std::uint64_t s_[4];
};

struct Vertex {
    V3 p;       ///< position
    V3 n;       ///< geometric normal (outside)
    int shape;  ///< index into Scene::shapes
};

struct Path {
    double x = 0, y = 0;    ///< film point (pixels)
    std::vector<Vertex> v;  ///< x1 … xk (v.back() on a light)
    int k() const { return int(v.size()); }
};

enum class SigmaSource { local, global };

/// The MLT small step: the HSLT manifold move (docs/renderer.md §5.8) or the retrace move with the
/// caustic move (§5.2, §5.7).
enum class SmallStep { hslt, retrace };

struct RenderOptions {
    std::string integrator = "pt";  ///< "pt" or "mlt"
    SigmaSource sigma = SigmaSource::local;
    std::uint64_t seed = 1;
    int threads = 0;                  ///< 0: std::thread::hardware_concurrency()
    double spp = 16;                  ///< pt: samples per pixel
    double mutations_per_pixel = 64;  ///< mlt: mutations per pixel (all chains)
    double time_budget = 0;           ///< seconds; 0 = none (stop at spp / mutations)
    bool indirect_only = false;       ///< only paths with ≥ 2 scattering vertices (k ≥ 3)
    int max_depth = -1;               ///< max scattering vertices; −1: the scene's
    // MLT
    double large_step_prob = 0.3;
    std::size_t bootstrap = 100000;  ///< independent samples for the normalisation and seeds
    double pixel_step = 0.01;        ///< std. deviation of the film-point step, × max(W, H)
    SmallStep small_step = SmallStep::retrace;
    HsltOptions hslt{};                    ///< the HSLT move's settings (--small-step hslt)
    double caustic_prob = 0.5;             ///< P(caustic move | small step, the path has a light-side chain)
    localsigma::hslt::StepOptions step{};  ///< s = clamp(scale·c·σ, s_min, s_max)
    localsigma::SigmaOptions sigma_options = localsigma::hslt::incident_slice();
    localsigma::Method sigma_method = localsigma::Method::analytic;
    bool drop_proposal_ratio = false;  ///< TESTS ONLY: omits T(y→x)/T(x→y) (biased on purpose)
    bool progress = true;
    const std::atomic<bool>* interrupt = nullptr;  ///< set → stop early and keep what was done
};

/// Per-material record of the σ the small steps used (forward step at glossy vertices).
struct SigmaStats {
    std::string material;
    double global_sigma = 0;
    std::uint64_t count = 0;
    std::vector<std::uint64_t> log_hist;  ///< 200 bins of log10 σ over [−5, 2)
    double quantile(double q) const;
};

struct RenderStats {
    double seconds = 0;
    double samples = 0;  ///< pt: path samples; mlt: mutations
    std::uint64_t large_steps = 0, large_accepted = 0;
    std::uint64_t small_steps = 0, small_accepted = 0, small_invalid = 0;
    std::uint64_t caustic_steps = 0, caustic_accepted = 0;  ///< the small steps that were caustic moves
    std::uint64_t perturbed_vertices = 0;                   ///< Σ over small steps of glossy vertices perturbed
    double normalisation = 0;                               ///< mlt: b = E[L(f)/p] from the bootstrap
    double bootstrap_seconds = 0;
    bool interrupted = false;
    std::vector<SigmaStats> sigma;  ///< mlt, per material
    HsltStats hslt;                 ///< mlt with --small-step hslt
};

/// Luminance f of a path (0 if invalid); the RGB contribution in `rgb`.
double path_contribution(const Scene& s, const Path& p, Rgb& rgb);

Image render_pt(const Scene& scene, const RenderOptions& opt, RenderStats& stats);
Image render_mlt(const Scene& scene, const RenderOptions& opt, RenderStats& stats);

}  // namespace lsr

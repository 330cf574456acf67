// localsigma example renderer — the modes (enums with their names), the options and the
// statistics of a render (docs/renderer.md §3).
#pragma once

#include "enum_names.hpp"
#include "hslt_state.hpp"
#include "mixing.hpp"

#include <localsigma/hslt.hpp>
#include <localsigma/sigma/global.hpp>

#include <atomic>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace lsr {

enum class Integrator { pt, mlt };
/// Where the half-vector step of the MLT small step gets its σ (sigma_modes.hpp, docs/renderer.md §5.9):
/// the library's two modes (localsigma::hslt::SigmaMode: local, global; sigma_modes.cpp maps these
/// to it) and the experiment's two further baselines, the nominal roughness of the responsible lobe
/// and one median σ per material.
enum class SigmaSource { local, global, lobe, median };
/// The MLT small-step move: the HSLT manifold move (docs/renderer.md §5.8) or the retrace move
/// with its caustic variant (§5.2, §5.7).
enum class SmallStep { retrace, hslt };

template <>
struct EnumNames<Integrator> {
    static constexpr NameTable<Integrator, 2> values{{{Integrator::pt, "pt"}, {Integrator::mlt, "mlt"}}};
};
template <>
struct EnumNames<SigmaSource> {
    static constexpr NameTable<SigmaSource, 4> values{{{SigmaSource::local, "local"},
                                                       {SigmaSource::global, "global"},
                                                       {SigmaSource::lobe, "lobe"},
                                                       {SigmaSource::median, "median"}}};
};
template <>
struct EnumNames<localsigma::GlobalFit> {
    static constexpr NameTable<localsigma::GlobalFit, 2> values{
        {{localsigma::GlobalFit::ndf_moment, "ndf_moment"}, {localsigma::GlobalFit::least_squares, "least_squares"}}};
};
template <>
struct EnumNames<SmallStep> {
    static constexpr NameTable<SmallStep, 2> values{{{SmallStep::retrace, "retrace"}, {SmallStep::hslt, "hslt"}}};
};

template <>
struct EnumNames<localsigma::hslt::BudgetSplit> {
    static constexpr NameTable<localsigma::hslt::BudgetSplit, 2> values{
        {{localsigma::hslt::BudgetSplit::chain, "chain"}, {localsigma::hslt::BudgetSplit::per_class, "class"}}};
};
template <>
struct EnumNames<StepRule> {
    static constexpr NameTable<StepRule, 3> values{
        {{StepRule::budget, "budget"}, {StepRule::lobe, "lobe"}, {StepRule::curvature, "curvature"}}};
};
template <>
struct EnumNames<StepShape> {
    static constexpr NameTable<StepShape, 2> values{
        {{StepShape::isotropic, "isotropic"}, {StepShape::covariance, "covariance"}}};
};
template <>
struct EnumNames<HsltChain> {
    static constexpr NameTable<HsltChain, 2> values{{{HsltChain::whole, "whole"}, {HsltChain::breakup, "breakup"}}};
};

struct RenderOptions {
    Integrator integrator = Integrator::pt;
    SigmaSource sigma = SigmaSource::local;
    std::uint64_t seed = 1;
    int threads = 0;                  ///< 0: std::thread::hardware_concurrency()
    double spp = 16;                  ///< pt: samples per pixel
    double mutations_per_pixel = 64;  ///< mlt: mutations per pixel (all chains)
    double time_budget = 0;           ///< seconds; 0 = none (stop at spp / mutations)
    bool indirect_only = false;       ///< only paths with ≥ 2 scattering vertices (k ≥ 3)
    int max_depth = -1;               ///< max scattering vertices; −1: the scene's
    // MLT
    SmallStep small_step = SmallStep::hslt;
    HsltOptions hslt{};  ///< the HSLT move's settings (small_step = hslt)
    double large_step_prob = 0.3;
    /// Mutations per chain: chains of this length, each seeded from the bootstrap with its own
    /// random stream, dealt round-robin to the threads (the HSLT authors' Mitsuba MLT starts a
    /// work unit — a chain — per 200 000 mutations); 0: one chain per thread for the whole run.
    std::uint64_t chain_mutations = 0;
    /// Burn-in of every chain (docs/renderer.md §5.10): this many small steps, not splatted, during
    /// which the HSLT step factor k follows Robbins–Monro, ln k ← ln k + n^(−0.6)·(a_n − adapt_target)
    /// with a_n the n-th small step's acceptance probability; then k is fixed. 0: no burn-in, k = 1.
    std::uint64_t adapt_steps = 0;
    double adapt_target = 0.3;
    std::size_t bootstrap = 100000;        ///< independent samples for the normalisation and seeds
    double pixel_step = 0.01;              ///< std. deviation of the film-point step, × max(W, H)
    double caustic_prob = 0.5;             ///< P(caustic move | small step, the path has a light-side chain)
    localsigma::hslt::StepOptions step{};  ///< s = clamp(scale·c·σ, s_min, s_max)
    localsigma::SigmaOptions sigma_options = localsigma::hslt::incident_slice();
    localsigma::Method sigma_method = localsigma::Method::analytic;
    /// A failed local estimate gives the step the estimator's σ_max instead of the material's
    /// global σ (localsigma::hslt::step_sigma): for measuring the trap it makes (docs/results.md).
    bool sigma_fallback_max = false;
    /// A measurement aid (--sigma-shadow): with a σ source other than local, the local σ is still
    /// computed at every vertex where the source is asked, and discarded. The chain visits the
    /// same states as without it, so the time it adds is the cost of local σ alone
    /// (localsigma-bench-renderer, docs/performance.md).
    bool sigma_shadow = false;
    /// --sigma global for materials without a scene "global_sigma" (docs/math.md §6.1).
    localsigma::GlobalFit global_fit = localsigma::GlobalFit::ndf_moment;
    std::size_t median_probe_paths = 4096;  ///< --sigma median: bootstrap paths resampled for the probe
    bool drop_proposal_ratio = false;       ///< TESTS ONLY: omits T(y→x)/T(x→y) (biased on purpose)
    bool progress = true;
    const std::atomic<bool>* interrupt = nullptr;  ///< set → stop early and keep what was done
};

/// Per-material record of the σ the small steps used (forward step at glossy vertices, every mode).
struct SigmaStats {
    std::string material;
    double global_sigma = 0;  ///< the σ of --sigma global (resolved with --global-fit)
    double median_sigma = std::numeric_limits<double>::quiet_NaN();  ///< --sigma median: the probe's median
    std::uint64_t median_samples = 0;                                ///< probe samples behind it
    std::uint64_t count = 0;
    double min = std::numeric_limits<double>::infinity(), max = -std::numeric_limits<double>::infinity();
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
    double bootstrap_seconds = 0;                           ///< start-up: the bootstrap and (--sigma median) the probe
    double median_probe_seconds = 0;                        ///< the part of bootstrap_seconds spent on the median probe
    bool interrupted = false;
    std::vector<SigmaStats> sigma;    ///< mlt, per material
    HsltStats hslt;                   ///< mlt with small_step = hslt
    std::vector<MixingStats> mixing;  ///< mlt, one per chain (mixing.hpp)
    std::uint64_t chains = 0;         ///< mlt: chains run (seeded before the time ran out)
};

}  // namespace lsr

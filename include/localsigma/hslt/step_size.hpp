// localsigma — from a vertex's σ to a half-vector perturbation step (docs/hslt.md §3).
//
// The HSLT authors' code sets the per-vertex step to s = c·σ with c = √(2/π), clamped to
// about [1e-8, 1.7] (Kaplanyan, Hanika, Dachsbacher 2014; their public Mitsuba 0.6 branch, src/libbidir/mut_halfvector.cpp); a Beckmann vertex uses σ = α.
// localsigma supplies σ per vertex (local) or per material (global), with one switch.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <cmath>
#include <concepts>
#include <limits>
#include <numbers>
#include <span>

#include "../sigma/local_sigma.hpp"

namespace localsigma::hslt {

/// Local σ per vertex, or one global σ per material (the published baseline).
enum class SigmaMode { local, global };

enum class VertexClass {
    specular,  ///< σ ≤ sigma_specular: not perturbed (step 0; the HSLT code resets h to 0)
    glossy,    ///< perturbed with s = c·σ
    diffuse,   ///< σ ≥ sigma_diffuse: the chain's perturbation ends here (step s_max)
};

struct StepOptions {
    double c = std::numbers::sqrt2 / std::sqrt(std::numbers::pi);  ///< √(2/π), the authors' constant
    double scale = 1.0;                                            ///< global multiplier (1 in the authors' code)
    double s_min = 1e-8;                                           ///< clamp of the step
    double s_max = 1.7;
    double sigma_specular = 1e-4;  ///< at or below: specular
    double sigma_diffuse = 10.0;   ///< at or above: diffuse (the slope measure puts Lambert near 0.7–1,
                                   ///< so diffuse is recognised by σ_max fallbacks and clamps)
};

struct VertexStep {
    double sigma = 0;  ///< the σ the step was made from
    double s = 0;      ///< isotropic step (standard deviation of each component of Δh)
    VertexClass kind = VertexClass::glossy;
};

/// Step from a σ. NaN or negative σ is treated as diffuse (the conservative large step).
LOCALSIGMA_HOST_DEVICE inline VertexStep step_from_sigma(double sigma, const StepOptions& opt = {}) {
    VertexStep v;
    v.sigma = sigma;
    if (!(sigma >= opt.sigma_diffuse) && sigma > opt.sigma_specular) {
        v.kind = VertexClass::glossy;
        v.s = std::clamp(opt.scale * opt.c * sigma, opt.s_min, opt.s_max);
    } else if (sigma <= opt.sigma_specular && sigma >= 0) {
        v.kind = VertexClass::specular;
        v.s = 0;
    } else {
        v.kind = VertexClass::diffuse;
        v.s = opt.s_max;
    }
    return v;
}

/// A tempered σ between a local and a global value: σ_local^β·σ_global^(1−β), β ∈ [0, 1]
/// (β = 1: σ_local, β = 0: σ_global; clamped to that range). Tempering narrows the spread of a
/// state-dependent σ by the power β, and with it the factor (σ_x/σ_y)² that a move between two
/// states of different σ pays in its proposal ratio (docs/hslt.md §3). A non-positive or
/// non-finite σ on either side, or a NaN β, gives σ_local unchanged.
LOCALSIGMA_HOST_DEVICE inline double tempered_sigma(double sigma_local, double sigma_global, double beta) {
    if (!(sigma_local > 0) || !(sigma_global > 0) || !std::isfinite(sigma_local) || !std::isfinite(sigma_global) ||
        std::isnan(beta))
        return sigma_local;
    if (beta >= 1) return sigma_local;
    if (beta <= 0) return sigma_global;
    return std::exp(beta * std::log(sigma_local) + (1 - beta) * std::log(sigma_global));
}

/// The default σ options for HSLT use: incident slice, slope measure.
LOCALSIGMA_HOST_DEVICE inline SigmaOptions incident_slice() {
    SigmaOptions o;
    o.slice = Slice::incident;
    o.measure = Measure::slope;
    return o;
}

/// The σ a step uses from a local estimate: its σ where the estimate holds (ok, or clamped up to
/// σ_min), the material's global σ where it failed or saw no Gaussian (f flat or rising, an
/// estimate past σ_max, f = 0, a non-finite value, a direction at the horizon). The estimator's own fallback, σ_max, would make such a
/// vertex a trap for a Metropolis chain: every proposal from it to a neighbour of ordinary σ pays
/// (s_y/s_x)² ≈ (σ/σ_max)² in the ratio and is rejected, while the states around it rarely
/// propose into it (docs/hslt.md §3; measured in docs/results.md, "Why local σ lost").
/// R: LocalSigma, or SigmaOnly (local_sigma_only).
template <class R>
requires std::same_as<R, LocalSigma> || std::same_as<R, SigmaOnly> LOCALSIGMA_HOST_DEVICE double step_sigma(
    const R& r, double global_sigma) {
    const bool held = r.status == Status::ok || r.status == Status::clamped_min;
    return held ? r.sigma : global_sigma;
}

/// σ for a vertex in either mode: local → local_sigma(model, i, o) on the incident slice
/// (the previous vertex is held, as in the perturbation), else the given per-material value.
/// A failed local estimate gives the per-material value too (step_sigma).
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE double vertex_sigma(SigmaMode mode, const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                           double global_sigma, const SigmaOptions& sigma_options = incident_slice()) {
    if (mode == SigmaMode::global) return global_sigma;
    return step_sigma(local_sigma(model, i, o, sigma_options), global_sigma);
}
/// The same with the σ method chosen at run time (the probe's and renderers' --sigma-method); an
/// unsupported method gives Status::unsupported_method, hence the per-material value.
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE double vertex_sigma(SigmaMode mode, const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                           double global_sigma, Method method,
                                           const SigmaOptions& sigma_options = incident_slice()) {
    if (mode == SigmaMode::global) return global_sigma;
    return step_sigma(local_sigma(model, i, o, method, sigma_options), global_sigma);
}
/// The hot-path form for a renderer: σ alone (local_sigma_only: no k, and the models' closed
/// forms), with options checked once.
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE double vertex_sigma(SigmaMode mode, const M& model, const Vec3<double>& i, const Vec3<double>& o,
                                           double global_sigma, Method method,
                                           const CheckedSigmaOptions& sigma_options) {
    if (mode == SigmaMode::global) return global_sigma;
    return step_sigma(local_sigma_only(model, i, o, method, sigma_options), global_sigma);
}
/// The same on directions taken as unit (AssumeUnit: no normalisation; the caller guarantees unit,
/// finite directions in the local frame).
template <Bsdf M>
LOCALSIGMA_HOST_DEVICE double vertex_sigma(AssumeUnit, SigmaMode mode, const M& model, const Vec3<double>& i,
                                           const Vec3<double>& o, double global_sigma, Method method,
                                           const CheckedSigmaOptions& sigma_options) {
    if (mode == SigmaMode::global) return global_sigma;
    return step_sigma(local_sigma_only(assume_unit, model, i, o, method, sigma_options), global_sigma);
}

/// Who shares the image-space budget of a perturbed chain (docs/hslt.md §3).
enum class BudgetSplit {
    /// every vertex that takes a share, w_j = σ_j/Σσ_k (the HSLT authors' rule: a glossy vertex
    /// next to a diffuse one, σ = 1000, gets w ≈ σ_j/1000)
    chain,
    /// the glossy vertices among themselves, w_j = σ_j/Σ_glossy σ_k; each diffuse vertex takes the
    /// whole footprint (w = 1). A glossy vertex alone among diffuse ones then gets the whole budget
    /// and its cap √(2/π)·σ_j can bind, as inside the authors' break-up sub-chains.
    per_class,
};

namespace detail {

/// Whether a vertex takes a share of the image-space budget: not specular, with a finite σ ≥ 0.
LOCALSIGMA_HOST_DEVICE inline bool takes_budget_share(const VertexStep& s) {
    return s.kind != VertexClass::specular && std::isfinite(s.sigma) && s.sigma >= 0;
}

/// Σσ_k over the vertices that take a share (the HSLT authors' normaliser); with
/// BudgetSplit::per_class over the glossy ones only.
LOCALSIGMA_HOST_DEVICE inline double budget_total(std::span<const VertexStep> steps,
                                                  BudgetSplit split = BudgetSplit::chain) {
    double total = 0;
    for (const auto& s : steps)
        if (takes_budget_share(s) && (split == BudgetSplit::chain || s.kind == VertexClass::glossy)) total += s.sigma;
    return total;
}

/// The vertex's share w_j = σ_j/Σσ_k (per_class: 1 for a diffuse vertex), or +∞ for "no share:
/// use the vertex's own cap" (specular, non-finite or negative σ, or Σσ_k = 0).
LOCALSIGMA_HOST_DEVICE inline double budget_weight(const VertexStep& s, double total,
                                                   BudgetSplit split = BudgetSplit::chain) {
    if (!takes_budget_share(s)) return std::numeric_limits<double>::infinity();
    if (split == BudgetSplit::per_class && s.kind == VertexClass::diffuse) return 1.0;
    if (!(total > 0)) return std::numeric_limits<double>::infinity();
    return s.sigma / total;
}

/// min(w·footprint, cap) for a finite share w and a footprint in [0, ∞); the cap for no share
/// (w = ∞), a NaN or infinite footprint; a negative footprint counts as 0.
LOCALSIGMA_HOST_DEVICE inline double budgeted_step(double w, double footprint, double cap) {
    if (!std::isfinite(w) || !std::isfinite(footprint)) return cap;
    return std::min(w * std::max(footprint, 0.0), cap);
}

}  // namespace detail

/// Path-level budget (the authors' image-space footprint): vertex j gets the share
/// w_j = σ_j/Σσ_k of the footprint v_j mapped to its h (from ray differentials, the caller's),
/// and its step is min(w_j·v_j, s_j). Specular vertices (s_j = 0) take no share; nor do
/// vertices with a non-finite or negative σ, which keep their own step s_j (as does every
/// vertex when Σσ_k = 0, or when v_j is NaN or infinite). budget_steps (manifold.hpp) is the
/// 2×2 version with the same weights.
/// `steps` and `footprint` have the same length; results are written to `out`. With
/// BudgetSplit::per_class the glossy vertices share among themselves and each diffuse vertex
/// (kind VertexClass::diffuse) takes its whole footprint.
LOCALSIGMA_HOST_DEVICE inline void split_budget(std::span<const VertexStep> steps, std::span<const double> footprint,
                                                std::span<double> out, BudgetSplit split = BudgetSplit::chain) {
    const double total = detail::budget_total(steps, split);
    for (std::size_t j = 0; j < steps.size() && j < footprint.size() && j < out.size(); ++j)
        out[j] = detail::budgeted_step(detail::budget_weight(steps[j], total, split), footprint[j], steps[j].s);
}

}  // namespace localsigma::hslt

#endif  // LOCALSIGMA_CXX20

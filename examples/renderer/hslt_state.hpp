// localsigma example renderer — the HSLT small step's options, counters and per-state cache
// (hslt_move.hpp, docs/renderer.md §5.8); separate so that RenderOptions, RenderStats and the
// chain's State can hold them.
#pragma once

#include "surface_param.hpp"

#include <localsigma/hslt/manifold.hpp>
#include <localsigma/sigma/lobes.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace lsr {

/// What the HSLT move walks (docs/renderer.md §5.11): the whole path between the fixed camera and
/// light vertices, or, as the HSLT authors' renderer does, a break-up of the path at an inner
/// vertex x_b drawn from the break-up pmf (localsigma::hslt::breakup_pmf): a lens sub-path
/// camera … x_b re-traced from a perturbed film point with its half vectors kept, and the
/// sub-chain x_b … light walked on the manifold with the light vertex perturbed on the emitter.
enum class HsltChain { whole, breakup };

/// How an inner vertex's half-vector step is sized (docs/renderer.md §5.12): the HSLT authors'
/// image-space budget split over the vertices in proportion to σ, each capped at √(2/π)·σ
/// (`budget`), or the local lobe's own Gaussian N(0, Σ_j), the image footprint only an upper cap
/// per vertex (`lobe`; localsigma::hslt::lobe_rule_step), or the Gaussian of the lobe's
/// second-order expansion with the footprint as a prior, its mean drifted towards the lobe's peak
/// (`curvature`; localsigma::hslt::curvature_step).
enum class StepRule { budget, lobe, curvature };
/// The lobe of the lobe and curvature rules: from the σ mode's σ alone (`isotropic`: Σ_j =
/// (σ_j²/2)·I, precision 2/σ_j²·I, gradient −(2/σ_j²)·h_j), or the local 2×2 covariance of the BSDF
/// in slope space with its precision and gradient (`covariance`, localsigma::local_covariance;
/// --sigma local only).
enum class StepShape { isotropic, covariance };

/// Settings of the HSLT move (the defaults are the HSLT authors' where they have one).
struct HsltOptions {
    double footprint = 0.02;          ///< image-space budget: this × max(W, H) pixels (authors: 2 %)
    int max_iterations = 50;          ///< Newton iterations (accepted and rejected trial steps) per walk
    double tolerance = 1e-9;          ///< convergence: max_j |h_j − h′_j| (slope units)
    double reverse_tolerance = 1e-6;  ///< reverse walk lands on x: |Δx_j| ≤ this × |x_j − x_{j−1}|
    double diffuse_sigma = 1000;      ///< σ of a "diffuse" vertex (the authors' effective roughness)
    /// Defensive mixture (docs/renderer.md §5.10): with this probability, per glossy or diffuse
    /// inner vertex, the step is the one the material's global σ would give (the same budget
    /// split with every glossy σ replaced by its global value); the acceptance uses the mixture
    /// density at both states. 0: the σ mode's step alone.
    double defensive = 0;
    /// The lobe draw (docs/renderer.md §5.10): at each glossy inner vertex the step's σ is one
    /// component of the lobe view (localsigma::local_lobes), drawn with its weight; its share of
    /// the budget is taken against the other vertices' σ-mode σ (localsigma::hslt::budget_step)
    /// and its cap is √(2/π)·σ_k. The acceptance uses the mixture density Σ_k w_k·N(L_k) at both
    /// states (with the defensive mixture's broad step as one more component of weight ε).
    bool lobes = false;
    /// Tempered σ at glossy vertices: σ_mode^β·σ_global^(1−β) (localsigma::hslt::tempered_sigma); 1: σ_mode.
    double temper = 1;
    /// Who shares the image-space budget (localsigma::hslt::BudgetSplit): the whole chain (the
    /// authors' rule) or the glossy vertices among themselves, each diffuse vertex taking it whole.
    localsigma::hslt::BudgetSplit split = localsigma::hslt::BudgetSplit::chain;
    /// Break-up by default: with local σ it beats the whole-path chain on ring, coated, the ring on
    /// a glossy floor and null, level on ctd (docs/results.md).
    HsltChain chain = HsltChain::breakup;
    /// Break-up chains: the film point and the light vertex move by isotropic Gaussians whose peak
    /// density is λ² × the uniform density (the HSLT authors' "probFactor", 50): σ_film =
    /// √(W·H/(2π))/λ pixels, σ_light = √(A/(2π))/λ on an emitter of area A.
    double lambda = 50;
    StepRule rule = StepRule::budget;
    StepShape shape = StepShape::isotropic;
    bool drop_mixture_density = false;  ///< TESTS ONLY: the ratio of the σ-mode component alone (biased on purpose)
    bool drop_determinant = false;      ///< TESTS ONLY: leave out the determinant ratio (biased on purpose)
    bool skip_reverse_walk = false;     ///< TESTS ONLY: no reversibility check (biased on purpose)
    bool drop_reverse_density = false;  ///< TESTS ONLY: the curvature rule's ratio without q(x | y) (biased on purpose)
    bool drop_breakup_pmf = false;      ///< TESTS ONLY: leave out P_b(y)/P_b(x) (biased on purpose)
    bool drop_lens_density = false;     ///< TESTS ONLY: leave out the lens re-trace Jacobians (biased on purpose)
    bool drop_light_density = false;  ///< TESTS ONLY: leave out the light perturbation's densities (biased on purpose)
};

/// Counters of the HSLT move (summed over chains; docs/renderer.md §5.8).
struct HsltStats {
    std::uint64_t steps = 0;      ///< HSLT proposals on paths with at least one inner vertex
    std::uint64_t film_only = 0;  ///< proposals on k = 1 paths (film-point perturbation only)
    std::uint64_t accepted = 0;   ///< accepted HSLT proposals (k ≥ 2; set by the caller)
    std::uint64_t newton_failures = 0, domain_failures = 0, singular_failures = 0;
    std::uint64_t reverse_failures = 0, occlusion_failures = 0, side_failures = 0, film_failures = 0;
    std::uint64_t zero_contribution = 0, state_failures = 0;  ///< f(y) = 0; x or y not walkable
    std::uint64_t walks = 0, iterations = 0;                  ///< forward walks and their iterations
    std::uint64_t reprojections = 0;        ///< walk steps on a mesh that left their triangle (re-projected by a ray)
    std::uint64_t refraction_vertices = 0;  ///< perturbed vertices with a refraction constraint (Σ over steps)
    struct PerClass {
        std::uint64_t vertices = 0, capped = 0;  ///< capped: the step is below s_j on an axis
        double share = 0;                        ///< Σ w_j = σ_j/Σσ
    } glossy, diffuse;
    /// Break-up chains (HsltChain::breakup): the distribution of the cut and what it did.
    struct Breakup {
        static constexpr std::size_t bins = 8;        ///< lengths ≥ bins − 1 share the last bin
        std::uint64_t whole = 0, whole_accepted = 0;  ///< proposals that walked the whole path
        /// by the lens sub-path's length b − 1 (vertices re-traced before x_b) and by the walked
        /// sub-chain's interior length k − 1 − b
        std::array<std::uint64_t, bins> lens{}, lens_accepted{}, sub{}, sub_accepted{};
        std::uint64_t lens_failures = 0;   ///< re-trace left the film, missed a shape or changed a type
        std::uint64_t light_failures = 0;  ///< the light vertex left its emitter's domain
        std::uint64_t light_fixed = 0;     ///< cuts with the light vertex held (a mesh emitter)
        PerClass glossy, diffuse;          ///< budget share and cap inside the walked sub-chain
    } breakup;
    /// The class of the last proposal, for the caller's acceptance count: −1 the whole path, else
    /// the lens length b − 1 and the sub-chain length (−2: no HSLT proposal).
    int last_lens = -2, last_sub = -2;
    void add(const HsltStats& o);
};

/// What the move needs of a state: a deterministic function of the path, cached with it.
struct HsltCache {
    // the path it was computed for (compared before use)
    double key_x = -1, key_y = -1;
    std::vector<V3> key;
    bool ok = false;  ///< the state is walkable (inner vertices in their domains, J regular)
    std::vector<localsigma::hslt::SurfaceVertex> sv;  ///< inner vertices x_1 … x_{k−1}, n facing x_{j−1}
    std::vector<V2> uv;          ///< shape parameters; on a mesh the chart coordinates of triangle prim[j]
    std::vector<int> prim;       ///< triangle of a mesh vertex (−1 on analytic shapes)
    std::vector<double> orient;  ///< +1 if the outside normal faces x_{j−1}, else −1
    std::vector<localsigma::Vec2<double>> h;
    std::vector<localsigma::hslt::Step2> L;
    std::vector<localsigma::hslt::Step2> L_broad;  ///< the global-σ steps of the defensive mixture (defensive > 0)
    std::vector<localsigma::hslt::VertexStep> steps;
    std::vector<char> diffuse;
    std::vector<localsigma::hslt::Mat2> film;  ///< ∂u/∂h_j with camera and light fixed (the image budget)
    std::vector<double> log_c;                 ///< ln|n_s·n_g| at a mesh vertex (0 on analytic shapes)
    // break-up chains (HsltChain::breakup only)
    std::vector<localsigma::hslt::VertexStep> steps_broad;  ///< the defensive mixture's global-σ steps
    std::vector<localsigma::Vec2<double>> lens_h;           ///< half-vector slope in the frame facing x_{j−1}
    std::vector<localsigma::hslt::VertexType> lens_type;
    std::vector<double> lens_log_jac;  ///< ln|∂x_{j+1}/∂h_j| (area per unit slope, x_j held)
    std::vector<double> pmf;           ///< break-up pmf: cut at inner vertex j, last entry the whole path
    // the lobe draw (HsltOptions::lobes only)
    std::vector<localsigma::LocalLobes> lobes;     ///< the lobe view per inner vertex (a diffuse one: its own σ)
    std::vector<localsigma::hslt::Step2> L_lobes;  ///< whole-path steps, L_lobes[j·capacity + k] for lobe k of x_j
    double log_det = 0;  ///< ln|∂(u, x_2 … x_{k−1})/∂h| = ln|det ∂u/∂x_1| − ln|det J|
    // the covariance shape of the lobe rule (HsltOptions::shape == covariance only)
    std::vector<localsigma::hslt::Mat2> cov;  ///< Σ_j in the walk's slope coordinates (hslt::tangent_frame)
    // the curvature rule (HsltOptions::rule == curvature only), in the walk's slope coordinates
    std::vector<localsigma::hslt::Mat2> prec;     ///< the lobe's precision −∇² ln f
    std::vector<localsigma::Vec2<double>> grad;   ///< ∇ ln f
    std::vector<localsigma::Vec2<double>> drift;  ///< μ_j, the mean of the step (0 for the other rules)
};

}  // namespace lsr

// localsigma example renderer — the HSLT small step: half-vector perturbation of every inner
// vertex of the path with both endpoints held, a Newton walk on the constraint manifold, and the
// exact Metropolis–Hastings ratio (docs/renderer.md §5.8; Kaplanyan, Hanika, Dachsbacher 2014,
// "The natural-constraint representation of the path space for efficient light transport
// simulation", ACM TOG 33(4), §4–5; Jakob & Marschner 2012, "Manifold exploration", ACM TOG 31(4),
// §4–5).
#pragma once

#include "hslt_state.hpp"
#include "mlt_state.hpp"
#include "path.hpp"
#include "sampler.hpp"
#include "surface_param.hpp"

#include <localsigma/hslt/manifold.hpp>
#include <localsigma/sigma/covariance.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace lsr {

/// What the HSLT move needs of the run (read-only during the chains).
struct HsltContext {
    const Scene& s;
    HsltOptions opt;
    localsigma::hslt::StepOptions step;  ///< s = clamp(scale·√(2/π)·σ, s_min, s_max)
    double pixel_sigma = 1;              ///< film step of the k = 1 move (pixels)
    /// σ of a glossy vertex from its local directions (i towards x_{j−1}, o towards x_{j+1}) in
    /// the material's BSDF frame: z is the normal facing x_{j−1}, or for a transmitting material
    /// its outside normal (Material::eval).
    std::function<double(const Material&, const V3& i, const V3& o)> sigma;
    /// The material's global σ: the broad component of the defensive mixture and the other end
    /// of the tempered σ (HsltOptions::defensive, temper).
    std::function<double(const Material&)> global_sigma;
    /// The lobe view at a glossy vertex (HsltOptions::lobes), directions as for `sigma`.
    std::function<localsigma::LocalLobes(const Material&, const V3& i, const V3& o)> lobes;
    /// f and σ at a glossy vertex of a reflecting material from one call, directions as for
    /// `sigma` (the proposal's path_contribution then hands σ to hslt_prepare); empty: f and σ
    /// are evaluated apart.
    FusedVertexFn fused;
    /// The chain's step factor (adapted during burn-in, RenderOptions::adapt_steps): every step
    /// L_j of the proposal, both mixture components, is scale·L_j, at x and at y alike.
    double scale = 1;
    /// The local covariance at a glossy vertex of a reflecting material, directions as for
    /// `sigma` in the BSDF frame Frame::from_normal(n) (HsltOptions::shape == covariance).
    std::function<localsigma::LocalCovariance(const Material&, const V3& i, const V3& o)> covariance{};
};

/// Whether the cache was computed for path p (film point and vertex positions equal).
bool hslt_cache_matches(const HsltCache& c, const Path& p);

/// The HSLT small step of the MLT driver (mlt.cpp): hslt_step with the run's σ source, the
/// state's caches and the run's counters.
SmallStepResult hslt_small_step(const MltContext& c, State& x, State& y, Rng& rng, MoveScratch& scratch,
                                RenderStats& stats);

/// k·L (k = 1 returns L itself: the chains without adaptation are bit-identical to before).
inline localsigma::hslt::Step2 scaled_step(const localsigma::hslt::Step2& L, double k) {
    return k == 1 ? L : localsigma::hslt::Step2{k * L.a, k * L.b, k * L.c, k * L.d};
}

/// Singular values λ₁ ≥ λ₂ ≥ 0 of a step matrix (from |det| and the Frobenius norm).
void step_singular_values(const localsigma::hslt::Step2& L, double& l1, double& l2);

/// Whether proposal y keeps x's side of arrival at inner vertices from … k−2 (0-based), and its
/// side of departure at a transmitting material (reflection stays reflection, refraction stays
/// refraction); the normals of y's vertices are those the walk set.
bool sides_kept(const Scene& s, const HsltCache& cx, const Path& y, std::size_t from);

/// Fills the cache of path p (f(p) > 0). false (and cache.ok = false) if p is not walkable.
/// sigma_hint: σ per inner vertex from path_contribution's fused evaluation of the same path
/// (NaN where it has none); σ is then not computed again.
bool hslt_prepare(const HsltContext& c, const Path& p, HsltCache& cache,
                  const std::vector<double>* sigma_hint = nullptr);

/// The camera's film map ∂u/∂x_1 (pixels per unit tangent displacement along the frame s, t) at
/// a point p seen from the camera; column-major (M[0] = ∂u/∂a, M[1] = ∂u/∂b).
localsigma::hslt::Mat2 film_map(const Camera& cam, const V3& p, const V3& s, const V3& t);

/// One HSLT proposal x → y. Draws its random numbers up front (2 per inner vertex; 2 for k = 1).
/// true if y is a valid proposal; then fy, rgb_y are its contribution and log_ratio is
/// ln[f(y)·T(y→x) / (f(x)·T(x→y))] for min(1, e^{log_ratio}).
bool hslt_step(const HsltContext& c, const Path& x, double fx, HsltCache& cx, Path& y, double& fy, Rgb& rgb_y,
               HsltCache& cy, Rng& rng, double& log_ratio, HsltStats& st);

/// The random numbers of one HSLT proposal, drawn up front: the stream does not depend on where
/// a proposal fails, nor on the cut.
struct BreakupDraws {
    const std::vector<localsigma::Vec2<double>>& g;  ///< standard normal step per inner vertex
    const std::vector<char>& wide;                   ///< defensive mixture: the broad component
    const std::vector<double>& lobe_u;               ///< lobe draw: a uniform per inner vertex
    localsigma::Vec2<double> film{0.0}, light{0.0};  ///< standard normal film and light steps
};

/// The break-up data of a prepared state (HsltChain::breakup; hslt_prepare calls it): the lens
/// half vectors, types and re-trace Jacobians, the defensive mixture's global-σ steps (`broad`),
/// and the break-up pmf. false if p has no material at an inner vertex.
bool breakup_prepare(const HsltContext& c, const Path& p, const std::vector<localsigma::hslt::VertexStep>& broad,
                     HsltCache& cache);

/// The light vertex's move of a break-up proposal: z ~ N(0, I₂) scaled to σ = √(A/(2π))/λ on an
/// emitter of area A is a displacement δ in the tangent frame (s, t) of ∂p/∂u at x, mapped to the
/// parameters by du = D⁻¹·δ (D = ∂(s, t)/∂(u, v), as in the manifold walk) and onto the shape by
/// p(uv + du). Density in area measure at y: q(y | x) = N(δ; σ)·|det D(x)|/|∂p/∂u × ∂p/∂v|(y);
/// the reverse step is −du, q(x | y) = N(D(y)·(−du); σ)·|det D(y)|/|∂p/∂u × ∂p/∂v|(x). Steps with
/// |du| > π/2 on an axis are rejected (both ways), so that on periodic parameters no other
/// preimage of y contributes; so are steps that leave the shape's domain (ok = false).
struct LightStep {
    bool ok = false;
    V3 p{0}, n{0};  ///< the new point and its outside normal
    localsigma::Vec2<double> du{0.0};
    double log_forward = 0, log_reverse = 0;  ///< ln q(y | x), ln q(x | y)
};
LightStep light_step(const Geometry& g, const V3& x, const localsigma::Vec2<double>& z, double lambda);

/// The entry of a pmf that a uniform u ∈ [0, 1) selects (entries ≤ 0 are never selected).
std::size_t sample_breakup(const std::vector<double>& pmf, double u);

/// The break-up proposal with the cut at inner vertex x_b (1 ≤ b ≤ k−1; hslt_breakup.cpp,
/// docs/renderer.md §5.11); as hslt_step.
bool hslt_breakup_step(const HsltContext& c, const Path& x, double fx, HsltCache& cx, std::size_t b,
                       const BreakupDraws& dr, Path& y, double& fy, Rgb& rgb_y, HsltCache& cy, double& log_ratio,
                       HsltStats& st);

enum class WalkResult { converged, not_converged, singular, left_domain };

/// Where a walk vertex lives: an analytic shape, or a mesh instance of a scene.
struct WalkSurface {
    const Geometry* geometry = nullptr;  ///< an analytic shape, or
    const Scene* scene = nullptr;        ///< a mesh: scene->meshes[mesh], re-projected through scene->accel
    int mesh = -1;
    /// the vertex's constraint: reflection, or refraction with η = η_o/η_i (the walk keeps it)
    localsigma::hslt::VertexType type{};
};

/// The surface of inner vertex v of a path.
WalkSurface walk_surface(const Scene& s, const Vertex& v);

/// The Newton walk on any surfaces: as below, with uv the chart coordinates of triangle prim[i] on
/// a mesh vertex (prim[i] unused on analytic shapes). A step that leaves its triangle is
/// re-projected by a ray from the previous vertex (docs/renderer.md §5.8); `reprojections` counts them.
WalkResult manifold_walk(const HsltOptions& o, const V3& first, const V3& last, const std::vector<WalkSurface>& surf,
                         const std::vector<double>& orient, std::vector<localsigma::hslt::SurfaceVertex>& sv,
                         std::vector<V2>& uv, std::vector<int>& prim,
                         const std::vector<localsigma::Vec2<double>>& target, std::vector<localsigma::Vec2<double>>& h,
                         int& iterations, std::uint64_t* reprojections = nullptr);

/// Newton walk on the manifold of paths first → sv … → last with the endpoints held, to the
/// half vectors `target` (Jakob & Marschner 2012: solve J·Δ = τ·(h′ − h), move in the tangent
/// planes, re-project onto the shapes; τ halved on failure or growth, doubled up to 1 on success).
/// sv, uv, h are updated in place (h = the half vectors at the final vertices).
WalkResult manifold_walk(const HsltOptions& o, const V3& first, const V3& last, const std::vector<const Geometry*>& geo,
                         const std::vector<double>& orient, std::vector<localsigma::hslt::SurfaceVertex>& sv,
                         std::vector<V2>& uv, const std::vector<localsigma::Vec2<double>>& target,
                         std::vector<localsigma::Vec2<double>>& h, int& iterations);

/// D = ∂(a, b)/∂(u, v) at a vertex: the tangent coordinates (a, b) along the frame (s, t) of
/// hs::tangent_frame(v) per unit parameter, [s·∂p/∂u s·∂p/∂v; t·∂p/∂u t·∂p/∂v] (the walk maps a
/// tangent displacement to (du, dv) by D⁻¹).
localsigma::hslt::Mat2 tangent_chart_map(const localsigma::hslt::SurfaceVertex& v);

/// The image-space budget in pixels: footprint × max(W, H).
double footprint_px(const HsltContext& c);

/// The SurfaceVertex at (u, v) of a shape, its normal on the side `orient` (±1 × the outside).
localsigma::hslt::SurfaceVertex surface_vertex(const Geometry& g, V2 uv, double orient);
/// The SurfaceVertex at chart coordinates uv of a mesh triangle (mesh.hpp): the shading normal and
/// its derivatives on the side `orient`, second derivatives of p zero.
localsigma::hslt::SurfaceVertex mesh_surface_vertex(const MeshInstance& m, std::uint32_t prim, V2 uv, double orient);

/// Counts a forward walk and its iterations; false (with the failure counted by kind) unless it converged.
bool walk_converged(WalkResult wr, int iterations, HsltStats& st);

/// The reverse walk (Kaplanyan et al. 2014, §5): from the proposal's vertices `sv`, `uv`, `prim`
/// (copied) with the ends `first`, `last` of x, to x's half vectors `h_x`; true if it lands on
/// `home` (x's vertices): |Δx_j| ≤ reverse_tolerance × |x_j − x_{j−1}|, x_{−1} = `first`.
bool walks_back(const HsltOptions& o, const V3& first, const V3& last, const std::vector<WalkSurface>& surf,
                const std::vector<double>& orient, const std::vector<localsigma::hslt::SurfaceVertex>& sv,
                const std::vector<V2>& uv, const std::vector<int>& prim,
                const std::vector<localsigma::Vec2<double>>& h_x,
                const std::vector<localsigma::hslt::SurfaceVertex>& home);

/// ln q(h_x | h_y; y's steps) − ln q(h_y | h_x; x's steps) of one vertex, the steps scaled by k:
/// the defensive mixture's density (L, L_broad, ε > 0) unless drop_mixture, else L's Gaussian.
double vertex_step_log_ratio(const localsigma::Vec2<double>& h_x, const localsigma::Vec2<double>& h_y,
                             const localsigma::hslt::Step2& L_x, const localsigma::hslt::Step2& Lb_x,
                             const localsigma::hslt::Step2& L_y, const localsigma::hslt::Step2& Lb_y, double eps,
                             double k, bool drop_mixture);

/// ln q(h_x | h_y) − ln q(h_y | h_x) of one vertex under the curvature rule: q(to | from) the
/// drifted Gaussian N(to; from + μ_from, k·L_from), in a defensive mixture with the broad step
/// k·Lb_from (ε > 0; localsigma::hslt::log_drift_mixture_density). drop_reverse (tests only):
/// −ln q(h_y | h_x) alone.
double curvature_step_log_ratio(const localsigma::Vec2<double>& h_x, const localsigma::Vec2<double>& h_y,
                                const localsigma::hslt::Step2& L_x, const localsigma::Vec2<double>& mu_x,
                                const localsigma::hslt::Step2& Lb_x, const localsigma::hslt::Step2& L_y,
                                const localsigma::Vec2<double>& mu_y, const localsigma::hslt::Step2& Lb_y, double eps,
                                double k, bool drop_reverse);

/// The lobe draw's steps of vertices steps[0 …] (HsltOptions::lobes): out[q·K + k], K =
/// LocalLobes::capacity, the budget step of vertex q with lobe k's σ (localsigma::hslt::budget_step:
/// its share against the others' σ-mode σ, its cap √(2/π)·σ_k); a diffuse vertex keeps its step.
/// false if a step of an existing lobe is singular.
bool lobe_steps(const HsltContext& c, std::span<const localsigma::hslt::VertexStep> steps,
                std::span<const localsigma::LocalLobes> lobes, std::span<const localsigma::hslt::Mat2> film,
                std::vector<localsigma::hslt::Step2>& out);

/// The steps of vertices steps[0 …] under HsltOptions::rule: the image budget split
/// (localsigma::hslt::budget_steps) or, for the lobe rule and the curvature rule's broad step, the lobe rule (localsigma::hslt::lobe_rule_step with Σ_j =
/// cov[j] for the covariance shape at a glossy vertex, else (σ_j²/2)·I, σ_j = steps[j].sigma; a
/// specular vertex a zero step). cov may be empty (isotropic everywhere).
void rule_steps(const HsltContext& c, std::span<const localsigma::hslt::VertexStep> steps,
                std::span<const localsigma::hslt::Mat2> cov, std::span<const localsigma::hslt::Mat2> film,
                std::span<localsigma::hslt::Step2> out);

/// The lobe a uniform u ∈ [0, 1) selects by the weights (the last one within rounding of 1).
std::size_t pick_lobe(const localsigma::LocalLobes& l, double u);

/// As vertex_step_log_ratio for the lobe draw: the density Σ_k (1 − ε)·w_k·N(k·L_k) + ε·N(k·L_broad)
/// at both states (L_x, L_y: K = LocalLobes::capacity steps per vertex, lobe k at [k]). With
/// drop_mixture (tests only) the Gaussian of the drawn component alone (`drawn`, −1 for the broad
/// step; at y the same index, or y's last lobe).
double lobe_step_log_ratio(const localsigma::Vec2<double>& h_x, const localsigma::Vec2<double>& h_y,
                           const localsigma::LocalLobes& w_x, const localsigma::hslt::Step2* L_x,
                           const localsigma::hslt::Step2& Lb_x, const localsigma::LocalLobes& w_y,
                           const localsigma::hslt::Step2* L_y, const localsigma::hslt::Step2& Lb_y, double eps,
                           double k, int drawn, bool drop_mixture);

/// The counters as the JSON object written by --stats (docs/renderer.md §5.8).
nlohmann::json hslt_stats_json(const HsltStats& st);

}  // namespace lsr

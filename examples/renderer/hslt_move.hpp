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

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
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
    /// The chain's step factor (adapted during burn-in, RenderOptions::adapt_steps): every step
    /// L_j of the proposal, both mixture components, is scale·L_j, at x and at y alike.
    double scale = 1;
};

/// Whether the cache was computed for path p (film point and vertex positions equal).
bool hslt_cache_matches(const HsltCache& c, const Path& p);

/// The HSLT small step of the MLT driver (mlt.cpp): hslt_step with the run's σ source, the
/// state's caches and the run's counters.
SmallStepResult hslt_small_step(const MltContext& c, State& x, State& y, Rng& rng, MoveScratch& scratch,
                                RenderStats& stats);

/// Fills the cache of path p (f(p) > 0). false (and cache.ok = false) if p is not walkable.
bool hslt_prepare(const HsltContext& c, const Path& p, HsltCache& cache);

/// The camera's film map ∂u/∂x_1 (pixels per unit tangent displacement along the frame s, t) at
/// a point p seen from the camera; column-major (M[0] = ∂u/∂a, M[1] = ∂u/∂b).
localsigma::hslt::Mat2 film_map(const Camera& cam, const V3& p, const V3& s, const V3& t);

/// One HSLT proposal x → y. Draws its random numbers up front (2 per inner vertex; 2 for k = 1).
/// true if y is a valid proposal; then fy, rgb_y are its contribution and log_ratio is
/// ln[f(y)·T(y→x) / (f(x)·T(x→y))] for min(1, e^{log_ratio}).
bool hslt_step(const HsltContext& c, const Path& x, double fx, HsltCache& cx, Path& y, double& fy, Rgb& rgb_y,
               HsltCache& cy, Rng& rng, double& log_ratio, HsltStats& st);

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

/// The SurfaceVertex at (u, v) of a shape, its normal on the side `orient` (±1 × the outside).
localsigma::hslt::SurfaceVertex surface_vertex(const Geometry& g, V2 uv, double orient);
/// The SurfaceVertex at chart coordinates uv of a mesh triangle (mesh.hpp): the shading normal and
/// its derivatives on the side `orient`, second derivatives of p zero.
localsigma::hslt::SurfaceVertex mesh_surface_vertex(const MeshInstance& m, std::uint32_t prim, V2 uv, double orient);

/// The counters as the JSON object written by --stats (docs/renderer.md §5.8).
nlohmann::json hslt_stats_json(const HsltStats& st);

}  // namespace lsr

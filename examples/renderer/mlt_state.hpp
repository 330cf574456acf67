// localsigma example renderer — the state of an MLT chain and what every move needs of it: the
// run's context, the chain's half vectors and Jacobians, σ and the step per vertex, the proposal
// ratio of a perturbed chain (docs/renderer.md §5).
//
// A small-step move lives in its own file (retrace_move.cpp) and is dispatched from render_mlt
// (mlt.cpp) by RenderOptions::small_step.
#pragma once

#include "path.hpp"
#include "render_options.hpp"
#include "run_control.hpp"
#include "scene.hpp"

#include <localsigma/hslt.hpp>

#include <optional>
#include <vector>

#include "sigma_modes.hpp"

namespace lsr {

/// What the moves of one render share (read-only during the chains).
struct MltContext {
    const Scene& s;
    const RenderOptions& opt;
    detail::DepthRange dr;
    double pixel_sigma;  ///< film step (pixels)
    localsigma::hslt::StepOptions step;
    SigmaModeTable sigma_table;  ///< per material: the global, table and median σ of the modes
};

/// The chain's state: a path and what the moves need of it.
struct State {
    Path path;
    Rgb rgb{0};
    double f = 0;        ///< luminance of the contribution
    double pdf_ind = 0;  ///< independent-sampler density (large-step acceptance)
    int b = 0;           ///< first non-glossy vertex (diffuse or the light), 1-based
    std::vector<V3> h;   ///< slope of the half vector at glossy vertices 1 … b−1 (xy used)
    /// reflection or refraction (η = η_o/η_i) at those vertices: the half vector's type, kept by the move
    std::vector<localsigma::hslt::VertexType> ht;
    std::vector<double> s;      ///< step at those vertices (valid once sigma_eye is set)
    std::vector<double> sigma;  ///< σ at those vertices (valid once sigma_eye is set)
    double log_jacobian = 0;    ///< Σ ln |∂x_{j+1}/∂h_j| over the glossy vertices
    // light-side chain (the caustic move, docs/renderer.md §5.7): x_c is the last diffuse vertex,
    // x_{c+1} … x_{k−1} are glossy; entry q belongs to vertex k−1−q (the order of the move).
    int c = 0;                                      ///< 0: the path has no light-side chain
    std::vector<V3> hl;                             ///< slope of the half vector, held direction towards the light
    std::vector<localsigma::hslt::VertexType> hlt;  ///< its type (η_o/η_i with i the held direction)
    std::vector<double> sl, sigmal;
    double log_jacobian_light = 0;  ///< Σ ln |∂x_{j−1}/∂h_j|, the last factor in film measure if c = 1
    // σ is a deterministic function of the path, so it is evaluated only when a move needs it
    // (the forward step of the chain being perturbed, the reverse step at the proposal); the
    // chain is bit-identical to evaluating it for every state, at a fraction of the σ cost.
    bool sigma_eye = false, sigma_light = false;
    HsltCache hslt;  ///< what the HSLT move needs of this state (hslt_move.hpp; keyed by the path)
};

/// Per-chain buffers a move may reuse from step to step (no allocation per step).
struct MoveScratch {
    std::vector<localsigma::Vec2<double>> normals;  ///< Gaussian draws
    double hslt_scale = 1;  ///< the chain's HSLT step factor (adapted during burn-in, then fixed)
};

/// What a small-step move returns to the driver.
struct SmallStepResult {
    bool valid = false;    ///< false: the proposal is invalid (rejected, counted in small_invalid)
    double log_ratio = 0;  ///< ln[f(y) T(y→x) / (f(x) T(x→y))] in the path measure, if valid
    bool caustic = false;  ///< the move was the caustic move (counted in caustic_accepted)
};

/// The first vertex j ≥ 1 that is diffuse or a light (k if there is none before the light).
int first_break(const Scene& s, const Path& p);
/// The last diffuse vertex c if x_{c+1} … x_{k−1} are glossy and there is at least one; else 0.
int last_break(const Scene& s, const Path& p);

/// σ at a vertex with local directions (i, o) in the material's BSDF frame (a transmitting
/// material seen from inside: mirrored, Material::eval), from the mode opt.sigma (sigma_modes.hpp).
double vertex_sigma(const MltContext& c, const Material& m, const V3& i, const V3& o);
/// The same with f(i, o) of the material from the same call (mode_sigma_with_f).
double vertex_sigma_with_f(const MltContext& c, const Material& m, const V3& i, const V3& o, Rgb& f);

/// Whether two lists of vertex types are equal (a move keeps each vertex's type; docs/renderer.md §5.2).
bool same_types(const std::vector<localsigma::hslt::VertexType>& a, const std::vector<localsigma::hslt::VertexType>& b);

/// What a re-trace from x_{j−1} through inner vertex j of p keeps and pays (1 ≤ j ≤ k−1; the
/// eye-side move and the break-up chains' lens sub-path): the slope of the half vector in the
/// shading frame facing x_{j−1}, the vertex's type, and |∂x_{j+1}/∂h_j| = |∂ω_o/∂h|·d²/|cos θ_{j+1}|
/// with x_j and its incoming direction held (area per unit slope). nullopt where the slope or the
/// Jacobian is not finite and positive (or x_j has no material).
struct RetraceVertex {
    localsigma::Vec2<double> h{0.0};
    localsigma::hslt::VertexType type{};
    double jacobian = 0;
};
std::optional<RetraceVertex> retrace_vertex(const Scene& s, const Path& p, int j);

/// Fills b, h and the Jacobians of both chains of a state whose path and f are set (σ and the
/// steps come from ensure_sigma, when a move needs them); false if invalid.
bool annotate(const MltContext& c, State& st);

/// σ and the step (step_from_sigma clamps it to [s_min, s_max], so it is always > 0) at the
/// vertices of one chain of an annotated state: the eye side (light_side = false) or the light side.
void ensure_sigma(const MltContext& c, State& st, bool light_side);

/// Σ_j ln[q(h_j(x) | h_j(y); s_j(y)) / q(h_j(y) | h_j(x); s_j(x))] over one perturbed chain
/// (hslt::log_proposal_ratio: the reverse density uses the step at the proposal).
double chain_proposal_ratio(const std::vector<V3>& hx, const std::vector<V3>& hy, const std::vector<double>& sx,
                            const std::vector<double>& sy);

/// Adds the σ of one chain of st (the forward step) to the per-material histograms of rs.
void record_sigma(const Scene& s, const State& st, bool light_side, RenderStats& rs);
/// Adds one σ at a vertex on `shape` to its material's histogram (nothing for a light).
void record_vertex_sigma(const Scene& s, int shape, double sigma, RenderStats& rs);

}  // namespace lsr

// localsigma — half-vector constraints of a specular/glossy chain, their block-tridiagonal
// Jacobian, its LU factorisation and determinant, and the image-space step budget
// (docs/hslt.md §6, "Manifold walk: constraints, Jacobian, determinant").
//
// A chain x_0, x_1 … x_n, x_{n+1} with both ends held. At every inner vertex x_i the constraint is
// the slope of the generalised half vector H_i = ω_i + η_i ω_o in the vertex's tangent frame
// (Kaplanyan, Hanika, Dachsbacher 2014, "The natural-constraint representation of the path space
// for efficient light transport simulation", ACM TOG 33(4), §4; Walter et al. 2007, Eq. 16):
//   h_i = (H·s, H·t)/(H·n),   ω_i = (x_{i−1} − x_i)/|·|,  ω_o = (x_{i+1} − x_i)/|·|.
// h_i depends on x_{i−1}, x_i, x_{i+1} only, so ∂h/∂x is block tridiagonal with 2×2 blocks
// (Jakob & Marschner 2012, "Manifold exploration", ACM TOG 31(4), §4–5, where the same
// structure holds for their constraint: the tangential components of the normalised half vector).
// Derivation of the blocks: see evaluate_chain below and docs/hslt.md §6.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <vector>

LOCALSIGMA_BEGIN_GLM_INCLUDES
#include <glm/mat2x2.hpp>
LOCALSIGMA_END_GLM_INCLUDES

#include "../core/vector.hpp"
#include "half_vector_space.hpp"
#include "proposal.hpp"
#include "step_size.hpp"

namespace localsigma::hslt {

using localsigma::Mat2;  // glm::dmat2 (core/vector.hpp)

/// Differential geometry of an inner path vertex on a surface parametrised by (u, v).
/// n is the unit SHADING normal, already flipped by the caller to the side the path arrives
/// from (the side of the previous vertex); dndu/dndv are the derivatives of that (unit) n.
/// d2pdu2 = ∂²p/∂u², d2pdudv = ∂²p/∂u∂v: needed for the derivative of the tangent frame
/// (zero on planes and on triangles).
struct SurfaceVertex {
    Vec3<double> p{0.0};
    Vec3<double> dpdu{0.0}, dpdv{0.0};
    Vec3<double> n{0.0, 0.0, 1.0};
    Vec3<double> dndu{0.0}, dndv{0.0};
    Vec3<double> d2pdu2{0.0}, d2pdudv{0.0};
    VertexType type{};  ///< reflection, or refraction with η = η_o/η_i (o towards the next vertex)
};

namespace detail {

inline bool finite3(const Vec3<double>& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

/// s before normalisation: dpdu minus its component along n (Gram–Schmidt).
inline Vec3<double> frame_s_unnormalised(const SurfaceVertex& x) { return x.dpdu - x.n * dot(x.n, x.dpdu); }

/// The frame where it is smooth and well defined: n unit to 1e-6, dpdu finite and not (nearly)
/// parallel to n (|dpdu − n(n·dpdu)| > 1e-9·|dpdu|). nullopt otherwise.
inline std::optional<Frame<double>> smooth_frame(const SurfaceVertex& x) {
    if (!finite3(x.n) || !finite3(x.dpdu) || std::abs(dot(x.n, x.n) - 1.0) > 1e-6) return std::nullopt;
    const Vec3<double> r = frame_s_unnormalised(x);
    const double rho = std::sqrt(dot(r, r));
    if (!(rho > 1e-9 * std::sqrt(dot(x.dpdu, x.dpdu)))) return std::nullopt;
    const Vec3<double> s = r * (1.0 / rho);
    return Frame<double>{s, cross(x.n, s), x.n};
}

}  // namespace detail

/// The vertex's tangent frame: s = normalize(dpdu − n (n·dpdu)), t = n × s, n.
/// (A smooth function of (u, v): this is the frame the slope h is measured in.)
/// Where it is undefined (n not unit, dpdu zero, parallel to n or not finite) the result is
/// Frame::from_normal(normalize(n)), or the standard frame (x, y, z) when n is zero or not
/// finite — an orthonormal frame, but not a smooth one; vertex_half_vector and evaluate_chain
/// report such vertices as undefined instead of using it.
inline Frame<double> tangent_frame(const SurfaceVertex& x) {
    if (const auto f = detail::smooth_frame(x)) return *f;
    const double len = std::sqrt(dot(x.n, x.n));
    if (!(len > 0) || !std::isfinite(len)) return {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    return Frame<double>::from_normal(x.n * (1.0 / len));
}

/// Half-vector constraint of an inner vertex x with neighbours at positions prev and next:
/// h = half_vector_slope(F.to_local(wi), F.to_local(wo), x.type) with F = tangent_frame(x),
/// wi = normalize(prev − x.p), wo = normalize(next − x.p). nullopt where undefined: a neighbour
/// at x.p, non-finite input, a frame that is not smooth (see tangent_frame), or H·n = 0.
/// Which side of the surface wi and wo lie on is not checked (that is the caller's validity test).
inline std::optional<Vec2<double>> vertex_half_vector(const Vec3<double>& prev, const SurfaceVertex& x,
                                                      const Vec3<double>& next) {
    const auto F = detail::smooth_frame(x);
    if (!F || !detail::finite3(prev) || !detail::finite3(next) || !detail::finite3(x.p)) return std::nullopt;
    const Vec3<double> di = prev - x.p, dn = next - x.p;
    const double li = std::sqrt(dot(di, di)), lo = std::sqrt(dot(dn, dn));
    if (!(li > 0) || !(lo > 0)) return std::nullopt;
    return half_vector_slope(F->to_local(di * (1.0 / li)), F->to_local(dn * (1.0 / lo)), x.type);
}

/// The first-order map from the tangent-plane displacement (a, b) of a vertex to its surface
/// parameters and its position: (du, dv) = uv_from_ab·(a, b), where uv_from_ab = D⁻¹ and
/// D = [[s·dpdu, s·dpdv], [t·dpdu, t·dpdv]] (the projection of dp = dpdu du + dpdv dv onto s, t);
/// dp = ea·a + eb·b with ea, eb = [dpdu dpdv]·D⁻¹'s columns. Without shading normals ea = s, eb = t;
/// with them ea, eb lie in the geometric tangent plane and project onto s, t.
struct TangentBasis {
    Frame<double> frame{};
    Mat2 uv_from_ab{1.0};
    Vec3<double> ea{0.0}, eb{0.0};
};

/// TangentBasis of a vertex; nullopt where the frame is not smooth or D is singular
/// (|det D| ≤ 1e-12·|dpdu|·|dpdv|, i.e. the surface is seen edge-on by the shading frame).
inline std::optional<TangentBasis> tangent_basis(const SurfaceVertex& x) {
    const auto F = detail::smooth_frame(x);
    if (!F || !detail::finite3(x.dpdv)) return std::nullopt;
    // glm is column-major: D[c][r]. Column 0 = ∂(a, b)/∂u, column 1 = ∂(a, b)/∂v.
    const Mat2 D(dot(F->s, x.dpdu), dot(F->t, x.dpdu), dot(F->s, x.dpdv), dot(F->t, x.dpdv));
    const double det = D[0][0] * D[1][1] - D[1][0] * D[0][1];
    const double scale = std::sqrt(dot(x.dpdu, x.dpdu) * dot(x.dpdv, x.dpdv));
    if (!(std::abs(det) > 1e-12 * scale) || !std::isfinite(det)) return std::nullopt;
    TangentBasis b;
    b.frame = *F;
    b.uv_from_ab = Mat2(D[1][1] / det, -D[0][1] / det, -D[1][0] / det, D[0][0] / det);
    b.ea = x.dpdu * b.uv_from_ab[0][0] + x.dpdv * b.uv_from_ab[0][1];
    b.eb = x.dpdu * b.uv_from_ab[1][0] + x.dpdv * b.uv_from_ab[1][1];
    return b;
}

/// Block-tridiagonal Jacobian of the chain x_0, x_1 … x_n, x_{n+1} (x_0 and x_{n+1} fixed):
/// rows = the n constraints h_1 … h_n, columns = the tangent-plane displacements (a_j, b_j) of
/// the inner vertices, x_j + a_j·s_j + b_j·t_j to first order (s_j, t_j from tangent_frame), i.e.
/// the AREA measure of the vertex (da db = dA). Block i (0-based, vertex i+1):
///   lower[i] = ∂h_i/∂x_{i−1} (lower[0] unused, zero), diag[i] = ∂h_i/∂x_i,
///   upper[i] = ∂h_i/∂x_{i+1} (upper[n−1] unused, zero).
/// Each block maps (da, db) to dh: dh = block * Vec2(da, db) (column 0 = ∂h/∂a, column 1 = ∂h/∂b).
/// With shading normals, the displacement is the surface's (TangentBasis::ea, eb) and
/// da db = (n·n_g) dA (the area projected onto the shading tangent plane); da db = dA otherwise.
struct ChainJacobian {
    std::vector<Mat2> lower, diag, upper;
    std::size_t size() const { return diag.size(); }
};

namespace detail {

/// dh of h = (A/C, B/C), A = H·s, B = H·t, C = H·n, for a variation dH of H and ds, dt, dn of the
/// frame (quotient rule): dh = ((dA − h_x dC)/C, (dB − h_y dC)/C).
inline Vec2<double> slope_variation(const Vec3<double>& H, const Frame<double>& F, const Vec2<double>& h,
                                    const Vec3<double>& dH, const Vec3<double>& ds, const Vec3<double>& dt,
                                    const Vec3<double>& dn) {
    const double C = dot(H, F.n);
    const double dA = dot(dH, F.s) + dot(H, ds);
    const double dB = dot(dH, F.t) + dot(H, dt);
    const double dC = dot(dH, F.n) + dot(H, dn);
    return {(dA - h.x * dC) / C, (dB - h.y * dC) / C};
}

/// d(normalize(q − p)) for a variation dq of the far point (−dq for a variation of p):
/// (I − ω ωᵀ)·dq/|q − p|.
inline Vec3<double> direction_variation(const Vec3<double>& w, double dist, const Vec3<double>& dq) {
    return (dq - w * dot(w, dq)) * (1.0 / dist);
}

/// What the constraint of one vertex and its derivatives are made of.
struct VertexTerms {
    Frame<double> F{};
    Vec3<double> wi{0.0}, wo{0.0}, H{0.0};
    double li = 0, lo = 0, eta = 1;
    Vec2<double> h{0.0};
};

/// The constraint h = (H·s, H·t)/(H·n) of x between prev and next (Kaplanyan et al. 2014, §4;
/// H = ω_i + η ω_o, Walter et al. 2007, Eq. 16, unnormalised: the orientation flip of
/// half_vector_slope cancels in the ratio). nullopt where vertex_half_vector is.
inline std::optional<VertexTerms> vertex_terms(const Vec3<double>& prev, const SurfaceVertex& x,
                                               const Vec3<double>& next) {
    const auto F = smooth_frame(x);
    if (!F || !finite3(prev) || !finite3(next) || !finite3(x.p)) return std::nullopt;
    VertexTerms v;
    v.F = *F;
    v.eta = x.type.effective_eta();
    const Vec3<double> di = prev - x.p, dn = next - x.p;
    v.li = std::sqrt(dot(di, di));
    v.lo = std::sqrt(dot(dn, dn));
    if (!(v.li > 0) || !(v.lo > 0)) return std::nullopt;
    v.wi = di * (1.0 / v.li);
    v.wo = dn * (1.0 / v.lo);
    v.H = v.wi + v.wo * v.eta;
    const double C = dot(v.H, F->n);
    if (!(std::abs(C) > 0) || !std::isfinite(C)) return std::nullopt;
    v.h = Vec2<double>(dot(v.H, F->s) / C, dot(v.H, F->t) / C);
    if (!std::isfinite(v.h.x) || !std::isfinite(v.h.y)) return std::nullopt;
    return v;
}

/// ∂h/∂(a, b) for a neighbour moving by ea·a + eb·b (x and its frame held): only one direction
/// moves, ∂H = (I − ω_iω_iᵀ)/d_i·e (previous) or η(I − ω_oω_oᵀ)/d_o·e (next).
inline Mat2 neighbour_block(const VertexTerms& v, bool previous, const Vec3<double>& ea, const Vec3<double>& eb) {
    const Vec3<double> zero(0.0);
    auto column = [&](const Vec3<double>& e) {
        const Vec3<double> dH =
            previous ? direction_variation(v.wi, v.li, e) : direction_variation(v.wo, v.lo, e) * v.eta;
        return slope_variation(v.H, v.F, v.h, dH, zero, zero, zero);
    };
    return Mat2(column(ea), column(eb));
}

}  // namespace detail

/// Which neighbour of a vertex moves (neighbour_jacobian).
enum class Neighbour { previous, next };

/// ∂h/∂(a, b) of the constraint of x when one neighbour moves by ea·a + eb·b, x and the other
/// neighbour held: evaluate_chain's lower/upper blocks for any displacement basis. For the
/// held ends x_0 (previous of the first inner vertex) and x_{n+1} (next of the last) this is
/// ∂h/∂x_end, which a walk uses to carry an end's motion through the chain:
/// ∂x_j/∂x_end = −[J⁻¹]_{j,·}·∂h/∂x_end (BlockTridiagonalLU::inverse_row). nullopt where
/// vertex_half_vector is.
inline std::optional<Mat2> neighbour_jacobian(const Vec3<double>& prev, const SurfaceVertex& x,
                                              const Vec3<double>& next, Neighbour which, const Vec3<double>& ea,
                                              const Vec3<double>& eb) {
    const auto v = detail::vertex_terms(prev, x, next);
    if (!v || !detail::finite3(ea) || !detail::finite3(eb)) return std::nullopt;
    return detail::neighbour_block(*v, which == Neighbour::previous, ea, eb);
}

/// Evaluates h at every inner vertex (h[i] for vertex i+1) and, if J is non-null, the Jacobian
/// (analytic, including the derivatives of the normal and of the tangent frame).
/// first = x_0's position, last = x_{n+1}'s position. false if any h is undefined (in the sense
/// of vertex_half_vector; with J, also a vertex whose tangent_basis is nullopt); the undefined
/// entries of h are then NaN and J is unspecified. Throws std::invalid_argument if
/// h.size() != inner.size().
///
/// Derivation (docs/hslt.md §6; the structure of Jakob & Marschner 2012, §4–5, with the
/// HSLT constraint of Kaplanyan et al. 2014, §4). With H = ω_i + η ω_o and the frame (s, t, n)
/// of x_i, h = (A/C, B/C), A = H·s, B = H·t, C = H·n, and for any variable ξ
///   ∂h = ((∂A − h_x ∂C)/C, (∂B − h_y ∂C)/C),  ∂A = ∂H·s + H·∂s  (likewise B with t, C with n).
/// Directions: ∂ω/∂q = (I − ω ωᵀ)/d for the far end q at distance d, the negative for x_i.
/// Neighbours x_{i±1} move by ea·a + eb·b (TangentBasis), the frame of x_i does not change:
///   lower = [∂h(∂H = Q_i ea_{i−1}), ∂h(∂H = Q_i eb_{i−1})], upper likewise with η Q_o ea_{i+1}.
/// x_i itself: in (u, v), ∂H/∂u = −(Q_i + η Q_o)·dpdu, and the frame moves:
///   r = dpdu − n(n·dpdu), s = r/|r|,
///   ∂r/∂u = d2pdu2 − dndu(n·dpdu) − n(dndu·dpdu + n·d2pdu2)   (∂/∂v: d2pdudv, dndv),
///   ∂s = (I − s sᵀ)∂r/|r|,   ∂t = ∂n × s + n × ∂s,   ∂n = dndu (dndv);
/// then diag = [∂h/∂u ∂h/∂v]·D⁻¹ (chain rule through (u, v) = D⁻¹(a, b), TangentBasis).
inline bool evaluate_chain(const Vec3<double>& first, std::span<const SurfaceVertex> inner, const Vec3<double>& last,
                           std::span<Vec2<double>> h, ChainJacobian* J) {
    const std::size_t n = inner.size();
    if (h.size() != n) throw std::invalid_argument("localsigma::hslt::evaluate_chain: h.size() != inner.size()");
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (J) {
        J->lower.assign(n, Mat2(0.0));
        J->diag.assign(n, Mat2(0.0));
        J->upper.assign(n, Mat2(0.0));
    }
    std::vector<std::optional<TangentBasis>> basis(J ? n : 0);
    for (std::size_t i = 0; J && i < n; ++i) basis[i] = tangent_basis(inner[i]);

    bool all_ok = true;
    for (std::size_t i = 0; i < n; ++i) {
        const SurfaceVertex& x = inner[i];
        const Vec3<double>& prev = i == 0 ? first : inner[i - 1].p;
        const Vec3<double>& next = i + 1 == n ? last : inner[i + 1].p;
        h[i] = Vec2<double>(nan);
        const auto terms = detail::vertex_terms(prev, x, next);
        if (!terms) {
            all_ok = false;
            continue;
        }
        h[i] = terms->h;
        if (!J) continue;
        if (!basis[i] || (i > 0 && !basis[i - 1]) || (i + 1 < n && !basis[i + 1])) {
            all_ok = false;
            continue;
        }
        const Frame<double>& F = terms->F;
        const Vec3<double>&wi = terms->wi, &wo = terms->wo, &H = terms->H;
        const double li = terms->li, lo = terms->lo, eta = terms->eta;
        const Vec2<double>& hi = terms->h;
        // Neighbours: only the directions move.
        if (i > 0) J->lower[i] = detail::neighbour_block(*terms, true, basis[i - 1]->ea, basis[i - 1]->eb);
        if (i + 1 < n) J->upper[i] = detail::neighbour_block(*terms, false, basis[i + 1]->ea, basis[i + 1]->eb);
        // The vertex itself, in (u, v): directions and frame move.
        const Vec3<double> r = detail::frame_s_unnormalised(x);
        const double rho = std::sqrt(dot(r, r));
        const double ndpdu = dot(x.n, x.dpdu);
        auto frame_s_variation = [&](const Vec3<double>& d2p, const Vec3<double>& dndx) {
            const Vec3<double> dr = d2p - dndx * ndpdu - x.n * (dot(dndx, x.dpdu) + dot(x.n, d2p));
            return (dr - F.s * dot(F.s, dr)) * (1.0 / rho);
        };
        auto self_variation = [&](const Vec3<double>& dp, const Vec3<double>& d2p, const Vec3<double>& dndx) {
            const Vec3<double> dH =
                -(detail::direction_variation(wi, li, dp) + detail::direction_variation(wo, lo, dp) * eta);
            const Vec3<double> ds = frame_s_variation(d2p, dndx);
            const Vec3<double> dt = cross(dndx, F.s) + cross(x.n, ds);
            return detail::slope_variation(H, F, hi, dH, ds, dt, dndx);
        };
        const Mat2 d_uv(self_variation(x.dpdu, x.d2pdu2, x.dndu), self_variation(x.dpdv, x.d2pdudv, x.dndv));
        J->diag[i] = d_uv * basis[i]->uv_from_ab;
    }
    return all_ok;
}

/// Block LU factorisation (Thomas algorithm on 2×2 blocks, no pivoting between blocks) of a
/// ChainJacobian: J = L·U with L unit block-lower-bidiagonal (multipliers M_i = lower_i·P_{i−1}⁻¹)
/// and U block-upper-bidiagonal (pivots P_0 = diag_0, P_i = diag_i − M_i·upper_{i−1}; upper_i
/// above). det J = Π det P_i (Golub & Van Loan, "Matrix Computations", 4th ed., §4.5.1; used
/// for the manifold walk by Jakob & Marschner 2012, §4–5).
class BlockTridiagonalLU {
public:
    /// false if a pivot block is singular or not finite (the chain is at a singular configuration).
    /// A pivot counts as singular when |det P| ≤ ε·‖P‖²_F (ε = machine epsilon: condition number
    /// beyond ~10¹⁶). Throws std::invalid_argument if lower/diag/upper differ in length.
    bool factor(const ChainJacobian& J) {
        const std::size_t n = J.size();
        if (J.lower.size() != n || J.upper.size() != n)
            throw std::invalid_argument("localsigma::hslt::BlockTridiagonalLU: lower/diag/upper lengths differ");
        pivot_inv_.assign(n, Mat2(0.0));
        mult_.assign(n, Mat2(0.0));
        upper_.assign(J.upper.begin(), J.upper.end());
        log_abs_det_ = 0;
        ok_ = true;
        Mat2 P(0.0);
        for (std::size_t i = 0; i < n; ++i) {
            if (i == 0) {
                P = J.diag[0];
            } else {
                mult_[i] = J.lower[i] * pivot_inv_[i - 1];
                P = J.diag[i] - mult_[i] * J.upper[i - 1];
            }
            const double det = P[0][0] * P[1][1] - P[1][0] * P[0][1];
            const double norm2 = P[0][0] * P[0][0] + P[0][1] * P[0][1] + P[1][0] * P[1][0] + P[1][1] * P[1][1];
            if (!std::isfinite(det) || !std::isfinite(norm2)) {
                ok_ = false;
                log_abs_det_ = std::numeric_limits<double>::quiet_NaN();
                return false;
            }
            if (!(std::abs(det) > std::numeric_limits<double>::epsilon() * norm2)) {
                ok_ = false;
                log_abs_det_ = -std::numeric_limits<double>::infinity();
                return false;
            }
            pivot_inv_[i] = Mat2(P[1][1] / det, -P[0][1] / det, -P[1][0] / det, P[0][0] / det);
            log_abs_det_ += std::log(std::abs(det));
        }
        return true;
    }

    /// Number of blocks of the factored matrix.
    std::size_t size() const { return pivot_inv_.size(); }
    /// Whether the last factor() succeeded.
    bool ok() const { return ok_; }

    /// Solves J·x = rhs (rhs and x of length n; may alias, i.e. be the same span). After a failed
    /// (or no) factor() x is filled with NaN. Throws std::invalid_argument on a length mismatch.
    void solve(std::span<const Vec2<double>> rhs, std::span<Vec2<double>> x) const {
        const std::size_t n = size();
        if (rhs.size() != n || x.size() != n)
            throw std::invalid_argument("localsigma::hslt::BlockTridiagonalLU::solve: length mismatch");
        if (!ok_) {
            std::fill(x.begin(), x.end(), Vec2<double>(std::numeric_limits<double>::quiet_NaN()));
            return;
        }
        // Forward: L y = rhs (y stored in x; each y_i reads rhs_i before x_i is written).
        for (std::size_t i = 0; i < n; ++i) {
            const Vec2<double> r = rhs[i];
            x[i] = i == 0 ? r : r - mult_[i] * x[i - 1];
        }
        // Backward: U x = y.
        for (std::size_t k = n; k-- > 0;) {
            const Vec2<double> y = k + 1 < n ? x[k] - upper_[k] * x[k + 1] : x[k];
            x[k] = pivot_inv_[k] * y;
        }
    }

    /// ln|det J| (sum over the pivot blocks). −inf after a factor() that found a singular
    /// pivot, NaN after one that found a non-finite pivot; 0 for n = 0.
    double log_abs_det() const { return log_abs_det_; }

    /// Block row r of J⁻¹: out[j] = [J⁻¹]_{r,j} (2×2), j = 0 … n−1 (solves with Jᵀ). After a
    /// failed factor() out is filled with NaN. Throws std::invalid_argument if r ≥ n or
    /// out.size() != n.
    void inverse_row(std::size_t r, std::span<Mat2> out) const {
        const std::size_t n = size();
        if (r >= n || out.size() != n)
            throw std::invalid_argument("localsigma::hslt::BlockTridiagonalLU::inverse_row: bad row or length");
        if (!ok_) {
            std::fill(out.begin(), out.end(), Mat2(std::numeric_limits<double>::quiet_NaN()));
            return;
        }
        // Jᵀ Z = E_r (E_r: identity in block r). Jᵀ = Uᵀ Lᵀ. Then [J⁻¹]_{r,j} = Z_jᵀ.
        // Uᵀ W = E_r: W_i = P_i⁻ᵀ (E_i − upper_{i−1}ᵀ W_{i−1}); W_i = 0 for i < r.
        for (std::size_t i = 0; i < r; ++i) out[i] = Mat2(0.0);
        for (std::size_t i = r; i < n; ++i) {
            const Mat2 rhs = i == r ? Mat2(1.0) : -(glm::transpose(upper_[i - 1]) * out[i - 1]);
            out[i] = glm::transpose(pivot_inv_[i]) * rhs;
        }
        // Lᵀ Z = W: Z_{n−1} = W_{n−1}, Z_i = W_i − M_{i+1}ᵀ Z_{i+1}.
        for (std::size_t k = n - 1; k-- > 0;) out[k] = out[k] - glm::transpose(mult_[k + 1]) * out[k + 1];
        for (std::size_t j = 0; j < n; ++j) out[j] = glm::transpose(out[j]);
    }

private:
    std::vector<Mat2> pivot_inv_, mult_, upper_;
    double log_abs_det_ = std::numeric_limits<double>::quiet_NaN();
    bool ok_ = false;
};

namespace detail {

/// Singular value decomposition of a 2×2 map M = U Σ Vᵀ: returns the right singular vectors
/// v1, v2 (columns of V, orthonormal) and λ1 ≥ λ2 ≥ 0. V diagonalises MᵀM = [[p, q], [q, r]]:
/// the angle θ = ½·atan2(2q, p − r) (the 2×2 symmetric Schur decomposition, Golub & Van Loan,
/// "Matrix Computations", 4th ed., §8.5); λ_k = |M v_k|.
struct Svd2 {
    Vec2<double> v1{1.0, 0.0}, v2{0.0, 1.0};
    double l1 = 0, l2 = 0;
};
inline Svd2 svd2(const Mat2& M) {
    const double p = M[0][0] * M[0][0] + M[0][1] * M[0][1];
    const double r = M[1][0] * M[1][0] + M[1][1] * M[1][1];
    const double q = M[0][0] * M[1][0] + M[0][1] * M[1][1];
    const double theta = 0.5 * std::atan2(2.0 * q, p - r);
    Svd2 s;
    s.v1 = Vec2<double>(std::cos(theta), std::sin(theta));
    s.v2 = Vec2<double>(-s.v1.y, s.v1.x);
    const Vec2<double> m1 = M * s.v1, m2 = M * s.v2;
    s.l1 = std::sqrt(m1.x * m1.x + m1.y * m1.y);
    s.l2 = std::sqrt(m2.x * m2.x + m2.y * m2.y);
    if (s.l2 > s.l1) {
        std::swap(s.l1, s.l2);
        std::swap(s.v1, s.v2);
    }
    return s;
}

/// One vertex's 2×2 budgeted step from its share w of the footprint and its cap (budget_steps).
inline Step2 budget_step2(double w, double cap, const Mat2& M, double footprint_px) {
    if (!std::isfinite(M[0][0] + M[0][1] + M[1][0] + M[1][1])) return Step2::isotropic(cap);
    const Svd2 d = svd2(M);
    const double inf = std::numeric_limits<double>::infinity();
    // Pixels per unit slope along V e_k is λ_k, so the budget w·footprint allows a slope step of
    // w·footprint/λ_k along that axis (∞ for λ_k = 0: the cap applies).
    const double s1 = budgeted_step(w, d.l1 > 0 ? footprint_px / d.l1 : inf, cap);
    const double s2 = budgeted_step(w, d.l2 > 0 ? footprint_px / d.l2 : inf, cap);
    // L = V·diag(s1, s2); Step2 is [[a, b], [c, d]] by rows.
    return Step2{d.v1.x * s1, d.v2.x * s2, d.v1.y * s1, d.v2.y * s2};
}

}  // namespace detail

/// Image-space budget (HSLT authors' code, as described in docs/hslt.md): vertex j has step
/// cap steps[j].s = √(2/π)·σ_j (step_from_sigma) and a 2×2 map film[j] = ∂u/∂h_j (pixels per unit
/// slope). The footprint (pixels) is split over the non-specular vertices with weights
/// w_j = σ_j/Σσ_k; with film[j] = U Σ Vᵀ (SVD, singular values λ₁ ≥ λ₂), the step along the
/// h-space axis V e_k is min(w_j·footprint/λ_k, s_j); the result is
/// out[j] = Step2 with L = V·diag(σ_{j,1}, σ_{j,2}). Specular (s = 0) → zero step; λ_k = 0 → the
/// cap s_j. Shares its weighting with split_budget (the scalar version), `split` included
/// (BudgetSplit::per_class: the glossy vertices share among themselves, a diffuse one takes it all).
/// Vertices that take no share of the footprint (non-finite or negative σ, or Σσ_k = 0), a
/// non-finite film[j] and a NaN or infinite footprint get the isotropic cap s_j·I; a negative
/// footprint counts as 0 (zero step for every vertex that takes a share). Throws
/// std::invalid_argument unless steps, film and out have the same length.
inline void budget_steps(std::span<const VertexStep> steps, std::span<const Mat2> film, double footprint_px,
                         std::span<Step2> out, BudgetSplit split = BudgetSplit::chain) {
    if (film.size() != steps.size() || out.size() != steps.size())
        throw std::invalid_argument("localsigma::hslt::budget_steps: steps, film and out lengths differ");
    const double total = detail::budget_total(steps, split);
    for (std::size_t j = 0; j < steps.size(); ++j)
        out[j] = detail::budget_step2(detail::budget_weight(steps[j], total, split), steps[j].s, film[j], footprint_px);
}

/// Vertex j's step of the image-space budget (budget_steps) when its own VertexStep is `own`
/// instead of steps[j], the other vertices unchanged: the share w = own.σ/(Σσ_k − σ_j + own.σ)
/// (the sums over the vertices that share, as in budget_steps) and the cap own.s. own = steps[j]
/// gives budget_steps' out[j]. A step whose σ is drawn per vertex — a component of the lobe view
/// (sigma/lobes.hpp) — takes its share against the other vertices' σ, so that each vertex's
/// density depends on its own draw only. Throws std::out_of_range unless j < steps.size().
inline Step2 budget_step(std::span<const VertexStep> steps, std::size_t j, const VertexStep& own, const Mat2& film,
                         double footprint_px, BudgetSplit split = BudgetSplit::chain) {
    if (j >= steps.size()) throw std::out_of_range("localsigma::hslt::budget_step: vertex index out of range");
    const auto counted = [&](const VertexStep& v) {
        return detail::takes_budget_share(v) && (split == BudgetSplit::chain || v.kind == VertexClass::glossy) ? v.sigma
                                                                                                               : 0.0;
    };
    const double total = detail::budget_total(steps, split) - counted(steps[j]) + counted(own);
    return detail::budget_step2(detail::budget_weight(own, total, split), own.s, film, footprint_px);
}

/// The lobe rule's step of one vertex (docs/hslt.md §8): Δh ~ N(0, Σ), drawn as L·g with
/// g ~ N(0, I₂), where Σ is the lobe's covariance in the walk's slope coordinates ((σ²/2)·I for a
/// σ alone; sigma/covariance.hpp for the 2×2 one). L = V·diag(s₁, s₂) over an orthonormal basis
/// V = (e₁, e₂), each axis capped so that this vertex alone moves the image by at most the whole
/// footprint along it: s_k = min(√(e_kᵀΣe_k), footprint_px/|film·e_k|, s_max). V is the
/// eigenbasis of Σ, or for an isotropic Σ the right singular vectors of film (so that the cap is
/// budget_steps' with the whole footprint for every vertex: the footprint caps, it is not
/// shared). A Σ with a non-finite entry or a non-positive variance gives s_max on that axis; a
/// non-finite film or footprint leaves √(e_kᵀΣe_k) and s_max; a negative footprint counts as 0.
inline Step2 lobe_rule_step(const Mat2& cov, const Mat2& film, double footprint_px, double s_max) {
    const double a = cov[0][0], c = cov[1][1], b = 0.5 * (cov[0][1] + cov[1][0]);
    const bool film_ok = std::isfinite(film[0][0] + film[0][1] + film[1][0] + film[1][1]) && !std::isnan(footprint_px);
    Vec2<double> e1(1.0, 0.0), e2(0.0, 1.0);
    if (b == 0 && a == c) {
        if (film_ok) {
            const detail::Svd2 d = detail::svd2(film);
            e1 = d.v1;
            e2 = d.v2;
        }
    } else if (std::isfinite(a + b + c)) {
        const localsigma::detail::SymmetricEigen2 eig = localsigma::detail::symmetric_eigen2(cov);
        e1 = eig.e1;
        e2 = eig.e2;
    }
    const double fp = std::max(footprint_px, 0.0);
    const auto axis = [&](const Vec2<double>& e) {
        const Vec2<double> ce = cov * e;
        const double v = e.x * ce.x + e.y * ce.y;
        double s = std::isfinite(v) && v > 0 ? std::sqrt(v) : s_max;
        if (s > s_max) s = s_max;
        if (film_ok) {
            const Vec2<double> m = film * e;
            const double px = std::sqrt(m.x * m.x + m.y * m.y);  // pixels per unit slope along e
            if (px > 0 && s * px > fp) s = fp / px;
        }
        return s;
    };
    const double s1 = axis(e1), s2 = axis(e2);
    // L = V·diag(s1, s2); Step2 is [[a, b], [c, d]] by rows.
    return Step2{e1.x * s1, e2.x * s2, e1.y * s1, e2.y * s2};
}

/// The curvature rule's proposal of one vertex (docs/hslt.md §3): Δh ~ N(μ, C).
struct CurvatureStep {
    Step2 L;                 ///< C = L·Lᵀ
    Vec2<double> mean{0.0};  ///< μ
};

/// The Gaussian of the lobe's second-order expansion with the image footprint as a prior, as
/// Hessian-Hamiltonian MC builds its proposal from the Hessian of ln f (Li, Lehtinen,
/// Ramamoorthi, Jakob, Durand 2015): ln f(h + Δ) ≈ ln f + gᵀΔ − ½ΔᵀP_lobeΔ, and the footprint
/// contributes the precision P_film = filmᵀfilm/footprint_px² (a Gaussian on the vertex's image
/// motion of one footprint's width). With P = P_lobe⁺ + P_film (P_lobe⁺: the lobe's precision
/// with its negative eigenvalues set to 0: no precision where the lobe is not concave),
/// C = P⁻¹ and μ = C·g, the Newton step towards the lobe's peak under that prior. In P's
/// eigenbasis (λ_k, e_k): c_k = min(1/λ_k, s_max²) (λ_k ≤ 0 or not finite: s_max²), μ's component
/// e_kᵀg/λ_k clamped to ±s_max (0 where λ_k ≤ 0), L = V·diag(√c_k). A non-finite film or footprint
/// counts as no prior; a non-finite precision or gradient as a flat lobe (P_lobe = 0, g = 0).
inline CurvatureStep curvature_step(const Mat2& precision, const Vec2<double>& gradient, const Mat2& film,
                                    double footprint_px, double s_max) {
    Mat2 P(0.0);
    // the lobe's part, its negative eigenvalues dropped
    const bool lobe_ok = std::isfinite(precision[0][0] + precision[0][1] + precision[1][0] + precision[1][1]) &&
                         std::isfinite(gradient.x + gradient.y);
    if (lobe_ok) {
        const localsigma::detail::SymmetricEigen2 eig = localsigma::detail::symmetric_eigen2(precision);
        const Vec2<double> e1 = eig.e1, e2 = eig.e2;
        const double l1 = std::max(0.0, eig.l1), l2 = std::max(0.0, eig.l2);
        P[0][0] = l1 * e1.x * e1.x + l2 * e2.x * e2.x;
        P[1][1] = l1 * e1.y * e1.y + l2 * e2.y * e2.y;
        P[0][1] = P[1][0] = l1 * e1.x * e1.y + l2 * e2.x * e2.y;
    }
    if (std::isfinite(film[0][0] + film[0][1] + film[1][0] + film[1][1]) && footprint_px > 0 &&
        std::isfinite(footprint_px)) {
        // filmᵀfilm: column-major, (filmᵀfilm)_ab = (film·e_a)·(film·e_b)
        const Vec2<double> c0 = film[0], c1 = film[1];
        const double w = 1 / (footprint_px * footprint_px);
        P[0][0] += w * (c0.x * c0.x + c0.y * c0.y);
        P[1][1] += w * (c1.x * c1.x + c1.y * c1.y);
        const double off = w * (c0.x * c1.x + c0.y * c1.y);
        P[0][1] += off;
        P[1][0] += off;
    }
    const Vec2<double> g = lobe_ok ? gradient : Vec2<double>(0.0);
    const localsigma::detail::SymmetricEigen2 eig = localsigma::detail::symmetric_eigen2(P);
    CurvatureStep r;
    double sk[2];
    const Vec2<double> e[2] = {eig.e1, eig.e2};
    for (int k = 0; k < 2; ++k) {
        const double lambda = k == 0 ? eig.l1 : eig.l2;
        const bool ok = lambda > 0 && std::isfinite(lambda);
        sk[k] = ok ? std::min(1 / std::sqrt(lambda), s_max) : s_max;
        const double m = ok ? std::clamp((e[k].x * g.x + e[k].y * g.y) / lambda, -s_max, s_max) : 0.0;
        r.mean += e[k] * m;
    }
    r.L = Step2{e[0].x * sk[0], e[1].x * sk[1], e[0].y * sk[0], e[1].y * sk[1]};
    return r;
}

/// Break-up weight of an inner vertex, the HSLT authors' rule for where a path is cut into a
/// walked sub-chain and a re-traced lens sub-path (docs/hslt.md §7):
///   p = max(1 − clamp(F, 0, 1), exp(−((t + d)² − t²)/σ²)),
/// t = |h| the vertex's half-vector slope length, σ its roughness (local or global σ; the large
/// effective σ of a diffuse vertex gives p ≈ 1), d = footprint_px·‖film⁻¹‖_F the slope change the
/// image budget allows (film = ∂u/∂h in pixels per unit slope), and F = π·|det film|/image_area
/// the fraction of the image swept by a unit disc of h. A cut is likely where a glossy lobe would
/// barely change over the step (g ≈ 1) or where h hardly moves the image (F ≪ 1). The authors'
/// F carries a resolution-dependent factor (docs/hslt.md §7); here it is the fraction of the image.
/// σ ≤ 0 (specular) leaves 1 − clamp(F, 0, 1); σ = ∞ gives 1; a NaN anywhere, or a non-finite
/// film map, gives 0: no cut at a vertex whose data is unknown.
inline double breakup_weight(double t, double sigma, const Mat2& film, double footprint_px, double image_area) {
    if (std::isnan(t) || std::isnan(sigma) || std::isnan(footprint_px) || !(image_area > 0) ||
        !std::isfinite(film[0][0] + film[0][1] + film[1][0] + film[1][1]))
        return 0.0;
    const detail::Svd2 sv = detail::svd2(film);
    const double area = std::numbers::pi * sv.l1 * sv.l2 / image_area;
    const double open = 1 - std::clamp(area, 0.0, 1.0);
    if (!(sigma > 0)) return open;
    if (std::isinf(sigma)) return 1.0;
    // ‖film⁻¹‖_F = √(1/λ₁² + 1/λ₂²); a singular film map allows an unbounded slope change (g = 0)
    const double d = sv.l2 > 0 ? std::max(footprint_px, 0.0) * std::sqrt(1 / (sv.l1 * sv.l1) + 1 / (sv.l2 * sv.l2))
                               : std::numeric_limits<double>::infinity();
    const double ta = std::abs(t);
    const double g = std::isfinite(d) ? std::exp(-((ta + d) * (ta + d) - ta * ta) / (sigma * sigma)) : 0.0;
    return std::max(open, g);
}

/// The break-up pmf from the weights p_0 … p_{n−1} of the inner vertices (breakup_weight):
/// out[j] = (1 − w)·p_j/S for a cut at vertex j and out[n] = w for the whole path walked, with
/// S = Σp_j and w = Σ(1 − p_j)·p_j/S, the weight-averaged chance that a chosen vertex is a poor
/// cut (the HSLT authors' quantity; their code renormalises it to w(S + w)/(S + S·w + w²), here
/// it is the probability itself). S = 0 gives the whole path with probability 1. Weights are
/// clamped to [0, 1] (a NaN counts as 0). out has n + 1 entries summing to 1; throws
/// std::invalid_argument otherwise.
inline void breakup_pmf(std::span<const double> p, std::span<double> out) {
    if (out.size() != p.size() + 1)
        throw std::invalid_argument("localsigma::hslt::breakup_pmf: out must have one entry more than p");
    const auto w = [&](std::size_t j) { return std::isnan(p[j]) ? 0.0 : std::clamp(p[j], 0.0, 1.0); };
    double S = 0, poor = 0;
    for (std::size_t j = 0; j < p.size(); ++j) {
        S += w(j);
        poor += (1 - w(j)) * w(j);
    }
    const std::size_t n = p.size();
    if (!(S > 0)) {
        for (std::size_t j = 0; j < n; ++j) out[j] = 0;
        out[n] = 1;
        return;
    }
    const double whole = poor / S;
    for (std::size_t j = 0; j < n; ++j) out[j] = (1 - whole) * w(j) / S;
    out[n] = whole;
}

}  // namespace localsigma::hslt

#endif  // LOCALSIGMA_CXX20

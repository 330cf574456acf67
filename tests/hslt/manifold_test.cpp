// HSLT manifold machinery: half-vector constraints of a chain, their analytic block-tridiagonal
// Jacobian, the block LU (solve, determinant, inverse rows), the 2×2 image-space budget, and a
// Newton walk on the constraint manifold built from these pieces.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include <glm/matrix.hpp>
#include <localsigma/hslt.hpp>

using namespace localsigma;
using namespace localsigma::hslt;

namespace {

using V3 = Vec3<double>;
using V2 = Vec2<double>;

// ---------------------------------------------------------------------------------------------
// Analytic test surfaces, parametrised here (independently of the library): p, ∂p/∂u, ∂p/∂v, the
// unit normal n (times a sign chosen by the chain) and its derivatives, ∂²p/∂u², ∂²p/∂u∂v.
// ---------------------------------------------------------------------------------------------
struct Surface {
    virtual ~Surface() = default;
    virtual SurfaceVertex at(V2 uv, double sign, VertexType type) const = 0;
    virtual V2 random_uv(std::mt19937_64& rng) const = 0;
};

struct Sphere final : Surface {  // (θ, φ): p = c + R(sinθ cosφ, sinθ sinφ, cosθ)
    V3 c;
    double R;
    Sphere(V3 c_, double R_) : c(c_), R(R_) {}
    SurfaceVertex at(V2 uv, double sign, VertexType type) const override {
        const double st = std::sin(uv.x), ct = std::cos(uv.x), sp = std::sin(uv.y), cp = std::cos(uv.y);
        SurfaceVertex x;
        const V3 e(st * cp, st * sp, ct);
        x.p = c + e * R;
        x.dpdu = V3(ct * cp, ct * sp, -st) * R;
        x.dpdv = V3(-st * sp, st * cp, 0.0) * R;
        x.n = e * sign;
        x.dndu = x.dpdu * (sign / R);
        x.dndv = x.dpdv * (sign / R);
        x.d2pdu2 = -e * R;
        x.d2pdudv = V3(-ct * sp, ct * cp, 0.0) * R;
        x.type = type;
        return x;
    }
    V2 random_uv(std::mt19937_64& rng) const override {
        std::uniform_real_distribution<double> u(0.3, 2.8), v(0, 2 * std::numbers::pi);
        return {u(rng), v(rng)};
    }
};

struct Plane final : Surface {  // p = o + u e1 + v e2 (e1, e2 not orthonormal)
    V3 o, e1, e2;
    Plane(V3 o_, V3 e1_, V3 e2_) : o(o_), e1(e1_), e2(e2_) {}
    SurfaceVertex at(V2 uv, double sign, VertexType type) const override {
        SurfaceVertex x;
        x.p = o + e1 * uv.x + e2 * uv.y;
        x.dpdu = e1;
        x.dpdv = e2;
        x.n = normalize(cross(e1, e2)) * sign;
        x.type = type;
        return x;
    }
    V2 random_uv(std::mt19937_64& rng) const override {
        std::uniform_real_distribution<double> u(-1, 1);
        return {u(rng), u(rng)};
    }
};

struct Cylinder final : Surface {  // p = c + (R cos u, R sin u, v)
    V3 c;
    double R;
    Cylinder(V3 c_, double R_) : c(c_), R(R_) {}
    SurfaceVertex at(V2 uv, double sign, VertexType type) const override {
        const double cu = std::cos(uv.x), su = std::sin(uv.x);
        SurfaceVertex x;
        x.p = c + V3(R * cu, R * su, uv.y);
        x.dpdu = V3(-R * su, R * cu, 0.0);
        x.dpdv = V3(0.0, 0.0, 1.0);
        x.n = V3(cu, su, 0.0) * sign;
        x.dndu = V3(-su, cu, 0.0) * sign;
        x.dndv = V3(0.0);
        x.d2pdu2 = V3(-R * cu, -R * su, 0.0);
        x.d2pdudv = V3(0.0);
        x.type = type;
        return x;
    }
    V2 random_uv(std::mt19937_64& rng) const override {
        std::uniform_real_distribution<double> u(0, 2 * std::numbers::pi), v(-1, 1);
        return {u(rng), v(rng)};
    }
};

// The plane z = 0 with a shading normal that differs from the geometric one:
// n = normalize(m), m = (β sin(ku), β cos(kv), 1); ∂n = (I − n nᵀ)∂m/|m|.
struct BumpyPlane final : Surface {
    double beta = 0.3, k = 2.0;
    SurfaceVertex at(V2 uv, double sign, VertexType type) const override {
        SurfaceVertex x;
        x.p = V3(uv.x, uv.y, 0.0);
        x.dpdu = V3(1, 0, 0);
        x.dpdv = V3(0, 1, 0);
        const V3 m(beta * std::sin(k * uv.x), beta * std::cos(k * uv.y), 1.0);
        const double lm = std::sqrt(dot(m, m));
        const V3 n = m * (1.0 / lm);
        auto dnorm = [&](const V3& dm) { return (dm - n * dot(n, dm)) * (1.0 / lm); };
        x.n = n * sign;
        x.dndu = dnorm(V3(beta * k * std::cos(k * uv.x), 0, 0)) * sign;
        x.dndv = dnorm(V3(0, -beta * k * std::sin(k * uv.y), 0)) * sign;
        x.type = type;
        return x;
    }
    V2 random_uv(std::mt19937_64& rng) const override {
        std::uniform_real_distribution<double> u(-1, 1);
        return {u(rng), u(rng)};
    }
};

V3 random_point(std::mt19937_64& rng, double r) {
    std::uniform_real_distribution<double> u(-r, r);
    return {u(rng), u(rng), u(rng)};
}

std::unique_ptr<Surface> random_surface(std::mt19937_64& rng, int kind) {
    std::uniform_real_distribution<double> u(0.5, 1.5);
    switch (kind % 4) {
        case 0:
            return std::make_unique<Sphere>(random_point(rng, 2.0), u(rng));
        case 1:
            return std::make_unique<Plane>(random_point(rng, 2.0), random_point(rng, 1.0), random_point(rng, 1.0));
        case 2:
            return std::make_unique<Cylinder>(random_point(rng, 2.0), u(rng));
        default:
            return std::make_unique<BumpyPlane>();
    }
}

// Deliberately independent oracle for h: the tangent frame by the test's own Gram–Schmidt and
// the library's single-vertex half_vector_slope (half_vector_space.hpp, tested on its own).
std::optional<V2> oracle_h(const V3& prev, const SurfaceVertex& x, const V3& next) {
    const V3 s = normalize(x.dpdu - x.n * dot(x.n, x.dpdu));
    const V3 t = cross(x.n, s);
    auto local = [&](const V3& w) { return V3(dot(w, s), dot(w, t), dot(w, x.n)); };
    return half_vector_slope(local(normalize(prev - x.p)), local(normalize(next - x.p)), x.type);
}

struct Chain {
    V3 first, last;
    std::vector<std::unique_ptr<Surface>> surf;
    std::vector<V2> uv;
    std::vector<double> sign;
    std::vector<VertexType> type;

    std::vector<SurfaceVertex> vertices() const {
        std::vector<SurfaceVertex> v;
        for (std::size_t i = 0; i < surf.size(); ++i) v.push_back(surf[i]->at(uv[i], sign[i], type[i]));
        return v;
    }
    std::vector<V2> oracle(const std::vector<SurfaceVertex>& v) const {
        std::vector<V2> h;
        for (std::size_t i = 0; i < v.size(); ++i) {
            const V3 prev = i == 0 ? first : v[i - 1].p, next = i + 1 == v.size() ? last : v[i + 1].p;
            h.push_back(oracle_h(prev, v[i], next).value_or(V2(NAN)));
        }
        return h;
    }
};

const VertexType kChainTypes[] = {VertexType::reflect(), VertexType::refract(1.5), VertexType::refract(1.0 / 1.5)};

// A random chain of n inner vertices, each on its own random surface, with well-conditioned
// geometry (neighbours ≥ 0.3 apart, |H·n| ≥ 0.2|H|, the shading frame not edge-on to dpdv), so
// that finite differences are accurate. n is flipped to the side of the previous vertex.
Chain random_chain(std::mt19937_64& rng, std::size_t n) {
    for (;;) {
        Chain c;
        c.first = random_point(rng, 3.0);
        c.last = random_point(rng, 3.0);
        std::uniform_int_distribution<int> kind(0, 3), ty(0, 2);
        for (std::size_t i = 0; i < n; ++i) {
            c.surf.push_back(random_surface(rng, kind(rng)));
            c.uv.push_back(c.surf.back()->random_uv(rng));
            c.type.push_back(kChainTypes[ty(rng)]);
            c.sign.push_back(1.0);
        }
        bool good = true;
        for (std::size_t i = 0; i < n && good; ++i) {
            SurfaceVertex x = c.surf[i]->at(c.uv[i], 1.0, c.type[i]);
            const V3 prev = i == 0 ? c.first : c.surf[i - 1]->at(c.uv[i - 1], 1.0, c.type[i - 1]).p;
            if (dot(prev - x.p, x.n) < 0) c.sign[i] = -1.0;
        }
        const auto v = c.vertices();
        for (std::size_t i = 0; i < n && good; ++i) {
            const V3 prev = i == 0 ? c.first : v[i - 1].p, next = i + 1 == n ? c.last : v[i + 1].p;
            const double li = length(prev - v[i].p), lo = length(next - v[i].p);
            if (li < 0.3 || lo < 0.3) good = false;
            const V3 H = (prev - v[i].p) / li + (next - v[i].p) / lo * v[i].type.effective_eta();
            if (std::abs(dot(H, v[i].n)) < 0.2 * length(H)) good = false;
            const V3 s = normalize(v[i].dpdu - v[i].n * dot(v[i].n, v[i].dpdu));
            const V3 t = cross(v[i].n, s);
            if (std::abs(dot(t, v[i].dpdv)) < 0.2 * length(v[i].dpdv)) good = false;  // D well conditioned
        }
        if (good) return c;
    }
}

/// random_chain with its vertices, h and the Jacobian of h; evaluate_chain must succeed on it.
struct EvaluatedChain {
    Chain c;
    std::vector<SurfaceVertex> v;
    std::vector<V2> h;
    ChainJacobian J;
};
EvaluatedChain evaluated_random_chain(std::mt19937_64& rng, std::size_t n) {
    EvaluatedChain e{random_chain(rng, n), {}, std::vector<V2>(n), {}};
    e.v = e.c.vertices();
    REQUIRE(evaluate_chain(e.c.first, e.v, e.c.last, e.h, &e.J));
    return e;
}

// ---------------------------------------------------------------------------------------------
// Dense linear algebra written here, deliberately independent of the block LU under test:
// Gaussian elimination with partial pivoting (solve, determinant, inverse).
// ---------------------------------------------------------------------------------------------
using Dense = std::vector<std::vector<double>>;

Dense assemble(const ChainJacobian& J) {
    const std::size_t n = J.size();
    Dense A(2 * n, std::vector<double>(2 * n, 0.0));
    auto put = [&](std::size_t bi, std::size_t bj, const Mat2& M) {
        for (int r = 0; r < 2; ++r)
            for (int c = 0; c < 2; ++c) A[2 * bi + r][2 * bj + c] = M[c][r];
    };
    for (std::size_t i = 0; i < n; ++i) {
        put(i, i, J.diag[i]);
        if (i > 0) put(i, i - 1, J.lower[i]);
        if (i + 1 < n) put(i, i + 1, J.upper[i]);
    }
    return A;
}

// Solves A X = B (B: m columns) with partial pivoting; returns X and writes ln|det A|.
Dense dense_solve(Dense A, Dense B, double* log_abs_det) {
    const std::size_t N = A.size(), m = B[0].size();
    double ld = 0;
    for (std::size_t k = 0; k < N; ++k) {
        std::size_t piv = k;
        for (std::size_t r = k + 1; r < N; ++r)
            if (std::abs(A[r][k]) > std::abs(A[piv][k])) piv = r;
        std::swap(A[k], A[piv]);
        std::swap(B[k], B[piv]);
        ld += std::log(std::abs(A[k][k]));
        for (std::size_t r = k + 1; r < N; ++r) {
            const double f = A[r][k] / A[k][k];
            for (std::size_t c = k; c < N; ++c) A[r][c] -= f * A[k][c];
            for (std::size_t c = 0; c < m; ++c) B[r][c] -= f * B[k][c];
        }
    }
    for (std::size_t k = N; k-- > 0;) {
        for (std::size_t c = 0; c < m; ++c) {
            double v = B[k][c];
            for (std::size_t j = k + 1; j < N; ++j) v -= A[k][j] * B[j][c];
            B[k][c] = v / A[k][k];
        }
    }
    if (log_abs_det) *log_abs_det = ld;
    return B;
}

ChainJacobian random_blocks(std::mt19937_64& rng, std::size_t n) {
    std::normal_distribution<double> g(0, 1);
    auto rnd = [&] { return Mat2(g(rng), g(rng), g(rng), g(rng)); };
    ChainJacobian J;
    J.lower.assign(n, Mat2(0.0));
    J.upper.assign(n, Mat2(0.0));
    for (std::size_t i = 0; i < n; ++i) {
        J.diag.push_back(rnd() + Mat2(2.0));
        if (i > 0) J.lower[i] = rnd();
        if (i + 1 < n) J.upper[i] = rnd();
    }
    return J;
}

}  // namespace

TEST_CASE("evaluate_chain: h equals half_vector_slope in the local frame", "[hslt][manifold]") {
    std::mt19937_64 rng(12);
    for (std::size_t n = 1; n <= 6; ++n) {
        for (int rep = 0; rep < 40; ++rep) {
            const auto [c, v, h, J] = evaluated_random_chain(rng, n);
            const auto ref = c.oracle(v);  // independent oracle (see oracle_h)
            REQUIRE(J.size() == n);
            std::vector<V2> h_noj(n);
            REQUIRE(evaluate_chain(c.first, v, c.last, h_noj, nullptr));
            for (std::size_t i = 0; i < n; ++i) {
                const double tol = 1e-12 * (1 + length(Vec3<double>(ref[i], 0)));
                CHECK(std::abs(h[i].x - ref[i].x) <= tol);
                CHECK(std::abs(h[i].y - ref[i].y) <= tol);
                CHECK(h_noj[i] == h[i]);
                const V3 prev = i == 0 ? c.first : v[i - 1].p, next = i + 1 == n ? c.last : v[i + 1].p;
                const auto hv = vertex_half_vector(prev, v[i], next);
                REQUIRE(hv);
                CHECK(std::abs(hv->x - ref[i].x) <= tol);
                CHECK(std::abs(hv->y - ref[i].y) <= tol);
                const Frame<double> F = tangent_frame(v[i]);
                CHECK(std::abs(dot(F.s, F.n)) < 1e-12);  // orthonormal, right-handed, s along dpdu
                CHECK(std::abs(dot(cross(F.s, F.t), F.n) - 1) < 1e-12);
                CHECK(std::abs(dot(F.t, v[i].dpdu)) < 1e-12 * length(v[i].dpdu));
                CHECK(dot(F.s, v[i].dpdu) > 0);
                // tangent_basis: e_a, e_b lie on the surface (span of dpdu, dpdv) and project onto
                // s, t as the identity (property check, independent of how D⁻¹ is computed).
                const auto B = tangent_basis(v[i]);
                REQUIRE(B);
                const V3 ng = cross(v[i].dpdu, v[i].dpdv);
                const double se = 1e-12 * (1 + length(B->ea) + length(B->eb));
                CHECK(std::abs(dot(B->ea, ng)) <= se * length(ng));
                CHECK(std::abs(dot(B->eb, ng)) <= se * length(ng));
                CHECK(std::abs(dot(F.s, B->ea) - 1) <= se);
                CHECK(std::abs(dot(F.t, B->ea)) <= se);
                CHECK(std::abs(dot(F.s, B->eb)) <= se);
                CHECK(std::abs(dot(F.t, B->eb) - 1) <= se);
            }
            CHECK(J.lower[0] == Mat2(0.0));
            CHECK(J.upper[n - 1] == Mat2(0.0));
        }
    }
}

TEST_CASE("evaluate_chain: analytic Jacobian equals central differences through (u, v)", "[hslt][manifold]") {
    // Deliberately independent oracle: vertex j is moved on its surface by (u, v) = uv_j + D_j⁻¹(a, b)
    // (D_j built here from the test's own frame), p, n and their derivatives are re-evaluated
    // from the surface's closed form, and h is recomputed by oracle_h; central differences with
    // step 1e-5 have truncation error ~1e-10 and rounding error ~1e-11 on these chains (the
    // largest relative difference seen is 6e-9; the tolerance is 1e-7).
    std::mt19937_64 rng(34);
    const double eps = 1e-5;
    double worst = 0;
    for (std::size_t n = 1; n <= 6; ++n) {
        for (int rep = 0; rep < 40; ++rep) {
            auto [c, v, h, J] = evaluated_random_chain(rng, n);
            for (std::size_t j = 0; j < n; ++j) {
                const V3 s = normalize(v[j].dpdu - v[j].n * dot(v[j].n, v[j].dpdu));
                const V3 t = cross(v[j].n, s);
                const double D00 = dot(s, v[j].dpdu), D01 = dot(s, v[j].dpdv), D10 = dot(t, v[j].dpdu),
                             D11 = dot(t, v[j].dpdv);
                const double det = D00 * D11 - D01 * D10;
                const V2 uv0 = c.uv[j];
                for (int ax = 0; ax < 2; ++ax) {
                    const V2 ab = ax == 0 ? V2(1, 0) : V2(0, 1);
                    const V2 duv((D11 * ab.x - D01 * ab.y) / det, (-D10 * ab.x + D00 * ab.y) / det);
                    c.uv[j] = uv0 + duv * eps;
                    const auto hp = c.oracle(c.vertices());
                    c.uv[j] = uv0 - duv * eps;
                    const auto hm = c.oracle(c.vertices());
                    c.uv[j] = uv0;
                    for (std::size_t i = 0; i < n; ++i) {
                        const V2 fd = (hp[i] - hm[i]) / (2 * eps);
                        V2 an(0.0);
                        if (i == j) an = J.diag[i][ax];
                        if (i + 1 == j) an = J.upper[i][ax];
                        if (j + 1 == i) an = J.lower[i][ax];
                        const double err = std::max(std::abs(an.x - fd.x), std::abs(an.y - fd.y)) /
                                           (1 + std::max(std::abs(fd.x), std::abs(fd.y)));
                        worst = std::max(worst, err);
                        CHECK(err < 1e-7);
                    }
                }
            }
        }
    }
    INFO("worst relative error " << worst);
    CHECK(worst < 1e-7);
}

TEST_CASE("evaluate_chain and vertex_half_vector: undefined configurations", "[hslt][manifold]") {
    const Sphere sph(V3(0), 1.0);
    const SurfaceVertex x = sph.at(V2(1.0, 0.5), 1.0, VertexType::reflect());
    const V3 prev = x.p + x.n * 2.0 + x.dpdu * 0.3, next = x.p + x.n * 1.5 - x.dpdv;
    REQUIRE(vertex_half_vector(prev, x, next));
    CHECK_FALSE(vertex_half_vector(x.p, x, next));  // neighbour on the vertex
    SurfaceVertex bad = x;
    bad.n = x.n * 2.0;  // not unit
    CHECK_FALSE(vertex_half_vector(prev, bad, next));
    bad = x;
    bad.dpdu = x.n;  // frame undefined
    CHECK_FALSE(vertex_half_vector(prev, bad, next));
    CHECK(std::abs(dot(tangent_frame(bad).s, bad.n)) < 1e-12);  // the documented fallback frame
    SurfaceVertex zero_n = x;
    zero_n.n = V3(0.0);
    CHECK(tangent_frame(zero_n).n == V3(0, 0, 1));
    zero_n.n = V3(NAN, 0, 1);
    CHECK(tangent_frame(zero_n).s == V3(1, 0, 0));
    zero_n.n = x.n * 3.0;  // not unit: the frame of normalize(n), orthonormal
    const Frame<double> Fz = tangent_frame(zero_n);
    CHECK(std::abs(dot(Fz.n, Fz.n) - 1) < 1e-12);
    CHECK(std::abs(dot(Fz.s, Fz.n)) < 1e-12);
    CHECK_FALSE(vertex_half_vector(prev, zero_n, next));
    bad = x;
    bad.p.x = NAN;
    CHECK_FALSE(vertex_half_vector(prev, bad, next));
    // H·n = 0: reflection with i and o mirror images about the tangent plane.
    const V3 in = x.dpdu * 0.5 + x.n * 0.5;
    CHECK_FALSE(vertex_half_vector(x.p + in, x, x.p + x.dpdu * 0.5 - x.n * 0.5));

    bad = x;
    bad.dpdu = x.n;
    bad.p = x.p + x.n * 1.2 + x.dpdv * 0.4;
    std::vector<SurfaceVertex> chain = {x, bad};
    std::vector<V2> h(2);
    ChainJacobian J;
    CHECK_FALSE(evaluate_chain(prev, chain, next, h, &J));
    CHECK(std::isfinite(h[0].x));
    CHECK(std::isnan(h[1].x));
    std::vector<V2> h1(1);
    CHECK_THROWS_AS(evaluate_chain(prev, chain, next, h1, &J), std::invalid_argument);
    // No inner vertex: trivially true, empty Jacobian.
    CHECK(evaluate_chain(prev, std::span<const SurfaceVertex>(), next, std::span<V2>(), &J));
    CHECK(J.size() == 0);
    // With a Jacobian, a vertex whose D is singular (dpdv ∥ dpdu) is undefined.
    SurfaceVertex flat = x;
    flat.dpdv = flat.dpdu;
    std::vector<SurfaceVertex> one = {flat};
    std::vector<V2> hh(1);
    CHECK(evaluate_chain(prev, one, next, hh, nullptr));
    CHECK_FALSE(evaluate_chain(prev, one, next, hh, &J));
    CHECK_FALSE(tangent_basis(flat));
}

TEST_CASE("BlockTridiagonalLU: solve, log|det| and inverse rows against dense elimination", "[hslt][manifold]") {
    // Deliberately independent oracle: the assembled 2n×2n matrix, Gaussian elimination with
    // partial pivoting written in this file (dense_solve).
    std::mt19937_64 rng(56);
    std::normal_distribution<double> g(0, 1);
    for (std::size_t n = 1; n <= 8; ++n) {
        for (int rep = 0; rep < 30; ++rep) {
            ChainJacobian J;
            if (rep % 2 == 0) {
                J = random_blocks(rng, n);
            } else if (n <= 6) {  // the Jacobian of a random chain
                J = evaluated_random_chain(rng, n).J;
            } else {
                continue;
            }
            BlockTridiagonalLU lu;
            REQUIRE(lu.factor(J));
            const Dense A = assemble(J);
            const std::size_t N = 2 * n;
            Dense B(N, std::vector<double>(N + 1, 0.0));  // columns: identity, then a random rhs
            std::vector<V2> rhs(n);
            for (std::size_t k = 0; k < N; ++k) B[k][k] = 1.0;
            for (std::size_t i = 0; i < n; ++i) {
                rhs[i] = V2(g(rng), g(rng));
                B[2 * i][N] = rhs[i].x;
                B[2 * i + 1][N] = rhs[i].y;
            }
            double ld = 0;
            const Dense X = dense_solve(A, B, &ld);
            double scale = 0;  // ‖A⁻¹‖_max, for relative tolerances
            for (std::size_t r = 0; r < N; ++r)
                for (std::size_t k = 0; k < N; ++k) scale = std::max(scale, std::abs(X[r][k]));
            double xscale = 0;
            for (std::size_t r = 0; r < N; ++r) xscale = std::max(xscale, std::abs(X[r][N]));

            std::vector<V2> x(n);
            lu.solve(rhs, x);
            for (std::size_t i = 0; i < n; ++i) {
                CHECK(std::abs(x[i].x - X[2 * i][N]) <= 1e-9 * xscale);
                CHECK(std::abs(x[i].y - X[2 * i + 1][N]) <= 1e-9 * xscale);
            }
            std::vector<V2> alias = rhs;  // in place
            lu.solve(alias, alias);
            for (std::size_t i = 0; i < n; ++i) CHECK(alias[i] == x[i]);

            CHECK(std::abs(lu.log_abs_det() - ld) <= 1e-9 * (1 + std::abs(ld)));

            std::vector<Mat2> row(n);
            for (std::size_t r = 0; r < n; ++r) {
                lu.inverse_row(r, row);
                for (std::size_t j = 0; j < n; ++j)
                    for (int a = 0; a < 2; ++a)
                        for (int b = 0; b < 2; ++b)
                            CHECK(std::abs(row[j][b][a] - X[2 * r + a][2 * j + b]) <= 1e-9 * scale);
            }
        }
    }
}

TEST_CASE("BlockTridiagonalLU: singular and non-finite pivots, bad sizes", "[hslt][manifold]") {
    std::mt19937_64 rng(78);
    ChainJacobian J = random_blocks(rng, 3);
    BlockTridiagonalLU lu;
    std::vector<V2> x(3), rhs(3, V2(1.0));
    std::vector<Mat2> row(3);
    CHECK_THROWS_AS(lu.solve(rhs, x), std::invalid_argument);  // never factored: size() is 0
    J.diag[0] = Mat2(1.0, 2.0, 2.0, 4.0);                      // singular first pivot
    CHECK_FALSE(lu.factor(J));
    CHECK(lu.log_abs_det() == -std::numeric_limits<double>::infinity());
    lu.solve(rhs, x);
    CHECK(std::isnan(x[2].y));
    lu.inverse_row(1, row);
    CHECK(std::isnan(row[0][0][0]));
    J.diag[0] = Mat2(NAN);
    CHECK_FALSE(lu.factor(J));
    CHECK(std::isnan(lu.log_abs_det()));
    J = random_blocks(rng, 3);
    REQUIRE(lu.factor(J));
    std::vector<V2> short_x(2);
    CHECK_THROWS_AS(lu.solve(rhs, short_x), std::invalid_argument);
    CHECK_THROWS_AS(lu.inverse_row(3, row), std::invalid_argument);
    J.upper.pop_back();
    CHECK_THROWS_AS(lu.factor(J), std::invalid_argument);
    ChainJacobian empty;
    REQUIRE(lu.factor(empty));
    CHECK(lu.log_abs_det() == 0.0);
}

TEST_CASE("budget_steps: film displacement within the share, caps, specular, split_budget", "[hslt][manifold]") {
    // Deliberately independent oracle: the film displacement of each step axis, film·L·e_k,
    // measured directly from the returned L (no SVD in the check), against w_j·footprint with
    // w_j = σ_j/Σσ computed here; and the scalar split_budget for isotropic maps.
    std::mt19937_64 rng(90);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    int active_caps = 0, free_axes = 0;
    for (int rep = 0; rep < 500; ++rep) {
        const std::size_t n = 1 + rep % 5;
        std::vector<VertexStep> steps;
        std::vector<Mat2> film;
        for (std::size_t j = 0; j < n; ++j) {
            const double r = u(rng);
            steps.push_back(step_from_sigma(r < 0.15 ? 0.0 : std::exp(-4 + 4 * u(rng))));
            const double scale = std::exp(6 * u(rng) - 1);
            film.push_back(Mat2(g(rng), g(rng), g(rng), g(rng)) * scale);
        }
        if (rep % 7 == 0) film[0] = Mat2(g(rng), 0.0, 2 * g(rng), 0.0);  // rank one: λ₂ = 0
        const double footprint = 10 * u(rng) + 0.5;
        std::vector<Step2> out(n);
        budget_steps(steps, film, footprint, out);
        double total = 0;
        for (const auto& s : steps)
            if (s.kind != VertexClass::specular) total += s.sigma;
        for (std::size_t j = 0; j < n; ++j) {
            const Step2& L = out[j];
            if (steps[j].kind == VertexClass::specular) {
                CHECK((L.a == 0 && L.b == 0 && L.c == 0 && L.d == 0));
                continue;
            }
            const double share = steps[j].sigma / total * footprint;
            const V2 col[2] = {V2(L.a, L.c), V2(L.b, L.d)};
            CHECK(std::abs(dot(Vec3<double>(col[0], 0), Vec3<double>(col[1], 0))) <=
                  1e-12 * (length(Vec3<double>(col[0], 0)) * length(Vec3<double>(col[1], 0)) + 1e-300));
            for (int k = 0; k < 2; ++k) {
                const double step = length(Vec3<double>(col[k], 0));
                CHECK(step <= steps[j].s * (1 + 1e-12));  // cap honoured
                const V2 df = film[j] * col[k];
                const double disp = std::sqrt(df.x * df.x + df.y * df.y);
                CHECK(disp <= share * (1 + 1e-9));
                if (step < steps[j].s * (1 - 1e-12)) {  // cap not active: the full share is used
                    ++free_axes;
                    CHECK(disp == Approx(share).epsilon(1e-9));
                } else {
                    ++active_caps;
                }
            }
        }
        // Isotropic maps (λ·rotation): L·Lᵀ = δ²I with δ = split_budget's step for footprint/λ.
        std::vector<Mat2> iso(n);
        std::vector<double> fp(n), ref(n);
        for (std::size_t j = 0; j < n; ++j) {
            const double lam = std::exp(4 * u(rng) - 1), th = 6 * u(rng);
            iso[j] = Mat2(std::cos(th), std::sin(th), -std::sin(th), std::cos(th)) * lam;
            fp[j] = footprint / lam;
        }
        budget_steps(steps, iso, footprint, out);
        split_budget(steps, fp, ref);
        for (std::size_t j = 0; j < n; ++j) {
            const Step2& L = out[j];
            const double d2 = ref[j] * ref[j];
            CHECK(std::abs(L.a * L.a + L.b * L.b - d2) <= 1e-12 * (d2 + 1e-300));
            CHECK(std::abs(L.c * L.c + L.d * L.d - d2) <= 1e-12 * (d2 + 1e-300));
            CHECK(std::abs(L.a * L.c + L.b * L.d) <= 1e-12 * (d2 + 1e-300));
        }
    }
    CHECK(active_caps > 50);  // both regimes were exercised
    CHECK(free_axes > 50);

    // Edge cases: a zero map → the cap on both axes; NaN σ → no share, the cap; NaN map → cap.
    std::vector<VertexStep> steps = {step_from_sigma(0.2), step_from_sigma(NAN), step_from_sigma(0.05)};
    std::vector<Mat2> film = {Mat2(0.0), Mat2(100.0), Mat2(NAN)};
    std::vector<Step2> out(3);
    budget_steps(steps, film, 5.0, out);
    CHECK(std::abs(out[0].det()) == Approx(steps[0].s * steps[0].s).epsilon(1e-12));
    CHECK(out[1].a == steps[1].s);
    CHECK(out[1].d == steps[1].s);
    CHECK(out[2].a == steps[2].s);
    std::vector<double> fp = {0.1, 0.1, 0.1}, sb(3);
    split_budget(steps, fp, sb);
    CHECK(sb[1] == steps[1].s);  // NaN σ: its own step, not NaN
    CHECK(sb[0] == Approx(0.1 * 0.2 / 0.25).epsilon(1e-12));
    // Negative σ (diffuse by step_from_sigma) takes no share and does not enter Σσ.
    const std::vector<VertexStep> neg = {step_from_sigma(0.2), step_from_sigma(-1.0)};
    std::vector<double> fp2 = {0.1, 0.1}, sb2(2);
    split_budget(neg, fp2, sb2);
    CHECK(sb2[0] == Approx(0.1).epsilon(1e-12));  // w = 1: the whole footprint
    CHECK(sb2[1] == neg[1].s);
    // NaN footprint: the caps; negative footprint: zero steps for the vertices with a share.
    const std::vector<Mat2> unit = {Mat2(1.0), Mat2(1.0)};
    std::vector<Step2> o2(2);
    budget_steps(neg, unit, NAN, o2);
    CHECK((o2[0].a == neg[0].s && o2[0].d == neg[0].s && o2[1].a == neg[1].s));
    budget_steps(neg, unit, -3.0, o2);
    CHECK((o2[0].a == 0 && o2[0].b == 0 && o2[0].c == 0 && o2[0].d == 0));
    CHECK(o2[1].a == neg[1].s);
    std::vector<Step2> short_out(2);
    CHECK_THROWS_AS(budget_steps(steps, film, 5.0, short_out), std::invalid_argument);
}

TEST_CASE("budget_step: one vertex with its own sigma against the others' in closed form", "[hslt][manifold]") {
    // Diagonal film maps diag(λ₁, λ₂): the step of vertex j with σ′ (cap √(2/π)·σ′) along axis k
    // is min(σ′/(σ′ + Σ_{i≠j} σ_i)·F/λ_k, √(2/π)·σ′), written out here; per_class: the sum over
    // the glossy vertices only, a diffuse vertex the whole footprint. own = steps[j] reproduces
    // budget_steps.
    const double c = std::sqrt(2 / std::numbers::pi), F = 4.0;
    std::vector<VertexStep> steps = {step_from_sigma(0.05), step_from_sigma(0.3), step_from_sigma(1000)};
    steps[2].kind = VertexClass::diffuse;
    const Mat2 film0(200.0, 0.0, 0.0, 20.0);  // λ = 200 along e_x, 20 along e_y (column-major)
    for (const double s_own : {0.02, 0.05, 0.3, 1.0}) {
        const Step2 L = budget_step(steps, 0, step_from_sigma(s_own), film0, F);
        const double w = s_own / (s_own + 0.3 + 1000);
        CHECK(std::abs(L.a) == Approx(std::min(w * F / 200, c * s_own)).epsilon(1e-12));
        CHECK(std::abs(L.d) == Approx(std::min(w * F / 20, c * s_own)).epsilon(1e-12));
        CHECK(L.b == 0);
        CHECK(L.c == 0);
        const Step2 P = budget_step(steps, 0, step_from_sigma(s_own), film0, F, BudgetSplit::per_class);
        const double wp = s_own / (s_own + 0.3);
        CHECK(std::abs(P.a) == Approx(std::min(wp * F / 200, c * s_own)).epsilon(1e-12));
        CHECK(std::abs(P.d) == Approx(std::min(wp * F / 20, c * s_own)).epsilon(1e-12));
    }
    // a diffuse vertex under per_class takes the whole footprint whatever the others' σ
    VertexStep d = step_from_sigma(1000);
    d.kind = VertexClass::diffuse;
    const Step2 D = budget_step(steps, 2, d, Mat2(100.0), F, BudgetSplit::per_class);
    CHECK(std::abs(D.a) == Approx(std::min(F / 100, d.s)).epsilon(1e-12));
    // own = steps[j]: budget_steps' step, for every vertex and both splits
    const std::vector<Mat2> film = {film0, Mat2(3.0, 1.0, -2.0, 7.0), Mat2(50.0)};
    for (const auto split : {BudgetSplit::chain, BudgetSplit::per_class}) {
        std::vector<Step2> out(3);
        budget_steps(steps, film, F, out, split);
        for (std::size_t j = 0; j < 3; ++j) {
            const Step2 L = budget_step(steps, j, steps[j], film[j], F, split);
            CHECK(L.a == Approx(out[j].a).epsilon(1e-14));
            CHECK(L.b == Approx(out[j].b).epsilon(1e-14));
            CHECK(L.c == Approx(out[j].c).epsilon(1e-14));
            CHECK(L.d == Approx(out[j].d).epsilon(1e-14));
        }
    }
    CHECK_THROWS_AS(budget_step(steps, 3, steps[0], film0, F), std::out_of_range);
}

namespace {

// max over the entries of J⁻¹ (from the block LU's inverse rows): large near a singular chain.
double inverse_max(const ChainJacobian& J) {
    BlockTridiagonalLU lu;
    if (!lu.factor(J)) return std::numeric_limits<double>::infinity();
    double m = 0;
    std::vector<Mat2> r(J.size());
    for (std::size_t j = 0; j < J.size(); ++j) {
        lu.inverse_row(j, r);
        for (const Mat2& b : r)
            for (int c = 0; c < 2; ++c)
                for (int k = 0; k < 2; ++k) m = std::max(m, std::abs(b[c][k]));
    }
    return m;
}

// The Newton walk of the smoke tests below (test code, not library code): J·Δ = h_target − h,
// (u, v) += D⁻¹Δ per vertex, the step halved (up to 10 times) until the max-norm error drops.
struct Walk {
    bool ok = false;
    int iterations = 0;
    double error = 0;
    std::vector<double> history;  ///< error after each iteration
};

Walk newton_walk(Chain& c, const std::vector<V2>& target, int max_iterations = 30, double tol = 1e-12) {
    const std::size_t n = c.surf.size();
    auto error_of = [&](const std::vector<V2>& hh) {
        double e = 0;
        for (std::size_t i = 0; i < n; ++i)
            e = std::max({e, std::abs(hh[i].x - target[i].x), std::abs(hh[i].y - target[i].y)});
        return e;
    };
    Walk w;
    auto v = c.vertices();
    std::vector<V2> h(n);
    ChainJacobian J;
    BlockTridiagonalLU lu;
    if (!evaluate_chain(c.first, v, c.last, h, &J)) return w;
    w.error = error_of(h);
    for (; w.iterations < max_iterations && w.error > tol; ++w.iterations) {
        if (!lu.factor(J)) return w;
        std::vector<V2> delta(n), res(n);
        for (std::size_t i = 0; i < n; ++i) res[i] = target[i] - h[i];
        lu.solve(res, delta);
        bool improved = false;
        double tau = 1.0;
        for (int tries = 0; tries < 10 && !improved; ++tries, tau *= 0.5) {
            std::vector<V2> uv = c.uv;
            for (std::size_t i = 0; i < n; ++i) uv[i] += tangent_basis(v[i])->uv_from_ab * (delta[i] * tau);
            std::swap(uv, c.uv);
            auto vt = c.vertices();
            std::vector<V2> ht(n);
            ChainJacobian Jt;
            if (evaluate_chain(c.first, vt, c.last, ht, &Jt) && error_of(ht) < w.error) {
                v = vt;
                h = ht;
                J = Jt;
                w.error = error_of(ht);
                improved = true;
            } else {
                std::swap(uv, c.uv);
            }
        }
        if (!improved) return w;
        w.history.push_back(w.error);
    }
    w.ok = w.error <= tol;
    return w;
}

// Quadratic convergence once close: e_k ≤ C·e_{k−1}² with C = 10⁴ for e_{k−1} < 10⁻⁵ (plus a
// rounding floor of 1e-13). A Jacobian with a relative error ρ converges linearly,
// e_k ≈ ρ·e_{k−1}, and fails this. Returns the number of steps checked.
int check_quadratic(const std::vector<double>& history) {
    int steps = 0;
    for (std::size_t k = 1; k < history.size(); ++k) {
        if (history[k - 1] < 1e-5 && history[k - 1] > 1e-12) {
            ++steps;
            CHECK(history[k] <= 1e4 * history[k - 1] * history[k - 1] + 1e-13);
        }
    }
    return steps;
}

}  // namespace

TEST_CASE("Newton walk on two spheres converges to a perturbed h", "[hslt][manifold]") {
    // A smoke test of the walk the renderer does with this API (the walk itself is not library
    // code): x_0 → sphere A (reflection) → sphere B (refraction into it, or reflection) → x_3,
    // both ends held. The target h is that of the same chain with its vertices moved on the
    // spheres; newton_walk must find that chain. The result is checked with the deliberately
    // independent oracle (oracle_h).
    for (int variant = 0; variant < 4; ++variant) {
        Chain c;
        c.first = V3(-2.0, 0.3, 2.5);
        // Refraction into sphere B: the end point lies inside the glass.
        c.last = variant % 2 ? V3(1.6, 0.1, 0.3) : V3(3.0, -0.4, 2.2);
        c.surf.push_back(std::make_unique<Sphere>(V3(-1.0, 0.0, 0.0), 1.0));
        c.surf.push_back(std::make_unique<Sphere>(V3(1.5, 0.0, 0.2), 0.8));
        c.uv = {V2(0.5, 0.2), V2(0.6, 2.9)};
        c.sign = {1.0, 1.0};
        c.type = {VertexType::reflect(), variant % 2 ? VertexType::refract(1.5) : VertexType::reflect()};
        // A reachable target: h of the chain with both vertices moved on their spheres.
        const double d = variant < 2 ? 0.05 : 0.15;
        const std::vector<V2> uv0 = c.uv;
        c.uv = {uv0[0] + V2(d, -0.5 * d), uv0[1] + V2(-0.7 * d, d)};
        const auto v_target = c.vertices();
        std::vector<V2> target(2);
        REQUIRE(evaluate_chain(c.first, v_target, c.last, target, nullptr));
        c.uv = uv0;
        const Walk w = newton_walk(c, target);
        INFO("variant " << variant << ", iterations " << w.iterations << ", error " << w.error);
        REQUIRE(w.ok);
        CHECK(w.error <= 1e-10);
        CHECK(w.iterations <= 8);  // Newton with an exact Jacobian converges in a handful of steps
        const auto v = c.vertices();
        const auto check = c.oracle(v);
        for (std::size_t i = 0; i < 2; ++i) {
            // The walk found the chain h came from. For the large perturbation the constraint map
            // is not injective on this range (another chain has the same h: the reason a walk
            // must be checked by walking back), so only h is checked there.
            if (variant < 2) CHECK(length(v[i].p - v_target[i].p) <= 1e-8);
            CHECK(std::abs(check[i].x - target[i].x) <= 1e-10);
            CHECK(std::abs(check[i].y - target[i].y) <= 1e-10);
        }
        CHECK(check_quadratic(w.history) >= 1);
    }
}

TEST_CASE("Newton walk on random chains with shading normals", "[hslt][manifold]") {
    // The same walk on random chains of 1–5 vertices (spheres, planes, cylinders, the bumpy
    // plane whose shading normal is not the geometric one; reflection and refraction) away from
    // folds (max|J⁻¹| ≤ 20): the target is h at a nearby chain (every (u, v) moved by up to 0.02),
    // the walk must land on that chain (positions to 1e-8) with h to 1e-10 by the independent
    // oracle, converging quadratically.
    std::mt19937_64 rng(314);
    std::uniform_real_distribution<double> u(-0.02, 0.02);
    int quadratic_steps = 0, walks = 0;
    for (std::size_t n = 1; n <= 5; ++n) {
        for (int rep = 0; rep < 10; ++rep) {
            EvaluatedChain e = evaluated_random_chain(rng, n);
            if (inverse_max(e.J) > 20) continue;  // near a fold: another chain may be closer
            Chain& c = e.c;
            ++walks;
            const std::vector<V2> uv0 = c.uv;
            for (auto& x : c.uv) x += V2(u(rng), u(rng));
            const auto v_target = c.vertices();
            std::vector<V2> target(n);
            REQUIRE(evaluate_chain(c.first, v_target, c.last, target, nullptr));
            c.uv = uv0;
            const Walk w = newton_walk(c, target);
            INFO("n " << n << ", rep " << rep << ", iterations " << w.iterations << ", error " << w.error);
            REQUIRE(w.ok);
            CHECK(w.iterations <= 8);
            const auto v = c.vertices();
            const auto check = c.oracle(v);
            for (std::size_t i = 0; i < n; ++i) {
                CHECK(length(v[i].p - v_target[i].p) <= 1e-8);
                CHECK(std::abs(check[i].x - target[i].x) <= 1e-10);
                CHECK(std::abs(check[i].y - target[i].y) <= 1e-10);
            }
            quadratic_steps += check_quadratic(w.history);
        }
    }
    CHECK(walks >= 35);
    CHECK(quadratic_steps >= 20);
}

TEST_CASE("neighbour_jacobian and inverse_row carry a held end's motion through the chain", "[hslt][manifold]") {
    // ∂h/∂x_end from neighbour_jacobian against central differences of oracle_h (moving x_0 or
    // x_{n+1} along random directions); and the transfer ∂x_j/∂x_{n+1} = −[J⁻¹]_{j,n−1}·∂h_n/∂x_{n+1}
    // against a deliberately independent oracle: move x_{n+1} by ±ε·e, walk the chain back to
    // the original h with newton_walk, and difference the walked vertices' (a, b) coordinates.
    std::mt19937_64 rng(2718);
    std::normal_distribution<double> g(0, 1);
    const double eps = 1e-5;
    int transfers = 0;
    for (std::size_t n = 1; n <= 4; ++n) {
        for (int rep = 0; rep < 10; ++rep) {
            auto [c, v, h0, J] = evaluated_random_chain(rng, n);
            const V3 ea(g(rng), g(rng), g(rng)), eb(g(rng), g(rng), g(rng));
            // ∂h_1/∂x_0 and ∂h_n/∂x_{n+1}.
            const V3 next0 = n == 1 ? c.last : v[1].p, prevn = n == 1 ? c.first : v[n - 2].p;
            const auto dfirst = neighbour_jacobian(c.first, v[0], next0, Neighbour::previous, ea, eb);
            const auto dlast = neighbour_jacobian(prevn, v[n - 1], c.last, Neighbour::next, ea, eb);
            REQUIRE(dfirst);
            REQUIRE(dlast);
            for (int ax = 0; ax < 2; ++ax) {
                const V3 e = ax == 0 ? ea : eb;
                const V2 fd_first =
                    (*oracle_h(c.first + e * eps, v[0], next0) - *oracle_h(c.first - e * eps, v[0], next0)) / (2 * eps);
                const V2 fd_last =
                    (*oracle_h(prevn, v[n - 1], c.last + e * eps) - *oracle_h(prevn, v[n - 1], c.last - e * eps)) /
                    (2 * eps);
                const V2 an_first = (*dfirst)[ax], an_last = (*dlast)[ax];
                CHECK(length(Vec3<double>(an_first - fd_first, 0)) <= 1e-7 * (1 + length(Vec3<double>(fd_first, 0))));
                CHECK(length(Vec3<double>(an_last - fd_last, 0)) <= 1e-7 * (1 + length(Vec3<double>(fd_last, 0))));
            }
            // Transfer of x_{n+1}'s motion along ea, on chains where it is moderate
            // (max|J⁻¹|·max|∂h/∂x_{n+1}| ≤ 20): where it is large (near-singular chains, H almost
            // tangent), the ε⁴ term of the walked differences is too large for these steps.
            BlockTridiagonalLU lu;
            REQUIRE(lu.factor(J));
            const double inv_max = inverse_max(J);
            const Mat2& dl = *dlast;
            const double dlast_max =
                std::max({std::abs(dl[0][0]), std::abs(dl[0][1]), std::abs(dl[1][0]), std::abs(dl[1][1])});
            if (inv_max * dlast_max > 20) continue;
            ++transfers;
            const V3 last0 = c.last;
            const std::vector<V2> uv0 = c.uv;
            // Central differences at ε and ε/2, Richardson-extrapolated (the ε² term cancels:
            // near-singular chains have large third derivatives).
            std::vector<std::vector<V2>> walked;
            for (double step : {eps, -eps, 0.5 * eps, -0.5 * eps}) {
                c.last = last0 + ea * step;
                c.uv = uv0;
                const Walk w = newton_walk(c, h0, 30, 1e-14);
                REQUIRE(w.error <= 1e-13);
                walked.push_back(c.uv);
            }
            c.last = last0;
            c.uv = uv0;
            std::vector<Mat2> row(n);
            for (std::size_t j = 0; j < n; ++j) {
                const auto B = tangent_basis(v[j]);
                REQUIRE(B);
                const Mat2 D = glm::inverse(B->uv_from_ab);  // (a, b) per (u, v)
                const V2 fd1 = D * ((walked[0][j] - walked[1][j]) / (2 * eps));
                const V2 fd2 = D * ((walked[2][j] - walked[3][j]) / eps);
                const V2 fd = (fd2 * 4.0 - fd1) / 3.0;
                lu.inverse_row(j, row);
                const V2 an = -(row[n - 1] * (*dlast)[0]);
                INFO("n " << n << ", vertex " << j << ": walked " << fd.x << ", " << fd.y << "; analytic " << an.x
                          << ", " << an.y);
                CHECK(length(Vec3<double>(an - fd, 0)) <= 1e-6 * (1 + length(Vec3<double>(an, 0))));
            }
        }
    }
    CHECK(transfers >= 20);
}

TEST_CASE("breakup_weight: the authors' rule in closed form", "[hslt][breakup]") {
    // film = R·diag(a, b): a unit slope change moves the film point by a or b pixels along the
    // principal axes, so d = f·√(1/a² + 1/b²) and a unit disc of h sweeps π·a·b pixels².
    const double a = 40, b = 10, f = 2.56, area = 128.0 * 128.0;
    const double d = f * std::sqrt(1 / (a * a) + 1 / (b * b));
    const double F = std::numbers::pi * a * b / area;  // 0.077
    for (const double angle : {0.0, 0.7, 2.1}) {
        const double c = std::cos(angle), s = std::sin(angle);
        const Mat2 R(c, s, -s, c);
        const Mat2 film = R * Mat2(a, 0, 0, b);
        for (const double t : {0.0, 0.3, 1.2})
            for (const double sigma : {0.02, 0.1, 0.5, 3.0}) {
                const double g = std::exp(-((t + d) * (t + d) - t * t) / (sigma * sigma));
                CHECK(breakup_weight(t, sigma, film, f, area) == Approx(std::max(1 - F, g)).epsilon(1e-12));
                // a film map that sweeps more than the image leaves g alone
                const Mat2 wide = film * 40.0;
                const double dw = d / 40, gw = std::exp(-((t + dw) * (t + dw) - t * t) / (sigma * sigma));
                CHECK(breakup_weight(t, sigma, wide, f, area) == Approx(gw).epsilon(1e-12));
            }
    }
    // a diffuse vertex (σ = 1000) is almost surely a cut; a specular one only where F < 1
    CHECK(breakup_weight(0.5, 1000, Mat2(4000, 0, 0, 4000), 2.56, area) > 0.999);
    CHECK(breakup_weight(0.5, 0, Mat2(a, 0, 0, b), f, area) == Approx(1 - F));
    CHECK(breakup_weight(0.5, std::numeric_limits<double>::infinity(), Mat2(4000, 0, 0, 4000), f, area) == 1.0);
    // a singular film map: an unbounded slope change (g = 0), no swept area (F = 0)
    CHECK(breakup_weight(0.5, 0.1, Mat2(0.0), f, area) == 1.0);
    // unknown data: no cut
    const double nan = std::numeric_limits<double>::quiet_NaN();
    CHECK(breakup_weight(nan, 0.1, Mat2(a, 0, 0, b), f, area) == 0.0);
    CHECK(breakup_weight(0.5, nan, Mat2(a, 0, 0, b), f, area) == 0.0);
    CHECK(breakup_weight(0.5, 0.1, Mat2(nan, 0, 0, b), f, area) == 0.0);
    CHECK(breakup_weight(0.5, 0.1, Mat2(a, 0, 0, b), f, 0.0) == 0.0);
}

TEST_CASE("breakup_pmf: weights to a normalised pmf with the whole-path entry", "[hslt][breakup]") {
    // p = (1, 0.5, 0): S = 1.5, whole = (0·1 + 0.5·0.5 + 1·0)/1.5 = 1/6
    const std::vector<double> p{1.0, 0.5, 0.0};
    std::vector<double> out(4);
    breakup_pmf(p, out);
    CHECK(out[3] == Approx(1.0 / 6));
    CHECK(out[0] == Approx((5.0 / 6) / 1.5));
    CHECK(out[1] == Approx((5.0 / 6) * 0.5 / 1.5));
    CHECK(out[2] == 0.0);
    CHECK(out[0] + out[1] + out[2] + out[3] == Approx(1.0));
    // one vertex of weight g: a cut with probability g, the whole path with 1 − g
    for (const double g : {0.05, 0.5, 0.9}) {
        std::vector<double> one{g}, o2(2);
        breakup_pmf(one, o2);
        CHECK(o2[0] == Approx(g));
        CHECK(o2[1] == Approx(1 - g));
    }
    // no weight anywhere (or NaN, clamped to 0): the whole path; weights above 1 count as 1
    std::vector<double> none{0.0, std::numeric_limits<double>::quiet_NaN()}, o3(3);
    breakup_pmf(none, o3);
    CHECK(o3[2] == 1.0);
    CHECK(o3[0] + o3[1] == 0.0);
    std::vector<double> big{7.0, 1.0}, o4(3);
    breakup_pmf(big, o4);
    CHECK(o4[0] == Approx(0.5));
    CHECK(o4[2] == 0.0);
    std::vector<double> wrong(2);
    CHECK_THROWS_AS(breakup_pmf(p, wrong), std::invalid_argument);
}

TEST_CASE("lobe_rule_step: the lobe's Gaussian where the footprint allows it, capped per axis", "[hslt][manifold]") {
    // Independent oracle: L·Lᵀ against Σ where no cap binds (the covariance of L·g, g ~ N(0, I)),
    // and each column's film displacement |film·L·e_k| against the whole footprint where one does,
    // measured from the returned L; the columns orthogonal.
    std::mt19937_64 rng(91);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    int free_cases = 0, capped_axes = 0;
    for (int rep = 0; rep < 400; ++rep) {
        // Σ = R·diag(v1, v2)·Rᵀ, an isotropic one every fifth draw
        const double th = 6 * u(rng), v1 = std::exp(-8 + 6 * u(rng));
        const double v2 = rep % 5 == 0 ? v1 : std::exp(-8 + 6 * u(rng));
        const double c = std::cos(th), s = std::sin(th);
        const Mat2 cov(c * c * v1 + s * s * v2, c * s * (v1 - v2), c * s * (v1 - v2), s * s * v1 + c * c * v2);
        const Mat2 film = Mat2(g(rng), g(rng), g(rng), g(rng)) * std::exp(8 * u(rng) - 2);
        const double footprint = 10 * u(rng) + 0.5, s_max = 1.7;
        const Step2 L = lobe_rule_step(cov, film, footprint, s_max);
        const V2 col[2] = {V2(L.a, L.c), V2(L.b, L.d)};
        CHECK(std::abs(col[0].x * col[1].x + col[0].y * col[1].y) <=
              1e-12 * (std::hypot(col[0].x, col[0].y) * std::hypot(col[1].x, col[1].y) + 1e-300));
        bool any_cap = false;
        for (int k = 0; k < 2; ++k) {
            const V2 df = film * col[k];
            const double disp = std::hypot(df.x, df.y);
            CHECK(disp <= footprint * (1 + 1e-9));
            CHECK(std::hypot(col[k].x, col[k].y) <= s_max * (1 + 1e-12));
            if (disp >= footprint * (1 - 1e-9)) {
                any_cap = true;
                ++capped_axes;
            }
        }
        if (!any_cap) {
            ++free_cases;
            // L·Lᵀ = Σ
            const double s00 = L.a * L.a + L.b * L.b, s01 = L.a * L.c + L.b * L.d, s11 = L.c * L.c + L.d * L.d;
            const double scale = v1 + v2;
            CHECK(std::abs(s00 - cov[0][0]) <= 1e-12 * scale);
            CHECK(std::abs(s01 - cov[0][1]) <= 1e-12 * scale);
            CHECK(std::abs(s11 - cov[1][1]) <= 1e-12 * scale);
        }
    }
    CHECK(free_cases > 50);
    CHECK(capped_axes > 50);
    // An isotropic Σ takes the film's singular axes: the cap is budget_steps' with the whole
    // footprint (w = 1) and the cap √(v).
    const Mat2 film(3.0, 1.0, -0.5, 0.2);
    const double v = 0.02;
    const Step2 L = lobe_rule_step(Mat2(v, 0.0, 0.0, v), film, 1.0, 1.7);
    std::vector<VertexStep> one = {step_from_sigma(1.0)};
    one[0].s = std::sqrt(v);
    std::vector<Mat2> f1 = {film};
    std::vector<Step2> ref(1);
    budget_steps(one, f1, 1.0, ref);
    CHECK(std::abs(L.det()) == Approx(std::abs(ref[0].det())).epsilon(1e-12));
    CHECK((L.a * L.a + L.b * L.b) == Approx(ref[0].a * ref[0].a + ref[0].b * ref[0].b).epsilon(1e-12));
    // Non-finite input: a NaN Σ gives s_max capped by the footprint; a NaN film leaves √v and s_max.
    const Step2 nan_cov = lobe_rule_step(Mat2(NAN), Mat2(1.0), 0.5, 1.7);
    CHECK(nan_cov.a == Approx(0.5));
    CHECK(nan_cov.d == Approx(0.5));
    const Step2 nan_film = lobe_rule_step(Mat2(4.0, 0.0, 0.0, 4.0), Mat2(NAN), 0.5, 1.7);
    CHECK(std::abs(nan_film.det()) == Approx(1.7 * 1.7));
}

TEST_CASE("curvature_step: the precision-weighted Newton step and its covariance", "[hslt][manifold]") {
    // Independent oracle: P = P_lobe + filmᵀfilm/footprint² and its explicit 2×2 inverse; L·Lᵀ =
    // P⁻¹ and μ = P⁻¹g where no clamp binds.
    std::mt19937_64 rng(92);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    int checked = 0;
    for (int rep = 0; rep < 300; ++rep) {
        const double th = 6 * u(rng), l1 = std::exp(6 * u(rng)), l2 = std::exp(6 * u(rng));
        const double c = std::cos(th), s = std::sin(th);
        const Mat2 P_lobe(c * c * l1 + s * s * l2, c * s * (l1 - l2), c * s * (l1 - l2), s * s * l1 + c * c * l2);
        const Mat2 film = Mat2(g(rng), g(rng), g(rng), g(rng)) * std::exp(4 * u(rng));
        const double footprint = 2 + 3 * u(rng);
        const V2 grad(g(rng), g(rng));
        const CurvatureStep cs = curvature_step(P_lobe, grad, film, footprint, 1.7);
        const Mat2 P = P_lobe + glm::transpose(film) * film * (1 / (footprint * footprint));
        const double det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
        const Mat2 C = Mat2(P[1][1], -P[0][1], -P[1][0], P[0][0]) * (1 / det);
        const V2 mu = C * grad;
        if (std::hypot(mu.x, mu.y) > 1.6 || C[0][0] + C[1][1] > 2.8) continue;  // a clamp would bind
        ++checked;
        const Step2& L = cs.L;
        const double s00 = L.a * L.a + L.b * L.b, s01 = L.a * L.c + L.b * L.d, s11 = L.c * L.c + L.d * L.d;
        const double scale = C[0][0] + C[1][1];
        CHECK(std::abs(s00 - C[0][0]) <= 1e-10 * scale);
        CHECK(std::abs(s01 - C[0][1]) <= 1e-10 * scale);
        CHECK(std::abs(s11 - C[1][1]) <= 1e-10 * scale);
        CHECK(std::abs(cs.mean.x - mu.x) <= 1e-10 * (std::abs(mu.x) + std::abs(mu.y) + 1e-12));
        CHECK(std::abs(cs.mean.y - mu.y) <= 1e-10 * (std::abs(mu.x) + std::abs(mu.y) + 1e-12));
    }
    CHECK(checked > 100);
    // A saddle without a film prior: the negative direction gets s_max and no drift, the other
    // its variance 1/λ and drift g/λ.
    const CurvatureStep sd = curvature_step(Mat2(-1.0, 0.0, 0.0, 4.0), V2(0.3, 0.8), Mat2(0.0), 1.0, 1.7);
    const double sx = std::hypot(sd.L.a, sd.L.c), sy = std::hypot(sd.L.b, sd.L.d);
    CHECK(std::max(sx, sy) == Approx(1.7));
    CHECK(std::min(sx, sy) == Approx(0.5));
    CHECK(sd.mean.x == Approx(0.0).margin(1e-15));
    CHECK(sd.mean.y == Approx(0.2));
    // Non-finite lobe data: a flat lobe, the film prior alone (isotropic film λ·I: variance fp²/λ²).
    const CurvatureStep nf = curvature_step(Mat2(NAN), V2(NAN, 0.0), Mat2(4.0), 2.0, 1.7);
    CHECK(std::abs(nf.L.det()) == Approx(0.25));
    CHECK(nf.mean.x == 0.0);
}

TEST_CASE("log_drift_mixture_density against the mixture written out", "[hslt][proposal]") {
    const V2 to(0.1, -0.2), from(0.05, 0.0), mean(0.02, -0.1);
    const Step2 a = Step2::anisotropic(0.3, 0.05, 0.02), b = Step2::isotropic(0.3);
    const auto gauss = [](const V2& d, const Step2& L) {
        const V2 z = L.solve(d);
        return std::exp(-0.5 * (z.x * z.x + z.y * z.y)) / (2 * std::numbers::pi * std::abs(L.det()));
    };
    for (double eps : {0.0, 0.2, 1.0}) {
        const double ref = std::log((1 - eps) * gauss(to - from - mean, a) + eps * gauss(to - from, b));
        CHECK(log_drift_mixture_density(to, from, mean, a, b, eps) == Approx(ref).epsilon(1e-12));
    }
    CHECK(std::isinf(log_drift_mixture_density(to, from, mean, a, b, NAN)));
    CHECK(log_drift_mixture_density(to, from, V2(0.0), a, b, 0.2) == Approx(log_mixture_density(to, from, a, b, 0.2)));
}

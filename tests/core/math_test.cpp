// Shared numerical maths (core/math.hpp) against closed forms and the standard library:
// erfinv against std::erf; the regularised incomplete gamma against its closed forms at a = 1
// (1 − e^−x) and a = 1/2 (erf √x), P + Q = 1 and the quantile's round trip; the Gauss–Legendre
// rules against exact integrals (an N-point rule integrates every polynomial of degree ≤ 2N − 1
// exactly, and misses x^(2N) by the closed-form error term) and the two-point rule's nodes
// ±1/√3; the Chebyshev sum against T_k(cos θ) = cos kθ, its dual derivative against
// T_k′(cos θ) = k·sin kθ/sin θ; the Chebyshev fit against the series of e^x (modified Bessel
// functions) and its nodes against the zeros of T_N; Roberts' R2 points against the plastic
// number and a closed-form integral.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>

#include <localsigma/core/dual.hpp>
#include <localsigma/core/math.hpp>

using namespace localsigma::detail;

TEST_CASE("erfinv inverts std::erf to near double precision", "[core][math]") {
    for (double y = -0.999; y < 1.0; y += 0.0185) {
        const double x = erfinv(y);
        CHECK(std::erf(x) == Approx(y).epsilon(0).margin(4e-16 * (1 + std::abs(y)) / (1 - std::abs(y))));
    }
    CHECK(erfinv(0.0) == 0.0);
    CHECK(std::isinf(erfinv(1.0)));
    CHECK(erfinv(1.0) > 0);
    CHECK(std::isinf(erfinv(-1.0)));
    CHECK(erfinv(-1.0) < 0);
}

TEST_CASE("Incomplete gamma against its closed forms, P + Q = 1 and the quantile's round trip", "[core][math]") {
    for (double x : {1e-3, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0}) {
        CAPTURE(x);
        CHECK(gamma_p(1.0, x) == Approx(-std::expm1(-x)).epsilon(1e-13));
        CHECK(gamma_q(1.0, x) == Approx(std::exp(-x)).epsilon(1e-13));
        CHECK(gamma_p(0.5, x) == Approx(std::erf(std::sqrt(x))).epsilon(1e-13));
        CHECK(gamma_q(0.5, x) == Approx(std::erfc(std::sqrt(x))).epsilon(1e-12));
        for (double a : {0.3, 2.5, 7.0}) CHECK(gamma_p(a, x) + gamma_q(a, x) == Approx(1.0).epsilon(1e-13));
    }
    for (double a : {0.25, 1.0, 3.5}) {
        for (double xi : {1e-6, 0.01, 0.3, 0.5, 0.9, 0.999}) {
            CAPTURE(a, xi);
            CHECK(gamma_p(a, gamma_p_inv(a, xi)) == Approx(xi).epsilon(1e-10));
        }
    }
}

namespace {

template <std::size_t N>
void check_gauss_legendre() {
    const auto& r = gauss_legendre<N>();
    // ∫_{−1}^{1} x^k dx = 2/(k + 1) for even k, 0 for odd k
    const auto rule = [&](int k) {
        double s = 0;
        for (std::size_t j = 0; j < N; ++j) s += r.w[j] * std::pow(r.x[j], k);
        return s;
    };
    for (int k = 0; k <= int(2 * N - 1); ++k) {
        CAPTURE(N, k);
        const double exact = k % 2 == 0 ? 2.0 / (k + 1) : 0.0;
        CHECK(rule(k) == Approx(exact).epsilon(0).margin(1e-14));
    }
    // x^(2N): the rule's error is 2^(2N+1)(N!)⁴/((2N + 1)((2N)!)²) (A&S 25.4.29 with f^(2N) = (2N)!)
    const int k = int(2 * N);
    const double n = double(N);
    const double error = std::exp((2 * n + 1) * std::log(2.0) + 4 * std::lgamma(n + 1) - std::log(2 * n + 1) -
                                  2 * std::lgamma(2 * n + 1));
    CHECK(2.0 / (k + 1) - rule(k) == Approx(error).epsilon(1e-5));
    for (std::size_t j = 1; j < N; ++j) CHECK(r.x[j] < r.x[j - 1]);  // decreasing, as documented
}

}  // namespace

TEST_CASE("Gauss-Legendre rules are exact to degree 2N - 1 and no further", "[core][math]") {
    check_gauss_legendre<2>();
    check_gauss_legendre<5>();
    check_gauss_legendre<16>();
    const auto& two = gauss_legendre<2>();
    CHECK(two.x[0] == Approx(1 / std::sqrt(3.0)).epsilon(1e-15));
    CHECK(two.x[1] == Approx(-1 / std::sqrt(3.0)).epsilon(1e-15));
}

TEST_CASE("chebyshev_sum against cos(k theta), its derivative through a dual", "[core][math]") {
    const std::array<double, 6> c{0.7, -0.3, 0.25, 0.1, -0.05, 0.02};
    for (double x = -0.95; x < 1.0; x += 0.1) {
        const double th = std::acos(x);
        double f = 0, df = 0;
        for (std::size_t k = 0; k < c.size(); ++k) {
            f += c[k] * std::cos(double(k) * th);
            df += c[k] * double(k) * std::sin(double(k) * th) / std::sin(th);
        }
        CAPTURE(x);
        CHECK(chebyshev_sum(c, x) == Approx(f).epsilon(0).margin(1e-15));
        const auto d = chebyshev_sum(c, localsigma::Dual<double>(x, 1.0));
        CHECK(d.v == Approx(f).epsilon(0).margin(1e-15));
        CHECK(d.d == Approx(df).epsilon(1e-12).margin(1e-13));
    }
}

TEST_CASE("chebyshev_fit: the coefficients of exp are 2 I_j(1), nodes are the zeros of T_N", "[core][math]") {
    // e^x = I_0(1) + 2 Σ_{j≥1} I_j(1) T_j(x) (Abramowitz & Stegun 9.6.34 with t = 1, θ = arccos x); at
    // N = 16 nodes the interpolant's coefficients differ from the series' by the aliased terms,
    // ~2 I_{2N−j}(1) < 1e-30, so they agree to rounding.
    constexpr std::size_t N = 16;
    std::array<double, N> f{};
    for (std::size_t k = 0; k < N; ++k) {
        const double x = chebyshev_node(k, N);
        CHECK(std::abs(std::cos(double(N) * std::acos(x))) < 1e-13);  // a zero of T_N (measured ≤ 1.1e-14)
        f[k] = std::exp(x);
    }
    const std::array<double, N> c = chebyshev_fit(f);
    for (std::size_t j = 0; j < N; ++j) {
        CAPTURE(j);
        const double expected = (j == 0 ? 1.0 : 2.0) * std::cyl_bessel_i(double(j), 1.0);
        CHECK(c[j] == Approx(expected).epsilon(0).margin(2e-15));  // measured ≤ 4.8e-16
    }
    // measured ≤ 1.6e-15 relative
    for (double x = -1.0; x <= 1.0; x += 0.125) CHECK(chebyshev_sum(c, x) == Approx(std::exp(x)).epsilon(8e-15));
}

TEST_CASE("r2_point steps by (1/g, 1/g^2) with g^3 = g + 1 and integrates a smooth function", "[core][math]") {
    double u0, v0, u1, v1;
    r2_point(0, u0, v0);
    r2_point(1, u1, v1);
    CHECK(u0 == 0.5);
    CHECK(v0 == 0.5);
    const double a1 = u1 - u0 + (u1 < u0 ? 1.0 : 0.0), a2 = v1 - v0 + (v1 < v0 ? 1.0 : 0.0);
    const double g = 1 / a1;
    CHECK(g * g * g == Approx(g + 1).epsilon(1e-15));  // the plastic number
    CHECK(a2 == Approx(a1 * a1).epsilon(1e-15));
    // ∫∫ sin(πu)·sin(πv) du dv = 4/π²: a low-discrepancy rule's error falls about like 1/n (a
    // pseudo-random one's like 1/√n, ~5e-3 at n = 4096).
    double s = 0;
    constexpr std::size_t n = 4096;
    for (std::size_t k = 0; k < n; ++k) {
        double u, v;
        r2_point(k, u, v);
        REQUIRE((u >= 0 && u < 1 && v >= 0 && v < 1));
        s += std::sin(std::numbers::pi * u) * std::sin(std::numbers::pi * v);
    }
    CHECK(s / double(n) == Approx(4 / (std::numbers::pi * std::numbers::pi)).epsilon(0).margin(2e-4));
}

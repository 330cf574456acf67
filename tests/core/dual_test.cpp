// Dual numbers (core/dual.hpp): every elementary rule against its closed-form derivative and
// against central differences of the plain double function; second derivatives through nested
// duals against closed forms; chain(); GLM interop; select()/clamp_below().
//
// Tolerances: closed forms are compared at 1e-12 relative (the rules and the closed forms are
// different expressions, each a few ulps off); central differences use the 5-point stencil
// (−f(x+2h) + 8f(x+h) − 8f(x−h) + f(x−2h))/(12h), truncation O(h⁴ f⁽⁵⁾) and rounding
// O(ε f/h), compared at 1e-7 relative with h = 1e-3·max(1, |x|).
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "../support/test_support.hpp"

namespace {

using localsigma::Dual;
using D1 = Dual<double>;
using D2 = Dual<Dual<double>>;
using lstest::rel_diff;

constexpr double kClosedTol = 1e-12;
constexpr double kFdTol = 1e-7;
constexpr double kInvSqrtPi = std::numbers::inv_sqrtpi;

template <class F>
double central_difference(F&& f, double x) {
    const double h = 1e-3 * std::max(1.0, std::abs(x));
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h);
}

/// Seeded nested dual at x: ((x, 1), (1, 0)), so f(x) = ((f, f′), (f′, f″)).
D2 seed2(double x) { return D2(D1(x, 1.0), D1(1.0, 0.0)); }

/// Checks a unary rule f at the points: value, f′ (closed form and central difference, with
/// two different seeds to check linearity in the seed), f″ (nested dual, closed form and
/// central difference of the first-order dual derivative).
template <class F, class DF, class D2F>
void check_unary(const std::string& name, F f, DF df, D2F d2f, const std::vector<double>& points) {
    for (double x : points) {
        INFO(name << " at x = " << x);
        const double fx = f(x);
        // first order, unit seed
        const D1 y = f(D1(x, 1.0));
        CHECK(rel_diff(y.v, fx) <= 1e-15);
        CHECK(rel_diff(y.d, df(x), 1e-300) <= kClosedTol);
        const double fd = central_difference([&](double t) { return f(t); }, x);
        CHECK(rel_diff(y.d, fd, 1e-5 * (1 + std::abs(fx))) <= kFdTol);  // floor: rounding ~ε|f|/h
        // first order, seed 2.5: derivative scales with the seed (chain rule a′·f′(a))
        const D1 y25 = f(D1(x, 2.5));
        CHECK(rel_diff(y25.d, 2.5 * df(x), 1e-300) <= kClosedTol);
        // second order via nested duals
        const D2 z = f(seed2(x));
        CHECK(rel_diff(z.v.v, fx) <= 1e-15);
        CHECK(rel_diff(z.v.d, df(x), 1e-300) <= kClosedTol);
        CHECK(rel_diff(z.d.v, df(x), 1e-300) <= kClosedTol);
        CHECK(rel_diff(z.d.d, d2f(x), 1e-300) <= kClosedTol);
        const double fd2 = central_difference([&](double t) { return f(D1(t, 1.0)).d; }, x);
        CHECK(rel_diff(z.d.d, fd2, 1e-5 * (1 + std::abs(y.d))) <= kFdTol);
    }
}

}  // namespace

TEST_CASE("Dual: elementary unary rules, first and second derivatives", "[dual]") {
    const double pi = std::numbers::pi;

    check_unary(
        "sqrt", [](auto x) { return localsigma::sqrt(x); }, [](double x) { return 0.5 / std::sqrt(x); },
        [](double x) { return -0.25 / (x * std::sqrt(x)); }, {0.3, 1.0, 7.5});
    check_unary(
        "cbrt", [](auto x) { return localsigma::cbrt(x); },
        [](double x) { return 1.0 / (3.0 * std::pow(std::abs(x), 2.0 / 3.0)); },
        [](double x) { return -2.0 / (9.0 * std::pow(std::abs(x), 5.0 / 3.0)) * (x < 0 ? -1.0 : 1.0); },
        {-8.0, 0.2, 3.0});
    check_unary(
        "exp", [](auto x) { return localsigma::exp(x); }, [](double x) { return std::exp(x); },
        [](double x) { return std::exp(x); }, {-2.0, 0.1, 3.0});
    check_unary(
        "expm1", [](auto x) { return localsigma::expm1(x); }, [](double x) { return std::exp(x); },
        [](double x) { return std::exp(x); }, {-1.0, 1e-3, 2.0});
    check_unary(
        "log", [](auto x) { return localsigma::log(x); }, [](double x) { return 1.0 / x; },
        [](double x) { return -1.0 / (x * x); }, {0.2, 1.0, 10.0});
    check_unary(
        "log1p", [](auto x) { return localsigma::log1p(x); }, [](double x) { return 1.0 / (1.0 + x); },
        [](double x) { return -1.0 / ((1.0 + x) * (1.0 + x)); }, {-0.5, 1e-3, 4.0});
    check_unary(
        "sin", [](auto x) { return localsigma::sin(x); }, [](double x) { return std::cos(x); },
        [](double x) { return -std::sin(x); }, {-2.0, 0.3, 1.2});
    check_unary(
        "cos", [](auto x) { return localsigma::cos(x); }, [](double x) { return -std::sin(x); },
        [](double x) { return -std::cos(x); }, {-2.0, 0.3, 1.2});
    check_unary(
        "tan", [](auto x) { return localsigma::tan(x); }, [](double x) { return 1.0 / (std::cos(x) * std::cos(x)); },
        [](double x) { return 2.0 * std::sin(x) / std::pow(std::cos(x), 3); }, {-1.0, 0.4, 1.3});
    check_unary(
        "asin", [](auto x) { return localsigma::asin(x); }, [](double x) { return 1.0 / std::sqrt(1.0 - x * x); },
        [](double x) { return x / std::pow(1.0 - x * x, 1.5); }, {-0.7, 0.1, 0.9});
    check_unary(
        "acos", [](auto x) { return localsigma::acos(x); }, [](double x) { return -1.0 / std::sqrt(1.0 - x * x); },
        [](double x) { return -x / std::pow(1.0 - x * x, 1.5); }, {-0.7, 0.1, 0.9});
    check_unary(
        "atan", [](auto x) { return localsigma::atan(x); }, [](double x) { return 1.0 / (1.0 + x * x); },
        [](double x) { return -2.0 * x / ((1.0 + x * x) * (1.0 + x * x)); }, {-3.0, 0.2, 1.5});
    check_unary(
        "erf", [](auto x) { return localsigma::erf(x); }, [](double x) { return 2.0 * kInvSqrtPi * std::exp(-x * x); },
        [](double x) { return -4.0 * x * kInvSqrtPi * std::exp(-x * x); }, {-1.5, 0.1, 0.8, 2.5});
    check_unary(
        "erfc", [](auto x) { return localsigma::erfc(x); },
        [](double x) { return -2.0 * kInvSqrtPi * std::exp(-x * x); },
        [](double x) { return 4.0 * x * kInvSqrtPi * std::exp(-x * x); }, {-1.5, 0.1, 0.8, 2.5});
    check_unary(
        "abs", [](auto x) { return localsigma::abs(x); }, [](double x) { return x < 0 ? -1.0 : 1.0; },
        [](double) { return 0.0; }, {-2.0, 0.5, 3.0});
    check_unary(
        "fabs", [](auto x) { return localsigma::fabs(x); }, [](double x) { return x < 0 ? -1.0 : 1.0; },
        [](double) { return 0.0; }, {-2.0, 0.5});
    for (double b : {-1.5, 0.5, 1.0, 2.0, 3.2}) {
        check_unary(
            "pow(x, " + std::to_string(b) + ")", [b](auto x) { return localsigma::pow(x, b); },
            [b](double x) { return b * std::pow(x, b - 1); },
            [b](double x) { return b * (b - 1) * std::pow(x, b - 2); }, {0.4, 1.7, 5.0});
    }
    // Composite: (e^{x²})″ = (2 + 4x²)e^{x²}
    check_unary(
        "exp(x^2)", [](auto x) { return localsigma::exp(x * x); }, [](double x) { return 2 * x * std::exp(x * x); },
        [](double x) { return (2 + 4 * x * x) * std::exp(x * x); }, {-0.8, 0.0, 0.6, 1.3});
    // Composite: (sin x / x)″ via the quotient rule, closed form
    check_unary(
        "sin(x)/x", [](auto x) { return localsigma::sin(x) / x; },
        [](double x) { return (x * std::cos(x) - std::sin(x)) / (x * x); },
        [](double x) { return ((2 - x * x) * std::sin(x) - 2 * x * std::cos(x)) / (x * x * x); }, {0.5, 2.0, pi});
}

TEST_CASE("Dual: abs at 0 takes the right derivative (documented convention)", "[dual]") {
    CHECK(localsigma::abs(D1(0.0, 2.0)).d == 2.0);
    CHECK(localsigma::abs(D1(0.0, -3.0)).d == -3.0);
    CHECK(localsigma::abs(D1(-0.0, 1.0)).v == 0.0);
}

TEST_CASE("Dual: pow with a constant exponent at special points (first order)", "[dual]") {
    // negative base, integer exponent: d/dx x³ = 3x² = 12 at −2
    const D1 p = localsigma::pow(D1(-2.0, 1.0), 3.0);
    CHECK(p.v == Approx(-8.0).epsilon(1e-15));
    CHECK(p.d == Approx(12.0).epsilon(1e-14));
    // at 0 with b > 1: value 0, derivative 0 (documented)
    const D1 z = localsigma::pow(D1(0.0, 1.0), 2.5);
    CHECK(z.v == 0.0);
    CHECK(z.d == 0.0);
    // b = 1 is the identity, derivative exactly the seed
    const D1 one = localsigma::pow(D1(0.0, 1.7), 1.0);
    CHECK(one.v == 0.0);
    CHECK(one.d == 1.7);
    // integer exponent passed as int converts to the scalar overload
    const D1 q = localsigma::pow(D1(1.5, 1.0), 2);
    CHECK(q.d == Approx(3.0).epsilon(1e-14));
}

TEST_CASE("nested pow with a constant exponent at a negative or zero base", "[dual]") {
    // d/dx x³ = 3x², d²/dx² x³ = 6x. At x = −1: (−1, 3, 3, −6); at x = 0: (0, 0, 0, 0).
    // dual.hpp's pow(Dual<T>, scalar) computes pow(a.v, T(b)) for T = Dual<double>, i.e. the
    // DUAL-exponent overload exp(b·log a): NaN for a < 0 and 0·(−inf) = NaN at a = 0.
    const D2 m = localsigma::pow(seed2(-1.0), 3.0);
    CHECK(m.v.v == Approx(-1.0));
    CHECK(m.v.d == Approx(3.0));
    CHECK(m.d.v == Approx(3.0));
    CHECK(m.d.d == Approx(-6.0));
    const D2 z = localsigma::pow(seed2(0.0), 3.0);
    CHECK(z.v.v == 0.0);
    CHECK(z.v.d == 0.0);
    CHECK(z.d.v == 0.0);
    CHECK(z.d.d == 0.0);
}

TEST_CASE("Dual: binary rules (*, /, atan2, pow with dual exponent, fmin, fmax)", "[dual]") {
    // Two functions of one parameter t: a(t) = 2 + 0.7t, b(t) = 0.5 − 1.3t, at t = t0, each
    // combination's t-derivative against closed form and central differences of the doubles.
    for (double t0 : {-0.4, 0.0, 0.9}) {
        INFO("t0 = " << t0);
        auto a_of = [](double t) { return 2.0 + 0.7 * t; };
        auto b_of = [](double t) { return 0.5 - 1.3 * t; };
        const double a = a_of(t0), b = b_of(t0), da = 0.7, db = -1.3;
        const D1 A(a, da), B(b, db);

        const D1 prod = A * B;
        CHECK(rel_diff(prod.v, a * b) <= 1e-15);
        CHECK(rel_diff(prod.d, da * b + a * db, 1e-300) <= kClosedTol);
        CHECK(rel_diff(prod.d, central_difference([&](double t) { return a_of(t) * b_of(t); }, t0), 1e-12) <= kFdTol);

        const D1 quot = A / B;
        CHECK(rel_diff(quot.v, a / b) <= 1e-15);
        CHECK(rel_diff(quot.d, (da * b - a * db) / (b * b), 1e-300) <= kClosedTol);
        CHECK(rel_diff(quot.d, central_difference([&](double t) { return a_of(t) / b_of(t); }, t0), 1e-12) <= kFdTol);

        const D1 at2 = localsigma::atan2(B, A);  // atan2(y = b, x = a)
        CHECK(rel_diff(at2.v, std::atan2(b, a)) <= 1e-15);
        CHECK(rel_diff(at2.d, (a * db - b * da) / (a * a + b * b), 1e-300) <= kClosedTol);
        CHECK(rel_diff(at2.d, central_difference([&](double t) { return std::atan2(b_of(t), a_of(t)); }, t0), 1e-12) <=
              kFdTol);

        // pow(a, b) with a dual exponent: a^b (b′ ln a + b a′/a)
        const D1 pw = localsigma::pow(A, B);
        CHECK(rel_diff(pw.v, std::pow(a, b)) <= 1e-14);
        CHECK(rel_diff(pw.d, std::pow(a, b) * (db * std::log(a) + b * da / a), 1e-300) <= kClosedTol);
        CHECK(rel_diff(pw.d, central_difference([&](double t) { return std::pow(a_of(t), b_of(t)); }, t0), 1e-12) <=
              kFdTol);

        // fmin/fmax: the value of std::fmin/fmax and the derivative of the chosen argument
        const D1 mn = localsigma::fmin(A, B), mx = localsigma::fmax(A, B);
        CHECK(mn.v == std::fmin(a, b));
        CHECK(mx.v == std::fmax(a, b));
        CHECK(mn.d == (a < b ? da : db));
        CHECK(mx.d == (a > b ? da : db));
        CHECK(rel_diff(mn.d, central_difference([&](double t) { return std::fmin(a_of(t), b_of(t)); }, t0), 1e-12) <=
              kFdTol);
        CHECK(rel_diff(mx.d, central_difference([&](double t) { return std::fmax(a_of(t), b_of(t)); }, t0), 1e-12) <=
              kFdTol);
    }
    // atan2 in all four quadrants: ∂/∂y = x/(x²+y²), ∂/∂x = −y/(x²+y²)
    const std::vector<std::pair<double, double>> quadrants{{1.0, 2.0}, {1.0, -2.0}, {-1.5, -0.5}, {-0.3, 0.8}};
    for (auto [y, x] : quadrants) {
        const D1 dy = localsigma::atan2(D1(y, 1.0), D1(x, 0.0));
        const D1 dx = localsigma::atan2(D1(y, 0.0), D1(x, 1.0));
        CHECK(dy.v == std::atan2(y, x));
        CHECK(rel_diff(dy.d, x / (x * x + y * y)) <= kClosedTol);
        CHECK(rel_diff(dx.d, -y / (x * x + y * y)) <= kClosedTol);
    }
    // Nested: second derivative of a quotient and of a product of two seeded functions,
    // h(x) = x²/(1 + x), h″ = 2/(1 + x)³
    for (double x : {0.2, 1.5}) {
        const D2 X = seed2(x);
        const D2 h = X * X / (D2(1.0) + X);
        CHECK(rel_diff(h.d.d, 2.0 / std::pow(1 + x, 3)) <= kClosedTol);
        const D2 at = localsigma::atan2(X, D2(2.0));  // ∂²/∂y² atan2(y, 2) = −4y/(4 + y²)²
        CHECK(rel_diff(at.d.d, -4.0 * x / ((4 + x * x) * (4 + x * x))) <= kClosedTol);
        const D2 pw = localsigma::pow(X, X);  // (x^x)″ = x^x((1 + ln x)² + 1/x)
        CHECK(rel_diff(pw.d.d, std::pow(x, x) * ((1 + std::log(x)) * (1 + std::log(x)) + 1 / x)) <= kClosedTol);
    }
}

TEST_CASE("Dual: arithmetic operators and compound assignment", "[dual]") {
    D1 a(3.0, 0.5), b(-2.0, 1.5);
    D1 c = a;
    c += b;
    CHECK((c.v == 1.0 && c.d == 2.0));
    c -= b;
    CHECK((c.v == 3.0 && c.d == 0.5));
    c *= b;  // (ab)′ = a′b + ab′ = −1 + 4.5
    CHECK((c.v == -6.0 && c.d == 3.5));
    c /= b;  // back to a
    CHECK(rel_diff(c.v, 3.0) <= 1e-15);
    CHECK(rel_diff(c.d, 0.5) <= 1e-15);
    const D1 n = -a;
    CHECK((n.v == -3.0 && n.d == -0.5));
    // mixed arithmetic with constants: derivative of a constant is 0
    const D1 k = 2.0 * a + 1.0;
    CHECK((k.v == 7.0 && k.d == 1.0));
    // comparisons look at values only
    CHECK(D1(1.0, 5.0) == D1(1.0, -5.0));
    CHECK(D1(1.0, 5.0) < D1(2.0, -5.0));
    // value-initialisation is zero
    const D1 zero{};
    CHECK((zero.v == 0.0 && zero.d == 0.0));
    const D2 zero2{};
    CHECK((zero2.v.v == 0.0 && zero2.v.d == 0.0 && zero2.d.v == 0.0 && zero2.d.d == 0.0));
    CHECK(localsigma::value_of(D2(D1(4.0, 1.0), D1(2.0, 3.0))) == 4.0);
    CHECK(localsigma::isfinite(D1(1.0, 2.0)));
    CHECK_FALSE(localsigma::isfinite(D1(1.0, INFINITY)));
    CHECK(localsigma::isnan(D1(NAN, 0.0)));
    CHECK(localsigma::isnan(D1(0.0, NAN)));
}

TEST_CASE("Dual: chain() against nested-dual evaluation", "[dual]") {
    // First order: chain(x, f(x0), f′(x0)) equals f(x) for an arbitrary dual x.
    for (double x0 : {-0.6, 0.4, 1.1}) {
        const D1 x(x0, 1.7);
        const D1 viaRule = localsigma::sin(x);
        const D1 viaChain = localsigma::chain(x, std::sin(x0), std::cos(x0));
        CHECK(rel_diff(viaChain.v, viaRule.v) <= 1e-15);
        CHECK(rel_diff(viaChain.d, viaRule.d) <= 1e-15);
        // the optional f″ is ignored at first order
        const D1 viaChain3 = localsigma::chain(x, std::sin(x0), std::cos(x0), 123.0);
        CHECK(viaChain3.d == viaChain.d);
    }
    // Second order: x = g(t) = t² + 0.3t − 0.1 seeded in t, a generic nested dual with all four
    // parts non-trivial; f = exp and f = atan applied by chain() must equal f(x) by the rules.
    for (double t0 : {-0.7, 0.5, 1.2}) {
        const D2 T = seed2(t0);
        const D2 x = T * T + D2(0.3) * T - D2(0.1);
        const double x0 = localsigma::value_of(x);
        {
            const D2 rule = localsigma::exp(x);
            const double e = std::exp(x0);
            const D2 ch = localsigma::chain(x, e, e, e);
            CHECK(rel_diff(ch.v.v, rule.v.v) <= 1e-14);
            CHECK(rel_diff(ch.v.d, rule.v.d) <= 1e-14);
            CHECK(rel_diff(ch.d.v, rule.d.v) <= 1e-14);
            CHECK(rel_diff(ch.d.d, rule.d.d) <= 1e-14);
            // and against the closed form (e^{g})″ = e^g (g′² + g″), g′ = 2t + 0.3, g″ = 2
            const double g1 = 2 * t0 + 0.3;
            CHECK(rel_diff(ch.d.d, e * (g1 * g1 + 2.0)) <= kClosedTol);
        }
        {
            const D2 rule = localsigma::atan(x);
            const double f1 = 1 / (1 + x0 * x0), f2 = -2 * x0 / ((1 + x0 * x0) * (1 + x0 * x0));
            const D2 ch = localsigma::chain(x, std::atan(x0), f1, f2);
            CHECK(rel_diff(ch.v.v, rule.v.v) <= 1e-14);
            CHECK(rel_diff(ch.v.d, rule.v.d) <= 1e-14);
            CHECK(rel_diff(ch.d.v, rule.d.v) <= 1e-14);
            CHECK(rel_diff(ch.d.d, rule.d.d, 1e-300) <= 1e-13);
        }
    }
}

TEST_CASE("Dual: GLM geometric functions on vec<3, Dual<double>>", "[dual][glm]") {
    STATIC_REQUIRE(std::numeric_limits<D1>::is_iec559);
    STATIC_REQUIRE(std::numeric_limits<D2>::is_iec559);
    STATIC_REQUIRE(std::numeric_limits<D1>::is_specialized);
    CHECK(std::numeric_limits<D1>::epsilon().v == std::numeric_limits<double>::epsilon());
    CHECK(std::numeric_limits<D1>::max().d == 0.0);

    using V = glm::vec<3, D1, glm::defaultp>;
    lstest::Rng rng(20240611);
    for (int k = 0; k < 50; ++k) {
        const lstest::V3 p = lstest::uniform_sphere(rng) * rng.uniform(0.2, 3.0);
        const lstest::V3 dp = lstest::uniform_sphere(rng) * rng.uniform(0.1, 2.0);
        const lstest::V3 q = lstest::uniform_sphere(rng), dq = lstest::uniform_sphere(rng);
        const V v(D1(p.x, dp.x), D1(p.y, dp.y), D1(p.z, dp.z));
        const V w(D1(q.x, dq.x), D1(q.y, dq.y), D1(q.z, dq.z));

        // length: |p|, d|p| = p·ṗ/|p|
        const D1 lg = glm::length(v), ll = localsigma::length(v);
        const double len = std::sqrt(lstest::dot3(p, p));
        CHECK(rel_diff(lg.v, len) <= 1e-15);
        CHECK(rel_diff(ll.v, len) <= 1e-15);
        CHECK(rel_diff(lg.d, lstest::dot3(p, dp) / len, 1e-12) <= 1e-13);
        CHECK(rel_diff(ll.d, lg.d, 1e-12) <= 1e-13);

        // normalize: n = p/|p|, ṅ = (ṗ − n(n·ṗ))/|p|
        const V ng = glm::normalize(v), nl = localsigma::normalize(v);
        const lstest::V3 n = p / len;
        const lstest::V3 dn = (dp - n * lstest::dot3(n, dp)) / len;
        for (int c = 0; c < 3; ++c) {
            CHECK(rel_diff(ng[c].v, n[c], 1e-14) <= 1e-14);
            CHECK(rel_diff(nl[c].v, n[c], 1e-14) <= 1e-14);
            CHECK(std::abs(ng[c].d - dn[c]) <= 1e-13 * (1 + glm::length(dp) / len));
            CHECK(std::abs(nl[c].d - dn[c]) <= 1e-13 * (1 + glm::length(dp) / len));
        }

        // dot: value p·q, derivative ṗ·q + p·q̇
        const D1 dg = glm::dot(v, w), dl = localsigma::dot(v, w);
        CHECK(std::abs(dg.v - lstest::dot3(p, q)) <= 1e-14 * (1 + len));
        CHECK(std::abs(dg.d - (lstest::dot3(dp, q) + lstest::dot3(p, dq))) <= 1e-13 * (1 + len));
        CHECK(std::abs(dl.v - dg.v) <= 1e-14 * (1 + len));
        CHECK(std::abs(dl.d - dg.d) <= 1e-13 * (1 + len));

        // cross: value p×q, derivative ṗ×q + p×q̇
        const V cg = glm::cross(v, w), cl = localsigma::cross(v, w);
        const lstest::V3 cv = glm::cross(p, q);
        const lstest::V3 cd = glm::cross(dp, q) + glm::cross(p, dq);
        for (int c = 0; c < 3; ++c) {
            CHECK(std::abs(cg[c].v - cv[c]) <= 1e-14 * (1 + len));
            CHECK(std::abs(cg[c].d - cd[c]) <= 1e-13 * (1 + len));
            CHECK(cl[c].v == cg[c].v);
            CHECK(cl[c].d == cg[c].d);
        }
    }
}

TEST_CASE("Dual: select() and clamp_below() keep the derivative of the chosen branch", "[dual]") {
    const D1 a(2.0, 3.0), b(5.0, -7.0);
    const D1 t = localsigma::select(true, a, b), f = localsigma::select(false, a, b);
    CHECK((t.v == 2.0 && t.d == 3.0));
    CHECK((f.v == 5.0 && f.d == -7.0));
    // branch-dependent code through select: |x| written as select(x < 0, −x, x)
    for (double x0 : {-1.5, 2.0}) {
        const D1 x(x0, 1.0);
        const D1 y = localsigma::select(x0 < 0, -x, x);
        CHECK(y.d == (x0 < 0 ? -1.0 : 1.0));
    }
    // nested duals: all four parts of the chosen branch
    const D2 p(D1(1.0, 2.0), D1(3.0, 4.0)), q(D1(5.0, 6.0), D1(7.0, 8.0));
    const D2 s = localsigma::select(false, p, q);
    CHECK((s.v.v == 5.0 && s.v.d == 6.0 && s.d.v == 7.0 && s.d.d == 8.0));
    // clamp_below: passthrough above the bound, constant (derivative 0) below
    const D1 above = localsigma::clamp_below(D1(0.5, 2.0), 0.1);
    const D1 below = localsigma::clamp_below(D1(0.05, 2.0), 0.1);
    CHECK((above.v == 0.5 && above.d == 2.0));
    CHECK((below.v == 0.1 && below.d == 0.0));
    // safe_sqrt above 0 is sqrt with its derivative
    const D1 ss = localsigma::safe_sqrt(D1(4.0, 1.0));
    CHECK((ss.v == 2.0 && ss.d == 0.25));
    // sqr
    const D1 sq = localsigma::sqr(D1(3.0, 1.0));
    CHECK((sq.v == 9.0 && sq.d == 6.0));
}

TEST_CASE("safe_sqrt of a clamped (<= 0) dual has a zero derivative", "[dual]") {
    // scalar.hpp documents clamp_below as "derivative of the chosen side (0 when clamped)"
    // and safe_sqrt as sqrt(max(x, 0)); but sqrt(Dual(0, 0)) = (0, 0/(2·0)) = (0, NaN).
    for (double x0 : {-1e-17, 0.0}) {
        const D1 s = localsigma::safe_sqrt(D1(x0, 1.0));
        CHECK(s.v == 0.0);
        CHECK(std::isfinite(s.d));
    }
}

TEST_CASE("Dual fmin/fmax follow std::fmin/fmax NaN semantics", "[dual]") {
    // std::fmin/fmax treat a NaN argument as missing and return the other one (IEEE minNum/
    // maxNum); the Dual versions return the first argument if it is NaN, so fmin(NaN, 1) is NaN
    // but fmin(1, NaN) is 1. scalar.hpp brings std::fmin into scope, so generic model code gets
    // different semantics for double and Dual.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    CHECK(localsigma::fmin(D1(nan, 0.0), D1(1.0, 2.0)).v == std::fmin(nan, 1.0));
    CHECK(localsigma::fmax(D1(nan, 0.0), D1(1.0, 2.0)).v == std::fmax(nan, 1.0));
    CHECK(localsigma::fmin(D1(nan, 0.0), D1(1.0, 2.0)).d == 2.0);
}

// The local 2×2 covariance in slope space (sigma/covariance.hpp).
//
// What is compared, each against an independent value:
//  - the Beckmann NDF lobe against its closed form Σ = diag(αx², αy²)/2 at every h (slope
//    measure), by all three methods;
//  - the GGX NDF lobe against its closed form P = 4A/(1 + q) − 8(As)(As)ᵀ/(1 + q)², written here
//    from the formula (the library's analytic path goes through the distribution's ln P22
//    derivatives), by dual and analytic; its saddle beyond t = α isotropic (Status::not_concave);
//  - the radial part against σ: along u = s/|s|, uᵀ∇ln m and uᵀ∇²ln m against the first and
//    second derivative of the incident slice's one-dimensional jet (a different
//    parameterisation: the Rodrigues rotation of core/slice.hpp), and uᵀ∇ln m = −2t/σ²_raw of
//    local_sigma on the incident slice, for every model;
//  - dual against finite differences on every model (both measures), a measured table included
//    (its C¹ lookup: where no bin edge lies within the stencil), and the table's gradient against
//    the model it was baked from;
//  - float directions against double, the run-time method against the compile-time one;
//  - hostile input and options: statuses, the documented fallbacks, never NaN.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <localsigma/localsigma.hpp>

#include "../support/analytic_models.hpp"
#include "../support/merl_test_support.hpp"

using namespace localsigma;

namespace {

Fresnel<double> gold() { return localsigma::test::gold_fresnel(); }

std::vector<std::pair<const char*, AnyBsdf<double>>> models() { return localsigma::test::analytic_models(); }

Vec3<double> direction(double theta, double phi) {
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

/// A reflection configuration from i and the half vector's slope s (o = reflect(i, h)); false
/// when o is not above the horizon.
bool config_from_slope(const Vec3<double>& i, const Vec2<double>& s, Vec3<double>& o) {
    const Vec3<double> h = normalize(Vec3<double>(s.x, s.y, 1.0));
    o = reflect(i, h);
    return o.z > 0.05;
}

struct Config {
    Vec3<double> i, o;
};

/// Reflection configurations with i up to 75° and |s| up to 1.2 (θh up to 50°), o above 3°.
std::vector<Config> configs(int n, unsigned seed, double max_slope = 1.2) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Config> v;
    while (int(v.size()) < n) {
        const Vec3<double> i = direction(1.3 * u(rng), 6.283185307179586 * u(rng));
        const double r = max_slope * std::sqrt(u(rng)), ph = 6.283185307179586 * u(rng);
        Vec3<double> o;
        if (config_from_slope(i, {r * std::cos(ph), r * std::sin(ph)}, o)) v.push_back({i, o});
    }
    return v;
}

/// v rounded to float through memory. Written as vec_cast<float>, GCC 12 at -O2 was seen to hand
/// the unrounded double components to the test's own vec_cast<double>(fi) while the library's
/// call got the rounded ones; the volatile stores make both sides read the same floats.
Vec3<float> to_float(const Vec3<double>& v) {
    volatile float x = float(v.x), y = float(v.y), z = float(v.z);
    return {x, y, z};
}

double rel(double a, double b, double scale) { return std::abs(a - b) / scale; }

void require_finite(const LocalCovariance& c) {
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
            REQUIRE(std::isfinite(c.cov[a][b]));
            REQUIRE(std::isfinite(c.precision[a][b]));
        }
    REQUIRE(std::isfinite(c.gradient.x));
    REQUIRE(std::isfinite(c.gradient.y));
    // positive definite, symmetric
    REQUIRE(c.cov[0][0] > 0);
    REQUIRE(c.cov[0][0] * c.cov[1][1] - c.cov[0][1] * c.cov[1][0] > 0);
    REQUIRE(c.cov[0][1] == c.cov[1][0]);
}

}  // namespace

TEST_CASE("covariance: Beckmann NDF lobe is diag(ax^2 ay^2)/2 at every h by every method", "[covariance]") {
    const double ax = 0.1, ay = 0.4;
    const BeckmannNdf<double> lobe(BeckmannDistribution<double>{ax, ay});
    const BeckmannNdf<double> iso(0.3);
    for (const Config& c : configs(200, 11)) {
        for (Method m : {Method::analytic, Method::dual, Method::finite_difference}) {
            const double tol = m == Method::finite_difference ? 1e-6 : 1e-10;
            const LocalCovariance r = local_covariance(lobe, c.i, c.o, m);
            CAPTURE(to_string(m), c.i.x, c.i.y, c.i.z, c.o.x, c.o.y, c.o.z);
            REQUIRE(r.status == Status::ok);
            REQUIRE(r.method == m);
            require_finite(r);
            CHECK(rel(r.cov[0][0], ax * ax / 2, ax * ax / 2) < tol);
            CHECK(rel(r.cov[1][1], ay * ay / 2, ay * ay / 2) < tol);
            CHECK(std::abs(r.cov[0][1]) < tol * ax * ay);
            // the gradient of ln P22 = −sᵀAs: −2As
            CHECK(rel(r.gradient.x, -2 * r.slope.x / (ax * ax), 2 * (1 + r.t) / (ax * ax)) < tol);
            CHECK(rel(r.gradient.y, -2 * r.slope.y / (ay * ay), 2 * (1 + r.t) / (ay * ay)) < tol);
            const LocalCovariance ri = local_covariance(iso, c.i, c.o, m);
            REQUIRE(ri.status == Status::ok);
            CHECK(rel(ri.cov[0][0], 0.045, 0.045) < tol);
            CHECK(rel(ri.cov[1][1], 0.045, 0.045) < tol);
            CHECK(std::abs(ri.cov[0][1]) < tol * 0.045);
        }
    }
}

TEST_CASE("covariance: GGX NDF lobe against its closed form and its saddle beyond t = alpha", "[covariance]") {
    const double ax = 0.3, ay = 0.5;
    const GgxNdf<double> lobe(GgxDistribution<double>{ax, ay});
    int saddles = 0, oks = 0;
    for (const Config& c : configs(300, 12)) {
        const Vec3<double> h = normalize(c.i + c.o);
        const double sx = h.x / h.z, sy = h.y / h.z;
        // P = −∇² ln P22 with ln P22 = −2 ln(1 + q) + const, q = sx²/ax² + sy²/ay²
        const double q = sx * sx / (ax * ax) + sy * sy / (ay * ay);
        const double asx = sx / (ax * ax), asy = sy / (ay * ay);
        const double p00 = 4 / (ax * ax * (1 + q)) - 8 * asx * asx / ((1 + q) * (1 + q));
        const double p11 = 4 / (ay * ay * (1 + q)) - 8 * asy * asy / ((1 + q) * (1 + q));
        const double p01 = -8 * asx * asy / ((1 + q) * (1 + q));
        const double scale = 4 / (ax * ax);
        const bool concave = p00 > 0 && p00 * p11 - p01 * p01 > 0;
        for (Method m : {Method::analytic, Method::dual}) {
            const LocalCovariance r = local_covariance(lobe, c.i, c.o, m);
            CAPTURE(to_string(m), sx, sy, q);
            require_finite(r);
            CHECK(rel(r.precision[0][0], p00, scale) < 1e-10);
            CHECK(rel(r.precision[1][1], p11, scale) < 1e-10);
            CHECK(rel(r.precision[0][1], p01, scale) < 1e-10);
            CHECK(rel(r.gradient.x, -4 * asx / (1 + q), scale) < 1e-10);
            CHECK(rel(r.gradient.y, -4 * asy / (1 + q), scale) < 1e-10);
            if (concave) {
                REQUIRE(r.status == Status::ok);
                const double det = p00 * p11 - p01 * p01;
                CHECK(rel(r.cov[0][0], p11 / det, p11 / det) < 1e-9);
                CHECK(rel(r.cov[1][1], p00 / det, p00 / det) < 1e-9);
                CHECK(rel(r.cov[0][1], -p01 / det, std::sqrt(p00 * p11) / det) < 1e-9);
            } else {
                // a saddle (q > 1 lies beyond it): the radial direction gets σ_max²/2
                REQUIRE(r.status == Status::not_concave);
                CHECK_FALSE(r.ok());
                const double vmax = 0.5 * 100.0 * 100.0;
                CHECK(r.cov[0][0] + r.cov[1][1] > vmax * (1 - 1e-12));
            }
        }
        (concave ? oks : saddles)++;
    }
    CHECK(oks > 30);
    CHECK(saddles > 30);
}

TEST_CASE("covariance: the exponential-power NDF lobe's closed form against the dual method", "[covariance]") {
    // ln P22 = ln(N/β²) − (|s|²/β² + x_min)^p in q = |s|² (bsdf/epd.hpp): the analytic Hessian
    // through ln_p22_u1/u2 against second-order duals through eval (p < 1: the heavy-tailed core
    // of ctd's glossy plastic; p > 1: a flat top).
    for (const double p : {0.6, 1.0, 1.8}) {
        const EpdNdfLobe<double> lobe(0.2, p);
        int compared = 0;
        for (const Config& c : configs(80, 18, 0.8)) {
            const LocalCovariance a = local_covariance<Method::analytic>(lobe, c.i, c.o);
            const LocalCovariance d = local_covariance<Method::dual>(lobe, c.i, c.o);
            if (a.t < 0.05) continue;  // the slope floor x_min makes the core's curvature steep at s = 0
            CAPTURE(p, a.t);
            REQUIRE(a.status == d.status);
            double scale = 1;
            for (int i = 0; i < 2; ++i)
                for (int j = 0; j < 2; ++j) scale = std::max(scale, std::abs(d.precision[i][j]));
            for (int i = 0; i < 2; ++i)
                for (int j = 0; j < 2; ++j) CHECK(std::abs(a.precision[i][j] - d.precision[i][j]) < 1e-9 * scale);
            CHECK(std::abs(a.gradient.x - d.gradient.x) < 1e-9 * (1 + std::abs(d.gradient.x)));
            CHECK(std::abs(a.gradient.y - d.gradient.y) < 1e-9 * (1 + std::abs(d.gradient.y)));
            ++compared;
        }
        CHECK(compared > 50);
    }
}

TEST_CASE("covariance: radial part against the incident slice's jet and local sigma", "[covariance]") {
    for (const auto& [name, model] : models()) {
        for (Measure measure : {Measure::slope, Measure::bsdf}) {
            CovarianceOptions copt;
            copt.measure = measure;
            SigmaOptions sopt;
            sopt.slice = Slice::incident;
            sopt.measure = measure;
            int compared = 0;
            for (const Config& c : configs(60, 13, 0.9)) {
                const LocalCovariance r = local_covariance<Method::dual>(model, c.i, c.o, copt);
                if (r.status == Status::zero_value || r.t < 1e-3) continue;
                CAPTURE(name, to_string(measure), c.i.x, c.i.y, c.i.z, c.o.x, c.o.y, c.o.z, to_string(r.status));
                REQUIRE(r.status != Status::non_finite);
                // the slice's jet: g(ε) = ln m along θh = θh0 + ε, t = tan θh, so with L(t) the
                // radial restriction, g′ = L′(1 + t²), g″ = L″(1 + t²)² + L′·2t(1 + t²)
                const SliceFrame f = make_slice_frame(c.i, c.o);
                const detail::LogJet g = detail::log_jet_dual(model, f, sopt, true, nullptr);
                REQUIRE(g.status == Status::ok);
                const double t = f.t, w = 1 + t * t;
                const double l1 = g.g1 / w, l2 = (g.g2 - l1 * 2 * t * w) / (w * w);
                const Vec2<double> u = r.slope / r.t;
                const double grad_u = dot(r.gradient, u);
                const double hess_uu = -(u.x * (r.precision[0][0] * u.x + r.precision[1][0] * u.y) +
                                         u.y * (r.precision[0][1] * u.x + r.precision[1][1] * u.y));
                CHECK(std::abs(grad_u - l1) <= 1e-8 * (1 + std::abs(l1)));
                CHECK(std::abs(hess_uu - l2) <= 1e-7 * (1 + std::abs(l2)));
                // σ² = −2t/L′ (the first-order estimator on the incident slice)
                const LocalSigma s = local_sigma<Method::dual>(model, c.i, c.o, sopt);
                if (std::isfinite(s.sigma2_raw) && s.sigma2_raw != 0)
                    CHECK(std::abs(grad_u + 2 * t / s.sigma2_raw) <= 1e-8 * (1 + std::abs(grad_u)));
                ++compared;
            }
            CAPTURE(name);
            CHECK(compared > 20);
        }
    }
}

TEST_CASE("covariance: dual against finite differences on every model", "[covariance]") {
    for (const auto& [name, model] : models()) {
        for (Measure measure : {Measure::slope, Measure::bsdf}) {
            CovarianceOptions opt;
            opt.measure = measure;
            int compared = 0;
            for (const Config& c : configs(40, 14, 0.9)) {
                const LocalCovariance d = local_covariance<Method::dual>(model, c.i, c.o, opt);
                const LocalCovariance f = local_covariance<Method::finite_difference>(model, c.i, c.o, opt);
                CAPTURE(name, to_string(measure), c.i.x, c.i.y, c.i.z, c.o.x, c.o.y, c.o.z);
                if (d.status == Status::zero_value) {
                    CHECK(f.status == Status::zero_value);
                    continue;
                }
                if (f.status == Status::non_finite) continue;  // a stencil point past the horizon
                double scale = 1;
                for (int a = 0; a < 2; ++a)
                    for (int b = 0; b < 2; ++b) scale = std::max(scale, std::abs(d.precision[a][b]));
                for (int a = 0; a < 2; ++a)
                    for (int b = 0; b < 2; ++b) CHECK(std::abs(d.precision[a][b] - f.precision[a][b]) < 1e-4 * scale);
                const double gs = 1 + std::abs(d.gradient.x) + std::abs(d.gradient.y);
                // (the step is sized for second differences: the first ones carry δ²·L‴/6)
                CHECK(std::abs(d.gradient.x - f.gradient.x) < 1e-4 * gs);
                CHECK(std::abs(d.gradient.y - f.gradient.y) < 1e-4 * gs);
                CHECK(d.status == f.status);
                ++compared;
            }
            CAPTURE(name);
            CHECK(compared > 20);
        }
    }
}

TEST_CASE("covariance: float directions and run-time method give the double compile-time result", "[covariance]") {
    const Beckmann<double> model(0.2, gold());
    for (const Config& c : configs(50, 15)) {
        const Vec3<float> fi = to_float(c.i), fo = to_float(c.o);
        const LocalCovariance a = local_covariance<Method::dual>(model, fi, fo);
        const LocalCovariance b = local_covariance<Method::dual>(model, vec_cast<double>(fi), vec_cast<double>(fo));
        const LocalCovariance r = local_covariance(model, vec_cast<double>(fi), vec_cast<double>(fo), Method::dual);
        const LocalCovariance best =
            local_covariance(AnyBsdf<double>(model), vec_cast<double>(fi), vec_cast<double>(fo));
        int which = 0;
        for (const LocalCovariance* x : {&b, &r, &best}) {
            CAPTURE(which++, c.i.x, c.i.y, c.i.z, c.o.x, c.o.y, c.o.z, to_string(a.status));
            REQUIRE(x->status == a.status);
            REQUIRE(x->method == Method::dual);
            for (int i = 0; i < 2; ++i)
                for (int j = 0; j < 2; ++j) REQUIRE(x->cov[i][j] == a.cov[i][j]);
        }
    }
    // An NDF lobe's best method is its closed form, also through AnyBsdf.
    const Config c = configs(1, 16)[0];
    CHECK(local_covariance(BeckmannNdf<double>(0.2), c.i, c.o).method == Method::analytic);
    CHECK(local_covariance(AnyBsdf<double>(BeckmannNdf<double>(0.2)), c.i, c.o).method == Method::analytic);
    CHECK(local_covariance(AnyBsdf<double>(Beckmann<double>(0.2)), c.i, c.o).method == Method::dual);
}

TEST_CASE("covariance: hostile input gives a status and the fallback, never NaN", "[covariance]") {
    const Beckmann<double> model(0.2);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const Vec3<double> i = direction(0.3, 0.2), o = direction(0.4, 3.0);
    const double vmax = 0.5 * 100.0 * 100.0;
    const auto fallback = [&](const LocalCovariance& r, Status s, double v) {
        CAPTURE(to_string(r.status));
        REQUIRE(r.status == s);
        CHECK_FALSE(r.ok());
        CHECK(r.cov[0][0] == v);
        CHECK(r.cov[1][1] == v);
        CHECK(r.cov[0][1] == 0);
        CHECK(r.gradient.x == 0);
    };
    fallback(local_covariance(model, Vec3<double>(nan, 0, 1), o), Status::invalid_direction, vmax);
    fallback(local_covariance(model, i, Vec3<double>(0, 0, 0)), Status::invalid_direction, vmax);
    fallback(local_covariance(model, i, Vec3<double>(0.3, 0, -1)), Status::below_horizon, vmax);
    fallback(local_covariance(model, i, Vec3<double>(1, 0, 0)), Status::below_horizon, vmax);
    CovarianceOptions bad;
    bad.sigma_min = -1;
    fallback(local_covariance(model, i, o, bad), Status::invalid_options, 0.5);
    bad = {};
    bad.fd_step = nan;
    fallback(local_covariance(model, i, o, bad), Status::invalid_options, 0.5);
    bad = {};
    bad.channel_weights = Rgb<double>(0.0);
    fallback(local_covariance(model, i, o, bad), Status::invalid_options, 0.5);
    // analytic on a model without the closed form, chosen at run time
    fallback(local_covariance(model, i, o, Method::analytic), Status::unsupported_method, vmax);
    // f = 0: a black Lambert
    fallback(local_covariance(Lambert<double>(Rgb<double>(0.0)), i, o), Status::zero_value, vmax);
    fallback(local_covariance<Method::finite_difference>(Lambert<double>(Rgb<double>(0.0)), i, o), Status::zero_value,
             vmax);
    // Lambert in the bsdf measure: ln f is flat in s, P = 0, both directions σ_max²/2
    const LocalCovariance flat = local_covariance(Lambert<double>(), i, o, CovarianceOptions{Measure::bsdf});
    REQUIRE(flat.status == Status::not_concave);
    CHECK(flat.cov[0][0] == vmax);
    CHECK(flat.cov[1][1] == vmax);
    // Lambert in the slope measure: m ∝ cos⁴θh, P = 4I/(1 + r²) − 8ssᵀ/(1 + r²)² (concave for r < 1)
    const LocalCovariance lam = local_covariance(Lambert<double>(), i, o);
    REQUIRE(lam.status == Status::ok);
    const double r2 = lam.t * lam.t, w = 1 / (1 + r2);
    CHECK(std::abs(lam.precision[0][0] - (4 * w - 8 * w * w * lam.slope.x * lam.slope.x)) < 1e-12);
    CHECK(std::abs(lam.precision[0][1] - (-8 * w * w * lam.slope.x * lam.slope.y)) < 1e-12);
    // clamping: a narrow lobe under a large σ_min gives σ_min²/2 in both directions
    CovarianceOptions wide;
    wide.sigma_min = 0.5;
    const LocalCovariance cl = local_covariance(BeckmannNdf<double>(0.05), i, o, wide);
    REQUIRE(cl.status == Status::clamped_min);
    CHECK(std::abs(cl.cov[0][0] - 0.125) < 1e-15);
    CHECK(std::abs(cl.cov[1][1] - 0.125) < 1e-15);
    CHECK(std::abs(cl.cov[0][1]) < 1e-15);
}

TEST_CASE("covariance: a MERL table, dual through its lookup against finite differences and the baked model",
          "[covariance]") {
    // The C¹ interpolated lookup has a second derivative that jumps at bin edges: finite differences
    // agree with the dual method where no edge lies inside the 3×3 stencil (most configurations,
    // stated as a fraction). Against the Beckmann conductor the table was baked from, the
    // gradient of ln m agrees closely; the precision only coarsely (a second derivative of
    // piecewise-quadratic interpolation: measured when written, relative differences of 0.08–1.7
    // with a median near 0.3 over these configurations), so it is not checked against the model.
    const Beckmann<double> model = lsmerl::beckmann_conductor(0.3);
    const MerlBsdf<double> merl(lsmerl::baked(model));
    int agree = 0, total = 0, gradient_close = 0;
    for (const Config& c : configs(60, 17, 0.5)) {
        const LocalCovariance d = local_covariance<Method::dual>(merl, c.i, c.o);
        const LocalCovariance f = local_covariance<Method::finite_difference>(merl, c.i, c.o);
        const LocalCovariance m = local_covariance<Method::dual>(model, c.i, c.o);
        if (d.status != Status::ok || f.status != Status::ok || m.status != Status::ok) continue;
        require_finite(d);
        ++total;
        double scale = 1, diff = 0;
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) {
                scale = std::max(scale, std::abs(d.precision[a][b]));
                diff = std::max(diff, std::abs(d.precision[a][b] - f.precision[a][b]));
            }
        agree += diff < 1e-3 * scale;
        const double gs = 1 + std::hypot(m.gradient.x, m.gradient.y);
        gradient_close += std::hypot(d.gradient.x - m.gradient.x, d.gradient.y - m.gradient.y) < 0.05 * gs;
    }
    CAPTURE(total, agree, gradient_close);
    REQUIRE(total > 40);
    CHECK(agree >= 0.8 * total);
    CHECK(gradient_close >= 0.9 * total);
}

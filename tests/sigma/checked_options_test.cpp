// SigmaOptions::checked(): options validated once give the same results as the per-call check.
//
// What is compared:
//  - valid() against the documented rule (σ_min > 0, σ_min ≤ σ_max < ∞; t_switch, fd_t_switch,
//    fd_step finite and ≥ 0; weights finite, ≥ 0, not all 0), stated case by case below;
//  - every LocalSigma field of local_sigma(…, opt.checked()) against local_sigma(…, opt), bit for
//    bit, for each method, with valid and invalid options, on random directions that include
//    non-unit, below-horizon, NaN and zero-length ones (so every status path is taken);
//  - eval_with_sigma with checked options against the plain call (f and σ bit for bit).
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <localsigma/localsigma.hpp>

#include "../support/sigma_compare.hpp"

using namespace localsigma;
using localsigma::test::require_same;
using localsigma::test::same;

namespace {

std::vector<SigmaOptions> option_cases() {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<SigmaOptions> v(1);  // defaults: valid
    SigmaOptions o;
    o.slice = Slice::incident;
    o.measure = Measure::bsdf;
    v.push_back(o);
    o = {};
    o.sigma_min = 0.5;  // clamps most estimates
    v.push_back(o);
    o = {};
    o.sigma_min = -1;
    v.push_back(o);
    o = {};
    o.sigma_max = inf;
    v.push_back(o);
    o = {};
    o.fd_step = nan;
    v.push_back(o);
    o = {};
    o.channel_weights = Rgb<double>(0.0);
    v.push_back(o);
    return v;
}

}  // namespace

TEST_CASE("checked options: valid() follows the documented rule", "[sigma][options]") {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    auto valid_with = [](auto edit) {
        SigmaOptions o;
        edit(o);
        return o.checked().valid();
    };
    CHECK(SigmaOptions{}.checked().valid());
    CHECK(valid_with([](SigmaOptions& o) { o.sigma_min = o.sigma_max = 2; }));
    CHECK(valid_with([](SigmaOptions& o) { o.t_switch = o.fd_t_switch = o.fd_step = 0; }));
    CHECK(valid_with([](SigmaOptions& o) { o.channel_weights = Rgb<double>(0, 1, 0); }));
    CHECK_FALSE(valid_with([](SigmaOptions& o) { o.sigma_min = 0; }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.sigma_min = nan; }));
    CHECK_FALSE(valid_with([](SigmaOptions& o) { o.sigma_max = 1e-6; }));  // below σ_min
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.sigma_max = inf; }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.sigma_max = nan; }));
    CHECK_FALSE(valid_with([](SigmaOptions& o) { o.t_switch = -1e-9; }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.t_switch = inf; }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.fd_t_switch = nan; }));
    CHECK_FALSE(valid_with([](SigmaOptions& o) { o.fd_step = -1; }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.fd_step = inf; }));
    CHECK_FALSE(valid_with([](SigmaOptions& o) { o.channel_weights = Rgb<double>(0.0); }));
    CHECK_FALSE(valid_with([](SigmaOptions& o) { o.channel_weights = Rgb<double>(1, -0.5, 1); }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.channel_weights = Rgb<double>(1, 1, inf); }));
    CHECK_FALSE(valid_with([&](SigmaOptions& o) { o.channel_weights = Rgb<double>(nan, 1, 1); }));
}

TEST_CASE("checked options: the same results as the per-call check", "[sigma][options]") {
    const Beckmann<> beckmann({0.05, 0.3}, Fresnel<>::conductor({0.2, 0.9, 1.1}, {3.9, 2.4, 2.2}));
    const Ggx<> ggx(0.2, Fresnel<>::dielectric(1.5));
    const Lambert<> lambert(Rgb<double>(0.6, 0.5, 0.4));
    std::mt19937_64 rng(20261218);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<std::pair<Vec3<double>, Vec3<double>>> dirs;
    for (int n = 0; n < 48; ++n) {
        Vec3<double> i(u(rng), u(rng), 2 * u(rng) + 0.5), o(u(rng), u(rng), 2 * u(rng) + 0.5);
        dirs.emplace_back(i * (1 + 3 * (u(rng) + 1)), o);  // non-unit, some below the horizon
    }
    dirs.emplace_back(Vec3<double>(0, 0, 1), Vec3<double>(0, 0, 1));  // t = 0
    dirs.emplace_back(Vec3<double>(std::numeric_limits<double>::quiet_NaN(), 0, 1), Vec3<double>(0, 0, 1));
    dirs.emplace_back(Vec3<double>(0.0), Vec3<double>(0, 0, 1));
    dirs.emplace_back(Vec3<double>(1e-310, 0, 1e-310), Vec3<double>(0, 0, 1));  // denormal: the slow path

    for (const SigmaOptions& opt : option_cases()) {
        const CheckedSigmaOptions c = opt.checked();
        for (const auto& [i, o] : dirs) {
            for (Method m : {Method::analytic, Method::dual, Method::finite_difference}) {
                require_same(local_sigma(beckmann, i, o, m, c), local_sigma(beckmann, i, o, m, opt));
                require_same(local_sigma(ggx, i, o, m, c), local_sigma(ggx, i, o, m, opt));
                require_same(local_sigma(lambert, i, o, m, c), local_sigma(lambert, i, o, m, opt));
            }
            const auto a = eval_with_sigma<Method::analytic>(beckmann, i, o, c);
            const auto b = eval_with_sigma<Method::analytic>(beckmann, i, o, opt);
            require_same(a.sigma, b.sigma);
            REQUIRE((same(a.f.x, b.f.x) && same(a.f.y, b.f.y) && same(a.f.z, b.f.z)));
            const Vec3<float> fi = vec_cast<float>(i), fo = vec_cast<float>(o);
            require_same(local_sigma<Method::dual>(ggx, fi, fo, c), local_sigma<Method::dual>(ggx, fi, fo, opt));
            const auto af = eval_with_sigma(ggx, fi, fo, c);
            const auto bf = eval_with_sigma(ggx, fi, fo, opt);
            require_same(af.sigma, bf.sigma);
        }
    }
}

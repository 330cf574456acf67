// Properties of the estimator and the global fit.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

const Method kMethods[] = {Method::analytic, Method::dual, Method::finite_difference};

AnyBsdf<> glossy_over_diffuse() {
    return Mixture<>({{0.5, Lambert<>(Rgb<double>(0.8))}, {0.5, Beckmann<>(0.05, Fresnel<>::dielectric(1.5))}});
}

std::vector<AnyBsdf<>> isotropic_models() {
    return {Lambert<>(),     Beckmann<>(0.1, Fresnel<>::dielectric(1.5)),
            Beckmann<>(0.6), Ggx<>(0.2, Fresnel<>::schlick(Rgb<double>(0.9))),
            Ggx<>(0.03),     BeckmannNdf<>(0.2),
            GgxNdf<>(0.4),   glossy_over_diffuse()};
}

Vec3<double> rotate_z(const Vec3<double>& v, double a) {
    return {std::cos(a) * v.x - std::sin(a) * v.y, std::sin(a) * v.x + std::cos(a) * v.y, v.z};
}

bool no_nan(const LocalSigma& r) {
    return !std::isnan(r.sigma) && !std::isnan(r.sigma2) && !std::isnan(r.sigma2_raw) && !std::isnan(r.k) &&
           !std::isnan(r.ln_k) && !std::isnan(r.t);
}

}  // namespace

TEST_CASE("sigma is continuous through t = 0", "[sigma][continuity]") {
    // Approach h = n along φd = 0 (the tilt direction the estimator uses at h = n, core/slice.hpp):
    // σ(t) = σ(0) + O(t²), so |σ(0) − σ(t)|/σ must be ≲ t²/σ² (the scale of a lobe of width σ;
    // GGX's σ² = (α² + t²)/2 changes by exactly t²/(4σ²)) plus the method's accuracy.
    for (const auto& m : isotropic_models()) {
        for (double theta_d : {0.0, 0.3, 0.9}) {
            for (Method method : kMethods) {
                Vec3<double> i0, o0, i1, o1;
                from_half_diff({0.0, 0.0, theta_d, 0.0}, i0, o0);
                from_half_diff({std::atan(1e-4), 0.0, theta_d, 0.0}, i1, o1);
                const LocalSigma a = local_sigma(m, i0, o0, method), b = local_sigma(m, i1, o1, method);
                INFO("theta_d=" << theta_d << " method=" << to_string(method) << " sigma0=" << a.sigma
                                << " sigma1=" << b.sigma);
                REQUIRE(a.status == b.status);
                // FD switches to second differences below t = 1e-4: its own accuracy (≈ 1e-5·σ) dominates.
                const double tol = (method == Method::finite_difference ? 5e-5 : 1e-9) + 1e-8 * (4 + 1 / a.sigma2);
                CHECK(std::abs(a.sigma - b.sigma) <= tol * a.sigma);
            }
        }
    }
}

TEST_CASE("difference slice: sigma(i, o) = sigma(o, i)", "[sigma][reciprocity]") {
    // The difference slice rotates (i, o) rigidly about an axis that depends on h only, so it
    // is symmetric; with a reciprocal f the estimate is too. Incident is not symmetric (it holds i).
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<AnyBsdf<>> ms = isotropic_models();
    ms.push_back(Beckmann<>({0.05, 0.3}, Fresnel<>::conductor({0.2, 0.9, 1.1}, {3.9, 2.4, 2.2})));
    for (const auto& m : ms) {
        for (int n = 0; n < 2000; ++n) {
            const Vec3<double> i = normalize(Vec3<double>(2 * u(rng) - 1, 2 * u(rng) - 1, u(rng) + 0.05));
            const Vec3<double> o = normalize(Vec3<double>(2 * u(rng) - 1, 2 * u(rng) - 1, u(rng) + 0.05));
            for (Method method : kMethods) {
                const LocalSigma a = local_sigma(m, i, o, method), b = local_sigma(m, o, i, method);
                REQUIRE(a.status == b.status);
                CHECK(std::abs(a.sigma - b.sigma) <= 1e-9 * a.sigma);
            }
        }
    }
}

TEST_CASE("isotropic models: sigma is invariant under rotations about the normal", "[sigma][isotropy]") {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    for (const auto& m : isotropic_models()) {
        for (int n = 0; n < 500; ++n) {
            Vec3<double> i = normalize(Vec3<double>(2 * u(rng) - 1, 2 * u(rng) - 1, u(rng) + 0.1));
            Vec3<double> o = normalize(Vec3<double>(2 * u(rng) - 1, 2 * u(rng) - 1, u(rng) + 0.1));
            if (n % 10 == 0) o = Vec3<double>(-i.x, -i.y, i.z);  // h = n exactly: the t = 0 branch
            const double angle = 6.283185307179586 * u(rng);
            for (Slice s : {Slice::difference, Slice::incident}) {
                SigmaOptions opt;
                opt.slice = s;
                for (Method method : kMethods) {
                    const LocalSigma a = local_sigma(m, i, o, method, opt);
                    const LocalSigma b = local_sigma(m, rotate_z(i, angle), rotate_z(o, angle), method, opt);
                    INFO("slice=" << to_string(s) << " method=" << to_string(method) << " n=" << n);
                    REQUIRE(a.status == b.status);
                    CHECK(std::abs(a.sigma - b.sigma) <= (method == Method::finite_difference ? 1e-6 : 1e-9) * a.sigma);
                }
            }
        }
    }
}

TEST_CASE("mixture: sigma follows the dominant lobe", "[sigma][mixture]") {
    // Holzschuch et al. 2016: for diffuse + glossy, σ ≈ the glossy lobe's σ near the specular peak
    // when the glossy lobe dominates, large where the diffuse lobe dominates. Independent check:
    // for f = Σ w_j f_j the log-slope is the value-weighted mean of the lobes', so
    // 1/σ² = Σ_j p_j/σ_j² with p_j = w_j f_j/f (exact; docs/math.md §5.4). Hence "dominates"
    // means p_g → 1 near the peak (σ ≈ σ_g/sqrt(p_g)), and p_g/σ_g² ≪ p_d/σ_d² in the tail.
    const Lambert<> diffuse(Rgb<double>(0.5));
    struct Case {
        double wd;
        Beckmann<> glossy;
    };
    const Case cases[] = {
        {0.5, Beckmann<>(0.05, Fresnel<>::dielectric(1.5))},  // plastic-like
        {0.2,
         Beckmann<>(0.05, Fresnel<>::conductor({0.143, 0.374, 1.442}, {3.983, 2.385, 1.603}))},  // gold over diffuse
    };
    const Vec3<double> i = normalize(Vec3<double>(0.5, 0.0, 0.8));
    int near = 0, far = 0;
    for (const auto& c : cases) {
        const Mixture<> mix({{c.wd, diffuse}, {1 - c.wd, c.glossy}});
        for (double theta = 0.0; theta < 0.7; theta += 0.005) {
            const Vec3<double> h(std::sin(theta), 0.0, std::cos(theta));
            const Vec3<double> o = reflect(i, h);
            if (o.z <= 0.05) continue;
            const double fd = c.wd * diffuse.eval(i, o).y, fg = (1 - c.wd) * c.glossy.eval(i, o).y;
            const Rgb<double> lum{kLuminanceR, kLuminanceG, kLuminanceB};
            const double fd_l = c.wd * dot(diffuse.eval(i, o), lum), fg_l = (1 - c.wd) * dot(c.glossy.eval(i, o), lum);
            for (Method method : kMethods) {
                const LocalSigma rm = local_sigma(mix, i, o, method);
                const LocalSigma rg = local_sigma(c.glossy, i, o, method);
                const LocalSigma rd = local_sigma(diffuse, i, o, method);
                REQUIRE(rm.ok());
                if (rg.status == Status::ok) {  // the exact mixing rule
                    const double inv = (fd_l / rd.sigma2 + fg_l / rg.sigma2) / (fd_l + fg_l);
                    CHECK(std::abs(rm.sigma2 * inv - 1) <= (method == Method::finite_difference ? 1e-5 : 1e-9));
                }
                if (fg > 50 * fd) {  // glossy dominates: within 2 % of the glossy lobe alone
                    CHECK(std::abs(rm.sigma / rg.sigma - 1) < 0.02);
                    ++near;
                }
                if (fd > 1e4 * fg) {  // diffuse dominates: σ → sqrt((1 + t²)/2) ≥ 0.707 = 14 α_g
                    CHECK(std::abs(rm.sigma / rd.sigma - 1) < 0.02);
                    CHECK(rm.sigma > 10 * 0.05);
                    ++far;
                }
            }
        }
    }
    CHECK(near >= 3 * 5);
    CHECK(far >= 3 * 10);
    // In the bsdf measure the diffuse-dominated region has no Gaussian at all: σ_max fallback.
    SigmaOptions bsdf;
    bsdf.measure = Measure::bsdf;
    const Mixture<> mix({{0.5, diffuse}, {0.5, cases[0].glossy}});
    const Vec3<double> h(std::sin(0.5), 0.0, std::cos(0.5));
    const LocalSigma r = local_sigma(mix, i, reflect(i, h), Method::dual, bsdf);
    CHECK((r.status == Status::clamped_max || r.status == Status::not_decreasing));
    CHECK(r.sigma == bsdf.sigma_max);
}

TEST_CASE("invalid inputs give a status, never NaN", "[sigma][robustness]") {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const Vec3<double> good(0.1, 0.2, 0.9), good2(-0.2, 0.1, 0.8);
    const AnyBsdf<> m = Beckmann<>(0.1, Fresnel<>::dielectric(1.5));
    struct Case {
        Vec3<double> i, o;
        Status expected;
    };
    const std::vector<Case> cases = {
        {{nan, 0, 1}, good, Status::invalid_direction},
        {good, {0, inf, 1}, Status::invalid_direction},
        {{0, 0, 0}, good, Status::invalid_direction},
        {good, {1e-320, 0, 0}, Status::below_horizon},  // denormal: scaled first, lies on the horizon
        {good, {1e-320, 0, 1e-320}, Status::ok},        // denormal but a valid direction
        {{0.3, 0.1, -0.5}, good, Status::below_horizon},
        {good, {1, 0, 0}, Status::below_horizon},
        {{1e300, -1e300, 1e300}, good, Status::ok},  // |v| would overflow: scaled first
    };
    for (const auto& c : cases) {
        for (Method method : kMethods) {
            const LocalSigma r = local_sigma(m, c.i, c.o, method);
            INFO("method=" << to_string(method) << " status=" << to_string(r.status));
            CHECK(r.status == c.expected);
            CHECK(no_nan(r));
            if (c.expected != Status::ok) {
                CHECK(r.sigma == SigmaOptions{}.sigma_max);
                CHECK(r.k == 0);
            }
        }
    }
    // f = 0: a narrow Beckmann lobe far from its peak underflows.
    Vec3<double> i, o;
    from_half_diff({std::atan(3.0), 0, 0.2, 0}, i, o);
    for (Method method : kMethods) {
        const LocalSigma r = local_sigma(BeckmannNdf<>(0.01), i, o, method);
        CHECK(r.status == Status::zero_value);
        CHECK(no_nan(r));
    }
    // Non-normalised directions are normalised: same σ as the unit vectors.
    for (Method method : kMethods) {
        const LocalSigma a = local_sigma(m, good, good2, method);
        const LocalSigma b = local_sigma(m, good * 7.5, good2 * 0.01, method);
        CHECK(a.status == Status::ok);
        CHECK(std::abs(a.sigma - b.sigma) <= 1e-12 * a.sigma);
    }
    // Invalid options.
    for (auto bad : {SigmaOptions{.sigma_min = 0}, SigmaOptions{.sigma_min = 2, .sigma_max = 1},
                     SigmaOptions{.sigma_max = inf}, SigmaOptions{.channel_weights = {0, 0, 0}},
                     SigmaOptions{.channel_weights = {nan, 1, 1}}, SigmaOptions{.fd_step = -1}}) {
        const LocalSigma r = local_sigma(m, good, good2, Method::dual, bad);
        CHECK(r.status == Status::invalid_options);
        CHECK(no_nan(r));
    }
}

namespace {

/// eval_with_sigma<method> on rejected input (docs/api.md, "Bad input"): f = 0 with the status
/// local_sigma gives; non-unit directions and invalid options give f at the normalised directions.
template <Method method, class M>
void check_eval_with_sigma_input(const M& m) {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const Vec3<double> good(0.1, 0.2, 0.9), good2(-0.2, 0.1, 0.8);
    INFO("method=" << to_string(method));
    struct Case {
        Vec3<double> i, o;
        Status expected;
    };
    for (const Case& c :
         {Case{{nan, 0, 1}, good, Status::invalid_direction}, Case{good, {0, inf, 1}, Status::invalid_direction},
          Case{{0, 0, 0}, good, Status::invalid_direction}, Case{{0.3, 0.1, -0.5}, good, Status::below_horizon}}) {
        const auto [f, s] = eval_with_sigma<method>(m, c.i, c.o);
        CHECK(s.status == c.expected);
        CHECK(s.status == local_sigma<method>(m, c.i, c.o).status);
        CHECK(f == Rgb<double>(0.0));
    }
    const Rgb<double> unit = m.eval(normalize(good), normalize(good2));
    REQUIRE(unit.x > 0);
    const auto [f, s] = eval_with_sigma<method>(m, good * 7.5, good2 * 0.01);
    CHECK(s.status == Status::ok);
    for (int c = 0; c < 3; ++c) CHECK(std::abs(f[c] - unit[c]) <= 1e-12 * unit[c]);
    const auto [fb, sb] = eval_with_sigma<method>(m, good * 7.5, good2, SigmaOptions{.sigma_min = -1});
    CHECK(sb.status == Status::invalid_options);
    CHECK(sb.sigma == 1.0);
    for (int c = 0; c < 3; ++c) CHECK(std::abs(fb[c] - unit[c]) <= 1e-12 * unit[c]);
}

}  // namespace

TEST_CASE("eval_with_sigma: f = 0 for rejected directions, f at the normalised directions otherwise",
          "[sigma][robustness]") {
    const Beckmann<> beckmann(0.1, Fresnel<>::dielectric(1.5));
    const AnyBsdf<> coat = Layered<double, AnyBsdf<>>(std::make_shared<const AnyBsdf<>>(Lambert<>()), 0.1, 1.5);
    for (const AnyBsdf<>& m : {AnyBsdf<>(beckmann), AnyBsdf<>(Lambert<>()), coat, glossy_over_diffuse()}) {
        check_eval_with_sigma_input<Method::analytic>(m);
        check_eval_with_sigma_input<Method::dual>(m);
        check_eval_with_sigma_input<Method::finite_difference>(m);
    }
    check_eval_with_sigma_input<Method::analytic>(beckmann);
}

TEST_CASE("clamps and fallback", "[sigma][clamp]") {
    Vec3<double> i, o;
    from_half_diff({std::atan(0.01), 0, 0.3, 0}, i, o);
    const BeckmannNdf<> narrow(0.001);
    SigmaOptions opt;
    opt.sigma_min = 0.01;
    const LocalSigma r = local_sigma(narrow, i, o, Method::dual, opt);
    CHECK(r.status == Status::clamped_min);
    CHECK(r.sigma == opt.sigma_min);
    CHECK(std::abs(std::sqrt(r.sigma2_raw) / 0.001 - 1) < 1e-10);  // the raw estimate is kept
    const BeckmannNdf<> wide(0.8);
    opt.sigma_max = 0.5;
    const LocalSigma w = local_sigma(wide, i, o, Method::analytic, opt);
    CHECK(w.status == Status::clamped_max);
    CHECK(w.sigma == 0.5);
    // k is the amplitude of the clamped Gaussian through the point: k·exp(−t²/σ²) = m.
    const double m = wide.eval(i, o).y * std::pow(make_slice_frame(i, o).cos_h, 4);
    CHECK(std::abs(w.k * std::exp(-w.t * w.t / w.sigma2) / m - 1) < 1e-12);
}

TEST_CASE("global sigma: the single-Gaussian fit", "[sigma][global]") {
    // Exact for a Beckmann NDF lobe (ln m affine in u); documented behaviour elsewhere.
    for (double alpha : {0.01, 0.05, 0.2, 0.5, 1.0}) {
        const GlobalSigma g = global_sigma(BeckmannNdf<>(alpha));
        CHECK(g.status == Status::ok);
        CHECK(std::abs(g.sigma / alpha - 1) < 1e-10);
        CHECK(std::abs(g.ln_k + std::log(3.141592653589793 * alpha * alpha)) < 1e-8);  // P22(0) = 1/(πα²)
        // The full microfacet BRDF: G2 and 1/(4 cos²θh) at θd = 0 widen the lobe slightly, by a
        // factor ≈ 1/sqrt(1 − α²) from the −ln cos²θh term (docs/math.md §6).
        const GlobalSigma b = global_sigma(Beckmann<>(alpha));
        CHECK(b.sigma > alpha);
        if (alpha <= 0.2) CHECK(std::abs(b.sigma / (alpha / std::sqrt(1 - alpha * alpha)) - 1) < 0.02);
    }
    // Lambert's slope-space lobe is (1 + u)^(−2): a finite best-fit Gaussian.
    const GlobalSigma l = global_sigma(Lambert<>());
    CHECK(l.status == Status::ok);
    CHECK(l.sigma > 0.7);
    // Bsdf measure: flat → not decreasing.
    GlobalFitOptions bsdf;
    bsdf.measure = Measure::bsdf;
    const GlobalSigma lb = global_sigma(Lambert<>(), bsdf);  // flat: the slope's sign is rounding
    CHECK((lb.status == Status::not_decreasing || lb.status == Status::clamped_max));
    CHECK(lb.sigma == bsdf.sigma_max);
    GlobalFitOptions bad;
    bad.samples = 0;
    CHECK(global_sigma(Lambert<>(), bad).status == Status::invalid_options);
}

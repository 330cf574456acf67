// σ alone (local_sigma_only, eval_with_sigma_only), the unit-direction entry (assume_unit), the
// first-order closed forms of the microfacet models (SliceDerivativeBsdf) and ndf_sigma.
//
// What is compared, each against an independent value:
//  - bit for bit, where the maths is the same: σ alone against local_sigma (dual and finite
//    differences for every model; analytic for models without a closed form), and the unit entry
//    against the normalising entry called with the directions it normalises to (every field,
//    k included), through AnyBsdf (one visit) and through the concrete models;
//  - the closed forms against the dual method (a different derivative: forward-mode through
//    eval) and against the analytic jets, for Beckmann and GGX, anisotropic, every masking, both
//    slices, both measures, double and float parameters: |σ²/σ²_dual − 1| ≤ 1e-9 and the same
//    status; f from the fused call against eval to 1e-11 (exp(−u) at u ≈ 500 rounds to u·ε_mach);
//  - ndf_sigma against the dual method on NdfLobe and against the isotropic closed forms;
//  - hostile directions: statuses, never NaN.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <type_traits>
#include <utility>
#include <vector>

#include <localsigma/localsigma.hpp>

#include "../support/analytic_models.hpp"
#include "../support/sigma_compare.hpp"

using namespace localsigma;
using localsigma::test::require_same;
using localsigma::test::require_same_sigma;
using localsigma::test::same;

namespace {

Fresnel<double> gold() { return localsigma::test::gold_fresnel(); }

std::vector<std::pair<const char*, AnyBsdf<double>>> models() { return localsigma::test::analytic_models(); }

bool has_closed_form(const AnyBsdf<double>& m) {
    return std::visit([](const auto& x) { return SliceDerivativeBsdf<std::remove_cvref_t<decltype(x)>>; }, m.variant());
}

/// Random directions: non-unit, some below the horizon, and the awkward ones.
std::vector<std::pair<Vec3<double>, Vec3<double>>> directions(std::uint64_t seed, bool hostile) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<std::pair<Vec3<double>, Vec3<double>>> dirs;
    for (int n = 0; n < 40; ++n) {
        const Vec3<double> i(u(rng), u(rng), 1.2 * u(rng) + 0.6), o(u(rng), u(rng), 1.2 * u(rng) + 0.6);
        dirs.emplace_back(i * (1 + 3 * (u(rng) + 1)), o * 0.5);
    }
    dirs.emplace_back(Vec3<double>(0, 0, 1), Vec3<double>(0, 0, 1));  // t = 0: the second-order form
    dirs.emplace_back(Vec3<double>(0.3, 0.1, 0.9), Vec3<double>(-0.3, -0.1, 0.9));
    if (hostile) {
        dirs.emplace_back(Vec3<double>(std::numeric_limits<double>::quiet_NaN(), 0, 1), Vec3<double>(0, 0, 1));
        dirs.emplace_back(Vec3<double>(0.0), Vec3<double>(0, 0, 1));
        dirs.emplace_back(Vec3<double>(1e-310, 0, 1e-310), Vec3<double>(0, 0, 1));
    }
    return dirs;
}

std::vector<SigmaOptions> option_cases() {
    std::vector<SigmaOptions> v(1);
    SigmaOptions o;
    o.slice = Slice::incident;
    o.measure = Measure::bsdf;
    v.push_back(o);
    o = {};
    o.slice = Slice::incident;
    o.sigma_min = 0.2;  // clamps many estimates
    v.push_back(o);
    o = {};
    o.sigma_min = -1;  // invalid
    v.push_back(o);
    return v;
}

const Method kMethods[] = {Method::analytic, Method::dual, Method::finite_difference};

/// A direction on the upper hemisphere with z ≥ 0.05 (t up to ~4 for a pair of them).
Vec3<double> upper_direction(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double z = 0.05 + 0.95 * u(rng), phi = 2 * 3.141592653589793 * u(rng);
    const double r = std::sqrt(1 - z * z);
    return Vec3<double>(r * std::cos(phi), r * std::sin(phi), z);
}

/// eval_with_sigma with the method chosen at run time.
template <class M>
BsdfValueAndSigma<double> eval_with_sigma_rt(const M& m, const Vec3<double>& i, const Vec3<double>& o, Method method,
                                             const CheckedSigmaOptions& c) {
    switch (method) {
        case Method::analytic:
            return eval_with_sigma<Method::analytic>(m, i, o, c);
        case Method::dual:
            return eval_with_sigma<Method::dual>(m, i, o, c);
        case Method::finite_difference:
            break;
    }
    return eval_with_sigma<Method::finite_difference>(m, i, o, c);
}

}  // namespace

TEST_CASE("sigma alone is bit for bit local_sigma where the maths is the same", "[sigma][sigma_only]") {
    for (const auto& [name, model] : models()) {
        INFO(name);
        const bool closed = has_closed_form(model);
        for (const SigmaOptions& opt : option_cases()) {
            const CheckedSigmaOptions c = opt.checked();
            for (const auto& [i, o] : directions(20261225, true)) {
                for (Method m : kMethods) {
                    if (m == Method::analytic && closed) continue;  // closed forms: the next test
                    const LocalSigma full = local_sigma(model, i, o, m, c);
                    require_same_sigma(local_sigma_only(model, i, o, m, c), full);
                    const auto fused = eval_with_sigma_only(model, i, o, m, c);
                    const auto full_fused = eval_with_sigma_rt(model, i, o, m, c);
                    require_same_sigma(fused.sigma, full_fused.sigma);
                    REQUIRE((same(fused.f.x, full_fused.f.x) && same(fused.f.y, full_fused.f.y) &&
                             same(fused.f.z, full_fused.f.z)));
                }
            }
        }
    }
    // the compile-time forms on a concrete model
    const Beckmann<double> b(BeckmannDistribution<double>{0.05, 0.3}, gold());
    const CheckedSigmaOptions c = SigmaOptions{}.checked();
    for (const auto& [i, o] : directions(7, true)) {
        require_same_sigma(local_sigma_only<Method::dual>(b, i, o, c), local_sigma<Method::dual>(b, i, o, c));
        require_same_sigma(local_sigma_only<Method::finite_difference>(b, i, o, c),
                           local_sigma<Method::finite_difference>(b, i, o, c));
    }
}

TEST_CASE("the unit entry is bit for bit the normalising entry on the normalised directions", "[sigma][sigma_only]") {
    for (const auto& [name, model] : models()) {
        INFO(name);
        for (const SigmaOptions& opt : option_cases()) {
            const CheckedSigmaOptions c = opt.checked();
            for (const auto& [i0, o0] : directions(99, false)) {
                Vec3<double> i = i0, o = o0;
                // what the normalising entry does (two-sided for the glass; the status is not needed)
                detail::prepare_direction(i, true);
                detail::prepare_direction(o, true);
                for (Method m : kMethods) {
                    require_same(local_sigma(assume_unit, model, i, o, m, c), local_sigma(model, i0, o0, m, c));
                    const SigmaOnly a = local_sigma_only(assume_unit, model, i, o, m, c);
                    const SigmaOnly b = local_sigma_only(model, i0, o0, m, c);
                    REQUIRE(a.status == b.status);
                    REQUIRE(same(a.sigma, b.sigma));
                    REQUIRE(same(a.sigma2_raw, b.sigma2_raw));
                    const auto fa = eval_with_sigma_only(assume_unit, model, i, o, m, c);
                    const auto fb = eval_with_sigma_only(model, i0, o0, m, c);
                    REQUIRE((same(fa.f.x, fb.f.x) && same(fa.f.y, fb.f.y) && same(fa.f.z, fb.f.z)));
                }
                const auto e = eval_with_sigma(assume_unit, model, i, o, c);
                const auto g = eval_with_sigma(model, i0, o0, c);
                require_same(e.sigma, g.sigma);
                REQUIRE((same(e.f.x, g.f.x) && same(e.f.y, g.f.y) && same(e.f.z, g.f.z)));
            }
        }
    }
}

namespace {

/// The closed form (local_sigma_only, analytic) against the dual method and the jets.
template <class M>
void check_closed_form(const M& model, const SigmaOptions& opt, std::uint64_t seed, int& compared) {
    static_assert(SliceDerivativeBsdf<M>);
    const CheckedSigmaOptions c = opt.checked();
    std::mt19937_64 rng(seed);
    for (int n = 0; n < 400; ++n) {
        const Vec3<double> i = upper_direction(rng), o = upper_direction(rng);
        const SigmaOnly a = local_sigma_only<Method::analytic>(model, i, o, c);
        const LocalSigma d = local_sigma<Method::dual>(model, i, o, c);
        const LocalSigma j = local_sigma<Method::analytic>(model, i, o, c);
        INFO("i = (" << i.x << ", " << i.y << ", " << i.z << "), o = (" << o.x << ", " << o.y << ", " << o.z << ")");
        REQUIRE(a.status == d.status);
        REQUIRE(std::isfinite(a.sigma));
        if (d.status == Status::zero_value || d.status == Status::non_finite) continue;
        if (std::abs(d.sigma2_raw) > 1e6) continue;  // g′ ≈ 0: the ratio is ill-conditioned
        INFO("sigma2 closed " << a.sigma2_raw << " dual " << d.sigma2_raw << " jets " << j.sigma2_raw << " slice "
                              << int(opt.slice) << " measure " << int(opt.measure));
        REQUIRE(std::abs(a.sigma2_raw / d.sigma2_raw - 1) <= 1e-9);
        REQUIRE(std::abs(a.sigma2_raw / j.sigma2_raw - 1) <= 1e-9);
        const auto fused = eval_with_sigma_only<Method::analytic>(model, i, o, c);
        using T = std::remove_cvref_t<decltype(model.distribution.alpha_x)>;
        const Rgb<double> f = vec_cast<double>(model.eval(vec_cast<T>(i), vec_cast<T>(o)));
        if constexpr (std::is_same_v<T, double>) {
            INFO("f = " << f.x << " fused " << fused.f.x);
            REQUIRE(std::abs(fused.f.x - f.x) <= 1e-11 * f.x);  // exp(−u) with u up to ~500: relative rounding u·ε_mach
            REQUIRE(std::abs(fused.f.z - f.z) <= 1e-11 * f.z);
        }
        ++compared;
    }
    // t = 0: the second-order form, the jets' own result
    const Vec3<double> n(0, 0, 1);
    require_same_sigma(local_sigma_only<Method::analytic>(model, n, n, c),
                       local_sigma<Method::analytic>(model, n, n, c));
}

}  // namespace

TEST_CASE("the microfacet closed forms agree with the dual method", "[sigma][sigma_only][closed_form]") {
    int compared = 0;
    for (Slice slice : {Slice::difference, Slice::incident})
        for (Measure measure : {Measure::slope, Measure::bsdf}) {
            SigmaOptions opt;
            opt.slice = slice;
            opt.measure = measure;
            opt.sigma_max = 1e3;
            for (Masking mk : {Masking::height_correlated, Masking::separable, Masking::none}) {
                check_closed_form(Beckmann<double>(BeckmannDistribution<double>{0.05, 0.3}, gold(), mk), opt, 1,
                                  compared);
                check_closed_form(Ggx<double>(GgxDistribution<double>{0.4, 0.15}, Fresnel<double>::dielectric(1.5), mk),
                                  opt, 2, compared);
            }
            check_closed_form(Beckmann<float>(BeckmannDistribution<float>{0.25f, 0.125f},
                                              Fresnel<float>::schlick(Rgb<float>(0.9f, 0.6f, 0.3f))),
                              opt, 3, compared);
            check_closed_form(Ggx<float>(0.3f, Fresnel<float>::dielectric(1.33f)), opt, 4, compared);
            check_closed_form(BeckmannNdf<double>(BeckmannDistribution<double>{0.2, 0.05}), opt, 5, compared);
            check_closed_form(GgxNdf<double>(0.35), opt, 6, compared);
        }
    CHECK(compared > 10000);  // most configurations have a fitted σ to compare
}

TEST_CASE("ndf_sigma: the NDF's sigma in closed form", "[sigma][closed_form]") {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const BeckmannDistribution<double> beckmann{0.3, 0.08};
    const GgxDistribution<double> ggx{0.15, 0.45};
    for (Measure measure : {Measure::slope, Measure::bsdf}) {
        SigmaOptions opt;
        opt.measure = measure;
        opt.sigma_max = 1e3;
        for (int n = 0; n < 300; ++n) {
            HalfDiff hd{std::atan(3 * u(rng)), 6.283185307179586 * u(rng), 1.2 * u(rng), 6.283185307179586 * u(rng)};
            Vec3<double> i, o;
            from_half_diff(hd, i, o);
            if (!(i.z > 0.02 && o.z > 0.02)) continue;
            const Vec3<double> h = half_vector(i, o);
            const LocalSigma db = local_sigma<Method::dual>(BeckmannNdf<double>(beckmann), i, o, opt);
            const SigmaOnly cb = ndf_sigma(beckmann, h, opt);
            // D underflows where the dual method sees f = 0 (zero_value); the closed form needs no value
            if (db.status != Status::zero_value) REQUIRE(cb.status == db.status);
            if (db.ok()) REQUIRE(std::abs(cb.sigma2_raw / db.sigma2_raw - 1) <= 1e-9);
            const LocalSigma dg = local_sigma<Method::dual>(GgxNdf<double>(ggx), i, o, opt);
            const SigmaOnly cg = ndf_sigma(ggx, h, opt);
            if (dg.status != Status::zero_value) REQUIRE(cg.status == dg.status);
            if (dg.ok()) REQUIRE(std::abs(cg.sigma2_raw / dg.sigma2_raw - 1) <= 1e-9);
        }
    }
    // isotropic, slope measure: σ = α (Beckmann) and σ² = (α² + t²)/2 (GGX) at every h
    for (double t : {0.0, 1e-8, 0.3, 2.0, 10.0}) {
        const Vec3<double> h(t / std::sqrt(1 + t * t), 0, 1 / std::sqrt(1 + t * t));
        CHECK(std::abs(ndf_sigma(BeckmannDistribution<double>{0.2, 0.2}, h).sigma / 0.2 - 1) <= 1e-14);
        CHECK(std::abs(ndf_sigma(GgxDistribution<double>{0.2, 0.2}, h).sigma2_raw / ((0.04 + t * t) / 2) - 1) <= 1e-12);
    }
    // bsdf measure past its validity (2α² > 1 + t²), and hostile half vectors: statuses, never NaN
    SigmaOptions bsdf;
    bsdf.measure = Measure::bsdf;
    const SigmaOnly nd = ndf_sigma(BeckmannDistribution<double>{0.9, 0.9}, Vec3<double>(0, 0, 1), bsdf);
    CHECK(nd.status == Status::not_decreasing);
    CHECK(nd.sigma == bsdf.sigma_max);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    CHECK(ndf_sigma(beckmann, Vec3<double>(nan, 0, 1)).status == Status::invalid_direction);
    CHECK(ndf_sigma(beckmann, Vec3<double>(0.0)).status == Status::invalid_direction);
    CHECK(ndf_sigma(ggx, Vec3<double>(0.1, 0, -1)).status == Status::below_horizon);
    SigmaOptions bad;
    bad.sigma_min = 0;
    CHECK(ndf_sigma(ggx, Vec3<double>(0, 0, 1), bad).status == Status::invalid_options);
}

TEST_CASE("sigma alone on hostile directions: statuses and never NaN", "[sigma][sigma_only]") {
    const Ggx<double> ggx(0.2, Fresnel<double>::dielectric(1.5));
    const CheckedSigmaOptions c = SigmaOptions{}.checked();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    CHECK(local_sigma_only(ggx, Vec3<double>(nan, 0, 1), Vec3<double>(0, 0, 1), c).status == Status::invalid_direction);
    CHECK(local_sigma_only(ggx, Vec3<double>(0.0), Vec3<double>(0, 0, 1), c).status == Status::invalid_direction);
    CHECK(local_sigma_only(ggx, Vec3<double>(0.3, 0, -1), Vec3<double>(0, 0, 1), c).status == Status::below_horizon);
    CHECK(local_sigma_only(assume_unit, ggx, Vec3<double>(0.6, 0, -0.8), Vec3<double>(0, 0, 1), c).status ==
          Status::below_horizon);
    const auto fused = eval_with_sigma_only(ggx, Vec3<double>(0.3, 0, -1), Vec3<double>(0, 0, 1), c);
    CHECK(fused.f.x == 0);
#ifdef NDEBUG
    // a violated precondition in a release build (the debug build asserts): a status, not NaN
    const SigmaOnly s = local_sigma_only(assume_unit, ggx, Vec3<double>(nan, 0, 1), Vec3<double>(0, 0, 1), c);
    CHECK(s.status == Status::non_finite);
    CHECK(s.sigma == SigmaOptions{}.sigma_max);
#endif
}

TEST_CASE("the CTD closed form agrees with the dual method", "[sigma][sigma_only][closed_form][ctd]") {
    // every preset (plastic diffuse, conductors, diffraction on), and a plain EPD without diffraction
    static_assert(SliceDerivativeBsdf<Ctd<double>> && SliceDerivativeBsdf<Ctd<float>>);
    std::vector<Ctd<double>> models;
    models.emplace_back(ctd_presets::glossy_plastic<double>());
    models.emplace_back(ctd_presets::polished_aluminium<double>());
    models.emplace_back(ctd_presets::satin_gold<double>());
    CtdParams<double> plain;
    plain.beta = 0.2;
    plain.p = 1.6;
    plain.masking = Masking::separable;
    models.emplace_back(plain);
    int compared = 0;
    for (Slice slice : {Slice::difference, Slice::incident})
        for (Measure measure : {Measure::slope, Measure::bsdf}) {
            SigmaOptions opt;
            opt.slice = slice;
            opt.measure = measure;
            opt.sigma_max = 1e3;
            const CheckedSigmaOptions c = opt.checked();
            std::mt19937_64 rng(11);
            for (const Ctd<double>& m : models)
                for (int n = 0; n < 300; ++n) {
                    const Vec3<double> i = upper_direction(rng), o = upper_direction(rng);
                    const SigmaOnly a = local_sigma_only<Method::analytic>(m, i, o, c);
                    const LocalSigma d = local_sigma<Method::dual>(m, i, o, c);
                    INFO("slice " << int(slice) << " measure " << int(measure) << " i = (" << i.x << ", " << i.y << ", "
                                  << i.z << "), o = (" << o.x << ", " << o.y << ", " << o.z << ")");
                    REQUIRE(a.status == d.status);
                    REQUIRE(std::isfinite(a.sigma));
                    if (!d.ok() || std::abs(d.sigma2_raw) > 1e6) continue;
                    INFO("sigma2 closed " << a.sigma2_raw << " dual " << d.sigma2_raw);
                    REQUIRE(std::abs(a.sigma2_raw / d.sigma2_raw - 1) <= 1e-9);
                    const auto fused = eval_with_sigma_only<Method::analytic>(m, i, o, c);
                    const Rgb<double> f = m.eval(i, o);
                    REQUIRE(std::abs(fused.f.x - f.x) <= 1e-11 * f.x);
                    REQUIRE(std::abs(fused.f.z - f.z) <= 1e-11 * f.z);
                    ++compared;
                }
        }
    CHECK(compared > 3000);
}

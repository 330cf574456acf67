// The principled BSDF (bsdf/principled.hpp): each lobe alone against its formula written out here
// from Burley 2012/2015 and pbrt-v3's disney.cpp (independently of the model's code), the sum of
// the lobes, sampling against the pdf (χ², family-wise 1 %), reciprocity, furnace bounds stated per
// parameter set, the clearcoat's σ at i = o in closed form, the three σ methods on random
// parameter sets, never NaN, and the JSON reader's errors. docs/principled.md.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <localsigma/bsdf/any.hpp>
#include <localsigma/bsdf/principled.hpp>
#include <localsigma/io/material_json.hpp>
#include <localsigma/localsigma.hpp>

#include "../support/chi2_family.hpp"
#include "../support/method_agreement.hpp"
#include "../support/test_support.hpp"

using namespace localsigma;
using lstest::V3;

namespace {
constexpr double kPi = std::numbers::pi;

double schlick_w(double c) { return std::pow(1 - c, 5); }
double luminance_y(const Rgb<double>& c) { return 0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z; }
double fr_dielectric(double c, double eta) {
    const double s2 = (1 - c * c) / (eta * eta);
    if (s2 >= 1) return 1;
    const double t = std::sqrt(1 - s2);
    const double rs = (c - eta * t) / (c + eta * t), rp = (eta * c - t) / (eta * c + t);
    return 0.5 * (rs * rs + rp * rp);
}

/// The principled model's value at (i, o) above the surface, written out from the formulas of
/// docs/principled.md (pbrt-v3 disney.cpp, Burley 2012 and 2015), channel k.
double reference_f(const PrincipledParams<double>& p, const V3& i, const V3& o, int k, unsigned lobes = 31) {
    const V3 h = lstest::unit(i + o);
    const double ci = i.z, co = o.z, cd = lstest::dot3(i, h);
    const Rgb<double> c = p.base_color;
    const double lum = luminance_y(c);
    const double tint = lum > 0 ? c[k] / lum : 1.0;
    const double wd = (1 - p.metallic) * (1 - p.specular_transmission);
    const double Fi = schlick_w(ci), Fo = schlick_w(co), Fd = schlick_w(cd);
    double f = 0;
    if (lobes & 1) {
        const double rr = 2 * p.roughness * cd * cd;
        f += wd * c[k] / kPi * ((1 - Fo / 2) * (1 - Fi / 2) + rr * (Fo + Fi + Fo * Fi * (rr - 1)));
    }
    if (lobes & 2) f += wd * p.sheen * ((1 - p.sheen_tint) + p.sheen_tint * tint) * Fd;
    if (lobes & 4) {
        const double aspect = std::sqrt(1 - 0.9 * p.anisotropic);
        const double ax = std::max(0.001, p.roughness * p.roughness / aspect),
                     ay = std::max(0.001, p.roughness * p.roughness * aspect);
        const double g = 1 / ((1 + lstest::ref::ggx_lambda(i, ax, ay)) * (1 + lstest::ref::ggx_lambda(o, ax, ay)));
        const double r0_ior = std::pow((p.ior - 1) / (p.ior + 1), 2);
        const double spec = p.specular < 0 ? r0_ior / 0.08 : p.specular;
        const double eta_s = p.specular < 0 ? p.ior : (1 + std::sqrt(0.08 * spec)) / (1 - std::sqrt(0.08 * spec));
        const double c0 =
            (1 - p.metallic) * 0.08 * spec * ((1 - p.specular_tint) + p.specular_tint * tint) + p.metallic * c[k];
        const double F = (1 - p.metallic) * fr_dielectric(cd, eta_s) + p.metallic * (c0 + (1 - c0) * Fd);
        f += lstest::ref::ggx_D(h, ax, ay) * g * F / (4 * ci * co);
    }
    if (lobes & 8) {
        const double a = 0.1 * (1 - p.clearcoat_gloss) + 0.001 * p.clearcoat_gloss, a2 = a * a;
        const double d = (a2 - 1) / (kPi * std::log(a2) * (1 + (a2 - 1) * h.z * h.z));
        auto sg = [](double x) { return 1 / (x + std::sqrt(0.0625 + x * x - 0.0625 * x * x)); };
        f += 0.25 * p.clearcoat * (0.04 + 0.96 * Fd) * d * sg(ci) * sg(co);
    }
    return f;
}

/// Parameter sets that reach every lobe and its corners.
std::vector<std::pair<std::string, PrincipledParams<double>>> param_sets() {
    std::vector<std::pair<std::string, PrincipledParams<double>>> s;
    s.emplace_back("defaults", PrincipledParams<double>{});
    s.emplace_back("car paint: clearcoat over metallic", PrincipledParams<double>{.base_color = {0.6, 0.05, 0.05},
                                                                                  .metallic = 0.9,
                                                                                  .roughness = 0.35,
                                                                                  .clearcoat = 1,
                                                                                  .clearcoat_gloss = 0.9});
    s.emplace_back("velvet: sheen, rough dielectric", PrincipledParams<double>{.base_color = {0.2, 0.5, 0.8},
                                                                               .roughness = 0.9,
                                                                               .specular = 0.3,
                                                                               .specular_tint = 0.6,
                                                                               .sheen = 1,
                                                                               .sheen_tint = 0.7});
    s.emplace_back(
        "brushed metal: anisotropic",
        PrincipledParams<double>{
            .base_color = {0.9, 0.7, 0.3}, .metallic = 1, .roughness = 0.3, .anisotropic = 0.8, .specular_tint = 0.5});
    s.emplace_back("half metallic, every lobe", PrincipledParams<double>{.base_color = {0.7, 0.4, 0.2},
                                                                         .metallic = 0.5,
                                                                         .roughness = 0.2,
                                                                         .anisotropic = 0.3,
                                                                         .specular = 0.8,
                                                                         .specular_tint = 0.3,
                                                                         .sheen = 0.5,
                                                                         .clearcoat = 0.5,
                                                                         .clearcoat_gloss = 0.2});
    return s;
}

V3 random_upper(lstest::Rng& rng, double zmin = 0.05) {
    for (;;) {
        const V3 v = lstest::uniform_hemisphere(rng);
        if (v.z > zmin) return v;
    }
}

}  // namespace

TEST_CASE("principled: each lobe alone and their sum against the formulas written out", "[principled]") {
    lstest::Rng rng(29001);
    for (const auto& [name, p] : param_sets()) {
        const Principled<double> m(p);
        INFO(name);
        for (int n = 0; n < 200; ++n) {
            const V3 i = random_upper(rng), o = random_upper(rng);
            const Rgb<double> all = m.eval(i, o);
            for (int k = 0; k < 3; ++k) {
                CHECK(all[k] == Approx(reference_f(p, i, o, k)).epsilon(1e-12));
                CHECK(m.only(PrincipledLobe::diffuse).eval(i, o)[k] ==
                      Approx(reference_f(p, i, o, k, 1)).epsilon(1e-12));
                CHECK(m.only(PrincipledLobe::sheen).eval(i, o)[k] ==
                      Approx(reference_f(p, i, o, k, 2)).epsilon(1e-12).margin(1e-300));
                CHECK(m.specular_term(i, o)[k] == Approx(reference_f(p, i, o, k, 4)).epsilon(1e-12));
                CHECK(m.clearcoat_term(i, o)[k] == Approx(reference_f(p, i, o, k, 8)).epsilon(1e-12).margin(1e-300));
                CHECK(m.diffuse_term(i, o)[k] + m.specular_term(i, o)[k] + m.clearcoat_term(i, o)[k] ==
                      Approx(all[k]).epsilon(1e-13));
            }
            // from inside, the reflection lobes are mirrored (pbrt-v3's |cos θ|) when it transmits
            CHECK(m.eval(-i, -o).x == 0);  // no transmission: one-sided
        }
    }
}

TEST_CASE("principled: defaults are pbrt-v3's and specular follows ior", "[principled]") {
    const Principled<double> m;
    const auto& p = m.params();
    CHECK(p.base_color.x == 0.5);
    CHECK(p.roughness == 0.5);
    CHECK(p.sheen_tint == 0.5);
    CHECK(p.clearcoat_gloss == 1);
    CHECK(p.ior == 1.5);
    CHECK(p.specular == Approx(0.5).epsilon(1e-14));  // 0.08·0.5 = 0.04 = ((1.5 − 1)/(1.5 + 1))²
    CHECK(m.specular_eta() == 1.5);
    CHECK(m.transmission_eta() == 0);
    // an explicit specular sets the reflection's index: 0.08·s = ((η − 1)/(η + 1))²
    const Principled<double> s(PrincipledParams<double>{.specular = 0.9});
    const double r0 = std::pow((s.specular_eta() - 1) / (s.specular_eta() + 1), 2);
    CHECK(r0 == Approx(0.072).epsilon(1e-13));
    // anisotropic: αx = r²/√(1 − 0.9a), αy = r²·√(1 − 0.9a), floored at 0.001
    const Principled<double> a(PrincipledParams<double>{.roughness = 0.4, .anisotropic = 1});
    CHECK(a.specular_lobe().distribution.alpha_x == Approx(0.16 / std::sqrt(0.1)).epsilon(1e-14));
    CHECK(a.specular_lobe().distribution.alpha_y == Approx(0.16 * std::sqrt(0.1)).epsilon(1e-14));
    const Principled<double> z(PrincipledParams<double>{.roughness = 0});
    CHECK(z.specular_lobe().distribution.alpha_x == 0.001);
    CHECK(z.clearcoat_alpha() == Approx(0.001));
}

TEST_CASE("principled: the transmission is the rough dielectric's Walter lobe times strans sqrt(c)", "[principled]") {
    const PrincipledParams<double> p{
        .base_color = {0.9, 0.6, 0.3}, .roughness = 0.4, .specular_transmission = 0.8, .ior = 1.45};
    const Principled<double> m(p);
    REQUIRE(m.transmission_eta() == 1.45);
    const auto& d = m.specular_lobe().distribution;
    const RoughDielectric<double> walter(d.alpha_x, d.alpha_y, 1.45, MicrofacetDistribution::ggx, Masking::separable,
                                         MultipleScattering::off);
    lstest::Rng rng(29002);
    int through = 0;
    for (int n = 0; n < 300; ++n) {
        const V3 i = random_upper(rng);
        V3 o = random_upper(rng);
        o.z = -o.z;
        const Rgb<double> f = m.eval(i, o), w = walter.eval(i, o);
        for (int k = 0; k < 3; ++k) CHECK(f[k] == Approx(0.8 * std::sqrt(p.base_color[k]) * w[k]).epsilon(1e-14));
        // from inside out as well
        const Rgb<double> back = m.eval(o, i), wb = walter.eval(o, i);
        CHECK(back.y == Approx(0.8 * std::sqrt(0.6) * wb.y).epsilon(1e-14));
        through += f.y > 0;
        // both below: the reflection lobes mirrored, and so are their lobe views
        CHECK(m.eval(-i, V3(-o.x, -o.y, o.z)).y == Approx(m.eval(i, V3(o.x, o.y, -o.z)).y).epsilon(1e-14));
        const V3 up(o.x, o.y, -o.z);
        CHECK(lobe_roughness(m, -i, -up) == lobe_roughness(m, i, up));
        CHECK(local_lobes(m, -i, -up).size() == local_lobes(m, i, up).size());
    }
    CHECK(through > 40);  // (random pairs: most do not refract into each other)
}

TEST_CASE("principled: reciprocity of the reflection lobes, f(i, o) = f(o, i)", "[principled]") {
    lstest::Rng rng(29003);
    for (const auto& [name, p] : param_sets()) {
        const Principled<double> m(p);
        for (int n = 0; n < 300; ++n) {
            const V3 i = random_upper(rng, 0.01), o = random_upper(rng, 0.01);
            const Rgb<double> a = m.eval(i, o), b = m.eval(o, i);
            for (int k = 0; k < 3; ++k) CHECK(a[k] == Approx(b[k]).epsilon(1e-12));
        }
    }
}

TEST_CASE("principled: sample() matches pdf() (chi-square), pdf integrates to at most 1", "[principled][sampling]") {
    // 9 cases, N = 10⁵ samples each over direction cells of the upper hemisphere (and the lower one
    // for transmission) + one rejection cell; family-wise level 1 % (Šidák); fixed seeds.
    struct Case {
        std::string name;
        PrincipledParams<double> p;
        double theta_i;
    };
    std::vector<Case> cases;
    double th[] = {30, 60, 10, 75, 45};
    int k = 0;
    for (const auto& [name, p] : param_sets()) cases.push_back({name, p, th[k++]});
    cases.push_back({"glass: specular transmission 1",
                     PrincipledParams<double>{.base_color = {1, 1, 1}, .roughness = 0.3, .specular_transmission = 1},
                     40});
    cases.push_back({"tinted glass over a diffuse share",
                     PrincipledParams<double>{.base_color = {0.8, 0.9, 0.6},
                                              .roughness = 0.5,
                                              .clearcoat = 0.5,
                                              .clearcoat_gloss = 0.5,  // (α 0.001 is too sharp for these cells)
                                              .specular_transmission = 0.6,
                                              .ior = 1.33},
                     65});
    cases.push_back(
        {"glossy clearcoat alone over black",
         PrincipledParams<double>{.base_color = {0, 0, 0}, .roughness = 1, .clearcoat = 1, .clearcoat_gloss = 0.6},
         20});
    cases.push_back({"glass seen from inside",
                     PrincipledParams<double>{.base_color = {0.9, 0.9, 1},
                                              .roughness = 0.4,
                                              .sheen = 0.5,
                                              .clearcoat = 0.3,
                                              .clearcoat_gloss = 0.3,
                                              .specular_transmission = 0.7},
                     -35});  // (θi < 0: i below the surface)
    std::vector<lstest::Chi2Case> family;
    std::vector<Principled<double>> models;
    for (const Case& c : cases) models.emplace_back(c.p);
    for (std::size_t n = 0; n < cases.size(); ++n) {
        V3 i = lstest::spherical(std::abs(cases[n].theta_i) * kPi / 180, 0.3);
        if (cases[n].theta_i < 0) i.z = -i.z;
        const bool two_sided = cases[n].p.specular_transmission > 0;
        family.push_back({cases[n].name, [&, n, i, two_sided](double& total) {
                              if (two_sided) {
                                  lstest::SphereBinning bins{lstest::DirectionBinning{24, 24, 12}};
                                  return lstest::checked_sampling_chi2(models[n], i, bins, 100000, 29100 + n, total);
                              }
                              return lstest::checked_sampling_chi2(models[n], i, lstest::DirectionBinning{24, 24, 12},
                                                                   100000, 29100 + n, total);
                          }});
    }
    lstest::check_chi2_family(family);
}

TEST_CASE("principled: furnace bounds, stated per parameter set", "[principled][furnace]") {
    // Albedo ∫ f |cos θo| dω by stratified cosine-weighted (upper) and uniform (lower) quadrature,
    // 4·10⁴ directions per θi, independent of the model's sampler. The bounds:
    //  - a white metal (metallic 1): ≤ 1 (single-scattering GGX, F ≤ 1, masking ≤ 1);
    //  - the clearcoat alone at weight 1: ≤ ¼ (F ≤ 1, GTR1 normalised, masking ≤ 1, times ¼);
    //  - white glass (specular_transmission 1): ≤ 1 (Walter's single scattering, F + (1 − F));
    //  - the white diffuse with retro-reflection at roughness 1: exactly 1 − 1/42 + 5r/84 at normal
    //    incidence (below), and ≤ 1.6 at grazing — Burley's retro-reflection adds energy there by
    //    design (Burley 2012, §5.3; measured: 1.28 at θi = 80°, 1.52 at 89°).
    struct Bound {
        std::string name;
        PrincipledParams<double> p;
        unsigned lobes;
        double bound;
    };
    const std::vector<Bound> bounds = {
        {"white metal r 0.3", {.base_color = {1, 1, 1}, .metallic = 1, .roughness = 0.3}, 31, 1.0},
        {"white metal r 1", {.base_color = {1, 1, 1}, .metallic = 1, .roughness = 1}, 31, 1.0},
        {"clearcoat alone", {.clearcoat = 1, .clearcoat_gloss = 0.5}, 8, 0.25},
        {"white glass", {.base_color = {1, 1, 1}, .roughness = 0.4, .specular_transmission = 1}, 31, 1.0},
        {"white diffuse r 1", {.base_color = {1, 1, 1}, .roughness = 1}, 1, 1.6},
    };
    const auto albedo = [](const Principled<double>& m, double theta) {
        const V3 i = lstest::spherical(theta * kPi / 180, 0.2);
        const int n = 200;
        double sum = 0;
        for (int a = 0; a < n; ++a)
            for (int c = 0; c < n; ++c) {
                const double u1 = (a + 0.5) / n, u2 = (c + 0.5) / n;
                const V3 o = sample_cosine_hemisphere(u1, u2);
                if (o.z > 0) sum += m.eval(i, o).y * kPi;  // f cos / (cos/π)
                if (m.transmission_eta() > 0) {            // the lower hemisphere, uniform in z
                    const double z = u1, r = std::sqrt(1 - z * z), phi = 2 * kPi * u2;
                    sum += m.eval(i, V3(r * std::cos(phi), r * std::sin(phi), -z)).y * z * 2 * kPi;
                }
            }
        return sum / (n * n);
    };
    for (const Bound& b : bounds) {
        const Principled<double> m = Principled<double>(b.p).only(std::uint8_t(b.lobes));
        double worst = 0;
        for (double theta : {0.0, 30.0, 60.0, 80.0, 89.0}) {
            const double a = albedo(m, theta);
            INFO(b.name << " theta_i " << theta << ": albedo " << a);
            CHECK(a <= b.bound * 1.01);  // 1 % for the quadrature of peaked lobes
            worst = std::max(worst, a);
        }
        CHECK(worst > 0.05 * b.bound);  // the lobe is there at all
    }
    // At normal incidence F_S(cos θi) = 0 and cos²θd = (1 + cos θo)/2, so the diffuse family's
    // albedo is ∫(1 − F_S/2)cos dω/π + ∫r(1 + c)F_S cos dω/π = 1 − 1/42 + 5r/84
    // (2∫(1 − c)⁵c dc = 1/21, 2∫(1 − c)⁵c² dc = 1/84).
    for (double r : {0.0, 0.5, 1.0}) {
        const Principled<double> m =
            Principled<double>(PrincipledParams<double>{.base_color = {1, 1, 1}, .roughness = r})
                .only(PrincipledLobe::diffuse);
        CHECK(albedo(m, 0.0) == Approx(1 - 1.0 / 42 + 5 * r / 84).epsilon(1e-3));  // (the quadrature: 4e-4)
    }
}

TEST_CASE("principled: the clearcoat's sigma at i = o in closed form", "[principled][sigma]") {
    // At i = o = h the difference slice moves h with θd = 0: cos θi = cos θo = cos θh = c and
    // m = f·c⁴ = K·D_GTR1(c)·c⁴·g(c)², D_GTR1·c⁴ ∝ 1/((α² + u)(1 + u)), u = tan²θh, g = pbrt-v3's
    // smithG_GGX at α = ¼. With dc/du = −c³/2:
    //   d ln m/du = −1/(α² + u) − 1/(1 + u) + 2·(d ln g/dc)·(−c³/2),
    //   d ln g/dc = −(1 + (1 − a)c/√(a + (1 − a)c²))/(c + √(a + (1 − a)c²)), a = 1/16,
    // and σ² = −1/(d ln m/du). The NDF factor alone gives σ² = 1/(1/(1 + u) + 1/(α² + u)).
    for (double gloss : {0.0, 0.5, 0.9}) {
        const Principled<double> m =
            Principled<double>(PrincipledParams<double>{.clearcoat = 1, .clearcoat_gloss = gloss})
                .only(PrincipledLobe::clearcoat);
        const double al = m.clearcoat_alpha(), a2 = al * al;
        for (double theta_h : {0.01, 0.05, 0.2, 0.5, 0.9}) {
            const V3 v = lstest::spherical(theta_h, 0.4);
            const double c = v.z, u = (1 - c * c) / (c * c);
            const double a = 1.0 / 16, q = std::sqrt(a + (1 - a) * c * c);
            const double dlng = -(1 + (1 - a) * c / q) / (c + q);
            const double g1 = -1 / (a2 + u) - 1 / (1 + u) + 2 * dlng * (-c * c * c / 2);
            for (Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
                const LocalSigma s = local_sigma(m, v, v, method);
                INFO("gloss " << gloss << " theta_h " << theta_h << " method " << to_string(method));
                REQUIRE(s.status == Status::ok);
                CHECK(s.sigma2 == Approx(-1 / g1).epsilon(method == Method::finite_difference ? 1e-6 : 1e-10));
            }
        }
    }
}

TEST_CASE("principled: analytic, dual and finite-difference sigma agree on random parameter sets",
          "[principled][sigma]") {
    lstest::Rng rng(29004);
    int compared = 0, transmitted = 0;
    for (int set = 0; set < 24; ++set) {
        PrincipledParams<double> p;
        p.base_color = {rng.uniform(), rng.uniform(), rng.uniform()};
        p.metallic = rng.uniform();
        p.roughness = 0.05 + 0.95 * rng.uniform();
        p.anisotropic = rng.uniform();
        p.specular = set % 3 == 0 ? -1 : rng.uniform();
        p.specular_tint = rng.uniform();
        p.sheen = rng.uniform();
        p.sheen_tint = rng.uniform();
        p.clearcoat = rng.uniform();
        p.clearcoat_gloss = rng.uniform();
        p.specular_transmission = set % 2 == 0 ? rng.uniform() : 0.0;
        p.ior = 1.1 + rng.uniform();
        const Principled<double> m(p);
        for (Slice slice : {Slice::difference, Slice::incident})
            for (int n = 0; n < 30; ++n) {
                V3 i = random_upper(rng, 0.1);
                V3 o = random_upper(rng, 0.1);
                if (m.transmission_eta() > 0 && n % 3 == 0) o.z = -o.z;
                if (m.transmission_eta() > 0 && n % 3 == 1) {  // both below: the mirrored lobes
                    i.z = -i.z;
                    o.z = -o.z;
                }
                SigmaOptions opt;
                opt.slice = slice;
                const LocalSigma a = local_sigma(m, i, o, Method::analytic, opt);
                const LocalSigma d = local_sigma(m, i, o, Method::dual, opt);
                const LocalSigma f = local_sigma(m, i, o, Method::finite_difference, opt);
                for (const LocalSigma* s : {&a, &d, &f}) {
                    CHECK_FALSE(std::isnan(s->sigma));
                    CHECK_FALSE(std::isnan(s->sigma2_raw));
                }
                if (a.status != Status::ok) continue;
                INFO("set " << set << " slice " << int(slice) << " t " << a.t);
                REQUIRE(d.status == Status::ok);
                CHECK(std::abs(a.sigma2 - d.sigma2) <= 1e-9 * d.sigma2);
                if (f.status == Status::ok) CHECK(std::abs(f.sigma2 - d.sigma2) <= 1e-4 * d.sigma2);
                ++compared;
                transmitted += i.z * o.z < 0;
            }
    }
    CHECK(compared > 1000);
    CHECK(transmitted > 50);
}

TEST_CASE("principled: bad input gives 0, nullopt or a status, never NaN", "[principled][robustness]") {
    const Principled<double> m(param_sets()[4].second);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const V3 n(0, 0, 1);
    CHECK(m.eval(n, V3(0, 0, -1)).y == 0);                            // below, no transmission
    CHECK(m.eval(n, n).y > 0);                                        // h = n
    CHECK(std::isfinite(m.eval(V3(1, 0, 1e-9), V3(-1, 0, 1e-9)).y));  // grazing
    CHECK(local_sigma(m, V3(nan, 0, 1), n).status == Status::invalid_direction);
    CHECK(local_sigma(m, n, V3(0.1, 0, -1)).status == Status::below_horizon);
    const LocalSigma at_n = local_sigma(m, n, n);
    CHECK(at_n.ok());
    CHECK_FALSE(std::isnan(at_n.sigma));
    CHECK_FALSE(m.sample(V3(0, 0, -1), 0.3, 0.3, 0.3).has_value());
    CHECK(m.pdf(n, V3(0, 0, -1)) == 0);
}

TEST_CASE("principled: the JSON description and its errors", "[principled][io]") {
    const AnyBsdf<double> m = parse_material(
        R"({"type":"principled","base_color":[0.6,0.05,0.05],"metallic":0.9,"roughness":0.35,"clearcoat":1,"clearcoat_gloss":0.9})");
    const Principled<double> ref(param_sets()[1].second);
    const V3 i = lstest::unit(V3(0.3, 0.1, 1)), o = lstest::unit(V3(-0.2, 0.2, 1));
    CHECK(m.eval(i, o).x == ref.eval(i, o).x);
    CHECK(parse_material(R"({"type":"principled"})").eval(i, o).y == Principled<double>().eval(i, o).y);
    const std::vector<std::pair<std::string, std::string>> bad = {
        {R"({"type":"principled","metallic":1.5})", "material.metallic: expected a number in [0, 1], got 1.5"},
        {R"({"type":"principled","roughness":-0.1})", "material.roughness: expected a number in [0, 1]"},
        {R"({"type":"principled","ior":1})", "material.ior: expected a number in (1, 4]"},
        {R"({"type":"principled","base_color":[0.5,0.5]})", "material.base_color"},
        {R"({"type":"principled","base_color":[0.5,2,0.5]})", "material.base_color[1]"},
        {R"({"type":"principled","subsurface":0.5})", "subsurface"},
        {R"({"type":"principled","sheen":"a lot"})", "material.sheen"},
        {R"({"type":"principled","clearcoat":1e999})", "material"},
        {R"({"type":"layered","coat":{"alpha":0.1,"eta":1.5},"base":{"type":"principled","specular_transmission":0.5}})",
         "material.base: a transmitting material"},
        {R"({"type":"blend","weight":0.5,"bsdfs":[{"type":"lambert"},{"type":"principled","specular_transmission":1}]})",
         "material.bsdfs[1]: a transmitting material"},
        {R"({"type":"mix","lobes":[{"weight":1,"bsdf":{"type":"principled"}}]})", "material.lobes[0].bsdf.type"},
    };
    for (const auto& [text, message] : bad) {
        INFO(text);
        try {
            (void)parse_material(text);
            FAIL("accepted");
        } catch (const MaterialError& e) {
            CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains(message));
        }
    }
}

TEST_CASE("principled: lobe views name the responsible lobe of a car paint", "[principled][sigma]") {
    // clearcoat (gloss 1: α 0.001) over a red metal (α 0.1225): the responsible lobe is the one
    // whose luminance contribution is largest, computed here from the terms
    PrincipledParams<double> p = param_sets()[1].second;
    p.clearcoat_gloss = 1;
    const Principled<double> m(p);
    const V3 i = lstest::spherical(0.5, 0.0);
    const auto lum = [](const Rgb<double>& f) { return kLuminanceR * f.x + kLuminanceG * f.y + kLuminanceB * f.z; };
    const double a_spec = m.specular_lobe().distribution.alpha_x;
    int clearcoat = 0, spec = 0;
    for (int k = 0; k <= 40; ++k) {
        const V3 o = lstest::spherical(0.5 + 0.02 * k, kPi);  // from the mirror direction outwards
        const double c = lum(m.clearcoat_term(i, o)), s = lum(m.specular_term(i, o)), d = lum(m.diffuse_term(i, o));
        const double expected = c >= s && c >= d ? m.clearcoat_alpha() : (s >= d ? a_spec : 1000.0);
        CHECK(lobe_roughness(m, i, o) == Approx(expected));
        clearcoat += expected == m.clearcoat_alpha();
        spec += expected == a_spec;
        const LocalLobes lobes = local_lobes(m, i, o);
        double w = 0;
        for (const LocalLobe& l : lobes) w += l.weight;
        CHECK(w == Approx(1));
    }
    CHECK(clearcoat >= 1);  // both lobes are responsible somewhere on the sweep
    CHECK(spec >= 5);
    // the global fits take it like any model: between the clearcoat's and the metal's roughness
    const GlobalSigma g = global_sigma(m);
    CHECK(g.status == Status::ok);
    CHECK(g.sigma > m.clearcoat_alpha());
    CHECK(g.sigma < 1.0);
    GlobalFitOptions moment;
    moment.fit = GlobalFit::ndf_moment;
    const GlobalSigma gm = global_sigma(m, moment);
    CHECK(gm.status == Status::ok);
    CHECK(std::isfinite(gm.sigma));
}

namespace {
/// pbrt-v3's clearcoat sampling pair as its disney.cpp has it: half vectors drawn from GTR1 at a
/// fixed α = 0.25, pdf D_GTR1(α_c)/(4 o·h) (docs/principled.md §2). Written out here to show that
/// the χ² of the sampling test separates it from this library's pair.
struct PbrtV3Clearcoat {
    Principled<double> m = Principled<double>(PrincipledParams<double>{.clearcoat = 1, .clearcoat_gloss = 0.5})
                               .only(PrincipledLobe::clearcoat);
    Rgb<double> eval(const Vec3<double>& i, const Vec3<double>& o) const { return m.eval(i, o); }
    static double gtr1(double c, double a) {
        const double a2 = a * a;
        return (a2 - 1) / (kPi * std::log(a2) * (1 + (a2 - 1) * c * c));
    }
    std::optional<BsdfSample> sample(const Vec3<double>& i, double u1, double u2, double) const {
        const double a2 = 0.0625;
        const double ct = std::sqrt(std::max(0.0, (1 - std::pow(a2, 1 - u1)) / (1 - a2)));
        const double st = std::sqrt(std::max(0.0, 1 - ct * ct));
        const Vec3<double> o = reflect(i, Vec3<double>(st * std::cos(2 * kPi * u2), st * std::sin(2 * kPi * u2), ct));
        if (!(o.z > 0)) return std::nullopt;
        const double p = pdf(i, o);
        if (!(p > 0)) return std::nullopt;
        return BsdfSample{o, eval(i, o) * (o.z / p), p};
    }
    double pdf(const Vec3<double>& i, const Vec3<double>& o) const {
        if (!(i.z > 0 && o.z > 0)) return 0;
        const Vec3<double> h = normalize(i + o);
        return gtr1(h.z, m.clearcoat_alpha()) / (4 * dot(o, h));
    }
};
}  // namespace

TEST_CASE("principled: pbrt-v3's clearcoat sampling pair fails the chi-square test that this one passes",
          "[principled][sampling]") {
    // 10⁵ samples on 24 × 24 direction cells at θi = 20°, gloss 0.5 (α_c = 0.0505). Measured when
    // written: χ² = 70008 (p = 0) for pbrt-v3's pair, 561 (p = 0.66) for this library's, 576 dof.
    const PbrtV3Clearcoat pbrt;
    const V3 i = lstest::spherical(20 * kPi / 180, 0.3);
    double total = 0, worst = 0;
    const lstest::Chi2Result theirs =
        lstest::sampling_chi2(pbrt, i, lstest::DirectionBinning{24, 24, 12}, 100000, 5, total, worst);
    const lstest::Chi2Result ours =
        lstest::sampling_chi2(pbrt.m, i, lstest::DirectionBinning{24, 24, 12}, 100000, 5, total, worst);
    INFO("pbrt-v3 chi2 " << theirs.chi2 << ", this library " << ours.chi2 << ", dof " << ours.dof);
    CHECK(theirs.p_value < 1e-6);
    CHECK(ours.p_value > 1e-3);
}

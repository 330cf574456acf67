// Sampling vs pdf (pbrt-v4 bsdfs_test style): for every model, sample() is run N times for a
// fixed incident direction, the outgoing directions are histogrammed, and the histogram is
// compared by Pearson's χ² with the expected counts N·∫_bin pdf(i, o) dω_o (plus one cell
// for the rejected samples, expected N·(1 − ∫pdf)), cells with expected count < 5 pooled.
//
// Significance: the family-wise level is 0.01 for all χ² tests in this file; each of the
// kChi2Tests tests uses the Šidák level 1 − (1 − 0.01)^(1/kChi2Tests). Seeds are fixed, so
// the outcome is deterministic; a correct sampler would fail (for a random seed) with
// probability ≤ 1 % over the whole file.
//
// Binnings (tests/support/chi2_binning.hpp):
//  * DirectionBinning: (cos θo, φo) cells, for Lambert and wide lobes.
//  * HalfSlopeBinning: cells in the stretched slope of the half vector h = normalize(i + o),
//    radius r = |(m̃x/sx, m̃y/sy)| mapped to g = r/(1 + r) ∈ [0, 1) and the azimuth; this
//    resolves lobes of any α at any incidence (including α = 0.05 at 80°). Expected counts use
//    dω_o = 4(o·h) dω_h, dω_h = cos³θh d²m̃, d²m̃ = sx sy r dr dφ, dr = dg/(1 − g)².
// Both integrate pdf() over each cell by an nsub × nsub midpoint rule (nsub = 12; 48 for the
// half-slope cells cut by the horizon). The quadrature bias, Σ(ΔE)²/E against an 8× finer
// rule, is below 0.4 for every case (vs. dof ≈ 140–210: < 0.03 standard deviations of χ²).
// N = 2·10⁵ samples per case on 12 × 20 cells: enough power to flag e.g. a 5 % error in the
// tan θ term of Beckmann's visible-slope CDF (p < 1e-6 in several cases).
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "../support/chi2_binning.hpp"
#include "../support/test_support.hpp"

namespace {

using localsigma::BsdfSample;
using localsigma::Rgb;
using lstest::V3;
constexpr double kPi = std::numbers::pi;

// Binnings: tests/support/chi2_binning.hpp
using lstest::DirectionBinning;
using lstest::HalfSlopeBinning;

// ---------------------------------------------------------------------------------------------
// Cases
// ---------------------------------------------------------------------------------------------
using SampleFn = std::function<std::optional<BsdfSample>(const V3&, double, double, double)>;
using PdfFn = std::function<double(const V3&, const V3&)>;
using EvalFn = std::function<Rgb<double>(const V3&, const V3&)>;

struct Model {
    SampleFn sample;
    PdfFn pdf;
    EvalFn eval;
};

template <class M>
Model wrap(M m) {
    return {[m](const V3& i, double u1, double u2, double u3) { return m.sample(i, u1, u2, u3); },
            [m](const V3& i, const V3& o) { return m.pdf(i, o); },
            [m](const V3& i, const V3& o) { return m.eval(i, o); }};
}

enum class Bins { direction, half_slope };

struct Case {
    std::string name;
    std::function<Model()> make;
    double theta_i, phi_i;
    Bins bins;
    double sx = 1, sy = 1;  ///< half-slope cell scale (≈ the roughness)
};

using localsigma::Fresnel;
using FresnelD = Fresnel<double>;
const FresnelD kGold = FresnelD::conductor({0.18, 0.42, 1.37}, {3.42, 2.35, 1.77});

template <template <class> class Dist>
localsigma::MicrofacetReflection<double, Dist> microfacet(double ax, double ay, FresnelD f = FresnelD::none()) {
    return localsigma::MicrofacetReflection<double, Dist>(Dist<double>{ax, ay}, f);
}

localsigma::Mixture<double> mixture_lambert_plus(localsigma::Lobe<double> glossy, double w_diffuse, double w_glossy) {
    using C = localsigma::Mixture<double>::Component;
    return localsigma::Mixture<double>(std::vector<C>{
        C{w_diffuse, localsigma::Lambert<double>(Rgb<double>(0.8, 0.6, 0.4))}, C{w_glossy, std::move(glossy)}});
}

constexpr double deg(double d) { return d * kPi / 180; }

std::vector<Case> chi2_cases() {
    using localsigma::BeckmannDistribution;
    using localsigma::GgxDistribution;
    std::vector<Case> c;
    // Lambert
    for (double t : {0.0, 45.0, 80.0})
        c.push_back({"Lambert", [] { return wrap(localsigma::Lambert<double>(Rgb<double>(0.9, 0.5, 0.2))); }, deg(t),
                     0.3, Bins::direction});
    // Beckmann / GGX, isotropic
    for (int model = 0; model < 2; ++model) {
        const std::string nm = model == 0 ? "Beckmann" : "GGX";
        auto mk = [model](double ax, double ay, FresnelD f) {
            return [=] {
                return model == 0 ? wrap(microfacet<BeckmannDistribution>(ax, ay, f))
                                  : wrap(microfacet<GgxDistribution>(ax, ay, f));
            };
        };
        for (double t : {0.0, 45.0, 80.0})
            c.push_back({nm + " a=0.05", mk(0.05, 0.05, kGold), deg(t), 0.0, Bins::half_slope, 0.05, 0.05});
        for (double t : {0.0, 45.0, 80.0})
            c.push_back({nm + " a=0.5", mk(0.5, 0.5, FresnelD::none()), deg(t), 1.0, Bins::half_slope, 0.5, 0.5});
        // near-normal incidence just outside Beckmann's radial branch (1 − cos θ of the
        // stretched direction ≈ 1.25e-9 > 1e-9)
        c.push_back({nm + " a=0.5 theta=1e-4", mk(0.5, 0.5, FresnelD::none()), 1e-4, 0.4, Bins::half_slope, 0.5, 0.5});
        // anisotropic, azimuth off the axes
        for (double t : {45.0, 80.0})
            c.push_back({nm + " ax=0.5 ay=0.1", mk(0.5, 0.1, kGold), deg(t), 0.7, Bins::half_slope, 0.5, 0.1});
        for (double t : {0.0, 60.0})
            c.push_back(
                {nm + " ax=0.05 ay=0.2", mk(0.05, 0.2, FresnelD::none()), deg(t), 2.0, Bins::half_slope, 0.05, 0.2});
        // direction-space binning of a wide lobe (a second, independent binning)
        c.push_back({nm + " a=0.5 (direction bins)", mk(0.5, 0.5, FresnelD::none()), deg(45), 0.5, Bins::direction});
    }
    // NDF lobes
    for (double t : {30.0, 75.0}) {
        c.push_back({"BeckmannNdf a=0.3", [] { return wrap(localsigma::BeckmannNdf<double>(0.3)); }, deg(t), 0.2,
                     Bins::half_slope, 0.3, 0.3});
        c.push_back({"GgxNdf ax=0.3 ay=0.15",
                     [] {
                         return wrap(localsigma::GgxNdf<double>(GgxDistribution<double>{0.3, 0.15}));
                     },
                     deg(t), 1.1, Bins::half_slope, 0.3, 0.15});
    }
    // Mixtures
    for (double t : {20.0, 70.0}) {
        c.push_back({"Mixture Lambert+Beckmann a=0.2",
                     [] { return wrap(mixture_lambert_plus(microfacet<BeckmannDistribution>(0.2, 0.2), 0.4, 0.6)); },
                     deg(t), 0.0, Bins::half_slope, 0.2, 0.2});
        c.push_back({"Mixture Lambert+GGX a=0.2",
                     [] { return wrap(mixture_lambert_plus(microfacet<GgxDistribution>(0.2, 0.2, kGold), 0.7, 0.5)); },
                     deg(t), 2.5, Bins::half_slope, 0.2, 0.2});
    }
    c.push_back({"Mixture Lambert+GGX a=0.5 (direction bins)",
                 [] { return wrap(mixture_lambert_plus(microfacet<GgxDistribution>(0.5, 0.5), 0.5, 0.5)); }, deg(45),
                 0.0, Bins::direction});
    // AnyBsdf
    c.push_back({"AnyBsdf(Mixture Lambert+GGX a=0.3)",
                 [] {
                     return wrap(localsigma::AnyBsdf<double>(
                         mixture_lambert_plus(microfacet<GgxDistribution>(0.3, 0.3), 0.3, 0.7)));
                 },
                 deg(45), 0.9, Bins::half_slope, 0.3, 0.3});
    c.push_back({"AnyBsdf(Beckmann ax=0.3 ay=0.1)",
                 [] { return wrap(localsigma::AnyBsdf<double>(microfacet<BeckmannDistribution>(0.3, 0.1))); }, deg(60),
                 0.4, Bins::half_slope, 0.3, 0.1});
    return c;
}

// 3 Lambert + 2 × 12 Beckmann/GGX + 4 NDF lobes + 5 mixtures + 2 AnyBsdf (checked against
// chi2_cases().size() at run time)
constexpr int kChi2Tests = 3 + 2 * 12 + 4 + 5 + 2;
constexpr double kFamilyAlpha = 0.01;
constexpr int kSamples = 200000;

struct RunStats {
    double max_pdf_rel = 0, max_weight_rel = 0, max_unit_err = 0;
    long bad_direction = 0, non_finite = 0;
};

void run_chi2_case(const Case& cs, std::uint64_t seed) {
    const Model m = cs.make();
    const V3 i = lstest::spherical(cs.theta_i, cs.phi_i);
    const DirectionBinning db;
    const HalfSlopeBinning hb{i, cs.sx, cs.sy};
    const int nbins = cs.bins == Bins::direction ? db.size() : hb.size();
    std::vector<double> obs(static_cast<std::size_t>(nbins) + 1, 0.0);

    lstest::Rng rng(seed);
    RunStats st;
    for (int n = 0; n < kSamples; ++n) {
        const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
        const std::optional<BsdfSample> s = m.sample(i, u1, u2, u3);
        if (!s) {
            obs.back() += 1;
            continue;
        }
        const V3 o = s->o;
        st.max_unit_err = std::max(st.max_unit_err, std::abs(std::sqrt(lstest::dot3(o, o)) - 1));
        if (!(o.z > 0)) ++st.bad_direction;
        const double pdf = m.pdf(i, o);
        const Rgb<double> f = m.eval(i, o);
        if (!std::isfinite(s->pdf) || !(s->pdf > 0) || !std::isfinite(s->weight.x) || !std::isfinite(s->weight.y) ||
            !std::isfinite(s->weight.z))
            ++st.non_finite;
        st.max_pdf_rel = std::max(st.max_pdf_rel, lstest::rel_diff(s->pdf, pdf));
        for (int c = 0; c < 3; ++c)
            st.max_weight_rel =
                std::max(st.max_weight_rel, lstest::rel_diff(s->weight[c], f[c] * o.z / s->pdf, 1e-300));
        obs[static_cast<std::size_t>(cs.bins == Bins::direction ? db.index(o) : hb.index(o))] += 1;
    }

    auto pdf_of = [&](const V3& o) { return m.pdf(i, o); };
    std::vector<double> p = cs.bins == Bins::direction ? db.probabilities(pdf_of) : hb.probabilities(pdf_of);
    double total = 0;
    for (double x : p) total += x;
    std::vector<double> expected(p.size() + 1);
    for (std::size_t k = 0; k < p.size(); ++k) expected[k] = kSamples * p[k];
    expected.back() = kSamples * std::max(0.0, 1 - total);

    const lstest::Chi2Result r = lstest::chi2_test(obs, expected);
    const double alpha = lstest::sidak(kFamilyAlpha, kChi2Tests);
    INFO(cs.name << " theta_i = " << cs.theta_i << " phi_i = " << cs.phi_i << ": chi2 = " << r.chi2 << ", dof = "
                 << r.dof << ", p = " << r.p_value << " (alpha = " << alpha << "), pooled " << r.pooled_cells
                 << ", rejected " << obs.back() << " of " << kSamples << ", integral of pdf = " << total);
    CHECK_FALSE(r.impossible);
    CHECK(r.dof >= 10);  // enough cells for the test to have power
    CHECK(r.p_value > alpha);
    // ∫ pdf dω over the upper hemisphere ≤ 1 (the missing mass is the below-horizon
    // reflections of visible normals); quadrature accuracy here ~1e-4
    CHECK(total <= 1 + 1e-3);
    CHECK(st.bad_direction == 0);
    CHECK(st.non_finite == 0);
    CHECK(st.max_unit_err <= 1e-12);
    CHECK(st.max_pdf_rel <= 1e-10);
    CHECK(st.max_weight_rel <= 1e-10);
}

void run_chi2_cases(const std::string& prefix) {
    const std::vector<Case> cases = chi2_cases();
    REQUIRE(static_cast<int>(cases.size()) == kChi2Tests);
    int ran = 0;
    for (std::size_t k = 0; k < cases.size(); ++k) {
        if (cases[k].name.rfind(prefix, 0) != 0) continue;
        run_chi2_case(cases[k], 1000 + 17 * k);
        ++ran;
    }
    CHECK(ran > 0);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The helpers of test_support.hpp
// ---------------------------------------------------------------------------------------------
TEST_CASE("support: Gauss-Legendre rules and direction samplers", "[support]") {
    // an n-point rule integrates x^k exactly for k ≤ 2n − 1: ∫_{−1}^{1} x^k = 2/(k + 1) (k even)
    for (int n : {1, 2, 5, 8, 16}) {
        const lstest::GaussLegendre g = lstest::gauss_legendre(n);
        double wsum = 0;
        for (double w : g.w) wsum += w;
        CHECK(wsum == Approx(2.0).epsilon(1e-14));
        for (int k = 0; k <= 2 * n - 1; ++k) {
            double s = 0;
            for (std::size_t j = 0; j < g.x.size(); ++j) s += g.w[j] * std::pow(g.x[j], k);
            INFO("n = " << n << ", k = " << k);
            CHECK(std::abs(s - (k % 2 == 0 ? 2.0 / (k + 1) : 0.0)) <= 1e-14);
        }
    }
    CHECK(lstest::integrate([](double x) { return std::exp(x); }, 0, 2) == Approx(std::exp(2.0) - 1).epsilon(1e-14));
    // samplers: unit length; hemisphere z uniform on (0, 1] (mean 1/2, E[z²] = 1/3); sphere
    // mean 0. N = 10⁵: 5σ bounds.
    lstest::Rng rng(8);
    const int n = 100000;
    double mz = 0, mz2 = 0, mx = 0, worst = 0;
    long not_upper = 0;
    V3 ms(0.0);
    for (int k = 0; k < n; ++k) {
        const V3 h = lstest::uniform_hemisphere(rng), s = lstest::uniform_sphere(rng);
        worst = std::max({worst, std::abs(glm::length(h) - 1), std::abs(glm::length(s) - 1)});
        if (h.z <= 0) ++not_upper;
        mz += h.z;
        mz2 += h.z * h.z;
        mx += h.x;
        ms += s;
    }
    CHECK(worst <= 1e-15);
    CHECK(not_upper == 0);
    CHECK(std::abs(mz / n - 0.5) <= 5 * std::sqrt(1.0 / 12 / n));
    CHECK(std::abs(mz2 / n - 1.0 / 3) <= 5 * std::sqrt(4.0 / 45 / n));
    CHECK(std::abs(mx / n) <= 5 * std::sqrt(1.0 / 3 / n));
    for (int c = 0; c < 3; ++c) CHECK(std::abs(ms[c] / n) <= 5 * std::sqrt(1.0 / 3 / n));
    // Rng: reproducible, in [0, 1)
    lstest::Rng a(123), b(123);
    for (int k = 0; k < 1000; ++k) {
        const double u = a.uniform();
        CHECK(u == b.uniform());
        CHECK((u >= 0 && u < 1));
    }
}

TEST_CASE("chi2 helper: regularised incomplete gamma against closed forms", "[support][chi2]") {
    // Q(1, x) = e^{−x}; Q(1/2, x) = erfc(√x); Q(2, x) = e^{−x}(1 + x); Q(3, x) = e^{−x}(1 + x + x²/2);
    // Q(5/2, x) = erfc(√x) + e^{−x}·2√x(1 + 2x/3)/√π. Both branches (x < a + 1 and x ≥ a + 1).
    for (double x : {1e-3, 0.1, 0.5, 1.0, 1.5, 2.9, 3.1, 5.0, 10.0, 30.0, 80.0}) {
        INFO("x = " << x);
        const double e = std::exp(-x), sx = std::sqrt(x);
        CHECK(lstest::rel_diff(lstest::gamma_q(1.0, x), e) <= 1e-12);
        CHECK(lstest::rel_diff(lstest::gamma_q(0.5, x), std::erfc(sx)) <= 1e-12);
        CHECK(lstest::rel_diff(lstest::gamma_q(2.0, x), e * (1 + x)) <= 1e-12);
        CHECK(lstest::rel_diff(lstest::gamma_q(3.0, x), e * (1 + x + x * x / 2)) <= 1e-12);
        CHECK(lstest::rel_diff(lstest::gamma_q(2.5, x),
                               std::erfc(sx) + e * 2 * sx * (1 + 2 * x / 3) / std::sqrt(kPi)) <= 1e-11);
    }
    CHECK(lstest::gamma_q(3.0, 0.0) == 1.0);
    // χ² table values (upper 1 % and 5 % points): dof 10 → 23.209, dof 100 → 124.342 (5 %)
    CHECK(lstest::chi2_sf(23.2093, 10) == Approx(0.01).epsilon(1e-4));
    CHECK(lstest::chi2_sf(124.342, 100) == Approx(0.05).epsilon(1e-4));
    // Šidák
    CHECK(lstest::sidak(0.01, 1) == Approx(0.01).epsilon(1e-14));
    CHECK(std::pow(1 - lstest::sidak(0.01, 37), 37) == Approx(0.99).epsilon(1e-14));
}

TEST_CASE("chi2 helper: accepts a correct sampler, rejects a biased one, pools small cells", "[support][chi2]") {
    const int n = 100000, bins = 50;
    lstest::Rng rng(5);
    std::vector<double> good(bins, 0.0), bad(bins, 0.0), expected(bins, double(n) / bins);
    for (int k = 0; k < n; ++k) {
        const double u = rng.uniform();
        good[static_cast<std::size_t>(u * bins)] += 1;
        const double v = std::pow(rng.uniform(), 1.05);  // a 5 % distortion
        bad[static_cast<std::size_t>(std::min(v * bins, bins - 1.0))] += 1;
    }
    const lstest::Chi2Result g = lstest::chi2_test(good, expected);
    const lstest::Chi2Result b = lstest::chi2_test(bad, expected);
    CHECK(g.dof == bins - 1);
    CHECK(g.p_value > 1e-3);
    CHECK(b.p_value < 1e-6);
    // pooling: 10 cells expected 1 each are merged into one cell of expectation 10
    std::vector<double> e2(20, 1.0), o2(20, 1.0);
    for (int k = 10; k < 20; ++k) e2[static_cast<std::size_t>(k)] = o2[static_cast<std::size_t>(k)] = 100;
    const lstest::Chi2Result pooled = lstest::chi2_test(o2, e2);
    CHECK(pooled.pooled_cells == 10);
    CHECK(pooled.cells == 11);
    CHECK(pooled.dof == 10);
    CHECK(pooled.chi2 == Approx(0.0).margin(1e-12));
    // a cell with expectation 0 is pooled with its neighbours (a midpoint rule may miss a
    // sliver of support); observations where the whole pool expects nothing are flagged
    const lstest::Chi2Result zero = lstest::chi2_test({3.0, 10.0, 10.0}, {0.0, 11.5, 11.5});
    CHECK_FALSE(zero.impossible);
    CHECK(zero.pooled_cells == 2);
    CHECK(zero.chi2 == Approx(1.5 * 1.5 / 11.5 + 1.5 * 1.5 / 11.5));
    const lstest::Chi2Result imp = lstest::chi2_test({3.0, 0.0}, {0.0, 0.0});
    CHECK(imp.impossible);
    CHECK(imp.p_value == 0.0);
}

// ---------------------------------------------------------------------------------------------
// χ² of the models
// ---------------------------------------------------------------------------------------------
TEST_CASE("sampling chi2: Lambert", "[sampling][chi2]") { run_chi2_cases("Lambert"); }
TEST_CASE("sampling chi2: Beckmann", "[sampling][chi2]") { run_chi2_cases("Beckmann a"); }
TEST_CASE("sampling chi2: Beckmann anisotropic", "[sampling][chi2]") { run_chi2_cases("Beckmann ax"); }
TEST_CASE("sampling chi2: GGX", "[sampling][chi2]") { run_chi2_cases("GGX a"); }
TEST_CASE("sampling chi2: GGX anisotropic", "[sampling][chi2]") { run_chi2_cases("GGX ax"); }
TEST_CASE("sampling chi2: NDF lobes", "[sampling][chi2]") {
    run_chi2_cases("BeckmannNdf");
    run_chi2_cases("GgxNdf");
}
TEST_CASE("sampling chi2: mixtures", "[sampling][chi2]") { run_chi2_cases("Mixture"); }
TEST_CASE("sampling chi2: AnyBsdf", "[sampling][chi2]") { run_chi2_cases("AnyBsdf"); }

// ---------------------------------------------------------------------------------------------
// ∫ pdf dω: 1 for Lambert; for microfacet lobes 1 minus the mass of visible normals whose
// mirror direction is below the horizon, the latter computed from the reference D and Λ.
// ---------------------------------------------------------------------------------------------
TEST_CASE("pdf integrates to 1 minus the below-horizon visible-normal mass", "[sampling][pdf]") {
    using localsigma::BeckmannDistribution;
    using localsigma::GgxDistribution;
    struct Cfg {
        int model;  // 0 Beckmann, 1 GGX
        double ax, ay, theta, phi;
    };
    const std::vector<Cfg> cfgs{{0, 0.05, 0.05, deg(80), 0.0}, {0, 0.5, 0.5, deg(45), 0.3}, {0, 0.5, 0.1, deg(70), 0.7},
                                {1, 0.05, 0.05, deg(80), 0.0}, {1, 0.5, 0.5, deg(45), 0.3}, {1, 0.5, 0.1, deg(70), 0.7},
                                {1, 0.8, 0.8, deg(0), 0.0},    {0, 0.8, 0.8, deg(0), 0.0},  {1, 0.3, 0.3, deg(0), 0.0}};
    for (const auto& c : cfgs) {
        const V3 i = lstest::spherical(c.theta, c.phi);
        const Model m = c.model == 0 ? wrap(microfacet<BeckmannDistribution>(c.ax, c.ay))
                                     : wrap(microfacet<GgxDistribution>(c.ax, c.ay));
        const double li =
            c.model == 0 ? lstest::ref::beckmann_lambda(i, c.ax, c.ay) : lstest::ref::ggx_lambda(i, c.ax, c.ay);
        // exact-boundary half-vector quadrature (test_support.hpp)
        const lstest::HalfVectorQuadrature hq{i, c.ax, c.ay};
        const double upper = hq.upper([&](const V3& o) { return m.pdf(i, o); });
        const double below = hq.lower([&](const V3& h) {
            const double D = c.model == 0 ? lstest::ref::beckmann_D(h, c.ax, c.ay) : lstest::ref::ggx_D(h, c.ax, c.ay);
            return D * std::max(0.0, lstest::dot3(i, h)) / (i.z * (1 + li));  // D_i(h), visible normals
        });
        INFO("model " << c.model << " ax " << c.ax << " ay " << c.ay << " theta " << c.theta << ": upper " << upper
                      << " below " << below);
        CHECK(std::abs(upper + below - 1) <= 1e-8);
        CHECK(upper <= 1 + 1e-9);
        // normal incidence, isotropic: o is above the horizon iff θh < 45°, i.e. slope < 1, and
        // G1(n) = 1, so ∫pdf = P(|m̃| < 1) = 1 − e^{−1/α²} (Beckmann), 1/(1 + α²) (GGX)
        if (c.theta == 0.0) {
            const double a2 = c.ax * c.ax;
            CHECK(std::abs(upper - (c.model == 0 ? 1 - std::exp(-1 / a2) : 1 / (1 + a2))) <= 1e-8);
        }
    }
    // Lambert: exactly cos θ/π, integrates to 1
    const localsigma::Lambert<double> lam;
    for (double t : {0.0, 1.0, 1.5}) {
        const V3 i = lstest::spherical(t, 0.2);
        DirectionBinning db{1, 1, 400};
        CHECK(std::abs(db.probabilities([&](const V3& o) { return lam.pdf(i, o); })[0] - 1) <= 1e-5);
    }
}

TEST_CASE("sample() rejects incident directions at or below the horizon", "[sampling]") {
    const std::vector<Model> models{
        wrap(localsigma::Lambert<double>()),
        wrap(microfacet<localsigma::BeckmannDistribution>(0.3, 0.3)),
        wrap(microfacet<localsigma::GgxDistribution>(0.3, 0.3)),
        wrap(localsigma::BeckmannNdf<double>(0.3)),
        wrap(localsigma::GgxNdf<double>(0.3)),
        wrap(mixture_lambert_plus(microfacet<localsigma::GgxDistribution>(0.3, 0.3), 0.5, 0.5))};
    for (const auto& m : models) {
        for (const V3& i : {V3(0.6, 0.0, -0.8), V3(1.0, 0.0, 0.0), V3(0.0, 0.0, -1.0)}) {
            CHECK_FALSE(m.sample(i, 0.3, 0.6, 0.2).has_value());
            CHECK(m.pdf(i, V3(0, 0, 1)) == 0.0);
        }
        CHECK(m.pdf(V3(0, 0, 1), V3(0.6, 0.0, -0.8)) == 0.0);
    }
}

TEST_CASE("sample_cosine_hemisphere: unit, upper, cosine-distributed", "[sampling]") {
    // cos θ of a cosine-weighted direction has P(cos θ ≤ c) = c²: E[z] = 2/3 (variance 1/18),
    // E[z²] = 1/2 (variance 1/12); the azimuth is uniform, E[x] = 0. N = 10⁵: 5σ bounds.
    CHECK(localsigma::sample_cosine_hemisphere(0.5, 0.5) == V3(0, 0, 1));
    lstest::Rng rng(21);
    const int n = 100000;
    double mz = 0, mz2 = 0, mx = 0, worst = 0;
    long not_upper = 0;
    for (int k = 0; k < n; ++k) {
        const double u1 = rng.uniform(), u2 = rng.uniform();
        const V3 o = localsigma::sample_cosine_hemisphere(u1, u2);
        worst = std::max(worst, std::abs(glm::length(o) - 1));
        if (!(o.z >= 0)) ++not_upper;
        mz += o.z;
        mz2 += o.z * o.z;
        mx += o.x;
    }
    CHECK(worst <= 1e-15);
    CHECK(not_upper == 0);
    CHECK(std::abs(mz / n - 2.0 / 3) <= 5 * std::sqrt(1.0 / 18 / n));
    CHECK(std::abs(mz2 / n - 0.5) <= 5 * std::sqrt(1.0 / 12 / n));
    CHECK(std::abs(mx / n) <= 5 * std::sqrt(0.25 / n));
}

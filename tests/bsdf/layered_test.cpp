// Layered coatings: the refracted-lobe σ prediction and the coat/base switch,
// method agreement, reciprocity, white furnace, sampling against the pdf (χ²).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <localsigma/bsdf/layered.hpp>
#include <localsigma/localsigma.hpp>

#include "../support/chi2_binning.hpp"
#include "../support/test_support.hpp"

using namespace localsigma;

namespace {

using CoatedBeckmann = Layered<double, Beckmann<>>;
using CoatedLambert = Layered<double, Lambert<>>;
using DoubleCoat = Layered<double, CoatedLambert>;

const Method kMethods[] = {Method::analytic, Method::dual, Method::finite_difference};

Vec3<double> random_upper(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    const double z = std::sqrt(u(rng)), phi = 6.283185307179586 * u(rng), r = std::sqrt(1 - z * z);
    return {r * std::cos(phi), r * std::sin(phi), z};
}

}  // namespace

TEST_CASE("layered: away from the coat peak sigma follows the refracted base lobe", "[layered][oracle]") {
    // Prediction (docs/layered.md §2): (i′ + o′)_xy = (i + o)_xy/η gives
    // tan θh′ = tan θh·(cos θi + cos θo)/(η(cos θi′ + cos θo′)), so a base Beckmann lobe of α_b is,
    // seen from outside, a Gaussian in t of σ_ext = η α_b (cos θi′ + cos θo′)/(cos θi + cos θo).
    // It treats the compression factor as constant along the slice; its variation, G2 of the base,
    // T, the cosines and cos⁴θh vs cos⁴θh′ bend it by O(α_b²) and with angle. Measured worst
    // deviation (docs/layered.md §2 has the table): ≤ 8.4 % for α_b ≤ 0.2, θi ≤ 0.6, θo ≤ 0.9 rad
    // (up to 23 % at α_b = 0.3, θi = 0.8). Stated tolerance here: 9 % on that domain.
    // Near the coat's specular peak the coat dominates: σ ≈ α_coat (within 5 %).
    const double eta = 1.5, a_coat = 0.01;
    int far = 0, near = 0;
    for (double a_base : {0.05, 0.1, 0.2}) {
        const CoatedBeckmann m(std::make_shared<const Beckmann<>>(a_base), a_coat, eta);
        for (double theta_i : {0.0, 0.3, 0.6}) {
            const Vec3<double> i(std::sin(theta_i), 0, std::cos(theta_i));
            for (double th = -0.4; th <= 0.4; th += 0.005) {
                const Vec3<double> h(std::sin(th), 0, std::cos(th));
                const Vec3<double> o = reflect(i, h);
                if (o.z < std::cos(0.9)) continue;
                const Vec3<double> ip = m.refract_in(i), op = m.refract_in(o);
                const double f_coat = std::visit([&](const auto& c) { return c.eval(i, o).y; }, m.coat());
                const double f_all = m.eval(i, o).y, f_base = f_all - f_coat;
                for (Method method : kMethods) {
                    const LocalSigma r = local_sigma(m, i, o, method);
                    REQUIRE(r.status == Status::ok);
                    INFO("a_base=" << a_base << " theta_i=" << theta_i << " theta_h=" << th
                                   << " method=" << to_string(method));
                    // base dominates the curvature when p_coat/α_c² ≪ p_base/σ_ext² (docs/math.md §5.4)
                    const double pred = eta * a_base * (ip.z + op.z) / (i.z + o.z);
                    if (f_coat / (a_coat * a_coat) < 1e-3 * f_base / (pred * pred)) {
                        CHECK(std::abs(r.sigma / pred - 1) < 0.09);
                        ++far;
                    }
                    if (f_coat > 30 * f_base) {
                        CHECK(std::abs(r.sigma / a_coat - 1) < 0.05);
                        ++near;
                    }
                }
            }
        }
    }
    CHECK(far > 100);
    CHECK(near > 10);
}

TEST_CASE("layered: the three methods agree on random configurations", "[layered][agreement]") {
    // Stated tolerances as for the core models (tests/sigma/agreement_test.cpp): analytic vs dual
    // 1e-9, finite differences vs dual 2e-5 (relative σ), on fitted (not clamped_max) estimates.
    auto lambert = std::make_shared<const Lambert<>>(Rgb<double>(0.7, 0.3, 0.2));
    auto gold =
        std::make_shared<const Beckmann<>>(0.2, Fresnel<>::conductor({0.188, 0.544, 1.332}, {3.403, 2.231, 1.869}));
    auto coated = std::make_shared<const CoatedLambert>(lambert, 0.05, 1.5, Rgb<double>(0.5, 1.0, 2.0), 0.3);
    struct Named {
        std::string name;
        std::function<LocalSigma(const Vec3<double>&, const Vec3<double>&, Method, const SigmaOptions&)> sigma;
    };
    const CoatedBeckmann coated_gold(gold, 0.02, 1.6);
    const DoubleCoat double_coat(coated, 0.1, 1.3);
    const std::vector<Named> models = {
        {"coated lambert", [&](auto& i, auto& o, Method m, auto& opt) { return local_sigma(*coated, i, o, m, opt); }},
        {"coated gold", [&](auto& i, auto& o, Method m, auto& opt) { return local_sigma(coated_gold, i, o, m, opt); }},
        {"double coat", [&](auto& i, auto& o, Method m, auto& opt) { return local_sigma(double_coat, i, o, m, opt); }},
    };
    for (const auto& nm : models) {
        for (Slice slice : {Slice::difference, Slice::incident}) {
            for (Measure measure : {Measure::slope, Measure::bsdf}) {
                std::mt19937_64 rng(4321);
                SigmaOptions opt;
                opt.slice = slice;
                opt.measure = measure;
                int compared = 0;
                double worst_ad = 0, worst_fd = 0;
                for (int n = 0; n < 10000; ++n) {
                    const Vec3<double> i = random_upper(rng);
                    Vec3<double> o = random_upper(rng);
                    if (n % 2 == 0) o = normalize(reflect(i, Vec3<double>(0, 0, 1)) + o * 0.15);  // near the peak
                    const LocalSigma a = nm.sigma(i, o, Method::analytic, opt);
                    const LocalSigma d = nm.sigma(i, o, Method::dual, opt);
                    const LocalSigma f = nm.sigma(i, o, Method::finite_difference, opt);
                    INFO(nm.name << " " << to_string(slice) << "/" << to_string(measure) << " n=" << n
                                 << " sigma a/d/f " << a.sigma << "/" << d.sigma << "/" << f.sigma);
                    REQUIRE_FALSE(std::isnan(a.sigma + d.sigma + f.sigma + a.k + d.k + f.k));
                    if (!(a.status == Status::ok && d.status == Status::ok && f.status == Status::ok)) continue;
                    const double ead = std::abs(a.sigma / d.sigma - 1), efd = std::abs(f.sigma / d.sigma - 1);
                    worst_ad = std::max(worst_ad, ead);
                    worst_fd = std::max(worst_fd, efd);
                    CHECK(ead <= 1e-9);
                    CHECK(efd <= 2e-5);
                    ++compared;
                }
                WARN(nm.name << " " << to_string(slice) << "/" << to_string(measure) << ": compared " << compared
                             << ", worst analytic-dual " << worst_ad << ", fd-dual " << worst_fd);
                CHECK(compared > 2500);
            }
        }
    }
}

TEST_CASE("layered: reciprocity and no NaN", "[layered][reciprocity]") {
    auto lambert = std::make_shared<const Lambert<>>(Rgb<double>(0.8));
    const CoatedLambert m(lambert, 0.05, 1.5, Rgb<double>(1.0, 0.5, 0.1), 0.2);
    const DoubleCoat dm(std::make_shared<const CoatedLambert>(m), 0.2, 1.2);
    std::mt19937_64 rng(8);
    for (int n = 0; n < 10000; ++n) {
        const Vec3<double> i = random_upper(rng), o = random_upper(rng);
        for (int c = 0; c < 3; ++c) {
            CHECK(std::abs(m.eval(i, o)[c] - m.eval(o, i)[c]) <= 1e-12 * m.eval(i, o)[c]);
            CHECK(std::abs(dm.eval(i, o)[c] - dm.eval(o, i)[c]) <= 1e-12 * dm.eval(i, o)[c]);
        }
    }
    // Normal and grazing directions, value and derivative finite.
    const Vec3<double> n(0, 0, 1), g = normalize(Vec3<double>(1, 0, 1e-9));
    for (const auto& [i, o] : {std::pair{n, n}, std::pair{n, g}, std::pair{g, g}}) {
        for (Method method : kMethods) {
            const LocalSigma r = local_sigma(dm, i, o, method);
            CHECK_FALSE(std::isnan(r.sigma + r.k + r.sigma2_raw));
        }
    }
}

TEST_CASE("layered: white furnace, energy never created", "[layered][furnace]") {
    // No absorption, white Lambert base (R = 1): the albedo ∫ f cos θo dω ≤ 1. Internal
    // reflection is ignored, so energy is lost; the measured loss is documented in docs/layered.md.
    // Estimator: importance sampling with N = 2e5, bound mean − 4·stderr ≤ 1.
    auto white = std::make_shared<const Lambert<>>(Rgb<double>(1.0));
    for (double a_coat : {0.02, 0.2, 0.6}) {
        for (double eta : {1.3, 1.5, 2.0}) {
            const CoatedLambert m(white, a_coat, eta);
            for (double theta_i : {0.0, 0.5, 1.0, 1.4}) {
                const Vec3<double> i(std::sin(theta_i), 0, std::cos(theta_i));
                std::mt19937_64 rng(1);
                std::uniform_real_distribution<double> u(0, 1);
                double s = 0, s2 = 0;
                const int N = 200000;
                for (int k = 0; k < N; ++k) {
                    const auto smp = m.sample(i, u(rng), u(rng), u(rng));
                    const double w = smp ? smp->weight.y : 0.0;
                    s += w;
                    s2 += w * w;
                }
                const double mean = s / N, se = std::sqrt(std::max(0.0, s2 / N - mean * mean) / N);
                INFO("a_coat=" << a_coat << " eta=" << eta << " theta_i=" << theta_i << " albedo=" << mean << " +- "
                               << se);
                CHECK(mean - 4 * se <= 1.0);
                // Independent lower bound: the base term alone, T(cos θi)·(1/η²)·∫ T(cos θo)·(1/π)·cos θo dω_o
                // = T(cos θi)·(2/η²)·∫₀¹ T(c)·c dc with ∫ dω_o = 2π ∫ dc (Gauss–Legendre by midpoint,
                // 20000 cells); the coat adds a non-negative term.
                double integral = 0;
                const int cells = 20000;
                for (int k = 0; k < cells; ++k) {
                    const double c = (k + 0.5) / cells;
                    integral += (1 - Fresnel<>::fresnel_dielectric(c, eta)) * c / cells;
                }
                const double base_term = (1 - Fresnel<>::fresnel_dielectric(i.z, eta)) * 2 / (eta * eta) * integral;
                CHECK(mean + 4 * se >= base_term);
                // The coat's single-scattering albedo is ≈ F(cos θi), spread by roughness (≤ +0.15 here).
                CHECK(mean < base_term + Fresnel<>::fresnel_dielectric(i.z, eta) + 0.15);
            }
        }
    }
}

namespace {

/// The χ² of tests/support/chi2_binning.hpp (one extra cell for the samples sample() rejects:
/// total internal reflection on the way out); also checks that sample() reports pdf(i, o).
template <class M, class Binning>
lstest::Chi2Result layered_chi2(const M& m, const Vec3<double>& i, const Binning& bins, int n, std::uint64_t seed,
                                double& total_pdf) {
    double worst_pdf = 0;
    const lstest::Chi2Result r = lstest::sampling_chi2(m, i, bins, n, seed, total_pdf, worst_pdf);
    CHECK(worst_pdf <= 1e-12);
    return r;
}

}  // namespace

TEST_CASE("layered: sample() matches pdf() (chi-square)", "[layered][sampling]") {
    // 6 cases, N = 6·10⁴ samples each: coat over Lambert, over rough copper and a double coat,
    // in direction cells (wide base lobes) or half-slope cells (scale = the coat's or the base's
    // lobe width). Family-wise level 1 % with the Šidák correction; seeds fixed (deterministic).
    const int n = 60000;
    auto lambert = std::make_shared<const Lambert<>>(Rgb<double>(0.8, 0.5, 0.3));
    auto copper = std::make_shared<const Beckmann<>>(
        0.3, Fresnel<>::conductor(Rgb<double>(0.275, 1.116, 1.247), Rgb<double>(3.373, 2.596, 2.456)));
    const CoatedLambert plastic(lambert, 0.1, 1.5);
    const CoatedBeckmann coated_cu(copper, 0.05, 1.5, Rgb<double>(0.2, 0.4, 0.8), 0.5, true);
    const DoubleCoat two(std::make_shared<const CoatedLambert>(lambert, 0.2, 1.3, Rgb<double>(0.5, 1.0, 2.0), 0.3),
                         0.08, 1.6);
    struct Case {
        std::string name;
        std::function<lstest::Chi2Result(double&)> run;
    };
    const Vec3<double> i30 = lstest::spherical(0.52, 0.4), i60 = lstest::spherical(1.05, 2.0),
                       i80 = lstest::spherical(1.4, 1.0);
    std::vector<Case> cases{
        {"coat 0.1 over Lambert, 30 deg, direction cells",
         [&](double& t) { return layered_chi2(plastic, i30, lstest::DirectionBinning{}, n, 11, t); }},
        {"coat 0.1 over Lambert, 80 deg, half-slope cells 0.1",
         [&](double& t) {
             return layered_chi2(plastic, i80, lstest::HalfSlopeBinning{i80, 0.1, 0.1}, n, 12, t);
         }},
        {"GGX coat 0.05 over copper, 30 deg, half-slope cells 0.05",
         [&](double& t) {
             return layered_chi2(coated_cu, i30, lstest::HalfSlopeBinning{i30, 0.05, 0.05}, n, 13, t);
         }},
        {"GGX coat 0.05 over copper, 60 deg, half-slope cells 0.4",
         [&](double& t) {
             return layered_chi2(coated_cu, i60, lstest::HalfSlopeBinning{i60, 0.4, 0.4}, n, 14, t);
         }},
        {"double coat, 30 deg, direction cells",
         [&](double& t) { return layered_chi2(two, i30, lstest::DirectionBinning{}, n, 15, t); }},
        {"double coat, 60 deg, half-slope cells 0.08",
         [&](double& t) {
             return layered_chi2(two, i60, lstest::HalfSlopeBinning{i60, 0.08, 0.08}, n, 16, t);
         }},
    };
    const double level = lstest::sidak(0.01, static_cast<int>(cases.size()));
    for (auto& c : cases) {
        double tot = 0;
        const lstest::Chi2Result r = c.run(tot);
        INFO(c.name << ": chi2 = " << r.chi2 << ", dof = " << r.dof << ", p = " << r.p_value
                    << ", integral of pdf = " << tot);
        CHECK_FALSE(r.impossible);
        CHECK(r.p_value > level);
        CHECK(tot <= 1 + 1e-3);
        CHECK(r.dof > 50);
    }
}

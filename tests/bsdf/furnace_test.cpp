// White furnace: with Fresnel none and white reflectance, the directional albedo
// ρ(i) = ∫ f(i, o) cos θo dω_o must not exceed 1.
//
// Two independent estimates per configuration:
//  * importance sampling, ρ̂ = mean of sample().weight over N draws (rejections count 0), with
//    its standard error; asserted: ρ̂ − 4·stderr ≤ 1 (not significantly above 1);
//  * deterministic quadrature of eval() over o via the exact-boundary half-vector rule of
//    test_support.hpp (12 × 12 panels of 16 points; it agrees with 16 × 16 panels to ≤ 4e-7,
//    worst for the strongly anisotropic GGX 0.05/0.8; checked at 1e-6), asserted ≤ 1 + 1e-6
//    and |ρ̂ − ρ_quad| ≤ 4σ + 1e-6, σ² = stderr² + p_rej/N (see check_albedo).
// Significance: ~160 configurations with one one-sided (false-alarm rate 3e-5) and one
// two-sided (6e-5) 4σ check each: family-wise false-alarm rate < 2 % (normal approximation;
// the seeds are fixed, so the outcome is deterministic).
// Per-sample bound: for a Smith microfacet lobe the weight is G2(i, o)/G1(i) ≤ 1, for Lambert
// R = 1, and for a mixture a mediant of those, so every weight is ≤ 1 (checked).
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "../support/test_support.hpp"

namespace {

using localsigma::BsdfSample;
using localsigma::Fresnel;
using localsigma::Masking;
using localsigma::Rgb;
using lstest::V3;
constexpr double kPi = std::numbers::pi;
constexpr int kSamples = 20000;

struct Estimate {
    double mean = 0, stderr_ = 0, max_weight = 0;
    long non_finite = 0;
};

template <class M>
Estimate importance_sampled_albedo(const M& m, const V3& i, std::uint64_t seed, int n = kSamples) {
    lstest::Rng rng(seed);
    double s = 0, s2 = 0;
    Estimate e;
    for (int k = 0; k < n; ++k) {
        const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
        const std::optional<BsdfSample> smp = m.sample(i, u1, u2, u3);
        if (!smp) continue;
        const double w = smp->weight.x;
        if (!std::isfinite(w)) ++e.non_finite;
        e.max_weight = std::max(e.max_weight, std::max({smp->weight.x, smp->weight.y, smp->weight.z}));
        s += w;
        s2 += w * w;
    }
    e.mean = s / n;
    e.stderr_ = std::sqrt(std::max(0.0, s2 / n - e.mean * e.mean) / (n - 1));
    return e;
}

template <class M>
double quadrature_albedo(const M& m, const V3& i, double sx, double sy, int panels = 12) {
    const lstest::HalfVectorQuadrature hq{i, sx, sy, panels, panels, 16};
    return hq.upper([&](const V3& o) { return m.eval(i, o).x * o.z; });
}

template <class M>
void check_albedo(const std::string& name, const M& m, double theta, double phi, double sx, double sy,
                  bool per_sample_bound, std::uint64_t seed) {
    const V3 i = lstest::spherical(theta, phi);
    const Estimate e = importance_sampled_albedo(m, i, seed);
    const double q = quadrature_albedo(m, i, sx, sy);
    const double q_fine = quadrature_albedo(m, i, sx, sy, 16);
    // Rejected samples (o below the horizon) are rare events for small α (probability
    // ~1e-4, i.e. ~2 of N): the sample variance misses them. Their Bernoulli variance is
    // added with the probability from quadrature of the pdf, p_rej = 1 − ∫ pdf dω_o.
    const lstest::HalfVectorQuadrature hq{i, sx, sy, 12, 12, 16};
    const double p_rej = std::max(0.0, 1 - hq.upper([&](const V3& o) { return m.pdf(i, o); }));
    const double sigma = std::sqrt(e.stderr_ * e.stderr_ + p_rej / kSamples);
    INFO(name << " theta_i = " << theta * 180 / kPi << " deg, phi_i = " << phi << ": IS " << e.mean << " +- "
              << e.stderr_ << ", quadrature " << q << " (finer " << q_fine << "), p_rej " << p_rej);
    CHECK(e.non_finite == 0);
    CHECK(e.mean - 4 * e.stderr_ <= 1.0);
    CHECK(std::abs(q - q_fine) <= 1e-6);
    CHECK(q <= 1 + 1e-6);
    CHECK(q > 0);
    CHECK(std::abs(e.mean - q) <= 4 * sigma + 1e-6);
    if (per_sample_bound) CHECK(e.max_weight <= 1 + 1e-12);
}

const std::vector<double> kThetasDeg{0, 20, 40, 60, 75, 85};
const std::vector<double> kAlphas{0.01, 0.05, 0.2, 0.5, 1.0};

}  // namespace

TEST_CASE("furnace: Lambert with R = 1 has albedo exactly 1", "[furnace]") {
    const localsigma::Lambert<double> lam(Rgb<double>(1.0));
    for (double t : kThetasDeg) {
        const V3 i = lstest::spherical(t * kPi / 180, 0.4);
        const Estimate e = importance_sampled_albedo(lam, i, 1);
        // every weight is R = 1 and nothing is rejected: ρ̂ = 1 up to summation rounding
        CHECK(e.mean == Approx(1.0).epsilon(1e-12));
        CHECK(e.stderr_ <= 1e-12);
        // quadrature in direction space: ∫ (1/π) cos θ dω = 1
        const double q = lstest::integrate(
            [&](double ct) {
                return lstest::integrate(
                    [&](double ph) { return lam.eval(i, lstest::spherical(std::acos(ct), ph)).x * ct; }, 0, 2 * kPi, 4,
                    8);
            },
            0, 1, 4, 8);
        CHECK(q == Approx(1.0).epsilon(1e-12));
    }
}

TEMPLATE_TEST_CASE("furnace: microfacet albedo <= 1 (height-correlated and separable masking)", "[furnace]",
                   localsigma::Beckmann<double>, localsigma::Ggx<double>) {
    using Dist = typename TestType::distribution_type;
    std::uint64_t seed = 10;
    for (const Masking masking : {Masking::height_correlated, Masking::separable}) {
        for (double a : kAlphas) {
            const TestType m(Dist{a, a}, Fresnel<double>::none(), masking);
            for (double t : kThetasDeg)
                check_albedo(std::string(Dist::name) + (masking == Masking::separable ? " separable" : "") +
                                 " alpha=" + std::to_string(a),
                             m, t * kPi / 180, 0.3, a, a, true, seed++);
        }
    }
    // anisotropic
    for (auto [ax, ay] : {std::pair{0.5, 0.1}, std::pair{0.05, 0.8}}) {
        const TestType m(Dist{ax, ay}, Fresnel<double>::none());
        for (double t : {0.0, 45.0, 80.0})
            for (double phi : {0.0, 1.0})
                check_albedo(std::string(Dist::name) + " ax=" + std::to_string(ax) + " ay=" + std::to_string(ay), m,
                             t * kPi / 180, phi, ax, ay, true, seed++);
    }
}

TEMPLATE_TEST_CASE("furnace: microfacet albedo sanity (1-D reference at normal incidence, alpha = 0.5, masking)",
                   "[furnace]", localsigma::Beckmann<double>, localsigma::Ggx<double>) {
    using Dist = typename TestType::distribution_type;
    constexpr bool beckmann = std::is_same_v<Dist, localsigma::BeckmannDistribution<double>>;
    const V3 n(0, 0, 1);
    // Normal incidence, isotropic: Λ(n) = 0 and o = mirror(n, h) has θo = 2θh, so
    // ρ(n) = 2π ∫_0^{π/4} D(θh) cos θh sin θh / (1 + Λ(θo = 2θh)) dθh — a 1-D integral with the
    // reference D and Λ (test_support.hpp), independent of the header and of the 2-D rule.
    for (double a : {0.05, 0.2, 0.5, 1.0}) {
        const TestType m(a);
        const double one_d = lstest::integrate(
            [&](double th) {
                const V3 h = lstest::spherical(th, 0.0), o = lstest::spherical(2 * th, 0.0);
                const double D = beckmann ? lstest::ref::beckmann_D(h, a, a) : lstest::ref::ggx_D(h, a, a);
                const double L = beckmann ? lstest::ref::beckmann_lambda(o, a, a) : lstest::ref::ggx_lambda(o, a, a);
                return 2 * kPi * D * std::cos(th) * std::sin(th) / (1 + L);
            },
            0, kPi / 4, 64, 16);
        const double q = quadrature_albedo(m, n, a, a);
        INFO(Dist::name << " alpha = " << a << ": 1-D " << one_d << ", 2-D " << q);
        CHECK(std::abs(q - one_d) <= 1e-7);  // observed < 1e-10
    }
    {
        const TestType m(0.5);
        const double q = quadrature_albedo(m, n, 0.5, 0.5);
        const Estimate e = importance_sampled_albedo(m, n, 77, 100000);
        INFO(Dist::name << " alpha = 0.5 at normal incidence: quadrature " << q << ", IS " << e.mean);
        CHECK(q > 0.5);       // sanity: single scattering keeps most of the energy (~0.9)
        CHECK(q < 1 - 1e-3);  // but does lose some at α = 0.5
        CHECK(e.mean > 0.5);
    }
    // Smooth limit: α = 0.01 keeps essentially all energy at moderate incidence (G2 ≈ 1)
    CHECK(quadrature_albedo(TestType(0.01), lstest::spherical(0.5, 0.0), 0.01, 0.01) > 0.99);
    // Separable masking (which ignores the height correlation) is pointwise below the
    // height-correlated one: (1 + Λi)(1 + Λo) ≥ 1 + Λi + Λo. (No monotonicity in α is asserted:
    // at grazing incidence ρ(α) is not monotone — e.g. Beckmann at 85°: ρ(0.2) ≈ 0.933 <
    // ρ(0.5) ≈ 0.960, by both estimators — because the visible normals of rough surfaces
    // face the grazing direction and reflect upwards.)
    for (double t : kThetasDeg) {
        const V3 i = lstest::spherical(t * kPi / 180, 0.0);
        for (double a : kAlphas) {
            const double q = quadrature_albedo(TestType(a), i, a, a);
            const double q_sep = quadrature_albedo(TestType(a, Fresnel<double>::none(), Masking::separable), i, a, a);
            INFO(Dist::name << " theta = " << t << " alpha = " << a << ": " << q << " (separable " << q_sep << ")");
            CHECK(q_sep <= q + 1e-12);
            // single scattering loses energy at high α (at small α Beckmann's Λ underflows to 0
            // and ρ = 1 to rounding)
            if (a >= 0.5) CHECK(q < 1 - 1e-3);
        }
    }
}

TEST_CASE("furnace: mixtures of white lobes with weights summing to 1, and AnyBsdf", "[furnace]") {
    using C = localsigma::Mixture<double>::Component;
    const localsigma::Lambert<double> white(Rgb<double>(1.0));
    std::uint64_t seed = 500;
    for (double a : {0.05, 0.5}) {
        const localsigma::Mixture<double> mix(std::vector<C>{C{0.3, white}, C{0.7, localsigma::Ggx<double>(a)}});
        const localsigma::Mixture<double> mix_b(std::vector<C>{C{0.6, white}, C{0.4, localsigma::Beckmann<double>(a)}});
        const localsigma::AnyBsdf<double> any(mix);
        for (double t : {0.0, 40.0, 80.0}) {
            // per sample, the mixture weight (Σ w_j f_j cos)/(Σ w_j pdf_j) is a mediant of the
            // lobes' weights (1 for Lambert, G2/G1 ≤ 1 for GGX), hence ≤ 1 as well
            check_albedo("Mixture 0.3 Lambert + 0.7 GGX a=" + std::to_string(a), mix, t * kPi / 180, 0.2, a, a, true,
                         seed++);
            check_albedo("Mixture 0.6 Lambert + 0.4 Beckmann a=" + std::to_string(a), mix_b, t * kPi / 180, 0.2, a, a,
                         true, seed++);
            check_albedo("AnyBsdf(Mixture)", any, t * kPi / 180, 0.2, a, a, true, seed++);
            // linearity: ρ_mix = Σ w_j ρ_j (quadrature)
            const V3 i = lstest::spherical(t * kPi / 180, 0.2);
            const double qm = quadrature_albedo(mix, i, a, a);
            const double ql = quadrature_albedo(white, i, a, a);
            const double qg = quadrature_albedo(localsigma::Ggx<double>(a), i, a, a);
            CHECK(std::abs(qm - (0.3 * ql + 0.7 * qg)) <= 1e-12);
            CHECK(std::abs(ql - 1) <= 1e-8);  // Lambert through the half-vector rule: 1
        }
    }
    const localsigma::AnyBsdf<double> any_ggx(
        localsigma::Ggx<double>(localsigma::GgxDistribution<double>{0.3, 0.6}, Fresnel<double>::none()));
    check_albedo("AnyBsdf(GGX ax=0.3 ay=0.6)", any_ggx, 1.0, 0.5, 0.3, 0.6, true, seed++);
}

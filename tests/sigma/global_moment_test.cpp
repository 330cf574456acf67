// The ndf_moment global fit (sigma/global.hpp, docs/math.md §6) against closed-form second
// moments of the slope distribution: Beckmann α² (isotropic and anisotropic), a mixture's
// Σwα²/Σw, the EPD's β²Γ(2/p)/Γ(1/p), GGX's and Lambert's truncated moments.
#include <catch2/catch.hpp>

#include <cmath>

#include <localsigma/bsdf/ctd.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

GlobalFitOptions moment_options() {
    GlobalFitOptions o;
    o.fit = GlobalFit::ndf_moment;
    return o;
}

/// GGX: with x = t²/α², P22 d²m̃ = dx/(1 + x)²; E[t²; t ≤ T] = α²∫₀ˣ x/(1 + x)² dx / ∫₀ˣ dx/(1 + x)²
/// = α²·((1 + X)/X)·(ln(1 + X) − X/(1 + X)), X = T²/α².
double ggx_truncated_sigma(double alpha, double t_max) {
    const double x = t_max * t_max / (alpha * alpha);
    return alpha * std::sqrt((1 + x) / x * (std::log1p(x) - x / (1 + x)));
}

/// Beckmann: x = t²/α², P22 d²m̃ = e^(−x) dx; E[t²; t ≤ T] = α²(1 − (1 + X)e^(−X))/(1 − e^(−X)).
double beckmann_truncated_sigma(double alpha, double t_max) {
    const double x = t_max * t_max / (alpha * alpha);
    return alpha * std::sqrt(-std::expm1(-x) > 0 ? (1 - (1 + x) * std::exp(-x)) / -std::expm1(-x) : 1.0);
}

}  // namespace

TEST_CASE("ndf moment: Beckmann returns alpha", "[sigma][global][moment]") {
    for (double alpha : {0.01, 0.05, 0.2, 0.5, 0.8}) {
        INFO("alpha = " << alpha);
        // No masking: f(h, h)·cos⁶θh = P22/4 exactly.
        const Beckmann<> bare(alpha, Fresnel<>::none(), Masking::none);
        const GlobalSigma g = global_sigma(bare, moment_options());
        CHECK(g.status == Status::ok);
        CHECK(std::abs(g.sigma / beckmann_truncated_sigma(alpha, 3) - 1) < 1e-6);
        CHECK(global_sigma_ndf_moment(bare).sigma == g.sigma);
        // A conductor with height-correlated masking: G2(h, h) = 1/(1 + 2Λ) removes mass at grazing
        // slopes only, so the moment is α to 1e-6 for α ≤ 0.2 and slightly below α beyond.
        const Beckmann<> metal(alpha, Fresnel<>::conductor({0.2, 0.9, 1.1}, {3.9, 2.4, 2.2}));
        const GlobalSigma m = global_sigma_ndf_moment(metal);
        if (alpha <= 0.2)
            CHECK(std::abs(m.sigma / alpha - 1) < 1e-6);
        else
            CHECK((m.sigma < alpha && m.sigma > 0.97 * alpha));
    }
    // anisotropic: E[m̃x² + m̃y²] = (αx² + αy²)/2 (64 azimuths; 16 would be 2 % off at αy/αx = 3)
    const Beckmann<> aniso(BeckmannDistribution<>{0.1, 0.3}, Fresnel<>::none(), Masking::none);
    CHECK(std::abs(global_sigma_ndf_moment(aniso).sigma / std::sqrt((0.01 + 0.09) / 2) - 1) < 1e-6);
}

TEST_CASE("ndf moment: a two-lobe Beckmann mixture returns sqrt(sum w alpha^2 / sum w)", "[sigma][global][moment]") {
    for (auto [w1, a1, w2, a2] : {std::tuple{0.6, 0.02, 0.4, 0.3}, {0.7, 0.035, 0.3, 0.25}, {1.0, 0.1, 3.0, 0.05}}) {
        const Mixture<> mix({{w1, Beckmann<>(a1, Fresnel<>::none(), Masking::none)},
                             {w2, Beckmann<>(a2, Fresnel<>::none(), Masking::none)}});
        const double expected = std::sqrt((w1 * a1 * a1 + w2 * a2 * a2) / (w1 + w2));
        INFO(w1 << " x " << a1 << " + " << w2 << " x " << a2);
        CHECK(std::abs(global_sigma_ndf_moment(mix).sigma / expected - 1) < 1e-6);
    }
}

TEST_CASE("ndf moment: EPD (CTD without diffraction) returns beta*sqrt(Gamma(2/p)/Gamma(1/p))",
          "[sigma][global][moment]") {
    for (auto [beta, p] : {std::pair{0.1, 1.0}, {0.05, 0.5}, {0.15, 1.5}, {0.2, 3.0}}) {
        CtdParams<> q;
        q.beta = beta;
        q.p = p;
        q.masking = Masking::none;
        const Ctd<> ctd(q);
        const double expected = beta * std::sqrt(std::tgamma(2 / p) / std::tgamma(1 / p));
        INFO("beta = " << beta << ", p = " << p);
        CHECK(std::abs(global_sigma_ndf_moment(ctd).sigma / expected - 1) < 1e-5);
    }
}

TEST_CASE("ndf moment: GGX and Lambert return the moment truncated at t_max", "[sigma][global][moment]") {
    for (double t_max : {3.0, 10.0})
        for (double alpha : {0.05, 0.2, 0.5}) {
            GlobalFitOptions o = moment_options();
            o.t_max = t_max;
            o.samples = 2048;  // the integrand does not vanish at t_max: midpoint rule O(h²)
            const Ggx<> ggx(alpha, Fresnel<>::none(), Masking::none);
            INFO("alpha = " << alpha << ", t_max = " << t_max);
            CHECK(std::abs(global_sigma(ggx, o).sigma / ggx_truncated_sigma(alpha, t_max) - 1) < 1e-5);
        }
    // Lambert: P ∝ cos⁶θh = (1 + x)^(−3), x = t²: E = (∫₀ˣ x(1 + x)^(−3) dx)/(∫₀ˣ (1 + x)^(−3) dx).
    const double x = 9, den = 0.5 * (1 - 1 / ((1 + x) * (1 + x))), num = (1 - 1 / (1 + x)) - den;
    GlobalFitOptions o = moment_options();
    o.samples = 2048;
    CHECK(std::abs(global_sigma(Lambert<>(), o).sigma / std::sqrt(num / den) - 1) < 1e-5);
}

TEST_CASE("ndf moment: bad options and zero BSDFs", "[sigma][global][moment]") {
    GlobalFitOptions o = moment_options();
    o.azimuths = 0;
    CHECK(global_sigma(Lambert<>(), o).status == Status::invalid_options);
    o = moment_options();
    o.t_max = std::nan("");
    CHECK(global_sigma_ndf_moment(Lambert<>(), o).status == Status::invalid_options);
    const GlobalSigma z = global_sigma_ndf_moment(Lambert<>(Rgb<double>(0.0)));
    CHECK(z.status == Status::zero_value);
    CHECK(z.sigma == GlobalFitOptions{}.sigma_max);
    // the least-squares fit stays the default
    CHECK(GlobalFitOptions{}.fit == GlobalFit::least_squares);
}

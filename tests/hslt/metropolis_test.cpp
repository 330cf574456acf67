// Detailed balance with a state-dependent step: a Metropolis–Hastings
// chain on a known 2-D target whose proposal uses s(h) through the helper reproduces the
// target; the same chain without the reverse-step correction is biased. The same for a defensive
// mixture of the local and a broad step, with and without its mixture density; the mixture
// density and the tempered σ against their closed forms.
#include <catch2/catch.hpp>

#include <array>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <localsigma/hslt.hpp>

using namespace localsigma;
using namespace localsigma::hslt;

namespace {

// Target: 0.6·N((0,0), 0.1²I) + 0.4·N((1, 0.5), 0.5²I) in the slope plane.
struct Target {
    double w1 = 0.6, s1 = 0.1, w2 = 0.4, s2 = 0.5;
    Vec2<double> m1{0, 0}, m2{1, 0.5};
    double log_density(const Vec2<double>& h) const {
        auto g = [](const Vec2<double>& x, const Vec2<double>& m, double s) {
            const Vec2<double> d = x - m;
            return std::exp(-(d.x * d.x + d.y * d.y) / (2 * s * s)) / (2 * std::numbers::pi * s * s);
        };
        return std::log(w1 * g(h, m1, s1) + w2 * g(h, m2, s2));
    }
    Vec2<double> sample(std::mt19937_64& rng) const {
        std::uniform_real_distribution<double> u(0, 1);
        std::normal_distribution<double> n(0, 1);
        return u(rng) < w1 ? m1 + Vec2<double>(n(rng), n(rng)) * s1 : m2 + Vec2<double>(n(rng), n(rng)) * s2;
    }
    /// CDF of the projection p·h for a unit vector p (a mixture of 1-D normals).
    double projected_cdf(double x, const Vec2<double>& p) const {
        auto phi = [](double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); };
        return w1 * phi((x - dot2(p, m1)) / s1) + w2 * phi((x - dot2(p, m2)) / s2);
    }
    static double dot2(const Vec2<double>& a, const Vec2<double>& b) { return a.x * b.x + a.y * b.y; }
};

/// A strongly state-dependent "local σ": narrow steps in the narrow mode, wide outside.
double local_step(const Vec2<double>& h) { return 0.03 + 0.5 * std::min(1.0, std::sqrt(h.x * h.x + h.y * h.y)); }

/// Kolmogorov–Smirnov statistic of samples against a CDF, and its asymptotic p-value
/// Q_KS(√n·D) = 2 Σ (−1)^{k−1} exp(−2k²λ²) (Kolmogorov 1933; Numerical Recipes §14.3.3).
double ks_p_value(std::vector<double> x, const auto& cdf) {
    std::sort(x.begin(), x.end());
    const double n = static_cast<double>(x.size());
    double d = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        const double f = cdf(x[k]);
        d = std::max({d, std::abs(f - k / n), std::abs((k + 1) / n - f)});
    }
    const double lambda = (std::sqrt(n) + 0.12 + 0.11 / std::sqrt(n)) * d;
    double q = 0;
    for (int k = 1; k <= 100; ++k) q += 2 * ((k % 2) ? 1 : -1) * std::exp(-2.0 * k * k * lambda * lambda);
    return std::clamp(q, 0.0, 1.0);
}

/// The kernels under test: the state-dependent step with and without its reverse-step
/// correction; the defensive mixture (with probability ε a fixed broad step, else the local one)
/// with its mixture density, and with the local component's density alone.
enum class Kernel { corrected, uncorrected, mixture, mixture_local_density_only, lobes, lobes_drawn_density_only };

/// A state-dependent two-lobe view (as local_lobes gives one): a narrow lobe whose weight and σ
/// move with h, and a broad one.
struct Lobes2 {
    std::array<Step2, 2> steps;
    std::array<double, 2> weights;
};
Lobes2 lobes_at(const Vec2<double>& h) {
    const double w = 0.5 + 0.4 * std::tanh(3 * h.x);
    return {{Step2::isotropic(0.05 * (1 + 2 * std::sqrt(h.x * h.x + h.y * h.y))), Step2::isotropic(0.5)}, {w, 1 - w}};
}

constexpr double kBroadStep = 0.4, kEps = 0.3;

/// Run `chains` independent chains, each started from an exact sample of the target, for
/// `steps` MH steps; return the final states. With a correct kernel they are exact target
/// samples (π is invariant), independent of each other.
std::vector<Vec2<double>> run(Kernel kernel, int chains, int steps, std::uint64_t seed) {
    const Target target;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Vec2<double>> out;
    out.reserve(chains);
    const bool mixture = kernel == Kernel::mixture || kernel == Kernel::mixture_local_density_only;
    const bool lobes = kernel == Kernel::lobes || kernel == Kernel::lobes_drawn_density_only;
    const Step2 broad = Step2::isotropic(kBroadStep);
    for (int c = 0; c < chains; ++c) {
        Vec2<double> h = target.sample(rng);
        for (int s = 0; s < steps; ++s) {
            const double sx = local_step(h);
            const bool wide = mixture && u(rng) < kEps;
            const Lobes2 lx = lobes_at(h);
            const int drawn = lobes && u(rng) >= lx.weights[0] ? 1 : 0;
            const Vec2<double> y = lobes ? perturb(h, lx.steps[std::size_t(drawn)], u(rng), u(rng))
                                         : perturb(h, wide ? kBroadStep : sx, u(rng), u(rng));
            const double sy = local_step(y);  // the reverse step, evaluated at the proposal
            double log_a = target.log_density(y) - target.log_density(h);
            switch (kernel) {
                case Kernel::corrected:
                case Kernel::mixture_local_density_only:
                    log_a += log_proposal_ratio(h, y, sx, sy);
                    break;
                case Kernel::uncorrected:
                    break;
                case Kernel::mixture:
                    log_a += log_mixture_density(h, y, Step2::isotropic(sy), broad, kEps) -
                             log_mixture_density(y, h, Step2::isotropic(sx), broad, kEps);
                    break;
                case Kernel::lobes: {
                    const Lobes2 ly = lobes_at(y);
                    log_a += log_lobe_mixture_density(h, y, ly.steps, ly.weights) -
                             log_lobe_mixture_density(y, h, lx.steps, lx.weights);
                    break;
                }
                case Kernel::lobes_drawn_density_only: {  // the drawn lobe's Gaussian at both states
                    const Lobes2 ly = lobes_at(y);
                    log_a += log_proposal_ratio(h, y, lx.steps[std::size_t(drawn)], ly.steps[std::size_t(drawn)]);
                    break;
                }
            }
            if (u(rng) < acceptance(log_a)) h = y;
        }
        out.push_back(h);
    }
    return out;
}

double min_p_over_projections(const std::vector<Vec2<double>>& states) {
    const Target target;
    double pmin = 1;
    for (double angle : {0.0, std::numbers::pi / 2, std::numbers::pi / 4, 3 * std::numbers::pi / 4}) {
        const Vec2<double> p(std::cos(angle), std::sin(angle));
        std::vector<double> x;
        x.reserve(states.size());
        for (const auto& h : states) x.push_back(Target::dot2(p, h));
        pmin = std::min(pmin, ks_p_value(x, [&](double v) { return target.projected_cdf(v, p); }));
    }
    return pmin;
}

}  // namespace

TEST_CASE("MH with a state-dependent step and the helper's proposal ratio keeps the target", "[hslt][mh]") {
    // 20000 independent chains × 40 steps. KS tests of 4 projections against the exact
    // marginal CDFs; significance 0.001 per test (family-wise ≈ 0.004).
    const auto states = run(Kernel::corrected, 20000, 40, 1);
    CHECK(min_p_over_projections(states) > 0.001);
}

TEST_CASE("the same chain without the reverse-step correction is biased", "[hslt][mh]") {
    // Dropping T(y→x)/T(x→y) leaves the acceptance of a symmetric proposal: the chain then
    // drifts away from the target. The test would pass only if the correction did not matter.
    const auto states = run(Kernel::uncorrected, 20000, 40, 1);
    CHECK(min_p_over_projections(states) < 1e-6);
}

TEST_CASE("a defensive mixture of the local and a broad step keeps the target with its mixture density", "[hslt][mh]") {
    // Same protocol and significance; with probability ε = 0.3 the step is a fixed broad one.
    const auto states = run(Kernel::mixture, 20000, 40, 1);
    CHECK(min_p_over_projections(states) > 0.001);
}

TEST_CASE("the mixture with the local component's density alone is biased", "[hslt][mh]") {
    // The broad draws are then weighed as if the local step had made them.
    const auto states = run(Kernel::mixture_local_density_only, 20000, 40, 1);
    CHECK(min_p_over_projections(states) < 1e-6);
}

TEST_CASE("a step whose sigma is drawn from a lobe view keeps the target with the lobe mixture density", "[hslt][mh]") {
    // Same protocol and significance: the lobe drawn with state-dependent weights, its σ
    // state-dependent too; the mixture over both lobes at both states in the ratio.
    const auto states = run(Kernel::lobes, 20000, 40, 1);
    CHECK(min_p_over_projections(states) > 0.001);
}

TEST_CASE("the lobe draw weighed by the drawn lobe's density alone is biased", "[hslt][mh]") {
    const auto states = run(Kernel::lobes_drawn_density_only, 20000, 40, 1);
    CHECK(min_p_over_projections(states) < 1e-6);
}

TEST_CASE("log_lobe_mixture_density: the K-component sum, weights normalised, and its limits", "[hslt][proposal]") {
    const std::array<Step2, 3> L{Step2::anisotropic(0.3, 0.05, 0.02), Step2::isotropic(0.4), Step2::isotropic(0.01)};
    const Vec2<double> from{0.1, -0.2};
    for (const Vec2<double> to : {Vec2<double>{0.12, -0.21}, Vec2<double>{0.9, 0.4}, Vec2<double>{3.0, 3.0}}) {
        const std::array<double, 3> w{2.0, 1.0, 1.0};
        double direct = 0;
        for (int k = 0; k < 3; ++k)
            direct += w[std::size_t(k)] / 4 * std::exp(log_proposal_density(to, from, L[std::size_t(k)]));
        if (direct > 0) CHECK(log_lobe_mixture_density(to, from, L, w) == Approx(std::log(direct)).epsilon(1e-12));
        // two components: the defensive mixture's formula
        const std::array<double, 2> w2{0.75, 0.25};
        CHECK(log_lobe_mixture_density(to, from, std::span(L).first(2), w2) ==
              Approx(log_mixture_density(to, from, L[0], L[1], 0.25)).epsilon(1e-12));
        // one component, NaN and negative weights ignored
        const std::array<double, 3> one{std::nan(""), -1.0, 5.0};
        CHECK(log_lobe_mixture_density(to, from, L, one) ==
              Approx(log_proposal_density(to, from, L[2])).epsilon(1e-12));
    }
    const std::array<double, 2> none{0.0, -1.0};
    CHECK(log_lobe_mixture_density(from, from, std::span(L).first(2), none) ==
          -std::numeric_limits<double>::infinity());
    const std::array<double, 3> w3{1.0, 1.0, 1.0};
    CHECK(log_lobe_mixture_density(from, from, std::span(L).first(2), w3) == -std::numeric_limits<double>::infinity());
}

TEST_CASE("log_mixture_density: the two-component formula, its limits and its normalisation", "[hslt][proposal]") {
    const Step2 a = Step2::anisotropic(0.3, 0.05, 0.02), b = Step2::isotropic(0.4);
    const Vec2<double> from{0.1, -0.2};
    // ε = 0 and ε = 1: one component; a NaN ε: −inf
    for (const Vec2<double> to : {Vec2<double>{0.12, -0.21}, Vec2<double>{0.9, 0.4}}) {
        CHECK(log_mixture_density(to, from, a, b, 0.0) == log_proposal_density(to, from, a));
        CHECK(log_mixture_density(to, from, a, b, 1.0) == log_proposal_density(to, from, b));
        CHECK(log_mixture_density(to, from, a, b, std::nan("")) == -std::numeric_limits<double>::infinity());
        // against the direct sum of the two densities
        const double eps = 0.25;
        const double direct = std::log((1 - eps) * std::exp(log_proposal_density(to, from, a)) +
                                       eps * std::exp(log_proposal_density(to, from, b)));
        CHECK(log_mixture_density(to, from, a, b, eps) == Approx(direct).epsilon(1e-12));
    }
    // far in the tail of the narrow component, where its exp underflows: the broad one remains
    const Vec2<double> far{3.0, 3.0};
    CHECK(std::isfinite(log_mixture_density(far, from, a, b, 0.1)));
    CHECK(log_mixture_density(far, from, a, b, 0.1) == Approx(std::log(0.1) + log_proposal_density(far, from, b)));
    // integrates to 1: midpoint rule on a grid covering both components (±8 broad widths)
    const int n = 1200;
    const double half = 8 * 0.4, dx = 2 * half / n;
    double sum = 0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
            const Vec2<double> to{from.x - half + (i + 0.5) * dx, from.y - half + (k + 0.5) * dx};
            sum += std::exp(log_mixture_density(to, from, a, b, 0.3)) * dx * dx;
        }
    CHECK(sum == Approx(1.0).epsilon(2e-3));
}

TEST_CASE("tempered_sigma: the geometric interpolation and its limits", "[hslt][step]") {
    CHECK(tempered_sigma(0.02, 0.2, 1.0) == 0.02);
    CHECK(tempered_sigma(0.02, 0.2, 0.0) == 0.2);
    CHECK(tempered_sigma(0.02, 0.2, 0.5) == Approx(std::sqrt(0.02 * 0.2)).epsilon(1e-14));
    CHECK(tempered_sigma(0.02, 0.2, 0.25) == Approx(std::pow(0.02, 0.25) * std::pow(0.2, 0.75)).epsilon(1e-14));
    // the ratio of two tempered σ with the same global value is the local ratio to the power β
    CHECK(tempered_sigma(0.3, 0.1, 0.4) / tempered_sigma(0.02, 0.1, 0.4) == Approx(std::pow(15.0, 0.4)).epsilon(1e-13));
    // outside [0, 1] clamped; unusable inputs leave σ_local unchanged
    CHECK(tempered_sigma(0.02, 0.2, 2.0) == 0.02);
    CHECK(tempered_sigma(0.02, 0.2, -1.0) == 0.2);
    CHECK(tempered_sigma(0.02, 0.0, 0.5) == 0.02);
    CHECK(tempered_sigma(0.02, std::numeric_limits<double>::infinity(), 0.5) == 0.02);
    CHECK(tempered_sigma(0.02, 0.2, std::nan("")) == 0.02);
    CHECK(std::isnan(tempered_sigma(std::nan(""), 0.2, 0.5)));
}

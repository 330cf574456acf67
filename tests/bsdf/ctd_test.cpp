// The CTD model (bsdf/ctd.hpp): reduction to Beckmann at p = 1 without diffraction, agreement of
// the three σ methods, reciprocity, the white furnace with diffraction off and on, sampling
// against the pdf (χ²), no NaN at h = n and at grazing for double and duals, the K-correlation
// spectrum's σ closed form, parameter validation. Tolerances and measured values: docs/ctd.md §9.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <localsigma/bsdf/any.hpp>
#include <localsigma/bsdf/ctd.hpp>

#include "../support/chi2_family.hpp"
#include "../support/method_agreement.hpp"
#include "../support/test_support.hpp"

using namespace localsigma;
using lstest::V3;

namespace {
constexpr double kPi = std::numbers::pi;

double rel(double a, double b) { return lstest::rel_diff(a, b); }

using lstest::gl16_panels;

struct NamedCtd {
    std::string name;
    CtdParams<double> params;
};

/// Presets plus the corners of the parameter space (heavy/flat EPD, strong/broad/narrow spectra).
std::vector<NamedCtd> models() {
    std::vector<NamedCtd> m{{"polished_aluminium", ctd_presets::polished_aluminium<double>()},
                            {"glossy_plastic", ctd_presets::glossy_plastic<double>()},
                            {"satin_gold", ctd_presets::satin_gold<double>()},
                            {"rough_ceramic", ctd_presets::rough_ceramic<double>()}};
    const CtdParams<double> heavy{.beta = 0.05,
                                  .p = 0.25,
                                  .fresnel = Fresnel<double>::conductor({0.2, 0.9, 1.1}, {3.9, 2.5, 2.3}),
                                  .sigma_s = 0.02,
                                  .corr_b = 0.3,
                                  .corr_c = 1.2,
                                  .diffuse = Rgb<double>(0.1, 0.2, 0.3)};
    m.push_back({"heavy tails p=0.25, broad spectrum", heavy});
    const CtdParams<double> flat{.beta = 0.3,
                                 .p = 4,
                                 .fresnel = Fresnel<double>::schlick({0.9, 0.8, 0.5}),
                                 .masking = Masking::separable,
                                 .sigma_s = 0.01,
                                 .corr_b = 40,
                                 .corr_c = 6};
    m.push_back({"flat top p=4, narrow spectrum, separable", flat});
    return m;
}

/// A random configuration: half sampled from the model (near its lobes), half uniform.
template <class M>
bool random_configuration(const M& m, lstest::Rng& rng, int n, V3& i, V3& o) {
    const double ct = std::sqrt(rng.uniform()), phi = 2 * kPi * rng.uniform();
    i = V3(std::sqrt(1 - ct * ct) * std::cos(phi), std::sqrt(1 - ct * ct) * std::sin(phi), ct);
    if (n % 2 == 0) {
        const auto s = m.sample(i, rng.uniform(), rng.uniform(), rng.uniform());
        if (!s) return false;
        o = s->o;
    } else {
        o = lstest::uniform_hemisphere(rng);
    }
    return i.z > 0 && o.z > 0;
}

/// Calls f(n, i, o) for the valid ones among `count` random configurations of m (seeded).
template <class M, class F>
void for_random_configurations(const M& m, std::uint64_t seed, int count, F&& f) {
    lstest::Rng rng(seed);
    for (int n = 0; n < count; ++n) {
        V3 i, o;
        if (random_configuration(m, rng, n, i, o)) f(n, i, o);
    }
}

/// CHECKs rel(a[c], b[c]) ≤ tol in every channel; returns the largest of the three.
double check_channels_close(const Rgb<double>& a, const Rgb<double>& b, double tol) {
    double worst = 0;
    for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, rel(a[c], b[c]));
        CHECK(rel(a[c], b[c]) <= tol);
    }
    return worst;
}

/// The finite-difference tolerance on σ (relative, against dual) of the agreement tests:
/// 2e-5·max(1, (1e-2/t)²) + (δ/min(cos θi, cos θo))², δ = ε_mach^{1/3} (reasons in the agreement test).
double fd_tolerance(double t, const V3& i, const V3& o) {
    const double delta = std::cbrt(std::numeric_limits<double>::epsilon());
    return 2e-5 * std::max(1.0, std::pow(1e-2 / std::max(t, 1e-12), 2)) + std::pow(delta / std::min(i.z, o.z), 2);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST_CASE("CTD: p = 1 without diffraction reduces to Beckmann (values and sigma, all methods)", "[ctd][reduction]") {
    // Values: the only difference is Λ from the table (≤ 3.4e-12 relative at p = 1, epd_test.cpp),
    // so ≤ 1e-6 is loose; measured ≈ 1e-12. σ: the difference is the table's derivatives
    // (≤ 3e-11, ≤ 7e-9); at grazing the t-derivatives of ln G2 and of ln(cos θi cos θo) cancel
    // (g″ at t = 0 is a difference of terms ≈ 2/cos²θ) and amplify them, so the σ comparison
    // takes cos θi, cos θo ≥ 0.02 (tolerance 1e-6 relative; measured in the WARN line).
    const auto gold = Fresnel<double>::conductor({0.188, 0.544, 1.332}, {3.403, 2.231, 1.869});
    struct Case {
        double beta;
        Fresnel<double> f;
        Masking masking;
    };
    const std::vector<Case> cases{{0.03, gold, Masking::height_correlated},
                                  {0.2, Fresnel<double>::dielectric(1.5), Masking::height_correlated},
                                  {0.7, Fresnel<double>::none(), Masking::separable}};
    for (const auto& c : cases) {
        CtdParams<double> p;
        p.beta = c.beta;
        p.p = 1;
        p.fresnel = c.f;
        p.masking = c.masking;
        const Ctd<double> ctd(p);
        const Beckmann<double> beck(BeckmannDistribution<double>{c.beta, c.beta}, c.f, c.masking);
        double worst_v = 0, worst_s = 0;
        for_random_configurations(beck, 17, 2500, [&](int, const V3& i, const V3& o) {
            worst_v = std::max(worst_v, check_channels_close(ctd.eval(i, o), beck.eval(i, o), 1e-6));
            if (!(i.z >= 0.02 && o.z >= 0.02)) return;
            for (Slice slice : {Slice::difference, Slice::incident})
                for (Measure measure : {Measure::slope, Measure::bsdf})
                    for (Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
                        SigmaOptions opt;
                        opt.slice = slice;
                        opt.measure = measure;
                        const LocalSigma x = local_sigma(ctd, i, o, method, opt),
                                         y = local_sigma(beck, i, o, method, opt);
                        INFO("beta = " << c.beta << " " << to_string(slice) << "/" << to_string(measure) << "/"
                                       << to_string(method) << ": " << x.sigma2_raw << " vs " << y.sigma2_raw << " ("
                                       << to_string(x.status) << "/" << to_string(y.status) << ")");
                        CHECK(x.status == y.status);
                        if (!x.ok() || !y.ok()) continue;
                        worst_s = std::max(worst_s, rel(x.sigma2_raw, y.sigma2_raw));
                        CHECK(rel(x.sigma2_raw, y.sigma2_raw) <= 1e-6);
                    }
        });
        WARN("p = 1 reduction, beta = " << c.beta << ": worst relative value difference " << worst_v << ", sigma^2 "
                                        << worst_s);
    }
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("CTD: analytic, dual and finite differences agree on 10^4 random configurations", "[ctd][agreement]") {
    // 6 models × 1800 configurations (≥ 10⁴ valid ones), both slices, both measures. Tolerances on
    // σ (relative, unclamped estimates where both methods fit):
    //  analytic vs dual: 1e-9 (both exact to rounding: the analytic method differentiates the same
    //    interpolants — Λ table, L Chebyshev series — in closed form);
    //  finite differences vs dual: 2e-5·max(1, (1e-2/t)²) + (δ/min(cos θi, cos θo))², δ = 6.1e-6
    //    rad — truncation O((δ/σ)²) as for the other models; for p < 1 the cusp of exp(−x^p) at
    //    t → 0 makes ln m vary on the scale t, so the O((δ/t)²) term grows below t ≈ 1e-2; and near
    //    the horizon ln cos θ varies on the scale cos θ (any model: these are configurations, not
    //    CTD properties).
    // Statuses must agree between analytic and dual (not_decreasing ≡ clamped_max: flat).
    int total = 0;
    for (const auto& nm : models()) {
        const Ctd<double> m(nm.params);
        for (Slice slice : {Slice::difference, Slice::incident})
            for (Measure measure : {Measure::slope, Measure::bsdf}) {
                SigmaOptions opt;
                opt.slice = slice;
                opt.measure = measure;
                lstest::AgreementTally tally;
                for_random_configurations(m, 4242, 1800, [&](int, const V3& i, const V3& o) {
                    const lstest::SigmaTriple r =
                        lstest::three_methods([&](Method method) { return local_sigma(m, i, o, method, opt); });
                    const auto& [a, d, f] = r;
                    INFO(nm.name << " " << to_string(slice) << "/" << to_string(measure) << " i=(" << i.x << "," << i.y
                                 << "," << i.z << ") o=(" << o.x << "," << o.y << "," << o.z << ") sigma2 a/d/f="
                                 << a.sigma2_raw << "/" << d.sigma2_raw << "/" << f.sigma2_raw << " status "
                                 << to_string(a.status) << "/" << to_string(d.status) << "/" << to_string(f.status));
                    lstest::require_no_nan(r);
                    tally.compare_fitted(r, 1e-9, fd_tolerance(a.t, i, o), true);
                });
                WARN(nm.name << " " << to_string(slice) << "/" << to_string(measure) << ": " << tally.valid
                             << " configurations, " << tally.compared << " compared; worst analytic-dual "
                             << tally.worst_ad << ", worst fd-dual as a fraction of its tolerance " << tally.worst_fd);
                CHECK(tally.compared >= 0.95 * tally.fitted);
                if (measure == Measure::slope) CHECK(tally.compared >= 1800 / 4);
                total += slice == Slice::difference && measure == Measure::slope ? tally.valid : 0;
            }
    }
    CHECK(total >= 10000);
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("CTD: reciprocity f(i, o) = f(o, i) and sigma(i, o) = sigma(o, i) on the difference slice",
          "[ctd][reciprocity]") {
    // Every factor is symmetric in (i, o): cos θd is evaluated as ½(i·h + o·h), Λi + Λo, cos θi cos θo,
    // |(i + o)_xy|², and the plastic diffuse (1 − F(cos θi))(1 − F(cos θo)). Rounding differs only
    // in the order of sums: ≤ 1e-13 relative. σ on the difference slice is symmetric (docs/math.md §3).
    for (const auto& nm : models()) {
        const Ctd<double> m(nm.params);
        double worst = 0, worst_s = 0;
        for_random_configurations(m, 99, 2000, [&](int n, const V3& i, const V3& o) {
            worst = std::max(worst, check_channels_close(m.eval(i, o), m.eval(o, i), 1e-13));
            if (n % 10 == 0) {
                const LocalSigma x = local_sigma(m, i, o), y = local_sigma(m, o, i);
                CHECK(x.status == y.status);
                if (x.ok() && y.ok()) {
                    worst_s = std::max(worst_s, rel(x.sigma2_raw, y.sigma2_raw));
                    CHECK(rel(x.sigma2_raw, y.sigma2_raw) <= 1e-9);
                }
            }
        });
        WARN(nm.name << ": worst relative |f(i,o) - f(o,i)| " << worst << ", sigma^2 " << worst_s);
    }
}

// ---------------------------------------------------------------------------------------------
namespace {

/// ∫ specular_term·cos θo dω by the exact-boundary half-vector rule of test_support.hpp.
double specular_albedo(const Ctd<double>& m, const V3& i, int c, int panels = 12) {
    const double s = std::max(0.01, double(m.params().beta));
    const lstest::HalfVectorQuadrature hq{i, s, s, panels, panels, 16};
    return hq.upper([&](const V3& o) { return m.specular_term(i, o)[c] * o.z; });
}

/// ∫ diffraction_term·cos θo dω = ∫ diffraction_term d²f̂ over the propagating disk, i in the xz
/// plane: polar coordinates about f̂ = 0 (φ ∈ [0, π], doubled), r log-uniform from 1e-7/b′ to
/// r_max/2 (resolves narrow cores and heavy tails alike), then
/// r = r_max/2·(2 − (1 − v)²) on the outer half (removes the √ of cos θo at the rim).
double diffraction_albedo(const Ctd<double>& m, double mu, int c, int refine = 1) {
    const double si = std::sqrt(1 - mu * mu);
    const V3 i(si, 0, mu);
    const double bp = m.params().corr_b / m.params().wavelength[c];
    double s = 0;
    gl16_panels(0, kPi, 8 * refine, [&](double phi, double wphi) {
        const double cphi = std::cos(phi), sphi = std::sin(phi), d = si * cphi;
        const double rmax = d + std::sqrt(d * d + mu * mu);
        auto f = [&](double r) {
            const double ox = r * cphi - si, oy = r * sphi, oz2 = 1 - ox * ox - oy * oy;
            return oz2 > 0 ? m.diffraction_term(i, V3(ox, oy, std::sqrt(oz2)))[c] : 0.0;
        };
        const double lo = std::log(1e-7 / bp), hi = std::log(rmax / 2);
        if (hi > lo)
            gl16_panels(lo, hi, std::max(2, static_cast<int>(std::ceil((hi - lo) / 0.5))) * refine,
                        [&](double eta, double w) {
                            const double r = std::exp(eta);
                            s += 2 * wphi * w * r * r * f(r);
                        });
        gl16_panels(0, 1, 4 * refine, [&](double v, double w) {
            const double rh = rmax / 2, r = rh * (2 - (1 - v) * (1 - v)), drdv = 2 * rh * (1 - v);
            s += 2 * wphi * w * drdv * r * f(r);
        });
    });
    return s;
}

struct IsEstimate {
    double mean = 0, stderr_ = 0;
    long non_finite = 0;
};
IsEstimate importance_sampled_albedo(const Ctd<double>& m, const V3& i, int c, std::uint64_t seed, int n) {
    lstest::Rng rng(seed);
    double s = 0, s2 = 0;
    IsEstimate e;
    for (int k = 0; k < n; ++k) {
        const auto smp = m.sample(i, rng.uniform(), rng.uniform(), rng.uniform());
        if (!smp) continue;
        const double w = smp->weight[c];
        if (!std::isfinite(w)) ++e.non_finite;
        s += w;
        s2 += w * w;
    }
    e.mean = s / n;
    e.stderr_ = std::sqrt(std::max(0.0, s2 / n - e.mean * e.mean) / (n - 1));
    return e;
}

}  // namespace

TEST_CASE("CTD: white furnace with Fresnel none and no diffuse, diffraction off", "[ctd][furnace]") {
    // Smith masking with Λ_EPD: ρ(i) ≤ 1; quadrature converged to 1e-6 (1e-5 at 88°, checked
    // against a finer rule), asserted ≤ 1 + 1e-6 (1e-5); the importance-sampled estimate agrees
    // within 4σ + 1e-5.
    for (double p : {0.25, 1.0, 4.0})
        for (double beta : {0.02, 0.3, 1.0})
            for (double theta : {0.0, 45.0, 75.0, 88.0}) {
                const CtdParams<double> par{.beta = beta, .p = p};
                const Ctd<double> m(par);
                const V3 i = lstest::spherical(theta * kPi / 180, 0.3);
                const double q = specular_albedo(m, i, 0);
                const double qf = (theta == 0.0 || theta == 88.0) ? specular_albedo(m, i, 0, 16) : q;
                const IsEstimate e = importance_sampled_albedo(m, i, 0, 5, 10000);
                INFO("p = " << p << ", beta = " << beta << ", theta = " << theta << ": quadrature " << q << " (finer "
                            << qf << "), IS " << e.mean << " +- " << e.stderr_);
                const double tq = theta > 85 ? 1e-5 : 1e-6;
                CHECK(std::abs(q - qf) <= tq);
                CHECK(q <= 1 + tq);
                CHECK(e.non_finite == 0);
                CHECK(std::abs(e.mean - q) <= 4 * e.stderr_ + 1e-5);
            }
}

TEST_CASE("CTD: white furnace with Fresnel none and no diffuse, diffraction on", "[ctd][furnace]") {
    // For a narrow specular lobe the halo carries at most the specular loss (Jensen, docs/ctd.md
    // §4); the light that follows D is moved, not created. What remains is second order in the
    // widths: at normal incidence a wide D lobe loses a little less than its peak (tilted facets
    // see a smaller local incidence; ρ0 corrects this to first order), and the halo's share 1 − ξ
    // grows slightly in its tail. Measured (this sweep and a 1620-configuration sweep of the
    // parameter corners, docs/ctd.md §9): ≤ 1 + 1e-5 for θi ≥ 45°; at θi = 0 an excess ≤ 2e-4 for
    // b ≥ 0.3 µm, ≤ 7e-3 at the corner b = 0.1 µm (b/λ ≈ 0.2), c = 101, σs = 20 nm.
    // Asserted: ≤ 1 + 2e-5 at θi = 85°, ≤ 1 + 5e-4 at θi = 0, the corner ≤ 1 + 1e-2, and the
    // presets (Fresnel none, no diffuse) ≤ 1 + 3e-4 at θi ∈ {0°, 40°, 80°, 89.5°}. Both quadratures are converged
    // to ≤ 1e-6 (checked against finer rules on a subset).
    double worst_normal = 0, worst_oblique = 0;
    int k = 0;
    struct Shape {
        double beta, p, b, c;
    };
    const Shape shapes[] = {{0.003, 0.5, 0.3, 4}, {0.003, 0.5, 50, 1.2}, {0.05, 2, 5, 2},
                            {0.4, 2, 0.3, 4},     {0.4, 2, 5, 1.2},      {0.4, 0.5, 50, 4}};
    for (double sigma : {0.005, 0.02})
        for (const Shape& sh : shapes)
            for (double theta : {0.0, 85.0}) {
                const double beta = sh.beta, b = sh.b, cc = sh.c;
                const CtdParams<double> par{.beta = beta, .p = sh.p, .sigma_s = sigma, .corr_b = b, .corr_c = cc};
                const Ctd<double> m(par);
                const double mu = std::cos(theta * kPi / 180);
                const V3 i(std::sqrt(1 - mu * mu), 0, mu);
                const int c = 2;  // the shortest wavelength: the strongest diffraction
                const double sa = specular_albedo(m, i, c), da = diffraction_albedo(m, mu, c);
                INFO("sigma_s = " << sigma << ", beta = " << beta << ", b = " << b << ", c = " << cc << ", theta = "
                                  << theta << ": specular " << sa << " + halo " << da << " = " << sa + da);
                if ((k++) % 6 == 0) {
                    CHECK(std::abs(da - diffraction_albedo(m, mu, c, 2)) <= 1e-6);
                    CHECK(std::abs(sa - specular_albedo(m, i, c, 16)) <= 1e-6);
                }
                if (theta >= 45) {
                    worst_oblique = std::max(worst_oblique, sa + da);
                    CHECK(sa + da <= 1 + 2e-5);
                } else {
                    worst_normal = std::max(worst_normal, sa + da);
                    CHECK(sa + da <= 1 + 5e-4);
                }
            }
    {
        const CtdParams<double> par{.beta = 0.4, .p = 5, .sigma_s = 0.02, .corr_b = 0.1, .corr_c = 101};
        const Ctd<double> m(par);
        const double tot = specular_albedo(m, V3(0, 0, 1), 2) + diffraction_albedo(m, 1.0, 2);
        WARN(
            "furnace with diffraction at the parameter corner (b = 0.1 um, c = 101, sigma_s = 20 nm, beta = 0.4, p = "
            "5): "
            << tot);
        CHECK(tot <= 1 + 1e-2);
    }
    WARN("furnace with diffraction: max albedo " << worst_normal << " at theta_i = 0, " << worst_oblique
                                                 << " at theta_i = 85 deg");
    for (const auto& nm : models()) {
        CtdParams<double> par = nm.params;
        if (!(par.sigma_s > 0)) continue;
        par.fresnel = Fresnel<double>::none();
        par.diffuse = Rgb<double>(0);
        const Ctd<double> m(par);
        double worst = 0;
        for (double theta : {0.0, 40.0, 80.0, 89.5})
            for (int c : {0, 2}) {
                const double mu = std::cos(theta * kPi / 180);
                const V3 i(std::sqrt(1 - mu * mu), 0, mu);
                const double tot = specular_albedo(m, i, c) + diffraction_albedo(m, mu, c);
                worst = std::max(worst, tot);
                INFO(nm.name << ", theta = " << theta << ", channel " << c << ": " << tot);
                CHECK(tot <= 1 + 3e-4);
                if (c == 2 && (theta == 40.0 || theta == 80.0)) {
                    const IsEstimate e = importance_sampled_albedo(m, i, c, 13, 20000);
                    CHECK(e.non_finite == 0);
                    CHECK(std::abs(e.mean - tot) <= 4 * e.stderr_ + 1e-5);
                }
            }
        WARN(nm.name << " (Fresnel none, no diffuse): max albedo " << worst);
    }
}

// ---------------------------------------------------------------------------------------------
namespace {

template <class M>
lstest::Chi2Result chi2_case(const M& m, const V3& i, double s, int n, std::uint64_t seed, double& total_pdf) {
    // cells in the scaled slope of h (isotropic scale s); the reported pdf must be pdf(i, o)
    return lstest::checked_sampling_chi2(m, i, lstest::HalfSlopeBinning{i, s, s}, n, seed, total_pdf);
}

}  // namespace

TEST_CASE("CTD: sample() matches pdf() (chi-square) and pdf integrates to at most 1", "[ctd][sampling]") {
    // 10 cases, N = 6·10⁴ samples each on 12 × 20 half-slope cells + one rejection cell; family-wise
    // level 1 % with the Šidák correction (seeds fixed: deterministic). The expected counts come
    // from pdf() integrated per cell (midpoint rule; its bias is far below the χ² scale here).
    const int n = 60000;
    std::vector<lstest::Chi2Case> cases;
    std::vector<Ctd<double>> ctds;
    for (const auto& nm : models()) ctds.emplace_back(nm.params);
    const double thetas[] = {30, 70, 45, 0, 60, 80};
    for (std::size_t k = 0; k < ctds.size(); ++k) {
        const V3 i = lstest::spherical(thetas[k] * kPi / 180, 0.7);
        const double s = std::max(0.02, double(ctds[k].params().beta));
        cases.push_back(
            {models()[k].name, [&, k, i, s](double& tot) { return chi2_case(ctds[k], i, s, n, 100 + k, tot); }});
    }
    // the diffraction lobe alone dominating (strong σs, narrow EPD) and the bare EPD lobes
    const CtdParams<double> haze{.beta = 0.01, .p = 0.7, .sigma_s = 0.03, .corr_b = 3, .corr_c = 2.5};
    const Ctd<double> hz(haze);
    cases.push_back({"diffraction-dominated",
                     [&](double& tot) { return chi2_case(hz, lstest::spherical(0.4, 0.2), 0.05, n, 7, tot); }});
    const EpdNdfLobe<double> e1(0.1, 0.3), e2(0.3, 3.0);
    cases.push_back(
        {"EPD lobe p=0.3", [&](double& tot) { return chi2_case(e1, lstest::spherical(0.9, 0.1), 0.1, n, 8, tot); }});
    cases.push_back(
        {"EPD lobe p=3", [&](double& tot) { return chi2_case(e2, lstest::spherical(0.3, 2.0), 0.3, n, 9, tot); }});
    cases.push_back({"satin_gold grazing",
                     [&](double& tot) { return chi2_case(ctds[2], lstest::spherical(1.45, 0.0), 0.15, n, 10, tot); }});
    lstest::check_chi2_family(cases);
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("CTD: no NaN at h = n and at grazing, for double and duals", "[ctd][robustness]") {
    // h = n exactly (i = o = n, and mirror pairs), grazing pairs, one direction grazing: eval on
    // double, Dual<double> and Dual<Dual<double>> at seeded slice points of both slices,
    // eval_jet of both orders, and local_sigma with every method: values and derivatives finite.
    std::vector<std::pair<V3, V3>> configs;
    const V3 n(0, 0, 1);
    configs.emplace_back(n, n);
    for (double th : {0.5, 1.5, 1.5707, 1.570796}) {
        const V3 i = lstest::spherical(th, 0.3);
        configs.emplace_back(i, lstest::mirror(i, n));
        configs.emplace_back(i, n);
        configs.emplace_back(n, i);
        configs.emplace_back(i, lstest::spherical(th, 2.0));
    }
    configs.emplace_back(V3(1, 0, 1e-12), V3(-1, 0, 1e-12));
    configs.emplace_back(V3(1, 0, 1e-300), V3(0, 1, 1e-300));
    auto finite2 = [](const Dual2& x) {
        return std::isfinite(x.v.v) && std::isfinite(x.v.d) && std::isfinite(x.d.v) && std::isfinite(x.d.d);
    };
    auto finite1 = [](const Dual1& x) { return std::isfinite(x.v) && std::isfinite(x.d); };
    std::vector<CtdParams<double>> params;
    for (const auto& nm : models()) params.push_back(nm.params);
    for (double p : {0.2, 5.0}) {
        CtdParams<double> q = ctd_presets::polished_aluminium<double>();
        q.p = p;
        q.corr_c = 1.01;
        q.diffuse = Rgb<double>(0.5);
        params.push_back(q);
    }
    for (const auto& par : params) {
        const Ctd<double> m(par);
        for (const auto& [i0, o0] : configs) {
            const V3 i = lstest::unit(i0), o = lstest::unit(o0);
            INFO("p = " << par.p << ", i = (" << i.x << "," << i.y << "," << i.z << "), o = (" << o.x << "," << o.y
                        << "," << o.z << ")");
            const Rgb<double> v = m.eval(i, o);
            for (int c = 0; c < 3; ++c) REQUIRE(std::isfinite(v[c]));
            const SliceFrame f = make_slice_frame(i, o);
            for (Slice slice : {Slice::difference, Slice::incident}) {
                Dual1 c1, s1;
                seed_first(c1, s1);
                Dual2 c2, s2;
                seed_second(c2, s2);
                const auto p1 = slice_point(f, slice, c1, s1);
                const auto p2 = slice_point(f, slice, c2, s2);
                const Rgb<Dual1> e1 = m.eval(p1.i, p1.o);
                const Rgb<Dual2> e2 = m.eval(p2.i, p2.o);
                const Rgb<Dual1> j1 = m.eval_jet(make_slice_jet<Dual1>(f, slice));
                const Rgb<Dual2> j2 = m.eval_jet(make_slice_jet<Dual2>(f, slice));
                for (int c = 0; c < 3; ++c) {
                    CHECK(finite1(e1[c]));
                    CHECK(finite2(e2[c]));
                    CHECK(finite1(j1[c]));
                    CHECK(finite2(j2[c]));
                }
                for (Measure measure : {Measure::slope, Measure::bsdf})
                    for (Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
                        SigmaOptions opt;
                        opt.slice = slice;
                        opt.measure = measure;
                        const LocalSigma r = local_sigma(m, i, o, method, opt);
                        CHECK_FALSE(std::isnan(r.sigma));
                        CHECK_FALSE(std::isnan(r.sigma2_raw));
                        CHECK_FALSE(std::isnan(r.k));
                        CHECK_FALSE(std::isnan(r.ln_k));
                    }
            }
            const double pd = m.pdf(i, o);
            CHECK(std::isfinite(pd));
            CHECK(pd >= 0);
        }
        // sampling at grazing incidence and at the normal never returns non-finite weights
        for (const V3& i : {n, lstest::unit(V3(1, 0, 1e-9))}) {
            lstest::Rng rng(3);
            for (int k = 0; k < 2000; ++k) {
                const auto s = m.sample(i, rng.uniform(), rng.uniform(), rng.uniform());
                if (!s) continue;
                CHECK(std::isfinite(s->pdf));
                CHECK(std::isfinite(s->weight.x));
                CHECK(s->o.z > 0);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
namespace {
/// The K-correlation spectrum of one channel as a lobe, f = Ŝ(|(i + o)_xy|²).
struct SpectrumLobe {
    const Ctd<double>* ctd;
    int channel;
    template <Scalar S>
    Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0)) return Rgb<S>(S(0));
        const Vec3<S> sum = i + o;
        return Rgb<S>(ctd->spectrum(sum.x * sum.x + sum.y * sum.y, channel));
    }
};
}  // namespace

TEST_CASE("CTD: local sigma of the spectrum lobe follows its closed form on the difference slice", "[ctd][sigma]") {
    // f̂² = 4cos²θd·u/(1 + u) with θd fixed ⇒ in the slope measure
    //   1/σ² = 2(c + 1)b′²cos²θd/((1 + u)²(1 + b′²f̂²)) + 2/(1 + u)
    // (docs/ctd.md §5), b′ = b/λ.
    // Tolerances: dual 1e-10; finite differences 2e-5 (t ≥ 1e-3).
    CtdParams<double> par = ctd_presets::satin_gold<double>();
    par.corr_b = 8;
    const Ctd<double> m(par);
    lstest::Rng rng(5);
    double worst_d = 0, worst_f = 0;
    for (int c = 0; c < 3; ++c) {
        const SpectrumLobe lobe{&m, c};
        SigmaOptions opt;
        opt.channel_weights = Rgb<double>(c == 0, c == 1, c == 2);
        for (int k = 0; k < 500; ++k) {
            const HalfDiff hd{std::atan(std::exp(rng.uniform(std::log(1e-3), std::log(2.0)))), rng.uniform(0, 2 * kPi),
                              rng.uniform(0, 1.3), rng.uniform(0, 2 * kPi)};
            V3 i, o;
            from_half_diff(hd, i, o);
            if (!(i.z > 1e-3 && o.z > 1e-3)) continue;
            const double t = std::tan(hd.theta_h), u = t * t, cd = std::cos(hd.theta_d);
            const double be2 = std::pow(par.corr_b / par.wavelength[c], 2), fh2 = 4 * cd * cd * u / (1 + u);
            const double inv =
                2 * (par.corr_c + 1) * be2 * cd * cd / ((1 + u) * (1 + u) * (1 + be2 * fh2)) + 2 / (1 + u);
            const LocalSigma d = local_sigma(lobe, i, o, Method::dual, opt);
            const LocalSigma f = local_sigma(lobe, i, o, Method::finite_difference, opt);
            INFO("channel " << c << ", t = " << t << ", theta_d = " << hd.theta_d << ": " << d.sigma2_raw << " / "
                            << f.sigma2_raw << " vs " << 1 / inv);
            worst_d = std::max(worst_d, rel(d.sigma2_raw, 1 / inv));
            worst_f = std::max(worst_f, rel(f.sigma2_raw, 1 / inv));
            CHECK(rel(d.sigma2_raw, 1 / inv) <= 1e-10);
            CHECK(rel(f.sigma2_raw, 1 / inv) <= 2e-5);
        }
    }
    WARN("spectrum lobe closed form: worst relative sigma^2 error dual " << worst_d << ", fd " << worst_f);
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("CTD: parameter ranges are enforced, presets construct, float instantiation", "[ctd][params]") {
    auto bad = [](auto mutate) {
        CtdParams<double> p;
        mutate(p);
        return p;
    };
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.beta = 0; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.beta = 3; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.p = 0.1; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.p = std::nan(""); })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.sigma_s = -0.01; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.corr_c = 1.0; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.corr_b = 0.01; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.wavelength.y = 2.0; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.diffuse.z = 1.5; })), std::invalid_argument);
    CHECK_THROWS_AS(Ctd<double>(bad([](auto& p) { p.fresnel = Fresnel<double>::dielectric(0.8); })),
                    std::invalid_argument);
    CHECK_THROWS_AS(EpdDistribution<double>(0.1, 6.0), std::invalid_argument);
    for (const auto& nm : models()) CHECK_NOTHROW(Ctd<double>(nm.params));
    // the simple constructor
    const Ctd<double> simple(0.2, 1.5, Fresnel<double>::dielectric(1.5));
    CHECK(simple.params().beta == 0.2);
    CHECK(simple.params().p == 1.5);
    CHECK(simple.params().sigma_s == 0);
    // ρ0 = ∫D cos²θm dω against a direct slope-space quadrature of the code's D (log r)
    for (const auto& bp : {std::pair{0.4, 0.2}, std::pair{2.0, 1.0}, std::pair{0.4, 5.0}, std::pair{0.02, 0.5}}) {
        const double beta = bp.first, p = bp.second;  // (no structured bindings: lambdas capture them)
        CtdParams<double> q;
        q.beta = beta;
        q.p = p;
        q.sigma_s = 0.01;
        const Ctd<double> m(q);
        const EpdDistribution<double> d(beta, p);
        double ref = 0;
        const double lo = std::log(1e-9), hi = std::log(std::pow(90.0, 0.5 / p));
        gl16_panels(lo, hi, static_cast<int>((hi - lo) / std::min(0.25, 0.25 / p)) + 1, [&](double eta, double w) {
            const double r = beta * std::exp(eta);
            const V3 mm = normal_from_slope(Vec2<double>(r, 0.0));
            const double c2 = mm.z * mm.z;
            ref += w * r * 2 * kPi * r * d.D(mm) * c2 * c2 * mm.z;  // P22 d²m̃ · cos θm
        });
        INFO("beta = " << beta << ", p = " << p << ": rho0 " << m.mean_facet_cos() << " vs " << ref);
        CHECK(rel(m.mean_facet_cos(), ref) <= 1e-10);
        // the L table against its own quadrature (docs/ctd.md §4.2: ≤ 3.6e-3 near μ → 0 for
        // b′ ≈ 2000, ≤ 2e-4 for μ > 0.1)
        for (double mu : {0.05, 0.3, 0.7, 1.0})
            for (int c = 0; c < 3; ++c)
                CHECK(rel(m.l_of_mu(mu, c), m.disk_integral(mu, c, [](double, double, double oz) { return oz; })) <=
                      1e-3);
    }
    // the plastic diffuse: F_dr,ext of η = 1.5 is 0.0917780 (notes Appendix A, mpmath)
    const Ctd<double> plastic(ctd_presets::glossy_plastic<double>());
    CHECK(plastic.fresnel_diffuse_reflectance() == Approx(0.0917780).epsilon(1e-6));
    // float instantiation evaluates and samples
    const Ctd<float> mf(CtdParams<float>{});
    const Rgb<float> v = mf.eval(Vec3<float>(0.f, 0.6f, 0.8f), Vec3<float>(0.f, -0.6f, 0.8f));
    CHECK(std::isfinite(v.x));
    CHECK(v.x > 0);
    CHECK(mf.sample(Vec3<float>(0.f, 0.6f, 0.8f), 0.3f, 0.4f, 0.5f).has_value());
    static_assert(AnalyticBsdf<Ctd<double>> && DualDifferentiableBsdf<Ctd<double>> && SamplableBsdf<Ctd<double>>);
    static_assert(AnalyticBsdf<EpdNdfLobe<double>> && SamplableBsdf<EpdNdfLobe<double>>);
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("CTD in AnyBsdf and under a coat: the three methods agree", "[ctd][agreement][layered]") {
    // AnyBsdf only dispatches: σ identical to the bare model. Under a coat (Layered), the base
    // is evaluated on the refracted configuration, where cos θd′ moves even on the difference
    // slice (SliceJet::cos_d_constant = false), so the CTD's analytic jets must carry F, L(μd), A
    // and ξ as jets there. Tolerances as in the agreement test above: analytic vs dual 1e-9;
    // finite differences vs dual 2e-5·max(1, (1e-2/t)²) + (δ/min cos)².
    int compared = 0;
    for (const auto& nm : models()) {
        const auto base = std::make_shared<const AnyBsdf<double>>(Ctd<double>(nm.params));
        const Layered<double, AnyBsdf<double>> coated(base, 0.05, 1.5, Rgb<double>(0.3, 0.6, 0.9), 0.2);
        const Ctd<double> bare(nm.params);
        for (Slice slice : {Slice::difference, Slice::incident}) {
            SigmaOptions opt;
            opt.slice = slice;
            for_random_configurations(coated, 777, 300, [&](int, const V3& i, const V3& o) {
                for (const Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
                    const LocalSigma x = local_sigma(*base, i, o, method, opt),
                                     y = local_sigma(bare, i, o, method, opt);
                    CHECK(x.status == y.status);
                    CHECK(x.sigma2_raw == y.sigma2_raw);
                }
                const auto [a, d, f] =
                    lstest::three_methods([&](Method method) { return local_sigma(coated, i, o, method, opt); });
                INFO(nm.name << " under a coat, " << to_string(slice) << " i=(" << i.x << "," << i.y << "," << i.z
                             << ") o=(" << o.x << "," << o.y << "," << o.z << ") sigma2 a/d/f=" << a.sigma2_raw << "/"
                             << d.sigma2_raw << "/" << f.sigma2_raw);
                REQUIRE_FALSE(std::isnan(a.sigma2_raw));
                if (!a.ok() || !d.ok() || a.status == Status::clamped_max) return;
                CHECK(rel(std::sqrt(a.sigma2_raw), std::sqrt(d.sigma2_raw)) <= 1e-9);
                if (f.ok()) CHECK(rel(std::sqrt(f.sigma2_raw), std::sqrt(d.sigma2_raw)) <= fd_tolerance(a.t, i, o));
                ++compared;
            });
        }
    }
    CHECK(compared >= 2000);
}

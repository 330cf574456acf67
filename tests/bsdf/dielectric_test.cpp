// The rough dielectric interface (bsdf/dielectric.hpp, Walter et al. 2007, with and without the
// energy compensation after Kulla & Conty 2017): value, reciprocity, sampling, energy, σ.
//
//  * eval of the single-scattering form (MultipleScattering::off) against an independent
//    transcription of Walter 2007 Eq. 13, 16, 20, 21 in the η_i, η_o form (half vector
//    −(η_i i + η_o o), Fresnel from the s/p amplitudes with both indices) with the
//    spherical-angle D and Λ of tests/support (ref::), on random pairs over the full sphere.
//  * non-symmetric reciprocity f(i, o)/η_o² = f(o, i)/η_i² of eval (f without the cosine), both
//    forms; the compensation lobe alone where no facet refracts.
//  * sampling against pdf: Pearson χ² over the full sphere of o (both hemispheres, cells of
//    tests/support/chi2_binning.hpp's DirectionBinning on each), family-wise level 0.01 with the
//    Šidák level per case, both forms; the sample weight equals eval·|cos θo|/pdf and is ≤ 1
//    (G2/G1) for the single-scattering form, ≤ 3 for the compensated mixture.
//  * white furnace of the compensated form: R + T = ∫ f(i, o)|cos θo| dω_o = 1 ± 0.01 for α ≤ 0.3,
//    η ∈ {1.3, 1.5, 1.7} (and 2.4, 4), θi ≤ 80° from either side, by its own sampler and, without
//    its table, by the single-scattering sampler plus a quadrature of the compensation lobe; the
//    single-scattering loss and the large-α values are printed (docs/math.md §7.6).
//  * the compensation lobe is separable (rank one per pair of sides) and rotation-invariant.
//  * σ: analytic, dual and finite differences agree on both forms (both slices, reflection and
//    transmission, from either side); σ = α exactly where the transmitted lobe is a Beckmann NDF
//    in the slope measure (single scattering, no masking, the cosines cos θi cos θo divided out,
//    difference slice: docs/math.md §5.6); σ(i, o) = σ(o, i) on the difference slice; the
//    transmission slice's half vector and its incident slice are those of the hslt helpers
//    (hslt/half_vector_space.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <localsigma/hslt.hpp>

#include "../support/chi2_binning.hpp"
#include "../support/test_support.hpp"

namespace {

using namespace localsigma;
using lstest::V3;
constexpr double kPi = std::numbers::pi;
using Dist = MicrofacetDistribution;
/// Relative agreement of two evaluations of f by different formulas. Not 1e-15: near the critical
/// angle cos θt = √(1 − sin²θt) amplifies the rounding of sin²θt (measured worst: 6e-9).
constexpr double kValueTolerance = 1e-7;

/// Unpolarised Fresnel reflectance from the s and p amplitudes with both indices (Born & Wolf §1.5).
double fresnel_ref(double cos_i, double n_i, double n_t) {
    const double sin_t = n_i / n_t * std::sqrt(std::max(0.0, 1 - cos_i * cos_i));
    if (sin_t >= 1) return 1;
    const double cos_t = std::sqrt(1 - sin_t * sin_t);
    const double rs = (n_i * cos_i - n_t * cos_t) / (n_i * cos_i + n_t * cos_t);
    const double rp = (n_t * cos_i - n_i * cos_t) / (n_t * cos_i + n_i * cos_t);
    return 0.5 * (rs * rs + rp * rp);
}

V3 upper(const V3& v) { return {v.x, v.y, std::abs(v.z)}; }

/// Walter 2007 Eq. 20/21 with η_i, η_o as written in the paper (independent of the header's
/// mirrored-frame form), height-correlated masking.
double walter_ref(const V3& i, const V3& o, double eta, double alpha, Dist dist) {
    const double ni = i.z > 0 ? 1 : eta, no = o.z > 0 ? 1 : eta;
    auto D = [&](const V3& m) {
        return dist == Dist::ggx ? lstest::ref::ggx_D(m, alpha, alpha) : lstest::ref::beckmann_D(m, alpha, alpha);
    };
    auto lam = [&](const V3& v) {
        return dist == Dist::ggx ? lstest::ref::ggx_lambda(upper(v), alpha, alpha)
                                 : lstest::ref::beckmann_lambda(upper(v), alpha, alpha);
    };
    const double g = 1 / (1 + lam(i) + lam(o));
    if (i.z * o.z > 0) {
        const V3 h = lstest::unit(V3((i + o) * (i.z > 0 ? 1.0 : -1.0)));  // Eq. 13
        const double f = fresnel_ref(std::abs(lstest::dot3(i, h)), ni, i.z > 0 ? eta : 1.0);
        return f * D(h) * g / (4 * std::abs(i.z) * std::abs(o.z));
    }
    V3 h = lstest::unit(V3(-(i * ni + o * no)));  // Eq. 16
    if (h.z < 0) h = -h;
    const double ih = lstest::dot3(i, h), oh = lstest::dot3(o, h);
    if (!(ih / i.z > 0 && oh / o.z > 0)) return 0;
    const double f = fresnel_ref(std::abs(ih), ni, no);
    const double den = ni * ih + no * oh;
    return std::abs(ih) * std::abs(oh) / (std::abs(i.z) * std::abs(o.z)) * no * no * (1 - f) * D(h) * g / (den * den);
}

/// A random direction on the whole sphere with |z| ≥ zmin.
V3 sphere_dir(lstest::Rng& rng, double zmin) {
    for (;;) {
        const V3 v = lstest::uniform_sphere(rng);
        if (std::abs(v.z) >= zmin) return v;
    }
}

/// A transmission configuration near the peak: i random, o = refraction of i through a facet
/// tilted by about `spread` (nullopt on total internal reflection).
std::optional<V3> refracted_near_peak(lstest::Rng& rng, const V3& i, double eta, double spread) {
    const double e = i.z > 0 ? eta : 1 / eta;
    const V3 m = lstest::unit(V3(spread * (2 * rng.uniform() - 1), spread * (2 * rng.uniform() - 1), 1.0));
    const V3 o = detail::refract_through(i, m, e);
    if (!std::isfinite(o.z) || !(o.z * i.z < 0) || std::abs(o.z) < 0.05) return std::nullopt;
    return o;
}

/// A random pair (i, o), both at |z| ≥ zmin; when `near_peak`, o is moved near the refraction of i
/// through a facet tilted by about `spread` (kept uniform on total internal reflection).
std::pair<V3, V3> random_pair(lstest::Rng& rng, double zmin, bool near_peak, double eta, double spread) {
    const V3 i = sphere_dir(rng, zmin);
    V3 o = sphere_dir(rng, zmin);
    if (near_peak)
        if (auto t = refracted_near_peak(rng, i, eta, spread)) o = *t;
    return {i, o};
}

}  // namespace

TEST_CASE("dielectric: eval matches Walter 2007 Eq. 20/21 written with eta_i, eta_o", "[dielectric]") {
    lstest::Rng rng(13001);
    for (Dist dist : {Dist::beckmann, Dist::ggx})
        for (double alpha : {0.05, 0.3, 1.0})
            for (double eta : {1.33, 1.5, 2.4}) {
                const RoughDielectric<> m(alpha, eta, dist, Masking::height_correlated, MultipleScattering::off);
                int nonzero_t = 0;
                for (int k = 0; k < 400; ++k) {
                    const auto [i, o] = random_pair(rng, 0.02, k % 2 == 0, eta, 0.5);
                    const double f = m.eval(i, o).x, r = walter_ref(i, o, eta, alpha, dist);
                    if (i.z * o.z < 0 && r > 0) ++nonzero_t;
                    INFO(alpha << " " << eta << " i " << i.x << "," << i.y << "," << i.z << " o " << o.x << "," << o.y
                               << "," << o.z);
                    CHECK(lstest::rel_diff(f, r, 1e-300) < kValueTolerance);
                    CHECK(m.eval(i, o).y == f);
                }
                CHECK(nonzero_t > 100);
            }
}

TEST_CASE("dielectric: non-symmetric reciprocity f(i, o)/eta_o^2 = f(o, i)/eta_i^2 (f without cosine)",
          "[dielectric][reciprocity]") {
    lstest::Rng rng(13002);
    for (MultipleScattering ms : {MultipleScattering::off, MultipleScattering::compensated})
        for (Dist dist : {Dist::beckmann, Dist::ggx})
            for (Masking mask : {Masking::height_correlated, Masking::separable, Masking::none})
                for (double eta : {1.2, 1.5, 3.0}) {
                    const RoughDielectric<> m(0.2, 0.35, eta, dist, mask, ms);
                    if (ms == MultipleScattering::compensated && mask == Masking::height_correlated)
                        CHECK(m.single_scattering_loss(0.3, true) > 0.01);  // (the lobe is there)
                    int transmitted = 0;
                    for (int k = 0; k < 300; ++k) {
                        const auto [i, o] = random_pair(rng, 0.01, k % 2 == 0, eta, 0.6);
                        const double ni = i.z > 0 ? 1 : eta, no = o.z > 0 ? 1 : eta;
                        const double a = m.eval(i, o).x / (no * no), b = m.eval(o, i).x / (ni * ni);
                        if (i.z * o.z < 0 && a > 0) ++transmitted;
                        CHECK(lstest::rel_diff(a, b, 1e-300) < kValueTolerance);
                    }
                    CHECK(transmitted > 75);
                }
    // the plain symmetry f(i, o) = f(o, i) fails for transmission: the factor is (η_o/η_i)²
    for (MultipleScattering ms : {MultipleScattering::off, MultipleScattering::compensated}) {
        const RoughDielectric<> m(0.2, 1.5, Dist::beckmann, Masking::height_correlated, ms);
        const V3 i = lstest::unit(V3(0.3, 0.1, 0.9));
        const V3 o = detail::refract_through(i, V3(0, 0, 1), 1.5);
        CHECK(m.eval(i, o).x / m.eval(o, i).x == Approx(1.5 * 1.5).epsilon(1e-12));
        // the compensation lobe alone (a pair no facet refracts): the same factor
        const RoughDielectric<> g(0.2, 1.5, Dist::ggx, Masking::height_correlated, ms);
        const V3 o_wrong = lstest::unit(V3(0.9, 0.0, -0.1)), i_steep = lstest::unit(V3(0.9, 0.0, 0.1));
        if (ms == MultipleScattering::compensated) {
            REQUIRE(g.eval(i_steep, o_wrong).x > 0);
            CHECK(g.eval(i_steep, o_wrong).x / g.eval(o_wrong, i_steep).x == Approx(1.5 * 1.5).epsilon(1e-12));
        }
    }
}

namespace {

using lstest::SphereBinning;

struct SamplingCase {
    Dist dist;
    double alpha, eta, theta_i;  ///< θi > 90°: i below the surface (inside the medium)
    MultipleScattering ms = MultipleScattering::off;
};

}  // namespace

TEST_CASE("dielectric: sampling matches pdf over the full sphere (chi^2), weight = eval cos/pdf <= 1",
          "[dielectric][sampling]") {
    const std::vector<SamplingCase> cases = {
        {Dist::beckmann, 0.2, 1.5, 30},
        {Dist::beckmann, 0.5, 1.5, 70},
        {Dist::ggx, 0.2, 1.5, 60},
        {Dist::ggx, 0.6, 2.0, 10},
        {Dist::beckmann, 0.3, 1.5, 160},
        {Dist::ggx, 0.3, 1.33, 130},
        {Dist::beckmann, 0.15, 1.5, 110},
        {Dist::ggx, 0.8, 1.5, 175},
        // the compensated model: the mixture of Walter's sampler and the compensation lobe's
        {Dist::ggx, 0.5, 1.5, 60, MultipleScattering::compensated},
        {Dist::beckmann, 0.3, 1.7, 150, MultipleScattering::compensated},
        {Dist::ggx, 0.3, 1.3, 115, MultipleScattering::compensated},
        {Dist::beckmann, 1.0, 1.5, 20, MultipleScattering::compensated},
    };
    const double level = lstest::sidak(0.01, int(cases.size()));
    const int n = 100000;
    int k = 0;
    for (const SamplingCase& c : cases) {
        const RoughDielectric<> m(c.alpha, c.eta, c.dist, Masking::height_correlated, c.ms);
        const bool off = c.ms == MultipleScattering::off;
        const V3 i = lstest::spherical(c.theta_i * kPi / 180, 0.4);
        SphereBinning bins{lstest::DirectionBinning{24, 24, 12}};
        double total_pdf = 0, worst_pdf = 0;
        const lstest::Chi2Result r =
            lstest::sampling_chi2(m, i, bins, n, 13100 + std::uint64_t(k++), total_pdf, worst_pdf);
        INFO("alpha " << c.alpha << " eta " << c.eta << " theta_i " << c.theta_i << " compensated " << !off << ": chi2 "
                      << r.chi2 << " dof " << r.dof << " p " << r.p_value << " int pdf " << total_pdf);
        CHECK_FALSE(r.impossible);
        CHECK(r.p_value > level);
        CHECK(worst_pdf < 1e-10);
        CHECK(total_pdf <= 1 + 2e-3);
        // the weight: eval·|cos θo|/pdf, and G2/G1 ≤ 1
        lstest::Rng rng(13200 + std::uint64_t(k));
        for (int s = 0; s < 2000; ++s) {
            const auto smp = m.sample(i, rng.uniform(), rng.uniform(), rng.uniform());
            if (!smp) continue;
            const double w = m.eval(i, smp->o).x * std::abs(smp->o.z) / m.pdf(i, smp->o);
            CHECK(smp->weight.x == Approx(w).epsilon(1e-12));
            // G2/G1 ≤ 1 for Walter's sampler; the mixture's weights stay bounded
            CHECK(smp->weight.x <= (off ? 1 + 1e-12 : 3.0));
        }
    }
}

namespace {

/// ∫ f(i, o)|cos θo| dω_o over both hemispheres by importance sampling (mean weight, rejected
/// samples count 0) and its standard error.
void sampled_albedo(const RoughDielectric<>& m, const V3& i, int n, std::uint64_t seed, double& mean, double& err) {
    lstest::Rng rng(seed);
    double s = 0, s2 = 0;
    for (int k = 0; k < n; ++k) {
        const auto smp = m.sample(i, rng.uniform(), rng.uniform(), rng.uniform());
        const double w = smp ? smp->weight.x : 0.0;
        s += w;
        s2 += w * w;
    }
    mean = s / n;
    err = std::sqrt(std::max(0.0, s2 / n - mean * mean) / (n - 1));
}

/// sampled_albedo in batches of 2000 samples until the standard error is ≤ 0.0025 (or 40000 samples).
void sampled_albedo_precise(const RoughDielectric<>& m, const V3& i, std::uint64_t seed, double& mean, double& err) {
    double s = 0, s2 = 0;
    int n = 0;
    do {
        double bm, be;
        sampled_albedo(m, i, 2000, seed + std::uint64_t(n) * 7919, bm, be);
        s += 2000 * bm;
        s2 += 2000 * (be * be * 1999 + bm * bm);  // Σw² of the batch from its mean and error
        n += 2000;
        mean = s / n;
        err = std::sqrt(std::max(0.0, s2 / n - mean * mean) / (n - 1));
    } while (err > 0.0025 && n < 40000);
}

/// ∫ (f_a − f_b)(i, o)|cos θo| dω_o over both hemispheres, for a smooth (lobe-free) difference, by
/// a product rule: composite Gauss–Legendre in z = |cos θo| × φ.
double smooth_quadrature(const V3& i, const RoughDielectric<>& a, const RoughDielectric<>& b) {
    double sum = 0;
    for (double side : {1.0, -1.0})
        for (const auto& [z, wz] : lstest::composite_rule(0.0, 1.0, 24, 8))
            for (const auto& [phi, wp] : lstest::composite_rule(0.0, 2 * kPi, 4, 4)) {
                const double r = std::sqrt(std::max(0.0, 1 - z * z));
                const V3 o(r * std::cos(phi), r * std::sin(phi), side * z);
                sum += (a.eval(i, o).x - b.eval(i, o).x) * z * wz * wp;
            }
    return sum;
}

const char* name_of(Dist d) { return d == Dist::ggx ? "ggx" : "beckmann"; }

}  // namespace

TEST_CASE("dielectric: white furnace of the compensated interface, R + T = 1 +- 0.01 (both sides)",
          "[dielectric][furnace]") {
    // R + T of the compensated model (the default) for α ≤ 0.3, η ∈ {1.3, 1.5, 1.7}, θi ≤ 80° from
    // outside and from inside, measured twice, neither by the model's table:
    //  (a) importance-sampling the compensated model's own sampler (mixture of Walter's sampler
    //      and the compensation lobe's);
    //  (b) the single-scattering model's R + T by its sampler (MultipleScattering::off, no table)
    //      plus the compensation lobe's albedo by a product quadrature of eval(compensated) −
    //      eval(off) (a smooth function of o).
    // Both must be within 0.01 of 1 (plus 4 standard errors, each ≤ 0.0025 where 40000 samples
    // reach it); 2 × 3 × 3 × 6 × 2 checks at 4σ: family-wise false-alarm rate < 1 % (normal
    // approximation). The single-scattering R + T is
    // printed for η = 1.5 (docs/math.md §7.6 quotes these lines).
    int k = 0;
    double worst = 0;
    char where[160] = "";
    for (Dist dist : {Dist::beckmann, Dist::ggx})
        for (double alpha : {0.01, 0.1, 0.3})
            for (double eta : {1.3, 1.5, 1.7}) {
                const RoughDielectric<> comp(alpha, eta, dist);
                const RoughDielectric<> single(alpha, eta, dist, Masking::height_correlated, MultipleScattering::off);
                for (double theta : {0.0, 50.0, 80.0, 180.0, 130.0, 100.0}) {
                    const V3 i = lstest::spherical(theta * kPi / 180, 0.3);
                    double mean, err, ss, ss_err;
                    sampled_albedo_precise(comp, i, 13300 + 100000 * std::uint64_t(k), mean, err);
                    sampled_albedo_precise(single, i, 13900 + 100000 * std::uint64_t(k++), ss, ss_err);
                    const double q = ss + smooth_quadrature(i, comp, single);
                    if (eta == 1.5)
                        std::printf(
                            "dielectric furnace: %-8s alpha %.2f eta 1.5 theta_i %5.1f: R + T single %.4f +- %.4f, "
                            "compensated %.4f +- %.4f (sampled), %.4f (single + quadrature)\n",
                            name_of(dist), alpha, theta, ss, ss_err, mean, err, q);
                    INFO(name_of(dist) << " alpha " << alpha << " eta " << eta << " theta_i " << theta
                                       << ": compensated R + T = " << mean << " +- " << err << ", single " << ss
                                       << " +- " << ss_err << ", single + quadrature " << q);
                    CHECK(std::abs(mean - 1) <= 0.01 + 4 * err);
                    CHECK(std::abs(q - 1) <= 0.01 + 4 * ss_err);
                    if (std::max(std::abs(mean - 1), std::abs(q - 1)) > worst) {
                        worst = std::max(std::abs(mean - 1), std::abs(q - 1));
                        std::snprintf(where, sizeof where,
                                      "%s alpha %.2f eta %.1f theta_i %.0f: %.4f +- %.4f, %.4f +- %.4f", name_of(dist),
                                      alpha, eta, theta, mean, err, q, ss_err);
                    }
                }
            }
    std::printf("dielectric furnace: worst |R + T - 1| of the compensated model %.4f (%s)\n", worst, where);
}

TEST_CASE("dielectric: the compensated interface up to eta 4 (printed; R + T = 1 +- 0.01)", "[dielectric][furnace]") {
    // η = 2.4 (diamond) and 4 (the range's end), α = 0.1 and 0.3, from outside and from inside.
    int k = 0;
    for (Dist dist : {Dist::beckmann, Dist::ggx})
        for (double alpha : {0.1, 0.3})
            for (double eta : {2.4, 4.0}) {
                const RoughDielectric<> comp(alpha, eta, dist);
                for (double theta : {0.0, 80.0, 180.0, 100.0}) {
                    const V3 i = lstest::spherical(theta * kPi / 180, 0.3);
                    double mean, err;
                    sampled_albedo_precise(comp, i, 14100 + 100000 * std::uint64_t(k++), mean, err);
                    std::printf(
                        "dielectric furnace: %-8s alpha %.2f eta %.1f theta_i %5.1f: R + T compensated %.4f +- %.4f\n",
                        name_of(dist), alpha, eta, theta, mean, err);
                    INFO(name_of(dist) << " alpha " << alpha << " eta " << eta << " theta_i " << theta << ": " << mean
                                       << " +- " << err);
                    CHECK(std::abs(mean - 1) <= 0.01 + 4 * err);
                }
            }
}

TEST_CASE("dielectric: R + T for large alpha, single scattering and compensated (printed)", "[dielectric][furnace]") {
    // The numbers docs/math.md §7.6 quotes for α = 0.5, 1 (not asserted there: the fit's accuracy
    // is only stated for α ≤ 0.3). Asserted: the single-scattering R + T ≤ 1, the compensated one
    // within 0.02 of 1, and the single-scattering loss grows with α at normal incidence.
    double previous = 0;
    for (Dist dist : {Dist::beckmann, Dist::ggx})
        for (double alpha : {0.5, 1.0}) {
            const RoughDielectric<> comp(alpha, 1.5, dist);
            const RoughDielectric<> single(alpha, 1.5, dist, Masking::height_correlated, MultipleScattering::off);
            double loss0 = 0;
            for (double theta : {0.0, 60.0, 80.0, 180.0, 120.0, 100.0}) {
                const V3 i = lstest::spherical(theta * kPi / 180, 0.3);
                double mean, err, ss, ss_err;
                sampled_albedo(single, i, 4000, 13400, ss, ss_err);
                sampled_albedo(comp, i, 4000, 13450, mean, err);
                std::printf(
                    "dielectric furnace: %-8s alpha %.1f eta 1.5 theta_i %5.1f: R + T single %.4f +- %.4f, compensated "
                    "%.4f +- %.4f\n",
                    name_of(dist), alpha, theta, ss, ss_err, mean, err);
                CHECK(ss - 4 * ss_err <= 1.0);
                CHECK(std::abs(mean - 1) <= 0.02 + 4 * err);
                if (theta == 0.0) loss0 = 1 - ss;
            }
            if (dist == Dist::ggx) CHECK(loss0 >= previous - 5e-3);
            previous = dist == Dist::ggx ? loss0 : 0;
        }
}

TEST_CASE("dielectric: the compensation lobe is separable, and off is Walter's model alone", "[dielectric]") {
    // f_comp − f_off = c_ab·g_a(μi)·g_b(μo) (rank one per pair of sides): for i, i' on side a and
    // o, o' on side b, Δ(i, o)Δ(i', o') = Δ(i, o')Δ(i', o), and Δ depends on |cos θ| only (azimuths
    // and the lobe's peak do not matter). The energy split: τ_2 = τ_1·M_1/(η²M_2) is what makes the
    // per-side albedos 1 (checked above); here its consequence c_12 = η²c_21 via eval.
    lstest::Rng rng(13950);
    for (Dist dist : {Dist::beckmann, Dist::ggx}) {
        const RoughDielectric<> comp(0.3, 1.5, dist);
        const RoughDielectric<> single(0.3, 1.5, dist, Masking::height_correlated, MultipleScattering::off);
        auto delta = [&](const V3& i, const V3& o) { return comp.eval(i, o).x - single.eval(i, o).x; };
        int checked = 0;
        for (int k = 0; k < 200; ++k) {
            const V3 i = sphere_dir(rng, 0.05), o = sphere_dir(rng, 0.05);
            V3 i2 = sphere_dir(rng, 0.05), o2 = sphere_dir(rng, 0.05);
            if (i2.z * i.z < 0) i2.z = -i2.z;
            if (o2.z * o.z < 0) o2.z = -o2.z;
            const double lhs = delta(i, o) * delta(i2, o2), rhs = delta(i, o2) * delta(i2, o);
            // (the differences are exact up to the rounding of f_single, ≤ 1e-15·f near a peak)
            const double scale =
                std::max({comp.eval(i, o).x, comp.eval(i2, o2).x, comp.eval(i, o2).x, comp.eval(i2, o).x, 1e-3});
            CHECK(std::abs(lhs - rhs) <= 1e-12 * scale * scale);
            // rotation about the normal leaves Δ unchanged
            const double c = std::cos(0.7), s = std::sin(0.7);
            const V3 ir(c * i.x - s * i.y, s * i.x + c * i.y, i.z);
            CHECK(delta(ir, o) == Approx(delta(i, o)).margin(1e-12 * scale));
            if (delta(i, o) > 0) ++checked;
        }
        CHECK(checked > 150);
        // off is the default-free single-scattering model: no compensation anywhere
        CHECK(single.single_scattering_loss(0.5, false) == 0);
        CHECK(single.compensation_transmitted_fraction(false) == 0);
        CHECK(comp.multiple_scattering() == MultipleScattering::compensated);
        CHECK(RoughDielectric<>().multiple_scattering() == MultipleScattering::compensated);
        // the split: 0 < τ_1 ≤ 1 and τ_2 = τ_1·M_1/(η²M_2) < τ_1 (more loss from inside)
        CHECK(comp.compensation_transmitted_fraction(false) > 0.5);
        CHECK(comp.compensation_transmitted_fraction(true) < comp.compensation_transmitted_fraction(false));
    }
}

namespace {

/// f·|cos θi||cos θo|: on the difference slice without masking the transmitted (and reflected)
/// lobe in the slope measure is then the NDF's P22 times constants (docs/math.md §5.6).
struct CosineWeighted {
    RoughDielectric<> d;
    double transmission_eta() const { return d.transmission_eta(); }
    template <Scalar S>
    Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        const S w = abs(i.z) * abs(o.z);
        const Rgb<S> f = d.eval(i, o);
        return {f.x * w, f.y * w, f.z * w};
    }
};

/// σ with one method on one slice.
LocalSigma sigma_of(const RoughDielectric<>& m, const V3& i, const V3& o, Method method, Slice slice) {
    SigmaOptions opt;
    opt.slice = slice;
    return local_sigma(m, i, o, method, opt);
}

}  // namespace

TEST_CASE("dielectric: analytic, dual and finite-difference sigma agree (reflection and transmission, both sides)",
          "[dielectric][sigma]") {
    lstest::Rng rng(13500);
    int compared = 0, transmitted = 0;
    for (MultipleScattering ms : {MultipleScattering::off, MultipleScattering::compensated})
        for (Dist dist : {Dist::beckmann, Dist::ggx})
            for (double alpha : {0.05, 0.3})
                for (Slice slice : {Slice::difference, Slice::incident}) {
                    const RoughDielectric<> m(alpha, alpha * 1.5, 1.5, dist, Masking::height_correlated, ms);
                    for (int k = 0; k < 120; ++k) {
                        const V3 i = sphere_dir(rng, 0.1);
                        std::optional<V3> o;
                        if (k % 3 != 0)
                            o = refracted_near_peak(rng, i, 1.5, 2 * alpha);
                        else
                            o = lstest::mirror(i, lstest::unit(V3(alpha * (2 * rng.uniform() - 1),
                                                                  alpha * (2 * rng.uniform() - 1), i.z > 0 ? 1 : -1)));
                        if (!o || std::abs(o->z) < 0.1) continue;
                        const LocalSigma a = sigma_of(m, i, *o, Method::analytic, slice);
                        const LocalSigma d = sigma_of(m, i, *o, Method::dual, slice);
                        const LocalSigma f = sigma_of(m, i, *o, Method::finite_difference, slice);
                        if (a.status != Status::ok) continue;  // (a grazing facet: not_decreasing etc.)
                        INFO("alpha " << alpha << " slice " << int(slice) << " t " << a.t << " sigma " << a.sigma);
                        REQUIRE(d.status == Status::ok);
                        REQUIRE(f.status == Status::ok);
                        CHECK(std::abs(a.sigma2 - d.sigma2) <= 1e-9 * a.sigma2);
                        CHECK(std::abs(f.sigma2 - d.sigma2) <= 1e-5 * d.sigma2);
                        ++compared;
                        if (i.z * o->z < 0) ++transmitted;
                    }
                }
    CHECK(compared > 1200);
    CHECK(transmitted > 700);
}

TEST_CASE(
    "dielectric: sigma = alpha for the transmitted Beckmann lobe in the slope measure (no masking, cosines "
    "divided out, difference slice)",
    "[dielectric][sigma]") {
    lstest::Rng rng(13600);
    int checked = 0;
    for (double alpha : {0.02, 0.1, 0.4})
        for (double eta : {1.33, 1.5, 2.0}) {
            const CosineWeighted w{
                RoughDielectric<>(alpha, eta, Dist::beckmann, Masking::none, MultipleScattering::off)};
            for (int k = 0; k < 40; ++k) {
                const V3 i = sphere_dir(rng, 0.1);
                const auto o =
                    k % 4 == 0
                        ? std::optional<V3>(lstest::mirror(
                              i, lstest::unit(V3(alpha * (2 * rng.uniform() - 1), 0.3 * alpha, i.z > 0 ? 1 : -1))))
                        : refracted_near_peak(rng, i, eta, 2 * alpha);
                if (!o || std::abs(o->z) < 0.05) continue;
                for (Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
                    const LocalSigma s = local_sigma(w.d, i, *o, method);  // (the model itself: for contrast)
                    const LocalSigma c = method == Method::analytic ? local_sigma(w, i, *o, Method::dual)
                                                                    : local_sigma(w, i, *o, method);
                    INFO("alpha " << alpha << " eta " << eta << " t " << c.t << " model sigma " << s.sigma);
                    REQUIRE(c.status == Status::ok);
                    CHECK(c.sigma == Approx(alpha).epsilon(method == Method::finite_difference ? 1e-6 : 1e-9));
                    ++checked;
                }
            }
        }
    CHECK(checked > 250);
    // anisotropic: σ = α(φh) = (cos²φh/αx² + sin²φh/αy²)^(−1/2) (docs/math.md §5.3) for transmission too
    const CosineWeighted w{RoughDielectric<>(0.05, 0.2, 1.5, Dist::beckmann, Masking::none, MultipleScattering::off)};
    const V3 i = lstest::unit(V3(0.4, -0.2, 0.85));
    const V3 h = lstest::unit(V3(0.1, 0.07, 1.0));
    const V3 o = detail::refract_through(i, h, 1.5);
    const double phi = std::atan2(h.y, h.x);
    const double expected = 1 / std::sqrt(std::pow(std::cos(phi) / 0.05, 2) + std::pow(std::sin(phi) / 0.2, 2));
    CHECK(local_sigma(w, i, o, Method::dual).sigma == Approx(expected).epsilon(1e-9));
}

TEST_CASE("dielectric: closed-form sigma of the model itself along straight-through and back-scatter configurations",
          "[dielectric][sigma]") {
    // (i, −i) and (i, i): i = ±h along the difference slice, so without masking
    // σ² = α²(1 + u)/(1 + u − α²), u = tan²θi (docs/math.md §5.6), from either side.
    for (double alpha : {0.05, 0.2, 0.5})
        for (double theta : {0.0, 10.0, 35.0, 60.0, 180.0, 150.0, 125.0}) {
            const RoughDielectric<> m(alpha, 1.5, Dist::beckmann, Masking::none, MultipleScattering::off);
            const V3 i = lstest::spherical(theta * kPi / 180, 0.7);
            const double u = (i.x * i.x + i.y * i.y) / (i.z * i.z);
            if (u > 100 * alpha * alpha) continue;  // (exp(−u/α²) < e⁻¹⁰⁰: far out in the tail)
            const double expected = alpha * std::sqrt((1 + u) / (1 + u - alpha * alpha));
            for (const V3& o : {V3(-i), i})
                for (Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
                    const LocalSigma s = local_sigma(m, i, o, method);
                    INFO("alpha " << alpha << " theta " << theta << " o.z " << o.z << " method " << int(method));
                    REQUIRE(s.status == Status::ok);
                    CHECK(s.sigma == Approx(expected).epsilon(method == Method::finite_difference ? 1e-6 : 1e-9));
                }
        }
}

TEST_CASE("dielectric: sigma(i, o) = sigma(o, i) on the difference slice, transmission included",
          "[dielectric][sigma]") {
    lstest::Rng rng(13700);
    const RoughDielectric<> m(0.15, 1.5, Dist::ggx);
    int checked = 0;
    for (int k = 0; k < 200; ++k) {
        const V3 i = sphere_dir(rng, 0.1);
        const auto o = refracted_near_peak(rng, i, 1.5, 0.3);
        if (!o) continue;
        const LocalSigma a = local_sigma(m, i, *o), b = local_sigma(m, *o, i);
        if (a.status != Status::ok) continue;
        CHECK(std::abs(a.sigma - b.sigma) <= 1e-10 * a.sigma);
        CHECK(std::abs(a.t - b.t) <= 1e-12 * (1 + a.t));
        ++checked;
    }
    CHECK(checked > 100);
}

TEST_CASE("dielectric: bad input gives 0, nullopt or a status, never NaN", "[dielectric][robustness]") {
    const RoughDielectric<> m(0.2, 1.5, Dist::ggx);
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const V3 good = lstest::unit(V3(0.2, 0.1, 0.9)), below = lstest::unit(V3(-0.1, 0.0, -0.9));
    for (const V3& bad : {V3(nan, 0, 1), V3(0, inf, 1), V3(0.6, 0.8, 0.0), V3(0, 0, 0)}) {
        CHECK(m.eval(good, bad).x == 0);
        CHECK(m.eval(bad, below).x == 0);
        CHECK(m.pdf(good, bad) == 0);
        CHECK(m.pdf(bad, good) == 0);
        CHECK_FALSE(m.sample(bad, 0.3, 0.4, 0.5).has_value());
        for (Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
            const LocalSigma s = local_sigma(m, good, bad, method);
            CHECK((s.status == Status::invalid_direction || s.status == Status::below_horizon));
            CHECK(s.sigma == SigmaOptions{}.sigma_max);
        }
    }
    // a configuration no facet refracts (o on the front side of every candidate facet): f = 0 for
    // the single-scattering model; the compensation lobe alone there (smooth: σ at σ_max or fitted)
    const V3 o_wrong = lstest::unit(V3(0.9, 0.0, -0.1)), i_steep = lstest::unit(V3(0.9, 0.0, 0.1));
    const RoughDielectric<> single(0.2, 1.5, Dist::ggx, Masking::height_correlated, MultipleScattering::off);
    CHECK(single.eval(i_steep, o_wrong).x == 0);
    CHECK(single.pdf(i_steep, o_wrong) == 0);
    CHECK(local_sigma(single, i_steep, o_wrong).status == Status::zero_value);
    CHECK(m.eval(i_steep, o_wrong).x > 0);
    CHECK(m.pdf(i_steep, o_wrong) > 0);
    CHECK(std::isfinite(local_sigma(m, i_steep, o_wrong).sigma));
    // a reflection model keeps rejecting directions below the surface
    const AnyBsdf<> brdf = Beckmann<>(0.2);
    CHECK(local_sigma(brdf, good, below).status == Status::below_horizon);
    const AnyBsdf<> any = m;
    CHECK(local_sigma(any, good, detail::refract_through(good, V3(0, 0, 1), 1.5)).status == Status::ok);
    // grazing but valid directions: finite
    for (double z : {1e-9, 1e-80, -1e-9, -1e-80}) {
        const V3 g = lstest::unit(V3(1, 0, z));
        for (const V3& o : {good, below, V3(-g.x, g.y, g.z), V3(-g.x, g.y, -g.z)}) {
            CHECK(std::isfinite(m.eval(g, o).x));
            CHECK(std::isfinite(m.eval(o, g).x));
            CHECK(std::isfinite(m.pdf(g, o)));
            CHECK(std::isfinite(local_sigma(m, g, o).sigma));
        }
    }
    CHECK_THROWS_AS(RoughDielectric<>(0.2, 1.0), std::invalid_argument);
    CHECK_THROWS_AS(RoughDielectric<>(0.2, 4.5), std::invalid_argument);
    CHECK_THROWS_AS(RoughDielectric<>(0.0, 1.5), std::invalid_argument);
    CHECK_THROWS_AS(RoughDielectric<>(nan, 1.5), std::invalid_argument);
}

TEST_CASE("dielectric: the transmission slice is the hslt helpers' half vector and refraction", "[dielectric][sigma]") {
    // make_slice_frame's h = hslt::generalized_half_vector(i, o, refract(e)), and the incident
    // slice's o(ε) = hslt::outgoing_from_slope(i, slope of h(ε), refract(e)): the σ of the
    // incident slice is the σ along an HSLT half-vector perturbation with i held.
    lstest::Rng rng(13800);
    int checked = 0;
    for (int k = 0; k < 200; ++k) {
        const V3 i = sphere_dir(rng, 0.1);
        const auto o = refracted_near_peak(rng, i, 1.5, 0.4);
        if (!o) continue;
        const double e = i.z > 0 ? 1.5 : 1 / 1.5;
        const hslt::VertexType type = hslt::VertexType::refract(e);
        const SliceFrame f = make_slice_frame(i, *o, 1.5);
        const auto m = hslt::generalized_half_vector(i, *o, type);
        REQUIRE(m.has_value());
        CHECK(f.refraction);
        CHECK(lstest::dot3(*m, f.h) == Approx(1.0).epsilon(1e-14));
        for (double eps : {-0.02, 0.005, 0.03}) {
            const SlicePoint<double> p = slice_point(f, Slice::incident, std::cos(eps), std::sin(eps));
            const hslt::InverseResult r = hslt::outgoing_from_slope(i, {p.h.x / p.h.z, p.h.y / p.h.z}, type);
            if (!r.ok()) continue;  // (the tilted facet is past the critical angle)
            CHECK(std::abs(r.o.x - p.o.x) + std::abs(r.o.y - p.o.y) + std::abs(r.o.z - p.o.z) < 1e-12);
            ++checked;
        }
    }
    CHECK(checked > 300);
}

TEST_CASE("dielectric: sigma of the model along the transmitted lobe (printed; docs/math.md section 7.6)",
          "[dielectric][sigma]") {
    // The numbers docs/math.md quotes: σ of the model itself (height-correlated masking, the
    // cosines kept) at o = refraction of i through a facet tilted by δ in the plane of incidence,
    // on both slices. Asserted: the analytic and finite-difference results agree.
    for (Dist dist : {Dist::beckmann, Dist::ggx})
        for (double theta : {30.0, 150.0}) {
            const double alpha = 0.1;
            const RoughDielectric<> m(alpha, 1.5, dist, Masking::height_correlated, MultipleScattering::off);
            const V3 i = lstest::spherical(theta * kPi / 180, 0.0);
            const double e = i.z > 0 ? 1.5 : 1 / 1.5;
            for (double delta_over_alpha : {0.0, 0.5, 1.0, 2.0}) {
                const double d = delta_over_alpha * alpha;
                const V3 h(std::sin(d), 0.0, std::cos(d));
                const V3 o = detail::refract_through(i, h, e);
                SigmaOptions inc;
                inc.slice = Slice::incident;
                const LocalSigma sd = local_sigma(m, i, o), si = local_sigma(m, i, o, inc);
                const LocalSigma fd = local_sigma(m, i, o, Method::finite_difference);
                std::printf(
                    "dielectric sigma: %-8s alpha %.2f eta 1.5 theta_i %5.1f delta %.1f alpha: t %.4f sigma "
                    "difference %.5f incident %.5f\n",
                    dist == Dist::ggx ? "ggx" : "beckmann", alpha, theta, delta_over_alpha, sd.t, sd.sigma, si.sigma);
                CHECK(sd.status == Status::ok);
                CHECK(si.status == Status::ok);
                CHECK(std::abs(fd.sigma - sd.sigma) <= 1e-5 * sd.sigma);
            }
        }
}

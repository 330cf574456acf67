// Microfacet distributions (bsdf/microfacet.hpp) and the Cook–Torrance model built on them
// (bsdf/microfacet_reflection.hpp, bsdf/ndf_lobe.hpp).
//
// Quadrature (deterministic): directions m(θ, φ) on the hemisphere with the substitution
// tan θ = s·tan ψ (s ≈ the roughness), which maps the lobe of any width and GGX's heavy tail
// to a smooth integrand on ψ ∈ [0, π/2); composite Gauss–Legendre in ψ and φ. For the
// projected-area integrals ∫(v·m)⁺D dm, the φ range is split where v·m changes sign at the
// horizon and the ψ range ends at the terminator v·m = 0, so every panel sees a smooth
// integrand. Quadrature tolerances (1e-9 normalisation, 1e-8·(1 + Λ) for Λ) are ~100× the
// observed quadrature error, far below any modelling error they are meant to catch.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "../support/test_support.hpp"

namespace {

using localsigma::BeckmannDistribution;
using localsigma::GgxDistribution;
using lstest::V3;
using D1 = localsigma::Dual<double>;
using D2 = localsigma::Dual<localsigma::Dual<double>>;
constexpr double kPi = std::numbers::pi;

struct Alphas {
    double ax, ay;
};
const std::vector<Alphas> kAlphas{{0.05, 0.05}, {0.3, 0.3}, {0.8, 0.8}, {0.05, 0.3}, {0.8, 0.2}, {0.5, 0.1}};

using Rule = std::vector<std::pair<double, double>>;

/// ∫ g(m) dω over {m : ψ(m) < ψmax(φ)}, θ = atan(s tan ψ): the φ quadrature rule is given,
/// composite Gauss–Legendre in ψ on [0, ψmax(φ)].
template <class G, class PsiMax>
double hemisphere_integral(G&& g, double s, const Rule& phi_rule, PsiMax&& psi_max, int psi_panels = 24,
                           int order = 16) {
    double total = 0;
    for (const auto& [phi, wphi] : phi_rule) {
        const double pm = psi_max(phi);
        double inner = 0;
        for (const auto& [psi, wpsi] : lstest::composite_rule(0.0, pm, psi_panels, order)) {
            const double tp = std::tan(psi);
            const double t = s * tp;
            const double theta = std::atan(t);
            const double dtheta = s * (1 + tp * tp) / (1 + t * t);
            inner += wpsi * g(lstest::spherical(theta, phi)) * std::sin(theta) * dtheta;
        }
        total += wphi * inner;
    }
    return total;
}
template <class G>
double hemisphere_integral(G&& g, double s) {
    return hemisphere_integral(g, s, lstest::composite_rule(0, 2 * kPi, 16, 16), [](double) { return kPi / 2; });
}

/// Gauss–Legendre on φ ∈ [c − π/2, c + π/2] through φ = c + (π/2) sin(πu/2), u ∈ [−1, 1]: nodes
/// cluster at both ends, where the terminator ψmax(φ) rises steeply to π/2 for grazing v.
Rule clustered_half_rule(double c, int panels = 16, int order = 16) {
    Rule r;
    for (const auto& [u, w] : lstest::composite_rule(-1, 1, panels, order))
        r.emplace_back(c + 0.5 * kPi * std::sin(0.5 * kPi * u), w * 0.25 * kPi * kPi * std::cos(0.5 * kPi * u));
    return r;
}

/// ∫ max(0, v·m) D(m) dm by splitting at the terminator.
template <class Dist>
double projected_area(const Dist& dist, const V3& v) {
    const double s = std::sqrt(dist.alpha_x * dist.alpha_y);
    const double phiv = std::atan2(v.y, v.x);
    auto g = [&](const V3& m) { return std::max(0.0, lstest::dot3(v, m)) * dist.D(m); };
    const double sv = std::hypot(v.x, v.y);
    if (sv == 0) return hemisphere_integral(g, s);
    // k(φ) = (v_xy·(cos φ, sin φ))/v_z; v·m = cos θ v_z (1 + k tan θ) vanishes at tan θ = −1/k.
    auto psi_max = [&](double phi) {
        const double k = sv * std::cos(phi - phiv) / v.z;
        if (k >= 0) return kPi / 2;
        return std::atan(-1.0 / (k * s));
    };
    return hemisphere_integral(g, s, lstest::composite_rule(phiv - kPi / 2, phiv + kPi / 2, 16, 16), psi_max) +
           hemisphere_integral(g, s, clustered_half_rule(phiv + kPi), psi_max);
}

template <class Dist>
std::string describe(const Dist& d) {
    return std::string(Dist::name) + " ax=" + std::to_string(d.alpha_x) + " ay=" + std::to_string(d.alpha_y);
}

/// Λ written generically (for nested duals) from the erf form, a = 1/b.
template <class S>
S beckmann_lambda_of_a(const S& a) {
    using localsigma::erf;
    using localsigma::exp;
    return (erf(a) - S(1)) * S(0.5) + exp(-a * a) / (S(2) * a * S(std::sqrt(kPi)));
}
template <class S>
S ggx_lambda_of_b2(const S& b2) {
    using localsigma::sqrt;
    return (S(-1) + sqrt(S(1) + b2)) * S(0.5);
}

D2 seed2(double x) { return D2(D1(x, 1.0), D1(1.0, 0.0)); }

}  // namespace

TEMPLATE_TEST_CASE("NDF normalisation: integral of D(m) cos(theta_m) over the hemisphere is 1", "[microfacet][ndf]",
                   BeckmannDistribution<double>, GgxDistribution<double>) {
    for (const auto& a : kAlphas) {
        const TestType dist{a.ax, a.ay};
        INFO(describe(dist));
        const double s = std::sqrt(a.ax * a.ay);
        const double integral = hemisphere_integral([&](const V3& m) { return dist.D(m) * m.z; }, s);
        CHECK(std::abs(integral - 1.0) <= 1e-9);
    }
}

TEMPLATE_TEST_CASE("NDF: D matches the spherical-angle closed form, anisotropic with ax = ay is isotropic",
                   "[microfacet][ndf]", BeckmannDistribution<double>, GgxDistribution<double>) {
    constexpr bool beckmann = std::is_same_v<TestType, BeckmannDistribution<double>>;
    lstest::Rng rng(7);
    for (const auto& a : kAlphas) {
        const TestType dist{a.ax, a.ay};
        INFO(describe(dist));
        for (int k = 0; k < 2000; ++k) {
            // slopes up to ~4α so that D is not underflowed
            const double t = 4 * std::max(a.ax, a.ay) * rng.uniform();
            const V3 m = lstest::spherical(std::atan(t), 2 * kPi * rng.uniform());
            const double ref = beckmann ? lstest::ref::beckmann_D(m, a.ax, a.ay) : lstest::ref::ggx_D(m, a.ax, a.ay);
            CHECK(lstest::rel_diff(dist.D(m), ref) <= 1e-12);
        }
        // below the horizon D = 0
        CHECK(dist.D(V3(0.6, 0.0, -0.8)) == 0.0);
        CHECK(dist.D(V3(1.0, 0.0, 0.0)) == 0.0);
    }
    for (double alpha : {0.05, 0.3, 0.8}) {
        const TestType dist{alpha, alpha};
        for (int k = 0; k < 500; ++k) {
            const double theta = std::atan(4 * alpha * rng.uniform());
            const double phi = 2 * kPi * rng.uniform();
            const V3 m = lstest::spherical(theta, phi);
            const double t2 = std::tan(theta) * std::tan(theta), c4 = std::pow(std::cos(theta), 4);
            const double iso =
                beckmann ? std::exp(-t2 / (alpha * alpha)) / (kPi * alpha * alpha * c4)
                         : 1.0 / (kPi * alpha * alpha * c4 * (1 + t2 / (alpha * alpha)) * (1 + t2 / (alpha * alpha)));
            CHECK(lstest::rel_diff(dist.D(m), iso) <= 1e-12);
            // rotation invariance about n
            const V3 mr = lstest::rotate_about_z(m, 2 * kPi * rng.uniform());
            CHECK(lstest::rel_diff(dist.D(mr), dist.D(m)) <= 1e-12);
        }
    }
}

TEMPLATE_TEST_CASE("Smith Lambda: defining integral (projected area) and the weak white furnace",
                   "[microfacet][lambda]", BeckmannDistribution<double>, GgxDistribution<double>) {
    // Smith: ∫ max(0, v·m) D(m) dm = cos θv (1 + Λ(v)), hence
    // ∫ G1(v) max(0, v·m) D(m)/cos θv dm = 1 (Heitz 2014, Eq. 43 / the "weak white furnace").
    for (const auto& a : kAlphas) {
        const TestType dist{a.ax, a.ay};
        for (double theta_deg : {0.0, 30.0, 60.0, 80.0, 88.0}) {
            for (double phi : {0.0, 0.7, 2.0}) {
                if (theta_deg == 0.0 && phi != 0.0) continue;
                const V3 v = lstest::spherical(theta_deg * kPi / 180, phi);
                INFO(describe(dist) << " theta_v = " << theta_deg << " phi_v = " << phi);
                const double area = projected_area(dist, v);
                const double lambda_num = area / v.z - 1;
                const double lambda = dist.lambda(v);
                CHECK(std::abs(lambda - lambda_num) <= 1e-8 * (1 + lambda));
                CHECK(std::abs(dist.G1(v) * area / v.z - 1.0) <= 1e-8);
            }
        }
    }
}

TEST_CASE("Beckmann Lambda: erf closed form, limits and monotonicity", "[microfacet][lambda]") {
    // Header: (exp(−a²)/(a√π) − erfc a)/2 with a cut-off to 0 for a > 25; reference: the erf form
    // (erf(a) − 1)/2 + exp(−a²)/(2a√π), whose cancellation for large a limits it to ~1e-16
    // absolute; hence abs 1e-15 + rel 1e-12.
    for (double b = 1e-3; b < 1e4; b *= 1.07) {
        INFO("b = " << b);
        const double ref = lstest::ref::beckmann_lambda_a(1 / b);
        const double got = BeckmannDistribution<double>::lambda_of_b2(b * b);
        CHECK(std::abs(got - ref) <= 1e-15 + 1e-12 * std::abs(ref));
        CHECK(got >= 0);
    }
    // a → 0 (grazing): Λ = 1/(2a√π) − 1/2 + a/√π·(… O(a)) → relative 1e-6 at a = 1e-6
    {
        const double a = 1e-6;
        CHECK(BeckmannDistribution<double>::lambda_of_b2(1 / (a * a)) ==
              Approx(1 / (2 * a * std::sqrt(kPi)) - 0.5).epsilon(1e-9));
    }
    // monotone non-decreasing in θ, 0 at normal incidence, for every azimuth / anisotropy
    for (const auto& al : kAlphas) {
        const BeckmannDistribution<double> dist{al.ax, al.ay};
        for (double phi : {0.0, 0.4, 1.3, 2.9}) {
            CHECK(dist.lambda(V3(0, 0, 1)) == 0.0);
            double prev = 0;
            for (int k = 1; k < 2000; ++k) {
                const double theta = (kPi / 2) * k / 2000.0;
                const double l = dist.lambda(lstest::spherical(theta, phi));
                CHECK(l >= prev);
                prev = l;
            }
        }
        // against the spherical-angle reference on random directions (anisotropic α(φ))
        lstest::Rng rng(11);
        for (int k = 0; k < 2000; ++k) {
            const V3 v = lstest::uniform_hemisphere(rng);
            const double ref = lstest::ref::beckmann_lambda(v, al.ax, al.ay);
            CHECK(std::abs(dist.lambda(v) - ref) <= 1e-15 + 1e-12 * ref);
        }
    }
}

TEST_CASE("GGX Lambda: (-1 + sqrt(1 + b^2))/2, its small-b series and monotonicity", "[microfacet][lambda]") {
    for (double b2 = 1e-3; b2 < 1e8; b2 *= 1.1) {
        INFO("b2 = " << b2);
        const double ref = 0.5 * (-1 + std::sqrt(1 + b2));  // loses ~ε/b² relative: fine for b² ≥ 1e-3
        CHECK(lstest::rel_diff(GgxDistribution<double>::lambda_of_b2(b2), ref) <= 1e-12);
    }
    for (double b2 = 1e-12; b2 < 1e-3; b2 *= 1.3) {
        INFO("b2 = " << b2);
        const double series =
            b2 / 4 - b2 * b2 / 16 + b2 * b2 * b2 / 32 - 5 * b2 * b2 * b2 * b2 / 256;  // next: 7b¹⁰/512
        CHECK(lstest::rel_diff(GgxDistribution<double>::lambda_of_b2(b2), series) <= 1e-12);
    }
    for (const auto& al : kAlphas) {
        const GgxDistribution<double> dist{al.ax, al.ay};
        for (double phi : {0.0, 0.4, 1.3, 2.9}) {
            CHECK(dist.lambda(V3(0, 0, 1)) == 0.0);
            double prev = 0;
            for (int k = 1; k < 2000; ++k) {
                const double l = dist.lambda(lstest::spherical((kPi / 2) * k / 2000.0, phi));
                CHECK(l >= prev);
                prev = l;
            }
        }
        lstest::Rng rng(12);
        for (int k = 0; k < 2000; ++k) {
            const V3 v = lstest::uniform_hemisphere(rng);
            const double ref = lstest::ref::ggx_lambda(v, al.ax, al.ay);  // naive form: abs error ~1e-16
            CHECK(std::abs(dist.lambda(v) - ref) <= 1e-16 + 1e-11 * ref);
        }
    }
}

TEST_CASE("Lambda: closed-form derivative helpers agree with nested duals", "[microfacet][lambda][dual]") {
    for (double a : {0.05, 0.3, 1.0, 1.6, 2.5, 6.0}) {
        INFO("a = " << a);
        double l0, l1, l2;
        BeckmannDistribution<double>::lambda_of_a_derivs(a, l0, l1, l2);
        const D2 j = beckmann_lambda_of_a(seed2(a));
        CHECK(std::abs(l0 - j.v.v) <= 1e-15 + 1e-12 * std::abs(j.v.v));
        CHECK(lstest::rel_diff(l1, j.v.d, 1e-300) <= 1e-11);
        CHECK(lstest::rel_diff(l2, j.d.d, 1e-300) <= 1e-11);
    }
    for (double b2 : {1e-6, 0.01, 0.5, 3.0, 1e4}) {
        INFO("b2 = " << b2);
        double l0, l1, l2;
        GgxDistribution<double>::lambda_of_b2_derivs(b2, l0, l1, l2);
        const D2 j = ggx_lambda_of_b2(seed2(b2));
        CHECK(lstest::rel_diff(l0, j.v.v) <= 1e-9);  // reference loses ~ε/b² at b² = 1e-6
        CHECK(lstest::rel_diff(l1, j.v.d) <= 1e-12);
        CHECK(lstest::rel_diff(l2, j.d.d) <= 1e-12);
    }
    // and the header's templated Λ through duals: dΛ/d(b²) matches
    for (double b2 : {0.01, 0.5, 3.0}) {
        const D1 g = GgxDistribution<double>::lambda_of_b2(D1(b2, 1.0));
        CHECK(lstest::rel_diff(g.d, 1 / (4 * std::sqrt(1 + b2))) <= 1e-12);
        const D1 b = BeckmannDistribution<double>::lambda_of_b2(D1(b2, 1.0));
        // dΛ/d(b²) = Λ′(a)·da/d(b²), a = (b²)^(−1/2)
        const double a = 1 / std::sqrt(b2);
        double l0, l1, l2;
        BeckmannDistribution<double>::lambda_of_a_derivs(a, l0, l1, l2);
        CHECK(lstest::rel_diff(b.d, l1 * (-0.5 * a * a * a), 1e-300) <= 1e-11);
    }
}

TEST_CASE("Cook-Torrance eval and pdf match an independent closed form", "[microfacet][eval]") {
    // f = F(i·h) D(h) G2(i, o)/(4 cos θi cos θo), G2 height-correlated 1/(1 + Λi + Λo),
    // separable 1/((1 + Λi)(1 + Λo)) or 1; pdf = G1(i) D(h)/(4 cos θi); NDF lobe f = D(h). All
    // with the spherical-angle D and Λ of test_support.hpp: 1e-12 relative.
    using localsigma::Fresnel;
    using localsigma::Masking;
    const std::vector<Fresnel<double>> fresnels{Fresnel<double>::none(), Fresnel<double>::dielectric(1.5),
                                                Fresnel<double>::conductor({0.18, 0.42, 1.37}, {3.42, 2.35, 1.77}),
                                                Fresnel<double>::schlick({0.9, 0.6, 0.3})};
    lstest::Rng rng(99);
    for (const auto& al : kAlphas) {
        for (const auto masking : {Masking::height_correlated, Masking::separable, Masking::none}) {
            for (const auto& fr : fresnels) {
                const localsigma::Beckmann<double> bk(BeckmannDistribution<double>{al.ax, al.ay}, fr, masking);
                const localsigma::Ggx<double> gx(GgxDistribution<double>{al.ax, al.ay}, fr, masking);
                const localsigma::BeckmannNdf<double> bn(BeckmannDistribution<double>{al.ax, al.ay});
                const localsigma::GgxNdf<double> gn(GgxDistribution<double>{al.ax, al.ay});
                for (int k = 0; k < 200; ++k) {
                    const V3 i = lstest::uniform_hemisphere(rng), o = lstest::uniform_hemisphere(rng);
                    const V3 h = lstest::unit(i + o);
                    const double ci = i.z, co = o.z;
                    const localsigma::Rgb<double> F = fr.eval(lstest::dot3(i, h));
                    for (int model = 0; model < 2; ++model) {
                        const double D =
                            model == 0 ? lstest::ref::beckmann_D(h, al.ax, al.ay) : lstest::ref::ggx_D(h, al.ax, al.ay);
                        const double li = model == 0 ? lstest::ref::beckmann_lambda(i, al.ax, al.ay)
                                                     : lstest::ref::ggx_lambda(i, al.ax, al.ay);
                        const double lo = model == 0 ? lstest::ref::beckmann_lambda(o, al.ax, al.ay)
                                                     : lstest::ref::ggx_lambda(o, al.ax, al.ay);
                        const double G2 = masking == Masking::height_correlated ? 1 / (1 + li + lo)
                                          : masking == Masking::separable       ? 1 / ((1 + li) * (1 + lo))
                                                                                : 1.0;
                        const localsigma::Rgb<double> f = model == 0 ? bk.eval(i, o) : gx.eval(i, o);
                        const double pdf = model == 0 ? bk.pdf(i, o) : gx.pdf(i, o);
                        const double ndf = model == 0 ? bn.eval(i, o).x : gn.eval(i, o).x;
                        const double ndf_pdf = model == 0 ? bn.pdf(i, o) : gn.pdf(i, o);
                        for (int c = 0; c < 3; ++c)
                            CHECK(lstest::rel_diff(f[c], F[c] * D * G2 / (4 * ci * co)) <= 1e-12);
                        CHECK(lstest::rel_diff(pdf, D / (1 + li) / (4 * ci)) <= 1e-12);
                        CHECK(lstest::rel_diff(ndf, D) <= 1e-12);
                        CHECK(lstest::rel_diff(ndf_pdf, pdf) <= 1e-12);
                    }
                }
            }
        }
    }
}

// Fresnel reflectance (bsdf/fresnel.hpp) against independent formulations:
//  * dielectric: Fresnel's angle form rs = −sin(θi − θt)/sin(θi + θt), rp = tan(θi − θt)/tan(θi + θt)
//    with Snell's law (not the cosine form the header uses), and the normal-incidence limit;
//  * conductor: the complex-arithmetic Fresnel equations with n = η + iκ (std::complex), the
//    header uses the real closed form;
//  * Schlick: its end points and the pow() form.
// Tolerances are absolute on F ∈ [0, 1]: 1e-12 (a few hundred ulps; both sides are O(1)
// expressions of O(1) inputs), except where stated.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <vector>

#include "../support/test_support.hpp"

namespace {

using F = localsigma::Fresnel<double>;
using localsigma::Rgb;
using D1 = localsigma::Dual<double>;

/// Dielectric reflectance from Snell's law in angles and Fresnel's sine/tangent forms.
double dielectric_angle_form(double cos_i, double eta) {
    const double ti = std::acos(cos_i);
    const double st = std::sin(ti) / eta;
    if (st >= 1) return 1.0;
    const double tt = std::asin(st);
    const double rs = -std::sin(ti - tt) / std::sin(ti + tt);
    const double rp = std::tan(ti - tt) / std::tan(ti + tt);
    return 0.5 * (rs * rs + rp * rp);
}

/// Conductor reflectance from the complex Fresnel equations, n = η + iκ, incident index 1.
double conductor_complex(double cos_i, double eta, double kappa) {
    // w = n cos θt = sqrt(n² − sin²θ), the principal root (Re, Im ≥ 0: the transmitted wave
    // decays); rs = (cos − w)/(cos + w), rp = (n² cos − w)/(n² cos + w).
    using C = std::complex<double>;
    const C n(eta, kappa);
    const double sin2 = 1 - cos_i * cos_i;
    const C w = std::sqrt(n * n - sin2);
    const C rs = (cos_i - w) / (cos_i + w);
    const C rp = (n * n * cos_i - w) / (n * n * cos_i + w);
    return 0.5 * (std::norm(rs) + std::norm(rp));
}

std::vector<double> cos_grid(int n, double lo, double hi) {
    std::vector<double> g;
    for (int k = 0; k < n; ++k) g.push_back(lo + (hi - lo) * k / (n - 1));
    return g;
}

}  // namespace

TEST_CASE("Fresnel dielectric: normal incidence is ((eta-1)/(eta+1))^2", "[fresnel]") {
    for (double eta : {0.5, 0.75, 1.1, 1.33, 1.5, 2.4, 4.0}) {
        INFO("eta = " << eta);
        const double r = (eta - 1) / (eta + 1);
        CHECK(std::abs(F::fresnel_dielectric(1.0, eta) - r * r) <= 1e-15);
        const Rgb<double> e = F::dielectric(eta).eval(1.0);
        CHECK(std::abs(e.x - r * r) <= 1e-15);
        CHECK(e.y == e.x);
        CHECK(e.z == e.x);
    }
    // η = 1: no interface, F = 0 at every non-grazing angle
    for (double c : cos_grid(20, 0.01, 1.0)) CHECK(std::abs(F::fresnel_dielectric(c, 1.0)) <= 1e-15);
}

TEST_CASE("Fresnel dielectric: agrees with the angle form of Fresnel's equations", "[fresnel]") {
    for (double eta : {0.5, 0.75, 1.1, 1.33, 1.5, 2.4}) {
        for (double c : cos_grid(99, 0.01, 0.99)) {
            INFO("eta = " << eta << ", cos = " << c);
            CHECK(std::abs(F::fresnel_dielectric(c, eta) - dielectric_angle_form(c, eta)) <= 1e-12);
        }
    }
}

TEST_CASE("Fresnel dielectric: grazing incidence tends to 1", "[fresnel]") {
    for (double eta : {1.1, 1.5, 2.4}) {
        INFO("eta = " << eta);
        CHECK(F::fresnel_dielectric(0.0, eta) == Approx(1.0).margin(1e-15));
        // 1 − F = O(cos θ) as cos θ → 0: 1 − F ≈ 2c(1 + η²)/√(η² − 1), bounded here by 10ηc/√(η² − 1)
        double prev = 0;
        for (double c : {1e-2, 1e-4, 1e-6, 1e-9}) {
            const double f = F::fresnel_dielectric(c, eta);
            CHECK(1 - f >= 0);
            CHECK(1 - f <= 10 * eta * c / std::sqrt(eta * eta - 1));
            CHECK(f >= prev);  // increases monotonically towards grazing
            prev = f;
        }
    }
}

TEST_CASE("Fresnel dielectric: total internal reflection for eta < 1 past the critical angle", "[fresnel]") {
    for (double eta : {0.5, 0.667, 0.9}) {
        INFO("eta = " << eta);
        const double cos_c = std::sqrt(1 - eta * eta);  // sin θc = η
        for (double c : cos_grid(50, 0.0, cos_c * (1 - 1e-9))) {
            INFO("cos = " << c);
            CHECK(F::fresnel_dielectric(c, eta) == 1.0);
        }
        // just inside the critical angle F < 1, and it approaches 1 continuously
        const double inside = F::fresnel_dielectric(cos_c * (1 + 1e-3), eta);
        CHECK(inside < 1.0);
        CHECK(inside > 0.5);
        // well inside: agrees with the angle form
        CHECK(std::abs(F::fresnel_dielectric(0.5 * (1 + cos_c), eta) - dielectric_angle_form(0.5 * (1 + cos_c), eta)) <=
              1e-12);
    }
}

TEST_CASE("Fresnel conductor: agrees with the complex Fresnel equations", "[fresnel]") {
    // (η, κ): gold, copper, aluminium, silver (visible range, approximate), a lossy dielectric,
    // and a strongly absorbing η < 1 case.
    const std::vector<std::pair<double, double>> iors{{0.18, 3.0}, {0.27, 2.6}, {1.2, 7.0}, {0.15, 3.6},
                                                      {1.5, 0.1},  {2.0, 1.0},  {0.5, 0.3}};
    for (auto [eta, kappa] : iors) {
        for (double c : cos_grid(101, 0.0, 1.0)) {
            INFO("eta = " << eta << ", kappa = " << kappa << ", cos = " << c);
            CHECK(std::abs(F::fresnel_conductor(c, eta, kappa) - conductor_complex(c, eta, kappa)) <= 1e-12);
        }
    }
}

TEST_CASE("Fresnel conductor: normal incidence is ((eta-1)^2+k^2)/((eta+1)^2+k^2)", "[fresnel]") {
    for (double eta : {0.15, 0.5, 1.0, 1.5, 3.0}) {
        for (double kappa : {0.0, 0.3, 2.6, 7.0}) {
            INFO("eta = " << eta << ", kappa = " << kappa);
            const double expected = ((eta - 1) * (eta - 1) + kappa * kappa) / ((eta + 1) * (eta + 1) + kappa * kappa);
            CHECK(std::abs(F::fresnel_conductor(1.0, eta, kappa) - expected) <= 1e-14);
        }
    }
}

TEST_CASE("Fresnel conductor with kappa = 0 equals the dielectric", "[fresnel]") {
    for (double eta : {1.05, 1.33, 1.5, 2.4, 0.7}) {
        for (double c : cos_grid(200, 1e-3, 1.0)) {
            INFO("eta = " << eta << ", cos = " << c);
            CHECK(std::abs(F::fresnel_conductor(c, eta, 0.0) - F::fresnel_dielectric(c, eta)) <= 1e-12);
        }
    }
}

TEST_CASE("Fresnel Schlick: end points and the (1 - cos)^5 form", "[fresnel]") {
    const Rgb<double> f0(0.04, 0.5, 0.95);
    const F s = F::schlick(f0);
    const Rgb<double> at1 = s.eval(1.0), at0 = s.eval(0.0);
    for (int c = 0; c < 3; ++c) {
        CHECK(at1[c] == Approx(f0[c]).margin(1e-15));
        CHECK(at0[c] == Approx(1.0).margin(1e-15));
    }
    for (double c : cos_grid(41, 0.0, 1.0)) {
        const Rgb<double> v = s.eval(c);
        for (int k = 0; k < 3; ++k) CHECK(std::abs(v[k] - (f0[k] + (1 - f0[k]) * std::pow(1 - c, 5))) <= 1e-15);
    }
}

TEST_CASE("Fresnel::eval dispatches per kind and per channel", "[fresnel]") {
    CHECK(F::none().eval(0.3) == Rgb<double>(1.0));
    const Rgb<double> eta(0.2, 0.9, 1.4), k(3.1, 2.5, 1.8);
    const Rgb<double> v = F::conductor(eta, k).eval(0.6);
    for (int c = 0; c < 3; ++c) CHECK(std::abs(v[c] - conductor_complex(0.6, eta[c], k[c])) <= 1e-12);
    const Rgb<double> d = F::dielectric(1.5).eval(0.6);
    CHECK(std::abs(d.x - dielectric_angle_form(0.6, 1.5)) <= 1e-12);
}

TEST_CASE("Fresnel: every kind stays in [0, 1] on a grid", "[fresnel]") {
    const std::vector<double> cs = cos_grid(101, 0.0, 1.0);
    for (double eta : {0.1, 0.3, 0.7, 1.0, 1.5, 3.0, 10.0}) {
        for (double c : cs) {
            INFO("eta = " << eta << ", cos = " << c);
            const double d = F::fresnel_dielectric(c, eta);
            CHECK((d >= 0 && d <= 1));
            // the conductor's documented domain is cos θ ∈ (0, 1] (at cos = 0 with η = 1, κ = 0 it
            // is 0/0); its real closed form may round to −1e-17 where F = 0 (η = 1, κ = 0)
            if (c == 0) continue;
            for (double kappa : {0.0, 0.01, 1.0, 5.0, 50.0}) {
                const double m = F::fresnel_conductor(c, eta, kappa);
                INFO("kappa = " << kappa);
                CHECK((m >= -1e-15 && m <= 1 + 1e-15));
            }
        }
    }
    for (double f0 : {0.0, 0.04, 0.5, 1.0})
        for (double c : cs) {
            const double v = F::schlick(Rgb<double>(f0)).eval(c).x;
            CHECK((v >= 0 && v <= 1));
        }
}

TEST_CASE("Fresnel: Dual<double> derivative in cos theta matches central differences", "[fresnel][dual]") {
    auto fd = [](auto&& f, double c) {
        const double h = 1e-4;
        return (-f(c + 2 * h) + 8 * f(c + h) - 8 * f(c - h) + f(c - 2 * h)) / (12 * h);
    };
    for (double c : {0.15, 0.4, 0.8}) {
        INFO("cos = " << c);
        for (double eta : {1.33, 1.8}) {
            const D1 d = F::fresnel_dielectric(D1(c, 1.0), D1(eta));
            CHECK(d.v == F::fresnel_dielectric(c, eta));
            CHECK(d.d ==
                  Approx(fd([&](double x) { return F::fresnel_dielectric(x, eta); }, c)).epsilon(1e-7).margin(1e-10));
        }
        for (const auto& ior : {std::pair{0.18, 3.0}, std::pair{1.5, 0.5}}) {
            const double eta = ior.first, kappa = ior.second;  // (not a structured binding: captured below)
            const D1 d = F::fresnel_conductor(D1(c, 1.0), D1(eta), D1(kappa));
            CHECK(d.v == F::fresnel_conductor(c, eta, kappa));
            CHECK(d.d == Approx(fd([&](double x) { return F::fresnel_conductor(x, eta, kappa); }, c))
                             .epsilon(1e-7)
                             .margin(1e-10));
        }
        const F s = F::schlick(Rgb<double>(0.04));
        const D1 ds = s.eval(D1(c, 1.0)).x;
        CHECK(ds.d == Approx(-5 * 0.96 * std::pow(1 - c, 4)).epsilon(1e-13));
    }
    // inside TIR the dielectric is the constant 1: derivative 0
    const D1 tir = F::fresnel_dielectric(D1(0.2, 1.0), D1(0.7));
    CHECK((tir.v == 1.0 && tir.d == 0.0));
}

TEST_CASE("Dual conductor with kappa = 0 and eta < 1 past the critical angle has a finite derivative",
          "[fresnel][dual]") {
    // Physically F ≡ 1 there (as the dielectric TIR branch returns), so dF/dcos = 0. The
    // conductor form computes a = safe_sqrt((a²+b² + t0)/2) with a²+b² = |t0|, t0 < 0: the
    // argument is exactly 0 and sqrt(Dual(0, 0)) has derivative 0/0 = NaN.
    const D1 d = F::fresnel_conductor(D1(0.3, 1.0), D1(0.7), D1(0.0));
    CHECK(d.v == Approx(1.0));
    CHECK(std::isfinite(d.d));
}

// local_lobes (sigma/lobes.hpp): the lobe view of a BSDF against closed forms — mixtures of
// Beckmann NDF lobes (weights w_c·D_c/Σ w·D, σ = α in the slope measure), the three methods, a
// coat over a base, CTD's terms, the two-Gaussian fit on exact data and on a baked two-lobe table —
// and never NaN.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

/// i, o at half-vector slope t and difference angle θd (φ's 0.3 and 1.1) on the back-scattering
/// family of tests/sigma/lobe_test.cpp.
void config(double t, double td, Vec3<double>& i, Vec3<double>& o) {
    from_half_diff({std::atan(t), 0.3, td, 1.1}, i, o);
}

double lum(const Rgb<double>& c) { return kLuminanceR * c.x + kLuminanceG * c.y + kLuminanceB * c.z; }

double beckmann_d(double t, double a) {
    const double c2 = 1 / (1 + t * t);
    return std::exp(-t * t / (a * a)) / (std::numbers::pi * a * a * c2 * c2);
}

double total_weight(const LocalLobes& l) {
    double s = 0;
    for (const auto& x : l) s += x.weight;
    return s;
}

}  // namespace

TEST_CASE("local lobes of a mixture of Beckmann lobes: the closed form", "[sigma][lobes]") {
    // Beckmann lobes without Fresnel and masking: f_c = D_c(h)/(4 i_z o_z), so the shares are
    // w_c·D_c/Σ w·D in closed form; each σ_c is the lobe's own local σ, and the one σ of the sum
    // is their harmonic blend 1/σ² = Σ p_c/σ_c² (docs/math.md §5.4), which local_sigma computes
    // from the mixture's own derivative.
    const auto lobe = [](double a) {
        return Beckmann<double>(BeckmannDistribution<double>{a, a}, Fresnel<double>::none(), Masking::none);
    };
    const double alpha[] = {0.05, 0.3, 0.8}, w[] = {0.6, 0.3, 0.1};
    const Mixture<double> m({{w[0], lobe(alpha[0])}, {w[1], lobe(alpha[1])}, {w[2], lobe(alpha[2])}});
    for (const Method method : {Method::analytic, Method::dual, Method::finite_difference})
        for (const double t : {0.0, 0.03, 0.1, 0.4, 1.2})
            for (const double td : {0.0, 0.5}) {
                Vec3<double> i, o;
                config(t, td, i, o);
                LocalLobesOptions opt;
                opt.method = method;
                const LocalLobes l = local_lobes(m, i, o, opt);
                double sum = 0;
                for (int c = 0; c < 3; ++c) sum += w[c] * beckmann_d(t, alpha[c]);
                INFO("t = " << t << ", theta_d = " << td << ", method " << int(method));
                CHECK(total_weight(l) == Approx(1.0));
                // every component with a share above rounding, with its closed-form share and its own σ
                std::size_t matched = 0;
                bool all_ok = true;
                for (int c = 0; c < 3; ++c) {
                    const double share = w[c] * beckmann_d(t, alpha[c]) / sum;
                    if (share < 1e-12) continue;  // (such a lobe may be listed with its tiny weight)
                    // a lobe whose own estimate fails (f·cos⁴θh not falling at t = 0 for the
                    // broad lobe on this slice) reports its α
                    const LocalSigma ls = local_sigma(lobe(alpha[c]), i, o, method, opt.sigma);
                    all_ok = all_ok && ls.ok();
                    const double own = ls.ok() ? ls.sigma : alpha[c];
                    for (const auto& x : l)
                        if (x.sigma == own) {
                            CHECK(x.weight == Approx(share).epsilon(1e-9));
                            ++matched;
                        }
                }
                std::size_t significant = 0;
                for (const auto& x : l) significant += x.weight >= 1e-12;
                CHECK(matched >= 1);
                CHECK(matched == significant);
                if (all_ok) {  // (the blend needs every component's own derivative)
                    double inv = 0;
                    for (const auto& x : l) inv += x.weight / (x.sigma * x.sigma);
                    const LocalSigma whole = local_sigma(m, i, o, method, opt.sigma);
                    CHECK(1 / std::sqrt(inv) ==
                          Approx(whole.sigma).epsilon(method == Method::finite_difference ? 1e-4 : 1e-9));
                }
            }
    // the methods agree on the lobes
    Vec3<double> i, o;
    config(0.05, 0.3, i, o);
    LocalLobesOptions a, f;
    a.method = Method::analytic;
    f.method = Method::finite_difference;
    const LocalLobes la = local_lobes(m, i, o, a), lf = local_lobes(m, i, o, f);
    REQUIRE(la.size() == lf.size());
    for (std::size_t k = 0; k < la.size(); ++k) {
        CHECK(lf[k].sigma == Approx(la[k].sigma).epsilon(1e-4));
        CHECK(lf[k].weight == la[k].weight);  // the shares are f's, whatever the method
    }
}

TEST_CASE("local lobes: a coat over a Lambert base, CTD's terms, a dielectric", "[sigma][lobes]") {
    const double eta = 1.5;
    const Layered<double, AnyBsdf<>> red(std::make_shared<const AnyBsdf<>>(Lambert<>(Rgb<double>(0.7, 0.1, 0.08))),
                                         0.03, eta);
    const Beckmann<> coat(0.03, Fresnel<>::dielectric(eta));
    const Ctd<> ctd(ctd_presets::satin_gold());
    const RoughDielectric<> glass(0.2, 1.5);
    for (const double t : {0.0, 0.02, 0.1, 0.5})
        for (const double td : {0.0, 0.6}) {
            Vec3<double> i, o;
            config(t, td, i, o);
            INFO("t = " << t << ", theta_d = " << td);
            // the coat's reflection: weight f_coat/f, σ its own local σ; the base: σ = diffuse
            const LocalLobes l = local_lobes(red, i, o);
            REQUIRE(l.size() == 2);
            CHECK(total_weight(l) == Approx(1.0));
            const double fc = lum(coat.eval(i, o)), f = lum(red.eval(i, o));
            const LocalSigma sc = local_sigma(coat, i, o, Method::dual, SigmaOptions{.slice = Slice::incident});
            for (const auto& x : l) {
                if (x.sigma == 1000.0)
                    CHECK(x.weight == Approx(1 - fc / f).epsilon(1e-9));
                else {
                    CHECK(x.sigma == Approx(sc.sigma).epsilon(1e-12));
                    CHECK(x.weight == Approx(fc / f).epsilon(1e-9));
                }
            }
            // CTD: core (local σ of its EPD lobe), halo, diffuse: three shares of f
            const LocalLobes c = local_lobes(ctd, i, o);
            CHECK(c.size() >= 2);
            CHECK(total_weight(c) == Approx(1.0));
            const double fs = lum(ctd.specular_term(i, o)), fd = lum(ctd.diffuse_term(i, o)),
                         fh = lum(ctd.diffraction_term(i, o));
            for (const auto& x : c)
                if (x.sigma == 1000.0) CHECK(x.weight == Approx(fd / (fs + fd + fh)).epsilon(1e-9));
            // the dielectric's reflection: Walter's lobe and its compensation lobe
            const LocalLobes g = local_lobes(glass, i, o);
            CHECK(total_weight(g) == Approx(1.0));
            for (const auto& x : g) CHECK(std::isfinite(x.sigma));
        }
}

TEST_CASE("local lobes: never NaN, one lobe where nothing contributes", "[sigma][lobes]") {
    const Mixture<double> m({{0.6, Beckmann<double>(0.02)}, {0.4, Beckmann<double>(0.3)}});
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const Vec3<double> up(0, 0, 1), below(0.3, 0, -0.9), bad(nan, 0, 1);
    for (const auto& [i, o] : {std::pair{up, below}, std::pair{below, up}, std::pair{bad, up}, std::pair{up, bad}}) {
        const LocalLobes l = local_lobes(m, i, o);
        REQUIRE(l.size() == 1);
        CHECK(l[0].weight == 1.0);
        CHECK(std::isfinite(l[0].sigma));
        CHECK(l[0].sigma > 0);
        const LocalLobes a = local_lobes(AnyBsdf<>(m), i, o);
        REQUIRE(a.size() == 1);
        CHECK(std::isfinite(a[0].sigma));
    }
}

TEST_CASE("the two-Gaussian fit recovers exact two-Gaussian data", "[sigma][lobes]") {
    for (const auto& [a1, s1, a2, s2] :
         {std::array{40.0, 0.02, 1.5, 0.3}, std::array{5.0, 0.1, 0.5, 0.6}, std::array{3.0, 0.2, 0.0, 1.0}}) {
        std::vector<double> t, g;
        for (int k = 0; k < 48; ++k) {
            const double u = k / 47.0, tk = 1.2 * u * u;
            t.push_back(tk);
            g.push_back(a1 * std::exp(-tk * tk / (s1 * s1)) + a2 * std::exp(-tk * tk / (s2 * s2)));
        }
        const auto fit = detail::fit_two_gaussians(t, g);
        INFO("a1 " << a1 << " s1 " << s1 << " a2 " << a2 << " s2 " << s2 << " -> " << fit.a1 << " " << fit.s1 << " "
                   << fit.a2 << " " << fit.s2);
        REQUIRE(fit.ok);
        if (a2 > 0) {
            CHECK(fit.s1 == Approx(s1).epsilon(1e-3));
            CHECK(fit.s2 == Approx(s2).epsilon(1e-3));
            CHECK(fit.a1 == Approx(a1).epsilon(1e-3));
            CHECK(fit.a2 == Approx(a2).epsilon(1e-3));
        } else {  // one Gaussian: the other amplitude 0
            const double s = fit.a1 > fit.a2 ? fit.s1 : fit.s2, a = std::max(fit.a1, fit.a2);
            CHECK(s == Approx(s1).epsilon(1e-3));
            CHECK(a == Approx(a1).epsilon(1e-3));
            CHECK(std::min(fit.a1, fit.a2) < 1e-3 * a);
        }
    }
    // fewer than two positive samples: no fit
    const std::vector<double> t{0.0, 0.1, 0.2}, g{1.0, 0.0, std::numeric_limits<double>::quiet_NaN()};
    CHECK(!detail::fit_two_gaussians(t, g).ok);
}

TEST_CASE("local lobes of a baked two-lobe table: the mixture's lobes", "[sigma][lobes][merl]") {
    // the experiment's ring material, 0.6·Beckmann 0.02 + 0.4·Beckmann 0.3, baked into a MERL table:
    // the table's two fitted Gaussians against the model's two components (σ each lobe's own local
    // σ, weights its share of f)
    const Fresnel<double> gold = Fresnel<double>::conductor({0.18, 0.42, 1.37}, {3.42, 2.35, 1.77});
    const Mixture<double> ring({{0.6, Beckmann<double>(0.02, gold)}, {0.4, Beckmann<double>(0.3, gold)}});
    const MerlBsdf<double> table(bake_merl<double>(ring));
    int both = 0;
    for (const double t : {0.0, 0.02, 0.04, 0.05, 0.06, 0.1, 0.3})
        for (const double td : {0.0, 0.4}) {
            Vec3<double> i, o;
            config(t, td, i, o);
            const LocalLobes model = local_lobes(ring, i, o), baked = local_lobes(table, i, o);
            INFO("t = " << t << ", theta_d = " << td);
            CHECK(total_weight(baked) == Approx(1.0));
            // the narrow and the broad lobe of each, by σ
            const auto narrow = [](const LocalLobes& l) {
                const LocalLobe* best = &l[0];
                for (const auto& x : l) best = x.sigma < best->sigma ? &x : best;
                return *best;
            };
            const LocalLobe nm = narrow(model), nb = narrow(baked);
            if (nm.weight > 0.01) CHECK(nb.sigma == Approx(0.02).epsilon(0.25));
            CHECK(nb.weight == Approx(nm.weight).margin(0.1));
            if (nm.weight > 0.05 && nm.weight < 0.95) ++both;
        }
    CHECK(both >= 2);
}

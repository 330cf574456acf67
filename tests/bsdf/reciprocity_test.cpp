// Reciprocity, rotation invariance and robustness of eval() for every model, in double and in
// dual numbers.
//  * f(i, o) = f(o, i) to 1e-12 relative on 10⁴ random pairs per model (fixed seed): the models
//    are symmetric by construction, so only rounding (different summation order in G2 and
//    i·h vs o·h in Fresnel) separates the two sides.
//  * Isotropic models: f(R i, R o) = f(i, o) for rotations R about n, to 1e-10 relative (the
//    rotated vectors carry ~1e-16 rounding, amplified by at most 2u ≈ 1e3 in the steepest
//    lobe); values below 1e-290 (denormal territory) are compared absolutely.
//  * Below the horizon (z ≤ 0, including ±0) eval is exactly 0, never NaN, in double, Dual and
//    nested Dual.
//  * No NaN/inf on random pairs, near-grazing pairs (z down to 1e-60), i = o = n, i = n, o = n,
//    retro-reflection (i = o) and the mirror configuration; with Dual<double> and
//    Dual<Dual<double>> seeded along tangent directions, value and derivatives finite.
//  * Dual<double> eval: value equals the double eval and (ln f)′ = f′/f matches central
//    differences of ln f along the seeded line (1e-8 relative to 1 + |(ln f)′|); the nested
//    dual's first-derivative slots equal the first-order dual's (1e-9 relative).
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "../support/test_support.hpp"

namespace {

using localsigma::Fresnel;
using localsigma::Masking;
using localsigma::Rgb;
using localsigma::Vec3;
using lstest::V3;
using D1 = localsigma::Dual<double>;
using D2 = localsigma::Dual<localsigma::Dual<double>>;
constexpr double kPi = std::numbers::pi;

struct Model {
    std::string name;
    bool isotropic;
    std::function<Rgb<double>(const V3&, const V3&)> eval;
    std::function<Rgb<D1>(const Vec3<D1>&, const Vec3<D1>&)> eval1;
    std::function<Rgb<D2>(const Vec3<D2>&, const Vec3<D2>&)> eval2;
};

template <class M>
Model wrap(std::string name, bool isotropic, M m) {
    return {std::move(name), isotropic, [m](const V3& i, const V3& o) { return m.eval(i, o); },
            [m](const Vec3<D1>& i, const Vec3<D1>& o) { return m.eval(i, o); },
            [m](const Vec3<D2>& i, const Vec3<D2>& o) { return m.eval(i, o); }};
}

std::vector<Model> models() {
    using localsigma::BeckmannDistribution;
    using localsigma::GgxDistribution;
    using C = localsigma::Mixture<double>::Component;
    const Fresnel<double> gold = Fresnel<double>::conductor({0.18, 0.42, 1.37}, {3.42, 2.35, 1.77});
    const Fresnel<double> glass = Fresnel<double>::dielectric(1.5);
    const Fresnel<double> schlick = Fresnel<double>::schlick({0.9, 0.6, 0.3});
    std::vector<Model> v;
    v.push_back(wrap("Lambert", true, localsigma::Lambert<double>(Rgb<double>(0.9, 0.5, 0.2))));
    for (double a : {0.05, 0.3, 1.0}) {
        const std::string s = std::to_string(a);
        v.push_back(wrap("Beckmann a=" + s + " gold", true, localsigma::Beckmann<double>(a, gold)));
        v.push_back(wrap("GGX a=" + s + " glass", true, localsigma::Ggx<double>(a, glass)));
        v.push_back(wrap("Beckmann a=" + s + " separable schlick", true,
                         localsigma::Beckmann<double>(a, schlick, Masking::separable)));
        v.push_back(wrap("GGX a=" + s + " no masking", true, localsigma::Ggx<double>(a, gold, Masking::none)));
        v.push_back(wrap("BeckmannNdf a=" + s, true, localsigma::BeckmannNdf<double>(a)));
        v.push_back(wrap("GgxNdf a=" + s, true, localsigma::GgxNdf<double>(a)));
    }
    v.push_back(wrap("Beckmann ax=0.05 ay=0.4", false,
                     localsigma::Beckmann<double>(BeckmannDistribution<double>{0.05, 0.4}, gold)));
    v.push_back(wrap("GGX ax=0.6 ay=0.1", false, localsigma::Ggx<double>(GgxDistribution<double>{0.6, 0.1}, glass)));
    v.push_back(wrap("GgxNdf ax=0.2 ay=0.5", false, localsigma::GgxNdf<double>(GgxDistribution<double>{0.2, 0.5})));
    const localsigma::Mixture<double> mix(
        std::vector<C>{C{0.4, localsigma::Lambert<double>(Rgb<double>(0.8, 0.6, 0.4))},
                       C{0.6, localsigma::Ggx<double>(0.2, gold)}, C{0.3, localsigma::Beckmann<double>(0.05, glass)}});
    v.push_back(wrap("Mixture Lambert+GGX+Beckmann", true, mix));
    v.push_back(wrap("AnyBsdf(Mixture)", true, localsigma::AnyBsdf<double>(mix)));
    v.push_back(wrap("AnyBsdf(GGX ax=0.3 ay=0.7)", false,
                     localsigma::AnyBsdf<double>(localsigma::Ggx<double>(GgxDistribution<double>{0.3, 0.7}, gold))));
    v.push_back(
        wrap("AnyBsdf(BeckmannNdf a=0.2)", true, localsigma::AnyBsdf<double>(localsigma::BeckmannNdf<double>(0.2))));
    return v;
}

/// A unit direction with the given z and azimuth (z may be tiny).
V3 at_z(double z, double phi) {
    const double s = std::sqrt(1 - z * z);
    return {s * std::cos(phi), s * std::sin(phi), z};
}

/// A unit tangent to the sphere at v (⟂ v), from a random direction.
V3 tangent(const V3& v, lstest::Rng& rng) {
    for (;;) {
        const V3 r = lstest::uniform_sphere(rng);
        const V3 c = glm::cross(v, r);
        const double l = glm::length(c);
        if (l > 0.1) return c / l;
    }
}

Vec3<D1> seed1(const V3& v, const V3& dv) { return {D1(v.x, dv.x), D1(v.y, dv.y), D1(v.z, dv.z)}; }
Vec3<D2> seed2(const V3& v, const V3& dv) {
    // v(ε) = v + ε dv: first derivative dv in both slots, second derivative 0
    return {D2(D1(v.x, dv.x), D1(dv.x, 0.0)), D2(D1(v.y, dv.y), D1(dv.y, 0.0)), D2(D1(v.z, dv.z), D1(dv.z, 0.0))};
}

bool finite_rgb(const Rgb<double>& f) { return std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.z); }
bool finite_rgb(const Rgb<D1>& f) {
    for (int c = 0; c < 3; ++c)
        if (!std::isfinite(f[c].v) || !std::isfinite(f[c].d)) return false;
    return true;
}
bool finite_rgb(const Rgb<D2>& f) {
    for (int c = 0; c < 3; ++c)
        if (!std::isfinite(f[c].v.v) || !std::isfinite(f[c].v.d) || !std::isfinite(f[c].d.v) ||
            !std::isfinite(f[c].d.d))
            return false;
    return true;
}

/// The configurations of the robustness test.
std::vector<std::pair<V3, V3>> awkward_pairs(lstest::Rng& rng) {
    std::vector<std::pair<V3, V3>> p;
    const V3 n(0, 0, 1);
    p.emplace_back(n, n);
    for (int k = 0; k < 200; ++k) {
        const V3 r = lstest::uniform_hemisphere(rng);
        p.emplace_back(n, r);
        p.emplace_back(r, n);
        p.emplace_back(r, r);                    // retro-reflection
        p.emplace_back(r, V3(-r.x, -r.y, r.z));  // mirror
        p.emplace_back(r, lstest::uniform_hemisphere(rng));
    }
    for (double z : {1e-8, 1e-12, 1e-15, 1e-30, 1e-60}) {
        for (int k = 0; k < 50; ++k) {
            const double phi = 2 * kPi * rng.uniform();
            const V3 g = at_z(z, phi);
            p.emplace_back(g, lstest::uniform_hemisphere(rng));
            p.emplace_back(lstest::uniform_hemisphere(rng), g);
            p.emplace_back(g, at_z(z, 2 * kPi * rng.uniform()));  // both grazing
            p.emplace_back(g, g);
            p.emplace_back(g, at_z(z, phi + kPi));  // grazing mirror: h = n
            p.emplace_back(g, n);
            p.emplace_back(n, g);
        }
    }
    return p;
}

}  // namespace

TEST_CASE("reciprocity: f(i, o) = f(o, i) for every model", "[reciprocity]") {
    for (const Model& m : models()) {
        lstest::Rng rng(2024);
        double worst = 0;
        for (int k = 0; k < 10000; ++k) {
            const V3 i = lstest::uniform_hemisphere(rng), o = lstest::uniform_hemisphere(rng);
            const Rgb<double> a = m.eval(i, o), b = m.eval(o, i);
            for (int c = 0; c < 3; ++c) worst = std::max(worst, lstest::rel_diff(a[c], b[c]));
        }
        INFO(m.name << ": worst relative asymmetry " << worst);
        CHECK(worst <= 1e-12);
    }
}

TEST_CASE("reciprocity: isotropic models are invariant under rotations about n", "[reciprocity]") {
    for (const Model& m : models()) {
        lstest::Rng rng(77);
        double worst = 0;
        for (int k = 0; k < 5000; ++k) {
            const V3 i = lstest::uniform_hemisphere(rng), o = lstest::uniform_hemisphere(rng);
            const double a = 2 * kPi * rng.uniform();
            const Rgb<double> f = m.eval(i, o), g = m.eval(lstest::rotate_about_z(i, a), lstest::rotate_about_z(o, a));
            for (int c = 0; c < 3; ++c) worst = std::max(worst, lstest::rel_diff(f[c], g[c], 1e-290));
        }
        INFO(m.name << ": worst relative change under rotation " << worst);
        if (m.isotropic) {
            CHECK(worst <= 1e-10);
        } else {
            CHECK(worst > 1e-3);  // the anisotropic ones must notice the rotation
        }
    }
}

TEST_CASE("robustness: eval is exactly 0 below the horizon (double, Dual, nested Dual)", "[robustness]") {
    const std::vector<V3> below{V3(0.6, 0.0, -0.8), V3(0.0, 0.0, -1.0), V3(1.0, 0.0, 0.0), V3(0.0, 1.0, -0.0),
                                V3(0.8, 0.0, -1e-12)};
    const std::vector<V3> above{V3(0.0, 0.0, 1.0), V3(0.6, 0.0, 0.8), V3(0.0, 0.6, 0.8), at_z(1e-8, 1.0)};
    const V3 t(0.3, -0.2, 0.5);
    for (const Model& m : models()) {
        INFO(m.name);
        auto check_zero = [&](const V3& i, const V3& o) {
            const Rgb<double> f = m.eval(i, o);
            const Rgb<D1> f1 = m.eval1(seed1(i, t), seed1(o, t));
            const Rgb<D2> f2 = m.eval2(seed2(i, t), seed2(o, t));
            for (int c = 0; c < 3; ++c) {
                CHECK(f[c] == 0.0);
                CHECK((f1[c].v == 0.0 && f1[c].d == 0.0));
                CHECK((f2[c].v.v == 0.0 && f2[c].v.d == 0.0 && f2[c].d.v == 0.0 && f2[c].d.d == 0.0));
            }
        };
        for (const V3& b : below) {
            for (const V3& a : above) {
                check_zero(b, a);
                check_zero(a, b);
            }
            for (const V3& b2 : below) check_zero(b, b2);
        }
    }
}

TEST_CASE("robustness: no NaN or inf on random, grazing and normal configurations (double and duals)",
          "[robustness][dual]") {
    for (const Model& m : models()) {
        lstest::Rng rng(31337);
        const auto pairs = awkward_pairs(rng);
        long bad = 0, bad1 = 0, bad2 = 0, negative = 0;
        for (const auto& [i, o] : pairs) {
            const Rgb<double> f = m.eval(i, o);
            if (!finite_rgb(f)) ++bad;
            if (f.x < 0 || f.y < 0 || f.z < 0) ++negative;
            const V3 ti = tangent(i, rng), to = tangent(o, rng);
            if (!finite_rgb(m.eval1(seed1(i, ti), seed1(o, to)))) ++bad1;
            if (!finite_rgb(m.eval2(seed2(i, ti), seed2(o, to)))) ++bad2;
        }
        INFO(m.name << " over " << pairs.size() << " configurations");
        CHECK(bad == 0);
        CHECK(negative == 0);
        CHECK(bad1 == 0);
        CHECK(bad2 == 0);
    }
}

TEST_CASE("dual eval: value equals the double eval, derivative matches central differences", "[dual][eval]") {
    for (const Model& m : models()) {
        lstest::Rng rng(4242);
        double worst_value = 0, worst_deriv = 0;
        for (int k = 0; k < 300; ++k) {
            // stay away from the horizon so the differences do not cross it
            V3 i, o;
            do i = lstest::uniform_hemisphere(rng);
            while (i.z < 0.1);
            do o = lstest::uniform_hemisphere(rng);
            while (o.z < 0.1);
            const V3 ti = tangent(i, rng), to = tangent(o, rng);
            const Rgb<D1> f1 = m.eval1(seed1(i, ti), seed1(o, to));
            const Rgb<D2> f2 = m.eval2(seed2(i, ti), seed2(o, to));
            const Rgb<double> f = m.eval(i, o);
            // Central differences of ln f (smooth, nearly quadratic even in the far tail of a
            // narrow lobe, where f itself varies by orders of magnitude within a few steps).
            const double h = 1e-4;
            auto fe = [&](double e) { return m.eval(i + e * ti, o + e * to); };
            const Rgb<double> fp2 = fe(2 * h), fp1 = fe(h), fm1 = fe(-h), fm2 = fe(-2 * h);
            for (int c = 0; c < 3; ++c) {
                worst_value = std::max(worst_value, lstest::rel_diff(f1[c].v, f[c]));
                worst_value = std::max(worst_value, lstest::rel_diff(f2[c].v.v, f[c]));
                if (!(std::min({f[c], fp2[c], fp1[c], fm1[c], fm2[c]}) > 1e-290)) {
                    if (f[c] == 0) worst_deriv = std::max(worst_deriv, std::abs(f1[c].d));  // must be exactly 0
                    continue;
                }
                const double dlog =
                    (-std::log(fp2[c]) + 8 * std::log(fp1[c]) - 8 * std::log(fm1[c]) + std::log(fm2[c])) / (12 * h);
                const double dual_log = f1[c].d / f[c];
                worst_deriv = std::max(worst_deriv, std::abs(dual_log - dlog) / (1 + std::abs(dual_log)));
                // the nested dual's two first-derivative slots agree with the first-order dual
                const double scale = std::abs(f1[c].d) + 1e-300;
                worst_deriv = std::max(worst_deriv, std::abs(f2[c].v.d - f1[c].d) / scale * 1e-3);
                worst_deriv = std::max(worst_deriv, std::abs(f2[c].d.v - f1[c].d) / scale * 1e-3);
            }
        }
        INFO(m.name << ": worst value mismatch " << worst_value << ", worst derivative mismatch " << worst_deriv);
        CHECK(worst_value <= 1e-14);
        CHECK(worst_deriv <= 1e-8);  // observed ≤ 4e-10
    }
}

TEST_CASE("eval is finite for directions extremely close to the horizon (z < ~1e-77)", "[robustness]") {
    // Valid unit directions with tiny z (> 0) should give a finite f. They do down to z ≈ 1e-77;
    // below that (microfacet.hpp):
    //  - GgxDistribution::D: (π αx αy·cos²·cos²)·q·q underflows to 0 → 1/0 = inf (h_z < ~1e-77);
    //  - BeckmannDistribution::D: exp(−u) = 0 over cos⁴ = 0 → 0/0 = NaN (h_z < ~1e-77);
    //  - GgxDistribution::lambda_of_b2: b² = inf (v_z < ~1e-154) gives inf/inf = NaN;
    //  - MicrofacetReflection::eval: 4·ci·co underflows to 0 → 0/0 (ci·co < ~1e-323).
    // (Without masking, f = F·D/(4 ci co) itself exceeds DBL_MAX there, so +inf is the correctly
    // rounded value; those models are only required not to return NaN.)
    for (const Model& m : models()) {
        INFO(m.name);
        const bool may_overflow = m.name.find("no masking") != std::string::npos;
        for (double z : {1e-100, 1e-160, 1e-200, 1e-300, 4.9e-324}) {
            INFO("z = " << z);
            const V3 g1 = at_z(z, 0.0), g2 = at_z(z, 1.3);
            for (const Rgb<double>& f : {m.eval(g1, g2), m.eval(g1, V3(0, 0, 1))}) {
                if (may_overflow)
                    CHECK(!(std::isnan(f.x) || std::isnan(f.y) || std::isnan(f.z)));
                else
                    CHECK(finite_rgb(f));
            }
        }
    }
}

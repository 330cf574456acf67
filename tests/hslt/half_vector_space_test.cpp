// HSLT half-vector space: round trips, Jacobians, failures, step sizes.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <localsigma/hslt.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;
using namespace localsigma::hslt;

namespace {

Vec3<double> random_upper(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    const double z = 0.02 + 0.98 * u(rng), phi = 2 * std::numbers::pi * u(rng), r = std::sqrt(1 - z * z);
    return {r * std::cos(phi), r * std::sin(phi), z};
}

Vec2<double> random_slope(std::mt19937_64& rng, double scale) {
    std::normal_distribution<double> n(0, scale);
    return {n(rng), n(rng)};
}

const VertexType kTypes[] = {VertexType::reflect(), VertexType::refract(1.5), VertexType::refract(1.0 / 1.33),
                             VertexType::refract(2.4)};

}  // namespace

TEST_CASE("round trip (i, h) -> o -> h to 1e-12", "[hslt][half_vector]") {
    std::mt19937_64 rng(2024);
    for (VertexType v : kTypes) {
        int ok = 0;
        for (int n = 0; n < 20000; ++n) {
            const Vec3<double> i = random_upper(rng);
            const Vec2<double> h = random_slope(rng, n % 2 ? 0.3 : 1.5);
            const InverseResult r = outgoing_from_slope(i, h, v);
            if (!r.ok()) continue;
            ++ok;
            INFO("eta=" << v.eta << " interaction=" << int(v.interaction));
            REQUIRE(std::abs(dot(r.o, r.o) - 1) < 1e-12);
            const auto back = half_vector_slope(i, r.o, v);
            REQUIRE(back.has_value());
            CHECK(std::abs(back->x - h.x) <= 1e-12 * (1 + std::abs(h.x)));
            CHECK(std::abs(back->y - h.y) <= 1e-12 * (1 + std::abs(h.y)));
            if (v.interaction == Interaction::reflection)
                CHECK(r.o.z > 0);
            else
                CHECK(r.o.z < 0);
        }
        CHECK(ok > 5000);
    }
}

TEST_CASE("round trip (i, o) -> h -> o", "[hslt][half_vector]") {
    std::mt19937_64 rng(99);
    for (VertexType v : kTypes) {
        int ok = 0;
        for (int n = 0; n < 20000; ++n) {
            const Vec3<double> i = random_upper(rng);
            Vec3<double> o = random_upper(rng);
            if (v.interaction == Interaction::refraction) o.z = -o.z;
            const auto h = half_vector_slope(i, o, v);
            if (!h) continue;
            const Vec3<double> m = normal_of_slope(*h);
            // A physical pair has i and o on the same side of the microfacet for reflection and
            // on opposite sides for refraction; the unit o on the other side shares m but is not
            // what the microfacet produces.
            const bool physical =
                v.interaction == Interaction::reflection ? dot(i, m) > 0 && dot(o, m) > 0 : dot(i, m) * dot(o, m) < 0;
            if (!physical) continue;
            const InverseResult r = outgoing_from_slope(i, *h, v);
            INFO("eta=" << v.eta << " failure=" << int(r.failure));
            REQUIRE(r.ok());
            ++ok;
            CHECK(length(r.o - o) <= 1e-11);
        }
        CHECK(ok > 2000);
    }
}

TEST_CASE("Jacobian |do/dh| matches central differences", "[hslt][jacobian]") {
    // Numerical Jacobian: o(h) is a unit vector, so the solid angle per unit area of h is
    // |∂o/∂h_x × ∂o/∂h_y|; central differences with δ = 1e-6 (error O(δ²) ≈ 1e-12 relative plus
    // rounding 1e-16/δ ≈ 1e-10). Tolerance 1e-6 relative.
    std::mt19937_64 rng(5);
    const double d = 1e-6;
    for (VertexType v : kTypes) {
        int checked = 0;
        for (int n = 0; n < 5000; ++n) {
            const Vec3<double> i = random_upper(rng);
            const Vec2<double> h = random_slope(rng, 0.7);
            const InverseResult c = outgoing_from_slope(i, h, v);
            const InverseResult xp = outgoing_from_slope(i, h + Vec2<double>(d, 0), v);
            const InverseResult xm = outgoing_from_slope(i, h - Vec2<double>(d, 0), v);
            const InverseResult yp = outgoing_from_slope(i, h + Vec2<double>(0, d), v);
            const InverseResult ym = outgoing_from_slope(i, h - Vec2<double>(0, d), v);
            if (!(c.ok() && xp.ok() && xm.ok() && yp.ok() && ym.ok())) continue;
            const Vec3<double> dx = (xp.o - xm.o) * (0.5 / d), dy = (yp.o - ym.o) * (0.5 / d);
            const double numeric = length(cross(dx, dy));
            const double analytic = jacobian_solid_angle(i, c.o, v);
            // skip the near-singular configurations (grazing transmission) where δ is too large
            if (numeric > 1e4 || analytic > 1e4) continue;
            INFO("eta=" << v.eta << " numeric=" << numeric << " analytic=" << analytic);
            CHECK(std::abs(analytic / numeric - 1) < 1e-6);
            ++checked;
        }
        CHECK(checked > 1000);
    }
}

TEST_CASE("Jacobian is consistent with the microfacet pdf", "[hslt][jacobian]") {
    // Independent check against the VNDF-sampling pdf: o = reflect(i, m) has pdf_o = D_i(m)/(4|o·m|)
    // and the slope density of m is D_i(m)·cos³θm... so pdf_h = pdf_o·|dω_o/d²h| must equal
    // P22(h)-based density D_i(m)·cos³θm (Heitz & d'Eon 2014 Eq. 17 combined with dω_m = cos³θm d²h).
    const Beckmann<> b(0.3);
    std::mt19937_64 rng(17);
    for (int n = 0; n < 2000; ++n) {
        const Vec3<double> i = random_upper(rng);
        const Vec2<double> h = random_slope(rng, 0.3);
        const InverseResult r = outgoing_from_slope(i, h, VertexType::reflect());
        if (!r.ok()) continue;
        const Vec3<double> m = normal_of_slope(h);
        const double d_i = b.distribution.G1(i) * std::max(0.0, dot(i, m)) * b.distribution.D(m) / i.z;
        const double pdf_h = b.pdf(i, r.o) * jacobian_solid_angle(i, r.o, VertexType::reflect());
        CHECK(std::abs(pdf_h / (d_i * m.z * m.z * m.z) - 1) < 1e-10);
    }
}

TEST_CASE("inverse failures are reported", "[hslt][robustness]") {
    const Vec3<double> i = normalize(Vec3<double>(0.9, 0.0, 0.1));
    // From the dense side at a grazing angle: total internal reflection.
    CHECK(outgoing_from_slope(i, {0.0, 0.0}, VertexType::refract(1.0 / 1.5)).failure ==
          InverseFailure::total_internal_reflection);
    // A steep microfacet sends the reflection below the horizon.
    CHECK(outgoing_from_slope(i, {-3.0, 0.0}, VertexType::reflect()).failure == InverseFailure::wrong_side);
    CHECK(outgoing_from_slope({NAN, 0, 1}, {0, 0}, VertexType::reflect()).failure == InverseFailure::invalid_input);
    CHECK(outgoing_from_slope({0, 0, 2}, {0, 0}, VertexType::reflect()).failure == InverseFailure::invalid_input);
    CHECK(outgoing_from_slope({0, 0, 1}, {INFINITY, 0}, VertexType::reflect()).failure ==
          InverseFailure::invalid_input);
    CHECK_FALSE(half_vector_slope({0, 0, 1}, {0, 0, -1}, VertexType::reflect()).has_value());  // i + o = 0
    CHECK(jacobian_solid_angle({0, 0, 1}, {0, 0, -1}, VertexType::reflect()) == 0.0);
}

TEST_CASE("step sizes: s = sqrt(2/pi) sigma, clamps, vertex classes, budget", "[hslt][step]") {
    StepOptions opt;
    CHECK(std::abs(opt.c - std::sqrt(2 / std::numbers::pi)) < 1e-15);
    for (double sigma : {0.001, 0.01, 0.1, 0.5, 1.0, 2.0}) {
        const VertexStep v = step_from_sigma(sigma, opt);
        CHECK(v.kind == VertexClass::glossy);
        CHECK(v.s == Approx(std::min(std::sqrt(2 / std::numbers::pi) * sigma, 1.7)).epsilon(1e-15));
    }
    CHECK(step_from_sigma(5.0, opt).s == 1.7);  // clamped at s_max
    CHECK(step_from_sigma(0.0, opt).kind == VertexClass::specular);
    CHECK(step_from_sigma(0.0, opt).s == 0.0);
    CHECK(step_from_sigma(100.0, opt).kind == VertexClass::diffuse);
    CHECK(step_from_sigma(NAN, opt).kind == VertexClass::diffuse);
    CHECK(step_from_sigma(-1.0, opt).kind == VertexClass::diffuse);
    opt.s_min = 1e-3;
    CHECK(step_from_sigma(2e-4, opt).s == 1e-3);

    // Budget: shares w_j = σ_j/Σσ, step min(w_j·v_j, s_j); the specular vertex keeps 0.
    const std::vector<VertexStep> steps = {step_from_sigma(0.1), step_from_sigma(0.0), step_from_sigma(0.3)};
    const std::vector<double> footprint = {0.4, 5.0, 0.1};
    std::vector<double> out(3);
    split_budget(steps, footprint, out);
    CHECK(out[0] == Approx(std::min(0.25 * 0.4, steps[0].s)));
    CHECK(out[1] == 0.0);
    CHECK(out[2] == Approx(std::min(0.75 * 0.1, steps[2].s)));

    // Per class: two glossy vertices (σ 0.1, 0.3) share among themselves, the diffuse vertex
    // (σ 1000, the renderers' effective roughness) takes its whole footprint. In the chain split
    // the same glossy vertices get σ_j/1000.4 of theirs.
    std::vector<VertexStep> mixed = {step_from_sigma(0.1), step_from_sigma(1000.0), step_from_sigma(0.3)};
    mixed[1].kind = VertexClass::diffuse;
    const std::vector<double> fp = {0.4, 2.0, 0.1};
    std::vector<double> chain(3), per_class(3);
    split_budget(mixed, fp, chain);
    split_budget(mixed, fp, per_class, BudgetSplit::per_class);
    CHECK(chain[0] == Approx(0.1 / 1000.4 * 0.4));
    CHECK(chain[1] == Approx(std::min(1000 / 1000.4 * 2.0, mixed[1].s)));
    CHECK(chain[2] == Approx(0.3 / 1000.4 * 0.1));
    CHECK(per_class[0] == Approx(std::min(0.25 * 0.4, mixed[0].s)));
    CHECK(per_class[1] == Approx(std::min(2.0, mixed[1].s)));
    CHECK(per_class[2] == Approx(std::min(0.75 * 0.1, mixed[2].s)));
    // budget_steps with isotropic film maps λ·I (footprint/λ per axis) gives the same steps
    const std::vector<Mat2> film = {Mat2(2.5), Mat2(0.5), Mat2(10.0)};
    std::vector<Step2> L(3);
    budget_steps(mixed, film, 1.0, L, BudgetSplit::per_class);
    for (std::size_t j = 0; j < 3; ++j) {
        CHECK(std::abs(L[j].det()) == Approx(per_class[j] * per_class[j]).epsilon(1e-12));
        CHECK(std::abs(L[j].a) + std::abs(L[j].c) == Approx(per_class[j]).epsilon(1e-12));
    }
    // a glossy vertex alone among diffuse ones: the whole footprint, so its cap √(2/π)·σ binds
    const std::vector<VertexStep> alone = {step_from_sigma(0.02), mixed[1]};
    const std::vector<double> wide = {1.0, 1.0};
    std::vector<double> a(2);
    split_budget(alone, wide, a, BudgetSplit::per_class);
    CHECK(a[0] == Approx(std::sqrt(2 / std::numbers::pi) * 0.02).epsilon(1e-15));
    // only diffuse vertices (Σ_glossy σ = 0): each takes its footprint
    const std::vector<VertexStep> diffuse_only = {mixed[1], mixed[1]};
    split_budget(diffuse_only, wide, a, BudgetSplit::per_class);
    CHECK(a[0] == Approx(std::min(1.0, mixed[1].s)));
    CHECK(a[1] == Approx(std::min(1.0, mixed[1].s)));
}

TEST_CASE("local vs global sigma mode: one switch", "[hslt][mode]") {
    const Mixture<> mix({{0.5, Lambert<>(Rgb<double>(0.8))}, {0.5, Beckmann<>(0.05, Fresnel<>::dielectric(1.5))}});
    const double global = global_sigma(mix).sigma;
    const Vec3<double> i = normalize(Vec3<double>(0.3, 0, 1));
    const Vec3<double> o = reflect(i, Vec3<double>(0, 0, 1));
    CHECK(vertex_sigma(SigmaMode::global, mix, i, o, global) == global);
    const double local = vertex_sigma(SigmaMode::local, mix, i, o, global);
    SigmaOptions inc;
    inc.slice = Slice::incident;
    CHECK(local == local_sigma(mix, i, o, inc).sigma);
    CHECK(local < 0.1);  // at the specular peak the glossy lobe sets σ
}

TEST_CASE("a failed local estimate gives the step the global sigma, not sigma_max", "[hslt][mode]") {
    // step_sigma keeps σ where the estimate holds (ok, clamped to σ_min) and takes the
    // material's σ where it does not: a σ_max vertex would trap the chain (docs/hslt.md §3).
    const Lambert<> lambert(Rgb<double>(0.8));
    const Vec3<double> i = normalize(Vec3<double>(0.3, 0, 1)), o = normalize(Vec3<double>(-0.5, 0.1, 1));
    const double global = 0.37;
    // Lambert in the bsdf measure: f does not fall with t (docs/math.md §5.5)
    SigmaOptions bsdf = incident_slice();
    bsdf.measure = Measure::bsdf;
    const LocalSigma flat = local_sigma(lambert, i, o, bsdf);
    REQUIRE(flat.status == Status::not_decreasing);
    REQUIRE(flat.sigma == bsdf.sigma_max);
    CHECK(vertex_sigma(SigmaMode::local, lambert, i, o, global, bsdf) == global);
    CHECK(step_sigma(flat, global) == global);
    // below the horizon, and a NaN direction
    CHECK(vertex_sigma(SigmaMode::local, lambert, i, Vec3<double>(0.3, 0, -1), global) == global);
    CHECK(vertex_sigma(SigmaMode::local, lambert, Vec3<double>(NAN, 0, 1), o, global) == global);
    // where the estimate holds it is kept, also when clamped up to σ_min
    const LocalSigma ok = local_sigma(lambert, i, o, incident_slice());
    REQUIRE(ok.status == Status::ok);
    CHECK(vertex_sigma(SigmaMode::local, lambert, i, o, global) == ok.sigma);
    SigmaOptions floor = incident_slice();
    floor.sigma_min = 5.0;
    const LocalSigma clamped = local_sigma(lambert, i, o, floor);
    REQUIRE(clamped.status == Status::clamped_min);
    CHECK(vertex_sigma(SigmaMode::local, lambert, i, o, global, floor) == 5.0);
    // an estimate past σ_max saw no Gaussian either
    SigmaOptions ceiling = incident_slice();
    ceiling.sigma_max = 0.1;
    REQUIRE(local_sigma(lambert, i, o, ceiling).status == Status::clamped_max);
    CHECK(vertex_sigma(SigmaMode::local, lambert, i, o, global, ceiling) == global);
}

TEST_CASE("proposal density: normalised, and sampling matches its covariance", "[hslt][proposal]") {
    const Step2 L = Step2::anisotropic(0.6, 0.3, 0.05);
    const Vec2<double> h0(0.2, -0.1);
    // ∫ q dh by midpoint quadrature over ±8 standard deviations.
    double sum = 0;
    const int n = 1200;
    const double half = 8 * 0.3, dh = 2 * half / n;
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
            const Vec2<double> h(h0.x - half + (a + 0.5) * dh, h0.y - half + (b + 0.5) * dh);
            sum += std::exp(log_proposal_density(h, h0, L)) * dh * dh;
        }
    CHECK(std::abs(sum - 1) < 1e-6);
    // Sample covariance vs L·Lᵀ: with N = 2e5 the standard error of each entry is ≈ 0.3²·√(2/N)
    // ≈ 3e-4; tolerance 5 standard errors.
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    const int N = 200000;
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (int k = 0; k < N; ++k) {
        const Vec2<double> d = perturb(h0, L, u(rng), u(rng)) - h0;
        sx += d.x;
        sy += d.y;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    const double cxx = L.a * L.a + L.b * L.b, cyy = L.c * L.c + L.d * L.d, cxy = L.a * L.c + L.b * L.d;
    const double se = 0.09 * std::sqrt(2.0 / N);
    CHECK(std::abs(sx / N) < 5 * 0.3 / std::sqrt(N));
    CHECK(std::abs(sy / N) < 5 * 0.3 / std::sqrt(N));
    CHECK(std::abs(sxx / N - cxx) < 5 * se);
    CHECK(std::abs(syy / N - cyy) < 5 * se);
    CHECK(std::abs(sxy / N - cxy) < 5 * se);
    // The isotropic ratio has the closed form (s_x²/s_y²)·exp(−|Δ|²/2·(1/s_y² − 1/s_x²)).
    const Vec2<double> hx(0.1, 0.2), hy(0.15, 0.1);
    const double s1 = 0.05, s2 = 0.2, d2 = 0.05 * 0.05 + 0.1 * 0.1;
    CHECK(std::exp(log_proposal_ratio(hx, hy, s1, s2)) ==
          Approx((s1 * s1) / (s2 * s2) * std::exp(-d2 / 2 * (1 / (s2 * s2) - 1 / (s1 * s1)))).epsilon(1e-12));
}

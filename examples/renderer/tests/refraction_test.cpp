// Refraction in the example renderer (docs/renderer.md §3, §6): paths through a rough dielectric
// (localsigma::RoughDielectric, Walter et al. 2007).
//
// Closed forms (a nearly smooth interface: Beckmann α = 0.01, η = 1.5, seen at normal incidence
// through a 2° field of view; F0 = ((η − 1)/(η + 1))², the Fresnel reflectance at normal
// incidence; the facets' and the pixels' angles (≤ 0.03 rad) change F by < 1e-4 relative):
//  - a glass slab before a uniform emitter Le, two scattering vertices (max_depth 2: the slab's
//    internal reflections need four): the camera sees (1 − F0)²·Le (pt);
//  - a camera at the centre of a glass sphere looking out at the emitter, one vertex: radiance
//    inside a medium of index η is η²·(1 − F0)·Le (L/η² is what an interface transmits
//    unchanged, Veach 1997, §5.2, Eq. 5.14). This is the test of the (η_i/η_o)² factor
//    between f(i → o) and f(o → i): on a path whose camera and light lie in the same medium the
//    factors of its interfaces multiply to 1, so only a path that starts inside a medium sees it
//    (pt through Material::sample, mlt through path_contribution).
// Bad input: a dielectric's η NaN, negative or ≤ 1 is a scene error naming the JSON path.
// Statistical ([statistical]): the glass scene (examples/scenes/glass.json) at 16×16, max_depth 5:
// mlt with the retrace move and with the HSLT move against pt, the protocol of unbiased_test.cpp
// (block means of R = 16 runs, Welch's t per block mapped to χ²₁, Σ ~ χ²_B, pass at p > 1e-3;
// relMSE of the averages ≤ 2 × its noise-only expectation).
#include "integrator.hpp"
#include "scene.hpp"

#include <catch2/catch.hpp>

#include "test_support.hpp"  // tests/support: χ² survival function

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace {

constexpr double kEta = 1.5;
const double kF0 = (kEta - 1) * (kEta - 1) / ((kEta + 1) * (kEta + 1));

lsr::RenderOptions options(lsr::Integrator integ) {
    lsr::RenderOptions o;
    o.integrator = integ;
    o.threads = 2;
    o.progress = false;
    return o;
}

/// Mean luminance of an image and its standard error over the pixels (a uniform scene: the pixels
/// are independent estimates of one value).
void pixel_mean(const lsr::Image& img, double& mean, double& se) {
    double s = 0, s2 = 0;
    const int n = img.width * img.height;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const auto p = img.at(x, y);
            const double l = lsr::luminance({p[0], p[1], p[2]});
            s += l;
            s2 += l * l;
        }
    mean = s / n;
    se = std::sqrt(std::max(0.0, (s2 / n - mean * mean) * n / (n - 1)) / n);
}

// A nearly smooth glass slab y ∈ [0, 0.1] (top normal +y, bottom −y: both point out of the
// glass) over a uniform emitter facing up; the camera looks straight down.
const char* kSlab = R"({
  "camera": {"position": [0, 3, 0], "look_at": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 2, "width": 8, "height": 8},
  "max_depth": 2,
  "materials": {"glass": {"type": "dielectric", "eta": 1.5, "alpha": 0.01}},
  "shapes": [
    {"type": "quad", "origin": [-2, 0.1, 2], "edge_u": [4, 0, 0], "edge_v": [0, 0, -4], "material": "glass"},
    {"type": "quad", "origin": [-2, 0, -2], "edge_u": [4, 0, 0], "edge_v": [0, 0, 4], "material": "glass"},
    {"type": "quad", "origin": [-3, -1, 3], "edge_u": [6, 0, 0], "edge_v": [0, 0, -6], "emission": 1}]})";

// The camera at the centre of a nearly smooth glass sphere, an emitter facing it outside.
const char* kInside = R"({
  "camera": {"position": [0, 0, 0], "look_at": [0, 0, -1], "fov_y_deg": 2, "width": 8, "height": 8},
  "max_depth": 1,
  "materials": {"glass": {"type": "dielectric", "eta": 1.5, "alpha": 0.01}},
  "shapes": [
    {"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "glass"},
    {"type": "quad", "origin": [-3, -3, -3], "edge_u": [6, 0, 0], "edge_v": [0, 6, 0], "emission": 1}]})";

std::string scene_error(const nlohmann::json& j) {
    try {
        (void)lsr::parse_scene(j, ".");
    } catch (const lsr::SceneError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST_CASE("a nearly smooth glass slab at normal incidence transmits (1 - F0)^2", "[renderer][refraction]") {
    const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(kSlab), ".");
    lsr::RenderOptions o = options(lsr::Integrator::pt);
    o.spp = 1024;
    lsr::RenderStats st;
    double mean = 0, se = 0;
    pixel_mean(lsr::render_pt(scene, o, st), mean, se);
    const double expected = (1 - kF0) * (1 - kF0);  // 0.9216
    std::printf("slab, pt: %.5f ± %.5f, closed form %.5f\n", mean, se, expected);
    CHECK(std::abs(mean - expected) < 5 * se + 1e-3 * expected);
    CHECK(se < 2e-3);  // the bound is tight enough to tell (1 − F0)² = 0.9216 from 1 − F0 = 0.96
}

TEST_CASE("a camera inside glass sees eta^2 (1 - F0) Le: the (eta_i/eta_o)^2 factor", "[renderer][refraction]") {
    const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(kInside), ".");
    const double expected = kEta * kEta * (1 - kF0);  // 2.16
    {
        lsr::RenderOptions o = options(lsr::Integrator::pt);
        o.spp = 1024;
        lsr::RenderStats st;
        double mean = 0, se = 0;
        pixel_mean(lsr::render_pt(scene, o, st), mean, se);
        std::printf("inside, pt: %.7f ± %.7f, closed form %.7f\n", mean, se, expected);
        CHECK(std::abs(mean - expected) < 5 * se + 1e-3 * expected);
    }
    {
        // mlt: the image's sum is the bootstrap's normalisation (docs/renderer.md §5.1), i.e. the
        // path contribution over the independent sampler's density; 8 runs give its spread
        lsr::RenderOptions o = options(lsr::Integrator::mlt);
        o.mutations_per_pixel = 16;
        o.bootstrap = 40000;
        o.small_step = lsr::SmallStep::retrace;
        constexpr int runs = 8;
        double s = 0, s2 = 0;
        for (int r = 0; r < runs; ++r) {
            o.seed = 100 + std::uint64_t(r);
            lsr::RenderStats st;
            double mean = 0, se = 0;
            pixel_mean(lsr::render_mlt(scene, o, st), mean, se);
            s += mean;
            s2 += mean * mean;
        }
        const double mean = s / runs, se = std::sqrt(std::max(0.0, (s2 / runs - mean * mean) / (runs - 1)));
        std::printf("inside, mlt: %.5f ± %.5f, closed form %.5f\n", mean, se, expected);
        CHECK(std::abs(mean - expected) < 5 * se + 1e-3 * expected);
        CHECK(se < 0.02 * expected);
    }
}

TEST_CASE("a dielectric with a NaN, negative or too small eta is refused at scene load", "[renderer][refraction]") {
    nlohmann::json j = nlohmann::json::parse(kSlab);
    CHECK(scene_error(j).empty());
    const auto with_eta = [&](const nlohmann::json& eta) {
        nlohmann::json k = j;
        k["materials"]["glass"]["eta"] = eta;
        return scene_error(k);
    };
    for (const double bad :
         {std::numeric_limits<double>::quiet_NaN(), -1.5, 0.0, 1.0, 0.7, 5.0, std::numeric_limits<double>::infinity()})
        CHECK_THAT(with_eta(bad), Catch::StartsWith("scene.materials.glass.eta: expected a number in (1, 4]"));
    CHECK_THAT(with_eta("1.5"), Catch::StartsWith("scene.materials.glass.eta:"));
    // the glass scene of the repository loads as a transmitting material
    const lsr::Scene g = lsr::load_scene(std::string(LOCALSIGMA_PROJECT_SOURCE_DIR) + "/examples/scenes/glass.json");
    bool found = false;
    for (const auto& m : g.materials)
        if (m.name == "glass") found = m.transmissive() && m.eta == kEta;
    CHECK(found);
}

// ---- statistical: mlt against pt on the glass scene (the protocol of unbiased_test.cpp) ----
namespace {

// Regularised incomplete beta I_x(a, b) by Lentz's continued fraction (Numerical Recipes §6.4).
double beta_cf(double a, double b, double x) {
    const double tiny = 1e-300;
    double c = 1, d = 1 - (a + b) * x / (a + 1);
    if (std::abs(d) < tiny) d = tiny;
    d = 1 / d;
    double h = d;
    for (int m = 1; m < 1000; ++m) {
        const double m2 = 2.0 * m;
        double aa = m * (b - m) * x / ((a - 1 + m2) * (a + m2));
        d = 1 + aa * d;
        if (std::abs(d) < tiny) d = tiny;
        c = 1 + aa / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1 / d;
        h *= d * c;
        aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1 + m2));
        d = 1 + aa * d;
        if (std::abs(d) < tiny) d = tiny;
        c = 1 + aa / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (std::abs(del - 1) < 1e-15) break;
    }
    return h;
}
double incomplete_beta(double a, double b, double x) {
    if (x <= 0) return 0;
    if (x >= 1) return 1;
    const double lbt = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
    if (x < (a + 1) / (a + b + 2)) return std::exp(lbt) * beta_cf(a, b, x) / a;
    return 1 - std::exp(lbt) * beta_cf(b, a, 1 - x) / b;
}
/// Two-sided p-value of Student's t with ν degrees of freedom: I_{ν/(ν+t²)}(ν/2, 1/2).
double student_two_sided(double t, double nu) { return incomplete_beta(0.5 * nu, 0.5, nu / (nu + t * t)); }
/// The χ²₁ value with the same upper tail as a two-sided p: (Φ⁻¹(1 − p/2))², by bisection on erfc.
double chi2_1_of_p(double p) {
    if (!(p > 0)) return 1e6;
    double lo = 0, hi = 40;
    for (int k = 0; k < 200; ++k) {
        const double mid = 0.5 * (lo + hi);
        (std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
    }
    const double z = 0.5 * (lo + hi);
    return z * z;
}

constexpr int kRuns = 16;
constexpr int kSize = 16;  // image side
constexpr int kBlock = 4;  // block side → 16 blocks

struct Runs {
    std::vector<double> mean, se;           ///< per block: mean over the runs, its standard error
    lsr::Image average;                     ///< the runs' average image
    std::vector<double> pixel_var_of_mean;  ///< per pixel and channel: run variance / R
    lsr::RenderStats first;                 ///< statistics of the first run
};

Runs run(const lsr::Scene& scene, lsr::RenderOptions opt, std::uint64_t seed0) {
    const int nb = (kSize / kBlock) * (kSize / kBlock);
    std::vector<double> sum(std::size_t(nb), 0.0), sum2(std::size_t(nb), 0.0);
    std::vector<double> ps(3 * kSize * kSize, 0.0), ps2(3 * kSize * kSize, 0.0);
    Runs r;
    r.average = lsr::Image(kSize, kSize);
    for (int k = 0; k < kRuns; ++k) {
        opt.seed = seed0 + std::uint64_t(k);
        lsr::RenderStats st;
        const lsr::Image img =
            opt.integrator == lsr::Integrator::pt ? lsr::render_pt(scene, opt, st) : lsr::render_mlt(scene, opt, st);
        if (k == 0) r.first = st;
        std::vector<double> blk(std::size_t(nb), 0.0);
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                const auto p = img.at(x, y);
                blk[std::size_t((y / kBlock) * (kSize / kBlock) + x / kBlock)] += lsr::luminance({p[0], p[1], p[2]});
                for (int c = 0; c < 3; ++c) {
                    r.average.at(x, y, c) += p[std::size_t(c)] / float(kRuns);
                    const std::size_t q = std::size_t(3 * (y * kSize + x) + c);
                    ps[q] += p[std::size_t(c)];
                    ps2[q] += double(p[std::size_t(c)]) * p[std::size_t(c)];
                }
            }
        for (int b = 0; b < nb; ++b) {
            sum[std::size_t(b)] += blk[std::size_t(b)];
            sum2[std::size_t(b)] += blk[std::size_t(b)] * blk[std::size_t(b)];
        }
    }
    for (std::size_t q = 0; q < ps.size(); ++q) {
        const double m = ps[q] / kRuns;
        r.pixel_var_of_mean.push_back(std::max(0.0, (ps2[q] / kRuns - m * m) * kRuns / (kRuns - 1)) / kRuns);
    }
    for (int b = 0; b < nb; ++b) {
        const double m = sum[std::size_t(b)] / kRuns;
        r.mean.push_back(m);
        r.se.push_back(std::sqrt(std::max(0.0, (sum2[std::size_t(b)] / kRuns - m * m) / (kRuns - 1))));
    }
    return r;
}

struct Verdict {
    double chi2 = 0, p = 1, relmse = 0, relmse_noise = 0;
    int dof = 0;
};

/// χ² over the blocks (blocks under 0.1 % of the mean block luminance in both are left out, as
/// in unbiased_test.cpp) and the relMSE of the averages against its noise-only expectation.
Verdict compare(const Runs& a, const Runs& ref) {
    Verdict v;
    double mean_block = 0;
    for (double m : ref.mean) mean_block += m / double(ref.mean.size());
    for (std::size_t b = 0; b < a.mean.size(); ++b) {
        if (ref.mean[b] < 1e-3 * mean_block && a.mean[b] < 1e-3 * mean_block) continue;
        const double va = a.se[b] * a.se[b], vr = ref.se[b] * ref.se[b];
        if (!(va + vr > 0)) {
            if (std::abs(a.mean[b] - ref.mean[b]) > 1e-12 * std::max(1.0, std::abs(ref.mean[b]))) v.chi2 += 1e6;
            continue;
        }
        const double t = (a.mean[b] - ref.mean[b]) / std::sqrt(va + vr);
        const double nu = (va + vr) * (va + vr) / (va * va / (kRuns - 1) + vr * vr / (kRuns - 1));
        v.chi2 += chi2_1_of_p(student_two_sided(t, nu));
        ++v.dof;
    }
    v.p = v.dof > 0 ? lstest::chi2_sf(v.chi2, v.dof) : (v.chi2 > 0 ? 0.0 : 1.0);
    const lsr::CompareOptions co{};
    v.relmse = lsr::compare(a.average, ref.average, co).relmse;
    for (std::size_t q = 0; q < a.pixel_var_of_mean.size(); ++q) {
        const double r = ref.average.rgb[q];
        v.relmse_noise += (a.pixel_var_of_mean[q] + ref.pixel_var_of_mean[q]) / (r * r + co.relmse_epsilon);
    }
    v.relmse_noise /= double(a.pixel_var_of_mean.size());
    return v;
}

void report(const char* what, const Verdict& v) {
    std::printf("%-28s chi2 %7.2f dof %2d  p %-9.3g relMSE %.3g = %.2f x noise-only %.3g\n", what, v.chi2, v.dof, v.p,
                v.relmse, v.relmse / v.relmse_noise, v.relmse_noise);
}

}  // namespace

TEST_CASE("mlt through rough glass converges to the pt reference (retrace and HSLT moves)",
          "[renderer][statistical][refraction]") {
    lsr::Scene scene = lsr::load_scene(std::string(LOCALSIGMA_PROJECT_SOURCE_DIR) + "/examples/scenes/glass.json");
    scene.camera.width = scene.camera.height = kSize;
    scene.camera.finalize();
    scene.max_depth = 5;
    lsr::RenderOptions o = options(lsr::Integrator::pt);
    o.spp = 512;
    o.mutations_per_pixel = 512;
    o.bootstrap = 20000;
    o.sigma = lsr::SigmaSource::local;
    const Runs ref = run(scene, o, 1000);
    o.integrator = lsr::Integrator::mlt;
    for (const auto move : {lsr::SmallStep::retrace, lsr::SmallStep::hslt}) {
        o.small_step = move;
        const Runs m = run(scene, o, 2000);
        const Verdict v = compare(m, ref);
        report(move == lsr::SmallStep::retrace ? "glass, mlt retrace" : "glass, mlt hslt", v);
        CHECK(v.p > 1e-3);
        CHECK(v.relmse <= 2 * v.relmse_noise);
        if (move == lsr::SmallStep::hslt) {
            const lsr::HsltStats& hs = m.first.hslt;
            CHECK(hs.steps + hs.film_only == m.first.small_steps);
            CHECK(hs.accepted > hs.steps / 10);             // the move does move
            CHECK(hs.refraction_vertices > hs.steps / 10);  // and walks through the glass
        } else {
            CHECK(m.first.small_accepted > m.first.small_steps / 10);
        }
    }
}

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

#include "test_support.hpp"          // tests/support
#include "tests/block_protocol.hpp"  // the statistical protocol of unbiased_test.cpp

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

// ---- statistical: mlt against pt on the glass scene (the protocol of tests/block_protocol.hpp) ----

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
    const BlockMeans ref = run(scene, o, 1000);
    o.integrator = lsr::Integrator::mlt;
    o.hslt.chain = lsr::HsltChain::whole;  // every inner vertex walked: through the glass on every step
    for (const auto move : {lsr::SmallStep::retrace, lsr::SmallStep::hslt}) {
        o.small_step = move;
        const BlockMeans m = run(scene, o, 2000);
        const Verdict v = compare(m, ref);
        report(move == lsr::SmallStep::retrace ? "glass, mlt retrace" : "glass, mlt hslt", v);
        CHECK(v.p > 1e-3);
        CHECK(v.relmse <= 2 * v.relmse_noise);
        if (move == lsr::SmallStep::hslt) {
            const lsr::HsltStats& hs = m.first_stats.hslt;
            CHECK(hs.steps + hs.film_only == m.first_stats.small_steps);
            CHECK(hs.accepted > hs.steps / 10);             // the move does move
            CHECK(hs.refraction_vertices > hs.steps / 10);  // and walks through the glass
        } else {
            CHECK(m.first_stats.small_accepted > m.first_stats.small_steps / 10);
        }
    }
}

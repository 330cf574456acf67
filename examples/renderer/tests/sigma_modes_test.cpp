// The σ modes of the MLT step (sigma_modes.hpp, docs/renderer.md §5.9): on a single Beckmann
// lobe all four give σ = α at every vertex the small steps perturb; the median probe is
// deterministic; the lobe mode follows the library's lobe_roughness.
#include "sigma_modes.hpp"
#include "integrator.hpp"
#include "scene.hpp"

#include <catch2/catch.hpp>

#include <localsigma/sigma/lobe.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <random>
#include <string>

namespace {

/// The null scene's geometry at 24², with the ring's BSDF replaced.
lsr::Scene ring_scene(const std::string& ring_bsdf) {
    const std::string text = R"({
  "name": "modes",
  "camera": {"position": [0, 2.3, 2.4], "look_at": [0, 0.05, 0.1], "up": [0, 1, 0], "fov_y_deg": 34,
             "width": 24, "height": 24},
  "max_depth": 4,
  "materials": {"floor": {"type": "lambert", "reflectance": 0.6},
                "ring": {"bsdf": )" +
                             ring_bsdf + R"(, "vertex": "glossy"}},
  "shapes": [
    {"name": "floor", "type": "quad", "origin": [-2.5, 0, 2.5], "edge_u": [5, 0, 0], "edge_v": [0, 0, -5], "material": "floor"},
    {"name": "ring", "type": "cylinder", "base": [0, 0, 0], "axis": [0, 1, 0], "radius": 0.6, "height": 0.35, "material": "ring"},
    {"name": "light", "type": "disk", "center": [-2.0, 0.9, -1.0], "normal": [2.0, -0.9, 1.0], "radius": 0.2, "emission": 40}
  ]})";
    return lsr::parse_scene(nlohmann::json::parse(text), ".");
}

int material_index(const lsr::Scene& s, const std::string& name) {
    for (std::size_t m = 0; m < s.materials.size(); ++m)
        if (s.materials[m].name == name) return int(m);
    return -1;
}

lsr::RenderStats render(const lsr::Scene& s, lsr::SigmaSource mode, localsigma::GlobalFit fit, int threads) {
    lsr::RenderOptions opt;
    opt.integrator = lsr::Integrator::mlt;
    opt.sigma = mode;
    opt.global_fit = fit;
    opt.mutations_per_pixel = 40;
    opt.bootstrap = 20000;
    opt.threads = threads;
    opt.progress = false;
    lsr::RenderStats st;
    (void)lsr::render_mlt(s, opt, st);
    return st;
}

}  // namespace

TEST_CASE("sigma modes: a single Beckmann NDF lobe gives sigma = alpha at every vertex in every mode",
          "[renderer][sigma]") {
    // f = D: local σ = α on either slice (docs/math.md §5.1), the least-squares fit = α
    // (docs/math.md §6), lobe_roughness = α, and the median of local σ = α.
    const double alpha = 0.05;
    const lsr::Scene s = ring_scene(R"({"type": "beckmann_ndf", "alpha": 0.05})");
    const int ring = material_index(s, "ring");
    REQUIRE(ring >= 0);
    for (auto mode :
         {lsr::SigmaSource::global, lsr::SigmaSource::lobe, lsr::SigmaSource::median, lsr::SigmaSource::local}) {
        const lsr::RenderStats st = render(s, mode, localsigma::GlobalFit::least_squares, 2);
        const lsr::SigmaStats& ss = st.sigma[std::size_t(ring)];
        INFO("mode " << int(mode) << ": " << ss.count << " vertices, sigma in [" << ss.min << ", " << ss.max << "]");
        REQUIRE(ss.count > 100);  // the small steps did perturb ring vertices
        CHECK(std::abs(ss.min / alpha - 1) < 1e-6);
        CHECK(std::abs(ss.max / alpha - 1) < 1e-6);
        CHECK(std::abs(ss.global_sigma / alpha - 1) < 1e-6);
        if (mode == lsr::SigmaSource::median) {
            CHECK(ss.median_samples > 100);
            CHECK(std::abs(ss.median_sigma / alpha - 1) < 1e-6);
        }
    }
}

TEST_CASE("sigma modes: the default global fit and the lobe roughness of a Beckmann BRDF are alpha",
          "[renderer][sigma]") {
    // ndf_moment on f·cos⁶θh = P22/4 (no masking, no Fresnel): α to 1e-6 (docs/math.md §6.1)
    const lsr::Scene s = ring_scene(R"({"type": "beckmann", "alpha": 0.08, "masking": "none"})");
    const int ring = material_index(s, "ring");
    const lsr::SigmaModeTable t = lsr::resolve_sigma_modes(s, localsigma::GlobalFit::ndf_moment);
    CHECK(std::abs(t.global[std::size_t(ring)] / 0.08 - 1) < 1e-6);
    CHECK(std::isnan(t.table[std::size_t(ring)]));
    lsr::RenderOptions opt;
    std::mt19937_64 g(3);
    std::uniform_real_distribution<double> u(-0.7, 0.7);
    for (int n = 0; n < 200; ++n) {
        const lsr::V3 i = glm::normalize(lsr::V3(u(g), u(g), 1)), o = glm::normalize(lsr::V3(u(g), u(g), 1));
        opt.sigma = lsr::SigmaSource::lobe;
        CHECK(lsr::mode_sigma(t, opt, s, ring, i, o) == 0.08);
        opt.sigma = lsr::SigmaSource::global;
        CHECK(lsr::mode_sigma(t, opt, s, ring, i, o) == t.global[std::size_t(ring)]);
        opt.sigma = lsr::SigmaSource::local;
        // the renderer takes σ alone (local_sigma_only: Beckmann's first-order closed form), equal
        // to the jets' σ to rounding
        const double full =
            localsigma::local_sigma(s.materials[std::size_t(ring)].bsdf, i, o, opt.sigma_method, opt.sigma_options)
                .sigma;
        CHECK(std::abs(lsr::mode_sigma(t, opt, s, ring, i, o) / full - 1) <= 1e-12);
    }
}

TEST_CASE("sigma modes: lobe follows the component, median is deterministic across thread counts",
          "[renderer][sigma]") {
    const lsr::Scene s = ring_scene(
        R"({"type": "mix", "lobes": [{"weight": 0.6, "bsdf": {"type": "beckmann", "alpha": 0.02}},
                                     {"weight": 0.4, "bsdf": {"type": "beckmann", "alpha": 0.3}}]})");
    const int ring = material_index(s, "ring");
    const lsr::SigmaModeTable t = lsr::resolve_sigma_modes(s, localsigma::GlobalFit::ndf_moment);
    lsr::RenderOptions opt;
    opt.sigma = lsr::SigmaSource::lobe;
    std::mt19937_64 g(4);
    std::uniform_real_distribution<double> u(-0.7, 0.7);
    int sharp = 0, hazy = 0;
    for (int n = 0; n < 400; ++n) {
        const lsr::V3 i = glm::normalize(lsr::V3(u(g), u(g), 1)), o = glm::normalize(lsr::V3(u(g), u(g), 1));
        const double v = lsr::mode_sigma(t, opt, s, ring, i, o);
        CHECK(v == localsigma::lobe_roughness(s.materials[std::size_t(ring)].bsdf, i, o));
        sharp += v == 0.02;
        hazy += v == 0.3;
    }
    CHECK(sharp + hazy == 400);
    CHECK(hazy > 0);  // random pairs are mostly off the sharp lobe's peak
    const lsr::RenderStats a = render(s, lsr::SigmaSource::median, localsigma::GlobalFit::ndf_moment, 1);
    const lsr::RenderStats b = render(s, lsr::SigmaSource::median, localsigma::GlobalFit::ndf_moment, 2);
    const auto& ma = a.sigma[std::size_t(ring)];
    const auto& mb = b.sigma[std::size_t(ring)];
    CHECK(ma.median_samples > 100);
    CHECK(ma.median_sigma == mb.median_sigma);
    CHECK(ma.median_samples == mb.median_samples);
    // the steps used exactly the median constant
    CHECK(mb.min == mb.median_sigma);
    CHECK(mb.max == mb.median_sigma);
}

TEST_CASE("sigma modes: the sigma shadow leaves the chain unchanged", "[renderer][sigma]") {
    // --sigma-shadow computes the local σ and discards it: the global chain must visit the same
    // states (what makes its time the cost of σ)
    const lsr::Scene s = ring_scene(R"({"type": "ctd", "preset": "satin_gold"})");
    lsr::RenderOptions opt;
    opt.integrator = lsr::Integrator::mlt;
    opt.small_step = lsr::SmallStep::hslt;
    opt.sigma = lsr::SigmaSource::global;
    opt.mutations_per_pixel = 20;
    opt.bootstrap = 5000;
    opt.threads = 1;
    opt.progress = false;
    lsr::RenderStats a, b;
    const lsr::Image plain = lsr::render_mlt(s, opt, a);
    opt.sigma_shadow = true;
    const lsr::Image shadow = lsr::render_mlt(s, opt, b);
    REQUIRE(a.hslt.steps > 1000);  // the HSLT move ran
    CHECK(a.hslt.steps == b.hslt.steps);
    // the same chain: the same acceptances; f at the glossy vertices comes from the fused local
    // call (as a local run takes it), equal to eval to rounding, so the images agree to rounding
    CHECK(a.small_accepted == b.small_accepted);
    CHECK(a.large_accepted == b.large_accepted);
    REQUIRE(plain.rgb.size() == shadow.rgb.size());
    double worst = 0;
    for (std::size_t k = 0; k < plain.rgb.size(); ++k)
        worst = std::max(
            worst, double(std::abs(plain.rgb[k] - shadow.rgb[k])) / std::max(1e-30, double(std::abs(plain.rgb[k]))));
    CHECK(worst <= 1e-6);
    // and the local σ does change the chain (the comparison can fail)
    opt.sigma_shadow = false;
    opt.sigma = lsr::SigmaSource::local;
    lsr::RenderStats c;
    CHECK(lsr::render_mlt(s, opt, c).rgb != plain.rgb);
}

// The MLT integrator converges to the path-traced reference, with local and with global σ, on a
// small version of ring, coated and ctd (null and the mesh scenes: break-up chains, below), with
// the retrace small step and with the HSLT move; and
// the test detects a wrong proposal ratio, and an HSLT move without its determinant ratio and
// reverse walk. pt and mlt against the closed-form irradiance under a disk light. On triangle
// meshes: pt on a finely tessellated sphere against the analytic sphere, and the HSLT move on a
// mesh scene against pt.
//
// Statistic: the image is cut into B blocks; for each block the mean luminance over R runs with
// fixed, distinct seeds gives a mean and a standard error per integrator. With
// Welch's t_b = (m_mlt − m_pt)/√(se_mlt² + se_pt²) mapped to the χ²₁ value of the same tail
// probability, Σ_b is χ²_B under "same expectation" (normal approximation of the run means,
// estimated variances accounted for; R = 16 runs per integrator). A scene passes when the χ² p-value
// is above 1e-3 (the stated significance). MLT's image sum equals the bootstrap normalisation
// b by construction, so it is the *distribution over blocks* that tests the chain. The seeds are
// fixed, so the outcome is deterministic.
#include "integrator.hpp"
#include "scene.hpp"
#include "tests/mesh_support.hpp"  // OBJ text of a tessellated sphere

#include <catch2/catch.hpp>

#include "tests/block_protocol.hpp"  // R runs → block means; Welch t → χ² over the blocks

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

lsr::Scene small_scene(const std::string& name) {
    lsr::Scene s = lsr::load_scene(name);
    s.camera.width = s.camera.height = kSize;
    s.camera.finalize();
    s.max_depth = 4;
    return s;
}

lsr::RenderOptions base_options() {
    // the retrace small step: the runs that test the HSLT move set it
    lsr::RenderOptions o{.threads = 2,
                         .spp = 512,
                         .mutations_per_pixel = 512,
                         .small_step = lsr::SmallStep::retrace,
                         .bootstrap = 20000,
                         .progress = false};
    if (const char* cp = std::getenv("LSR_TEST_CAUSTIC_PROB")) o.caustic_prob = std::stod(cp);
    if (const char* m = std::getenv("LSR_TEST_MPP")) o.mutations_per_pixel = std::stod(m);
    return o;
}

// MLT against pt on one built-in scene with full light, and on ring also with indirect-only light
// (the break-up tests below run indirect light on every scene): the retrace move with local and
// global σ on every configuration; the HSLT move as described below. One test case per scene
// (below), so that CTest runs them in parallel.
void check_mlt_against_pt(const std::string& name) {
    for (const bool indirect : {false, true}) {
        if (indirect && name != "ring" && !std::getenv("LSR_TEST_HSLT_ALL")) continue;
        DYNAMIC_SECTION(name << (indirect ? " indirect-only" : " full")) {
            const lsr::Scene scene = small_scene(name);
            lsr::RenderOptions o = base_options();
            o.indirect_only = indirect;
            o.integrator = lsr::Integrator::pt;
            const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
            o.integrator = lsr::Integrator::mlt;
            for (const auto mode : {lsr::SigmaSource::local, lsr::SigmaSource::global}) {
                o.sigma = mode;
                const Verdict v = compare(run(scene, o, 2000 + kSeedShift), ref);
                report((name + (indirect ? " indirect" : " full") +
                        (mode == lsr::SigmaSource::local ? " local" : " global"))
                           .c_str(),
                       v);
                CHECK(v.p > 1e-3);
                // The averages' relMSE must be explained by their noise: ≤ 2 × the noise-only
                // expectation. Measured when written: 0.84–1.51 over these 16 configurations
                // (caustic pixels make both the relMSE and its variance estimate heavy-tailed);
                // the chain without the proposal ratio gives 3.4 (next test case).
                CHECK(v.relmse <= 2 * v.relmse_noise);
            }
            // The HSLT move (docs/renderer.md §5.8), local σ, on every configuration above, against
            // the same reference. On coated (full light) the chain without the determinant ratio
            // and without the reverse walk must fail the same test.
            o.small_step = lsr::SmallStep::hslt;
            o.hslt.chain = lsr::HsltChain::whole;  // the break-up chains: the test cases below
            o.sigma = lsr::SigmaSource::local;
            const BlockMeans m = run(scene, o, 3000 + kSeedShift);
            const lsr::HsltStats& hs = m.first_stats.hslt;
            CHECK(hs.steps + hs.film_only == m.first_stats.small_steps);
            CHECK(hs.accepted > hs.steps / 10);  // the move does move
            const Verdict v = compare(m, ref);
            report((name + (indirect ? " indirect" : " full") + " hslt local").c_str(), v);
            CHECK(v.p > 1e-3);
            CHECK(v.relmse <= 2 * v.relmse_noise);
            if ((name == "coated" && !indirect) || std::getenv("LSR_TEST_HSLT_ALL")) {
                o.hslt.drop_determinant = true;
                o.hslt.skip_reverse_walk = true;
                const Verdict broken = compare(run(scene, o, 3000 + kSeedShift), ref);
                report((name + (indirect ? " indirect" : " full") + " hslt, no det., no reverse").c_str(), broken);
                CHECK(broken.p < 1e-3);
                CHECK(broken.relmse > 2 * broken.relmse_noise);
            }
        }
    }
}

}  // namespace

TEST_CASE("mlt converges to the pt reference on ring", "[renderer][statistical]") { check_mlt_against_pt("ring"); }
TEST_CASE("mlt converges to the pt reference on coated", "[renderer][statistical]") { check_mlt_against_pt("coated"); }
TEST_CASE("mlt converges to the pt reference on ctd", "[renderer][statistical]") { check_mlt_against_pt("ctd"); }
// The null scene (the experiment's control: every σ mode gives its chrome σ 0.03) runs with the
// break-up chains only (below): its chrome caustic, lit through a 0.2-radius light, needs chains
// four times as long as the other scenes for the block means' normal approximation (2048
// mutations per pixel), and the whole-path chain's parts are those of ring, coated and ctd.

namespace {

/// A scene where local σ varies strongly within one path class: camera → glossy two-lobe floor
/// (σ from 0.05 to 0.4) → disk light (max_depth 1).
const char* kTwoLobeFloor =
    R"({"camera": {"position": [0, 1.2, 2.5], "look_at": [0, 0, 0], "fov_y_deg": 50, "width": 16, "height": 16},
      "max_depth": 1,
      "materials": {"floor": {"bsdf": {"type": "mix", "lobes": [
          {"weight": 0.6, "bsdf": {"type": "beckmann", "alpha": 0.05}},
          {"weight": 0.4, "bsdf": {"type": "beckmann", "alpha": 0.4}}]}, "vertex": "glossy"}},
      "shapes": [{"type": "quad", "origin": [-3, 0, 3], "edge_u": [6, 0, 0], "edge_v": [0, 0, -6], "material": "floor"},
                 {"type": "disk", "center": [0, 2.2, -2.6], "normal": [0, -0.5, 1], "radius": 0.5, "emission": 5}]})";

/// Camera → diffuse floor → a glossy reflector (weight w of a Beckmann α₁ lobe, 1 − w of α₂) →
/// disk light, max_depth 2: the camera does not see the reflector, so every indirect path is
/// floor then reflector.
std::string two_lobe_reflector(double w, double a1, double a2) {
    const auto num = [](double v) { return std::to_string(v); };
    return R"({"camera": {"position": [0, 3.0, 0.8], "look_at": [0, 0, -0.3], "fov_y_deg": 24, "width": 16, "height": 16},
      "max_depth": 2,
      "materials": {"floor": {"type": "lambert", "reflectance": 0.7},
                    "reflector": {"bsdf": {"type": "mix", "lobes": [
                        {"weight": )" +
           num(w) + R"(, "bsdf": {"type": "beckmann", "alpha": )" + num(a1) + R"(}},
                        {"weight": )" +
           num(1 - w) + R"(, "bsdf": {"type": "beckmann", "alpha": )" + num(a2) + R"(}}]}, "vertex": "glossy"}},
      "shapes": [{"type": "quad", "origin": [-2, 0, 2], "edge_u": [4, 0, 0], "edge_v": [0, 0, -4], "material": "floor"},
                 {"type": "quad", "origin": [-1.5, 0, -1.2], "edge_u": [3, 0, 0], "edge_v": [0, 1.2, 0], "material": "reflector"},
                 {"type": "disk", "center": [0, 2.6, 2.4], "normal": [0, -0.6, -1], "radius": 0.4, "emission": 8}]})";
}

}  // namespace

TEST_CASE("dropping the proposal ratio is detected as bias", "[renderer][statistical]") {
    // With a state-dependent step the ratio T(y→x)/T(x→y) ≠ 1; leaving it out changes the
    // stationary distribution. The two-lobe floor above; same protocol, default settings: the
    // chain with the ratio passes, the chain without it fails.
    // (Measured when written: p = 0.59 with the ratio, p = 2e-34 without.)
    const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(kTwoLobeFloor), ".");
    lsr::RenderOptions o = base_options();
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(scene, o, 1000);
    o.integrator = lsr::Integrator::mlt;
    o.sigma = lsr::SigmaSource::local;
    const Verdict with_ratio = compare(run(scene, o, 2000), ref);
    report("glossy floor, local, with the ratio", with_ratio);
    CHECK(with_ratio.p > 1e-3);
    CHECK(with_ratio.relmse <= 2 * with_ratio.relmse_noise);
    o.drop_proposal_ratio = true;
    const Verdict without = compare(run(scene, o, 2000), ref);
    report("glossy floor, local, ratio dropped", without);
    CHECK(without.p < 1e-3);
    CHECK(without.relmse > 2 * without.relmse_noise);
}

TEST_CASE("the HSLT move's defensive mixture and tempered sigma keep the pt reference", "[renderer][statistical]") {
    // The two-lobe floor with the HSLT move and local σ, the image budget wide enough (footprint
    // 1 = 16 pixels) that the cap √(2/π)·σ sets the step: the defensive mixture (ε = 0.5, the
    // floor's global σ as the broad component) and the tempered σ (β = 0.5) must pass the same
    // test; the mixture whose ratio carries only the local component's density must fail it.
    // (Measured when written: p = 0.25 with the mixture density, 6e-206 without; tempered 0.19.)
    const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(kTwoLobeFloor), ".");
    lsr::RenderOptions o = base_options();
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
    o.integrator = lsr::Integrator::mlt;
    o.small_step = lsr::SmallStep::hslt;
    o.hslt.chain = lsr::HsltChain::whole;
    o.sigma = lsr::SigmaSource::local;
    o.hslt.footprint = 1.0;
    o.hslt.defensive = 0.5;
    const Verdict mixture = compare(run(scene, o, 2000 + kSeedShift), ref);
    report("two-lobe floor, hslt, defensive mixture", mixture);
    CHECK(mixture.p > 1e-3);
    CHECK(mixture.relmse <= 2 * mixture.relmse_noise);
    o.hslt.drop_mixture_density = true;
    const Verdict without = compare(run(scene, o, 2000 + kSeedShift), ref);
    report("two-lobe floor, hslt, mixture density dropped", without);
    CHECK(without.p < 1e-3);
    o.hslt.drop_mixture_density = false;
    o.hslt.defensive = 0;
    o.hslt.temper = 0.5;
    const Verdict tempered = compare(run(scene, o, 2000 + kSeedShift), ref);
    report("two-lobe floor, hslt, tempered sigma", tempered);
    CHECK(tempered.p > 1e-3);
    CHECK(tempered.relmse <= 2 * tempered.relmse_noise);
}

TEST_CASE("the caustic move converges to the pt reference and its ratio is tested", "[renderer][statistical]") {
    // Camera → diffuse floor → glossy two-lobe reflector → disk light, indirect light only with
    // max_depth 2: the camera does not see the reflector, so every path is a caustic path
    // (diffuse x1, glossy x2) and with caustic_prob = 1 every small step is the light-side move of
    // docs/renderer.md §5.7 (film point moved through the camera connection). Same protocol and
    // significance as above. Local σ at the reflector ranges over the two lobes, so the chain
    // without T(y→x)/T(x→y) must fail.
    const std::string text = two_lobe_reflector(0.6, 0.06, 0.3);
    const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(text), ".");
    lsr::RenderOptions o = base_options();
    o.indirect_only = true;
    o.caustic_prob = 1;
    o.mutations_per_pixel = 2048;
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
    o.integrator = lsr::Integrator::mlt;
    for (const auto mode : {lsr::SigmaSource::local, lsr::SigmaSource::global}) {
        o.sigma = mode;
        const BlockMeans m = run(scene, o, 2000 + kSeedShift);
        // every small step is a caustic move
        const lsr::RenderStats& st = m.first_stats;
        CHECK(st.caustic_steps == st.small_steps);
        std::printf("caustic moves: %.0f %% invalid, %.0f %% accepted\n",
                    100.0 * double(st.small_invalid) / double(st.small_steps),
                    100.0 * double(st.caustic_accepted) / double(st.small_steps));
        const Verdict v = compare(m, ref);
        report(mode == lsr::SigmaSource::local ? "caustic move, local" : "caustic move, global", v);
        CHECK(v.p > 1e-3);
        CHECK(v.relmse <= 2 * v.relmse_noise);
    }
    o.sigma = lsr::SigmaSource::local;
    o.drop_proposal_ratio = true;
    const Verdict without = compare(run(scene, o, 2000 + kSeedShift), ref);
    report("caustic move, local, ratio dropped", without);
    CHECK(without.p < 1e-3);
}

namespace {

/// A glossy sphere (radius 0.5 on the floor) under a quad light; `sphere` is its shape and
/// `floor` the floor's (16×16 pixels, max_depth 4).
lsr::Scene glossy_sphere_scene(const std::string& sphere, const std::string& floor) {
    const std::string text =
        R"({"camera": {"position": [0, 1.0, 2.6], "look_at": [0, 0.45, 0], "fov_y_deg": 40, "width": 16, "height": 16},
      "max_depth": 4,
      "materials": {"floor": {"type": "lambert", "reflectance": 0.6},
                    "glossy": {"type": "beckmann", "alpha": 0.15, "fresnel": {"type": "conductor", "preset": "gold"}}},
      "shapes": [)" +
        floor + ", " + sphere + R"(,
                 {"type": "quad", "origin": [-0.4, 2.0, -0.4], "edge_u": [0.8, 0, 0], "edge_v": [0, 0, 0.8], "emission": 10}]})";
    return lsr::parse_scene(nlohmann::json::parse(text), ".");
}

const char* kAnalyticFloor =
    R"({"type": "quad", "origin": [-2, 0, 2], "edge_u": [4, 0, 0], "edge_v": [0, 0, -4], "material": "floor"})";

std::string mesh_sphere(const std::string& file) {
    return R"({"type": "mesh", "file": ")" + file +
           R"(", "transform": [{"scale": 0.5}, {"translate": [0, 0.5, 0]}], "material": "glossy"})";
}

}  // namespace

TEST_CASE("path tracer and mlt match the closed-form irradiance under a disk light", "[renderer][statistical]") {
    // (A Monte Carlo estimate against a closed form: with the convergence tests, in the optimised
    // build only.) A Lambertian floor (ρ) below a downward disk light (radius R, height h, radiance Le): at the
    // point below the centre E = π·Le·R²/(R² + h²), so the floor's radiance is ρ·Le·R²/(R² + h²).
    // The camera looks at that point with a narrow field of view (the pixel footprint is tiny).
    const double rho = 0.5, R = 0.5, h = 1.0, Le = 4.0;
    const std::string text =
        R"({"camera": {"position": [0, 2.2, 2.0], "look_at": [0, 0, 0], "fov_y_deg": 1.0, "width": 8, "height": 8},
      "max_depth": 1,
      "materials": {"floor": {"type": "lambert", "reflectance": 0.5}},
      "shapes": [{"type": "quad", "origin": [-50, 0, 50], "edge_u": [100, 0, 0], "edge_v": [0, 0, -100], "material": "floor"},
                 {"type": "disk", "center": [0, 1, 0], "normal": [0, -1, 0], "radius": 0.5, "emission": 4}]})";
    const lsr::Scene s = lsr::parse_scene(nlohmann::json::parse(text), ".");
    const double expected = rho * Le * R * R / (R * R + h * h);
    lsr::RenderOptions o;
    o.threads = 2;
    o.progress = false;
    o.spp = 4096;
    lsr::RenderStats st;
    const lsr::Image pt = lsr::render_pt(s, o, st);
    o.integrator = lsr::Integrator::mlt;
    o.mutations_per_pixel = 4096;
    o.bootstrap = 100000;
    const lsr::Image mlt = lsr::render_mlt(s, o, st);
    double mean_pt = 0, mean_mlt = 0;
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) {
            mean_pt += pt.at(x, y, 1) / 64.0;
            mean_mlt += mlt.at(x, y, 1) / 64.0;
        }
    // Both are noisy estimates: 8·8·4096 samples put the relative standard error well below 0.5 %
    // (NEE with a ≤ 2 % spread of the cosine term over the light); 1.5 % is a > 3σ bound.
    CHECK(mean_pt == Approx(expected).epsilon(0.015));
    CHECK(mean_mlt == Approx(expected).epsilon(0.015));
}

TEST_CASE("pt on a finely tessellated mesh sphere agrees with the analytic sphere", "[renderer][statistical][mesh]") {
    // The sphere as 96 × 192 latitude–longitude bands (36 480 triangles, vertices on the sphere,
    // exact corner normals) against the analytic sphere, same protocol and significance as above
    // (pt against pt, distinct seeds). The inscribed polyhedron lies within R·(Δθ² + Δφ²)/8 =
    // 2.7e-4·R of the sphere (Δ = π/96): the image differences it causes are two orders of
    // magnitude below the run-to-run noise of a block (≈ 1 %), so the test sees the shading
    // normals and the Embree path, not the tessellation.
    const auto file = lstest::write_scratch("fine_sphere.obj", lstest::sphere_obj(96, 192));
    const lsr::Scene analytic = glossy_sphere_scene(
        R"({"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "glossy"})", kAnalyticFloor);
    const lsr::Scene mesh = glossy_sphere_scene(mesh_sphere(file.string()), kAnalyticFloor);
    REQUIRE(mesh.meshes.size() == 1);
    lsr::RenderOptions o = base_options();
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(analytic, o, 1000 + kSeedShift);
    const Verdict v = compare(run(mesh, o, 5000 + kSeedShift), ref);
    report("mesh sphere against the sphere, pt", v);
    CHECK(v.p > 1e-3);
    CHECK(v.relmse <= 2 * v.relmse_noise);
}

TEST_CASE("mlt with the HSLT move converges to the pt reference on a mesh scene", "[renderer][statistical][mesh]") {
    // A glossy mesh sphere (24 × 48 bands, 2 256 triangles with corner normals: the walk crosses
    // triangle edges and is re-projected by rays) on a mesh floor (one quad face, two triangles),
    // local σ, against pt on the same scene: the protocol and significance of the test cases above.
    const auto sphere = lstest::write_scratch("coarse_sphere.obj", lstest::sphere_obj(24, 48));
    const auto floor = lstest::write_scratch("floor.obj", "v -2 0 2\nv 2 0 2\nv 2 0 -2\nv -2 0 -2\nf 1 2 3 4\n");
    const lsr::Scene scene = glossy_sphere_scene(
        mesh_sphere(sphere.string()), R"({"type": "mesh", "file": ")" + floor.string() + R"(", "material": "floor"})");
    REQUIRE(scene.meshes.size() == 2);
    lsr::RenderOptions o = base_options();
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
    o.integrator = lsr::Integrator::mlt;
    o.small_step = lsr::SmallStep::hslt;
    o.hslt.chain = lsr::HsltChain::whole;  // the walk over the whole path crosses the most triangle edges
    o.sigma = lsr::SigmaSource::local;
    const BlockMeans m = run(scene, o, 3000 + kSeedShift);
    const lsr::HsltStats& hs = m.first_stats.hslt;
    std::printf(
        "mesh scene, hslt: %llu steps, %.2f accepted, %llu re-projections, %llu reverse-walk failures, "
        "%llu Newton failures\n",
        (unsigned long long)hs.steps, double(hs.accepted) / double(std::max<std::uint64_t>(1, hs.steps)),
        (unsigned long long)hs.reprojections, (unsigned long long)hs.reverse_failures,
        (unsigned long long)hs.newton_failures);
    CHECK(hs.steps + hs.film_only == m.first_stats.small_steps);
    CHECK(hs.accepted > hs.steps / 10);
    CHECK(hs.reprojections > hs.steps / 100);  // the walks do cross triangle edges
    const Verdict v = compare(m, ref);
    report("mesh scene, hslt local", v);
    CHECK(v.p > 1e-3);
    CHECK(v.relmse <= 2 * v.relmse_noise);
}

namespace {

/// MLT with break-up chains (docs/renderer.md §5.11), local σ, against the pt reference `ref` of
/// the same scene and options; at least `min_cut` of the proposals must cut the path.
void check_breakup_against_pt(const std::string& name, const lsr::Scene& scene, lsr::RenderOptions o,
                              const BlockMeans& ref, double min_cut = 0.5) {
    o.integrator = lsr::Integrator::mlt;
    o.small_step = lsr::SmallStep::hslt;
    o.sigma = lsr::SigmaSource::local;
    o.hslt.chain = lsr::HsltChain::breakup;
    const BlockMeans m = run(scene, o, 4000 + kSeedShift);
    const lsr::HsltStats& hs = m.first_stats.hslt;
    std::uint64_t cuts = 0;
    for (const auto v : hs.breakup.lens) cuts += v;
    std::printf("%s, break-up: %llu steps, %.2f accepted, %.2f cut, %.2f whole path\n", name.c_str(),
                (unsigned long long)hs.steps, double(hs.accepted) / double(std::max<std::uint64_t>(1, hs.steps)),
                double(cuts) / double(std::max<std::uint64_t>(1, hs.steps)),
                double(hs.breakup.whole) / double(std::max<std::uint64_t>(1, hs.steps)));
    CHECK(hs.accepted > hs.steps / 10);
    CHECK(double(cuts) > min_cut * double(hs.steps));  // the pmf does cut
    const Verdict v = compare(m, ref);
    report((name + " break-up local").c_str(), v);
    CHECK(v.p > 1e-3);
    CHECK(v.relmse <= 2 * v.relmse_noise);
}

void check_breakup_on(const std::string& name) {
    lsr::Scene scene = small_scene(name);
    lsr::RenderOptions o = base_options();
    // Indirect light (every path has two or more inner vertices, so every proposal can be cut
    // inside it), except on null: there its only indirect paths are the chrome caustic through a
    // small light, whose run means are too skewed for the normal approximation with either HSLT
    // chain (whole path, 2048 mutations per pixel: p = 7e-5 when written; break-up 0.0015), so null
    // is tested with full light, as the whole-path move is. Its dim caustic blocks also need
    // longer chains (check_mlt_against_pt).
    o.indirect_only = name != "null";
    if (name == "null" && !std::getenv("LSR_TEST_MPP")) o.mutations_per_pixel = 2048;
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
    check_breakup_against_pt(name, scene, o, ref);
}

}  // namespace

TEST_CASE("break-up chains converge to the pt reference on ring", "[renderer][statistical]") {
    check_breakup_on("ring");
}
TEST_CASE("break-up chains converge to the pt reference on coated", "[renderer][statistical]") {
    check_breakup_on("coated");
}
TEST_CASE("break-up chains converge to the pt reference on ctd", "[renderer][statistical]") { check_breakup_on("ctd"); }
TEST_CASE("break-up chains converge to the pt reference on null", "[renderer][statistical]") {
    check_breakup_on("null");
}
TEST_CASE("break-up chains converge to the pt reference on car", "[renderer][statistical]") { check_breakup_on("car"); }
TEST_CASE("break-up chains converge to the pt reference on car_paint", "[renderer][statistical][mesh]") {
    check_breakup_on("car_paint");  // the principled materials (docs/principled.md)
}
TEST_CASE("break-up chains converge to the pt reference on ring_mesh", "[renderer][statistical][mesh]") {
    check_breakup_on("ring_mesh");
}
TEST_CASE("break-up chains converge to the pt reference on coated_mesh", "[renderer][statistical][mesh]") {
    check_breakup_on("coated_mesh");
}

TEST_CASE("break-up chains detect a dropped pmf ratio or lens density or light density", "[renderer][statistical]") {
    // Camera → glossy two-lobe sphere (σ from 0.05 to 0.4) and a diffuse floor → a large sphere
    // light, indirect light, max_depth 2. λ = 4 makes the film and light steps wide (σ_light =
    // 0.35 R), so the light kernel's density ratio (the sphere's chart is not area-preserving)
    // and the re-trace Jacobians at x and at y differ by far more than noise: the chain without
    // either must fail the test that the complete chain passes. (Measured when written: complete
    // p = 0.60, lens density dropped 4e-38, light density dropped 4e-5; the pmf ratio dropped
    // 0.54, too small a change here, hence the floor below.)
    const std::string text =
        R"({"camera": {"position": [0, 1.4, 3.0], "look_at": [0, 0.4, 0], "fov_y_deg": 40, "width": 16, "height": 16},
      "max_depth": 2,
      "materials": {"ball": {"bsdf": {"type": "mix", "lobes": [
                        {"weight": 0.6, "bsdf": {"type": "beckmann", "alpha": 0.05}},
                        {"weight": 0.4, "bsdf": {"type": "beckmann", "alpha": 0.4}}]}, "vertex": "glossy"},
                    "floor": {"type": "lambert", "reflectance": [0.7, 0.7, 0.7]}},
      "shapes": [{"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "ball"},
                 {"type": "quad", "origin": [-3, 0, 3], "edge_u": [6, 0, 0], "edge_v": [0, 0, -6], "material": "floor"},
                 {"type": "sphere", "center": [-1.2, 2.0, -0.6], "radius": 0.6, "emission": 4}]})";
    const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(text), ".");
    lsr::RenderOptions o = base_options();
    o.indirect_only = true;
    o.hslt.lambda = 4;
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
    check_breakup_against_pt("sphere light", scene, o, ref);
    o.integrator = lsr::Integrator::mlt;
    o.small_step = lsr::SmallStep::hslt;
    o.sigma = lsr::SigmaSource::local;
    o.hslt.chain = lsr::HsltChain::breakup;
    for (const bool lens : {true, false}) {
        lsr::RenderOptions d = o;
        d.hslt.drop_lens_density = lens;
        d.hslt.drop_light_density = !lens;
        const Verdict v = compare(run(scene, d, 4000 + kSeedShift), ref);
        report(lens ? "sphere light, lens density dropped" : "sphere light, light density dropped", v);
        CHECK(v.p < 1e-3);
    }
    // The two-lobe floor (one inner vertex): the pmf is P(cut) = g, P(whole) = 1 − g with
    // g = exp(−((t + d)² − t²)/σ²), which local σ (0.05 … 0.4) moves over most of [0, 1].
    // (Measured when written: complete p = 0.94, pmf ratio dropped 1e-11.)
    const lsr::Scene floor = lsr::parse_scene(nlohmann::json::parse(kTwoLobeFloor), ".");
    lsr::RenderOptions f = base_options();
    f.integrator = lsr::Integrator::pt;
    const BlockMeans floor_ref = run(floor, f, 1000 + kSeedShift);
    check_breakup_against_pt("two-lobe floor", floor, f, floor_ref, 0.2);
    f.integrator = lsr::Integrator::mlt;
    f.small_step = lsr::SmallStep::hslt;
    f.sigma = lsr::SigmaSource::local;
    f.hslt.chain = lsr::HsltChain::breakup;
    f.hslt.drop_breakup_pmf = true;
    const Verdict v = compare(run(floor, f, 4000 + kSeedShift), floor_ref);
    report("two-lobe floor, pmf ratio dropped", v);
    CHECK(v.p < 1e-3);
}

TEST_CASE("the HSLT lobe draw keeps the pt reference and its mixture density is tested", "[renderer][statistical]") {
    // The step's σ drawn per glossy vertex from the lobe view (HsltOptions::lobes), the image
    // budget wide enough (footprint 1) that each lobe's cap √(2/π)·σ_k sets the step: on the
    // two-lobe floor with the whole-path chain, and with break-up chains on a two-lobe reflector seen
    // via a diffuse floor (the walked sub-chain's glossy vertex) and on ring (a MERL table: the
    // binned two-Gaussian fits). The chain whose ratio carries only the drawn lobe's density at
    // both states must fail where it passes. (Measured when written: floor p = 0.47, dropped
    // 3e-74; reflector 0.34, dropped 7e-6; ring 0.16.)
    SECTION("two-lobe floor, whole path") {
        lsr::RenderOptions o = base_options();
        const lsr::Scene floor = lsr::parse_scene(nlohmann::json::parse(kTwoLobeFloor), ".");
        o.integrator = lsr::Integrator::pt;
        const BlockMeans ref = run(floor, o, 1000 + kSeedShift);
        o.integrator = lsr::Integrator::mlt;
        o.small_step = lsr::SmallStep::hslt;
        o.hslt.chain = lsr::HsltChain::whole;
        o.sigma = lsr::SigmaSource::local;
        o.hslt.footprint = 1.0;
        o.hslt.lobes = true;
        const Verdict v = compare(run(floor, o, 2000 + kSeedShift), ref);
        report("two-lobe floor, hslt, lobe draw", v);
        CHECK(v.p > 1e-3);
        CHECK(v.relmse <= 2 * v.relmse_noise);
        o.hslt.drop_mixture_density = true;
        const Verdict d = compare(run(floor, o, 2000 + kSeedShift), ref);
        report("two-lobe floor, hslt, lobe draw, mixture density dropped", d);
        CHECK(d.p < 1e-3);
    }
    SECTION("reflector, break-up") {
        // camera → diffuse floor → two-lobe reflector → light: a cut at the floor leaves the
        // reflector alone in the walked sub-chain
        const std::string text = two_lobe_reflector(0.5, 0.03, 0.5);
        const lsr::Scene scene = lsr::parse_scene(nlohmann::json::parse(text), ".");
        lsr::RenderOptions b = base_options();
        b.indirect_only = true;
        b.integrator = lsr::Integrator::pt;
        const BlockMeans ref = run(scene, b, 1000 + kSeedShift);
        b.hslt.footprint = 1.0;
        b.hslt.lobes = true;
        check_breakup_against_pt("reflector, lobe draw", scene, b, ref);
        b.integrator = lsr::Integrator::mlt;
        b.small_step = lsr::SmallStep::hslt;
        b.sigma = lsr::SigmaSource::local;
        b.hslt.chain = lsr::HsltChain::breakup;
        b.hslt.drop_mixture_density = true;
        const Verdict d = compare(run(scene, b, 4000 + kSeedShift), ref);
        report("reflector, break-up, lobe draw, mixture density dropped", d);
        CHECK(d.p < 1e-3);
    }
    SECTION("ring, break-up") {
        lsr::Scene ring = small_scene("ring");
        lsr::RenderOptions r = base_options();
        r.indirect_only = true;
        r.integrator = lsr::Integrator::pt;
        const BlockMeans ref = run(ring, r, 1000 + kSeedShift);
        r.hslt.lobes = true;
        check_breakup_against_pt("ring, lobe draw", ring, r, ref);
    }
}

TEST_CASE("mlt with short chains converges to the pt reference", "[renderer][statistical]") {
    // --chain-mutations: chains of 5000 mutations, each seeded from the bootstrap with its own
    // stream, dealt to two threads in turn (ring, indirect light, HSLT break-up with local σ).
    // Each chain starts from the bootstrap's distribution, so the image stays unbiased however
    // short the chains; their count is ⌈M/5000⌉ for M = 16²·mpp mutations.
    lsr::Scene ring = small_scene("ring");
    lsr::RenderOptions o = base_options();
    o.indirect_only = true;
    o.integrator = lsr::Integrator::pt;
    const BlockMeans ref = run(ring, o, 1000 + kSeedShift);
    o.chain_mutations = 5000;
    o.integrator = lsr::Integrator::mlt;
    o.small_step = lsr::SmallStep::hslt;
    o.sigma = lsr::SigmaSource::local;
    o.hslt.chain = lsr::HsltChain::breakup;
    const BlockMeans m = run(ring, o, 2000 + kSeedShift);
    const auto M = std::uint64_t(std::round(o.mutations_per_pixel * kSize * kSize));
    CHECK(m.first_stats.chains == (M + 4999) / 5000);
    CHECK(m.first_stats.samples == double(M));
    const Verdict v = compare(m, ref);
    report("ring, chains of 5000 mutations", v);
    CHECK(v.p > 1e-3);
    CHECK(v.relmse <= 2 * v.relmse_noise);
}

namespace {

/// Break-up chains under a step rule (docs/renderer.md §5.12) against pt, indirect light: ring
/// with both shapes (a MERL table: its covariance by finite differences) and coated with the
/// covariance (coats over Lambertian and copper bases: by second-order duals); `after(name,
/// scene, options, ref)` runs on each scene after its checks.
template <class After>
void check_rule_against_pt(lsr::StepRule rule, const std::string& label, After&& after) {
    // ring (a MERL table: both shapes) and, with LSR_TEST_HSLT_ALL, coated (the coat's covariance
    // by second-order duals; measured when written: p = 0.20 lobe rule, 0.26 curvature rule)
    for (const char* name : {"ring", "coated"}) {
        if (std::string(name) == "coated" && !std::getenv("LSR_TEST_HSLT_ALL")) continue;
        const lsr::Scene scene = small_scene(name);
        lsr::RenderOptions o = base_options();
        o.indirect_only = true;
        o.integrator = lsr::Integrator::pt;
        const BlockMeans ref = run(scene, o, 1000 + kSeedShift);
        o.hslt.rule = rule;
        for (const auto shape : {lsr::StepShape::isotropic, lsr::StepShape::covariance}) {
            if (std::string(name) == "coated" && shape == lsr::StepShape::isotropic) continue;
            o.hslt.shape = shape;
            check_breakup_against_pt(std::string(name) + ", " + label +
                                         (shape == lsr::StepShape::covariance ? ", covariance" : ", isotropic"),
                                     scene, o, ref);
        }
        after(std::string(name), scene, o, ref);
    }
}

}  // namespace

TEST_CASE("the lobe step rule keeps the pt reference isotropic and with the local covariance",
          "[renderer][statistical]") {
    // --step-rule lobe: each inner vertex's step is its lobe's Gaussian N(0, Σ_j), the footprint
    // only a cap per axis, with Σ_j = (σ_j²/2)·I or the BSDF's local 2×2 covariance in slope space,
    // rotated into the walk's frame. The proposal is asymmetric (Σ at x and at y differ), so the
    // acceptance's densities at both states carry it. (Measured when written: ring p = 0.90
    // isotropic, 0.061 covariance; coated 0.20.)
    check_rule_against_pt(lsr::StepRule::lobe, "lobe rule", [](auto&&...) {});
}

TEST_CASE("the curvature step rule keeps the pt reference and its reverse density is tested",
          "[renderer][statistical]") {
    // --step-rule curvature: Δh_j ~ N(μ_j, C_j) from the lobe's second-order expansion with the
    // footprint as a prior, μ_j the Newton step towards the lobe's peak. The drift makes the
    // proposal strongly asymmetric: on ring the chain whose ratio leaves out the reverse density
    // q(x | y) must fail where the complete one passes. (Measured when written: ring p = 0.049
    // isotropic, 0.42 covariance, dropped 1.4e-15; coated 0.26.)
    check_rule_against_pt(
        lsr::StepRule::curvature, "curvature rule",
        [](const std::string& name, const lsr::Scene& scene, lsr::RenderOptions d, const BlockMeans& ref) {
            if (name != "ring") return;
            d.integrator = lsr::Integrator::mlt;
            d.small_step = lsr::SmallStep::hslt;
            d.sigma = lsr::SigmaSource::local;
            d.hslt.chain = lsr::HsltChain::breakup;
            d.hslt.shape = lsr::StepShape::isotropic;
            d.hslt.drop_reverse_density = true;
            const Verdict v = compare(run(scene, d, 4000 + kSeedShift), ref);
            report("ring, curvature rule, reverse density dropped", v);
            CHECK(v.p < 1e-3);
        });
}

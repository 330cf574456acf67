// Geometry, camera, scene parsing and the path tracer against closed forms.
#include "scene.hpp"
#include "integrator.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

using lsr::V3;

namespace {

V3 random_unit(std::mt19937_64& g) {
    std::normal_distribution<double> n;
    const V3 v(n(g), n(g), n(g));
    return glm::normalize(v);
}

std::string read_file(const std::string& path) {
    std::ifstream in(path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

std::string scene_error(const std::string& text) {
    try {
        (void)lsr::parse_scene(nlohmann::json::parse(text), ".");
    } catch (const lsr::SceneError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST_CASE("ray-shape intersections lie on the surfaces and match the textbook quadratic", "[renderer]") {
    std::mt19937_64 g(7);
    std::uniform_real_distribution<double> u(-2, 2);
    int sphere_hits = 0, cyl_hits = 0;
    for (int n = 0; n < 20000; ++n) {
        const lsr::Ray r{V3(u(g), u(g), u(g)), random_unit(g)};
        // sphere: textbook t = −b ± √(b² − c) (unit direction)
        const lsr::Sphere s{V3(0.1, -0.2, 0.3), 0.9};
        const V3 oc = r.o - s.center;
        const double b = glm::dot(oc, r.d), c = glm::dot(oc, oc) - s.radius * s.radius, disc = b * b - c;
        const auto h = lsr::intersect(s, r, 1e-9, 1e30);
        if (disc > 1e-9) {
            double t = -b - std::sqrt(disc);
            if (t <= 1e-9) t = -b + std::sqrt(disc);
            if (t > 1e-6) {
                REQUIRE(h);
                CHECK(h->t == Approx(t).epsilon(1e-9));
                ++sphere_hits;
            }
        } else if (disc < -1e-9) {
            CHECK_FALSE(h);
        }
        // cylinder band: hit point at radius R, axial coordinate in [0, height], normal radial
        const lsr::Cylinder cy{V3(0, -0.5, 0), V3(0, 1, 0), 0.7, 1.0};
        if (const auto hc = lsr::intersect(cy, r, 1e-9, 1e30)) {
            const V3 p = r.o + r.d * hc->t;
            CHECK(std::hypot(p.x, p.z) == Approx(0.7).epsilon(1e-9));
            CHECK(p.y >= -0.5 - 1e-9);
            CHECK(p.y <= 0.5 + 1e-9);
            CHECK(glm::dot(hc->n, V3(p.x, 0, p.z) / 0.7) == Approx(1).epsilon(1e-9));
            ++cyl_hits;
        }
    }
    CHECK(sphere_hits > 1000);
    CHECK(cyl_hits > 1000);
}

TEST_CASE("uniform area sampling puts the right share into a sub-region", "[renderer]") {
    // Fraction of samples with z > 0.5 on a unit sphere: (1 − 0.5)/2 = 1/4 (Archimedes); on a disk
    // of radius 1 inside radius 0.5: 1/4; on a cylinder band below half height: 1/2.
    std::mt19937_64 g(11);
    std::uniform_real_distribution<double> u(0, 1);
    const int n = 200000;
    int sph = 0, dsk = 0, cyl = 0;
    for (int k = 0; k < n; ++k) {
        sph += lsr::sample_area(lsr::Sphere{V3(0), 1}, u(g), u(g)).p.z > 0.5;
        dsk += glm::length(lsr::sample_area(lsr::Disk{V3(0), V3(0, 0, 1), 1}, u(g), u(g)).p) < 0.5;
        cyl += lsr::sample_area(lsr::Cylinder{V3(0), V3(0, 0, 1), 1, 2}, u(g), u(g)).p.z < 1;
    }
    // binomial standard deviation √(n p (1 − p)); 5σ bounds
    auto within = [&](int count, double p) { return std::abs(count - n * p) < 5 * std::sqrt(n * p * (1 - p)); };
    CHECK(within(sph, 0.25));
    CHECK(within(dsk, 0.25));
    CHECK(within(cyl, 0.5));
}

TEST_CASE("camera film points and directions are inverse", "[renderer]") {
    lsr::Scene s = lsr::load_scene("coated");
    std::mt19937_64 g(3);
    std::uniform_real_distribution<double> ux(0, s.camera.width), uy(0, s.camera.height);
    for (int k = 0; k < 1000; ++k) {
        const double x = ux(g), y = uy(g);
        double x2, y2;
        REQUIRE(s.camera.film_point(s.camera.direction(x, y), x2, y2));
        CHECK(x2 == Approx(x).margin(1e-9));
        CHECK(y2 == Approx(y).margin(1e-9));
    }
}

TEST_CASE("the built-in scenes equal examples/scenes/*.json and parse", "[renderer]") {
    for (const auto& name : lsr::builtin_scene_names()) {
        // Appended step by step: GCC 12 reports a false -Warray-bounds on the chained
        // `std::string + literal + string + literal` here once catch.hpp is included first.
        std::string file = LOCALSIGMA_PROJECT_SOURCE_DIR "/examples/scenes/";
        file += name;
        file += ".json";
        const std::string text = read_file(file);
        INFO(file);
        REQUIRE_FALSE(text.empty());
        CHECK(nlohmann::json::parse(text) == nlohmann::json::parse(lsr::builtin_scene_json(name)));
#if defined(__SANITIZE_ADDRESS__)
        // the mesh scenes take ≈ 6 s together at -O0 (their meshes; the materials of ring and
        // coated): the sanitizer build parses them coarsened in mesh_test.cpp instead
        if (name == "ring_mesh" || name == "coated_mesh" || name == "car" || name == "car_paint") continue;
#endif
        const lsr::Scene s = lsr::load_scene(name);
        CHECK(s.lights.size() >= 1);
        CHECK(s.name == name);
    }
}

TEST_CASE("malformed scenes give errors with the JSON path", "[renderer]") {
    const std::string cam = R"("camera": {"position": [0, 1, 3], "look_at": [0, 0, 0]})";
    const std::string light =
        R"({"type": "disk", "center": [0, 2, 0], "normal": [0, -1, 0], "radius": 0.2, "emission": 5})";
    auto scene = [&](const std::string& materials, const std::string& shapes) {
        return "{" + cam + R"(, "materials": )" + materials + R"(, "shapes": )" + shapes + "}";
    };
    CHECK(scene_error(scene("{}", "[" + light + "]")).empty());
    CHECK_THAT(scene_error(scene("{}", "[]")), Catch::Contains("scene.shapes"));
    CHECK_THAT(scene_error(scene("{}", R"([{"type": "cone"}])")), Catch::Contains("scene.shapes[0].type"));
    CHECK_THAT(scene_error(scene(
                   "{}", R"([{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "x"}, )" + light + "]")),
               Catch::Contains("scene.shapes[0].material"));
    CHECK_THAT(scene_error(scene(R"({"m": {"type": "beckmann", "alpha": -1}})", "[" + light + "]")),
               Catch::Contains("scene.materials.m.alpha"));
    CHECK(scene_error(scene(R"({"m": {"type": "dielectric", "eta": 1.5, "alpha": 0.1}})", "[" + light + "]")).empty());
    CHECK_THAT(scene_error(scene(R"({"m": {"bake_merl": {"type": "dielectric", "eta": 1.5, "alpha": 0.1}}})",
                                 "[" + light + "]")),
               Catch::Contains("scene.materials.m.bake_merl: a dielectric") && Catch::Contains("MERL"));
    CHECK_THAT(scene_error(scene(R"({"m": {"bsdf": {"type": "lambert"}, "vertex": "shiny"}})", "[" + light + "]")),
               Catch::Contains("scene.materials.m.vertex"));
    CHECK_THAT(scene_error(scene("{}", R"([{"type": "sphere", "center": [0, "a", 0], "radius": 1, "emission": 1}])")),
               Catch::Contains("scene.shapes[0].center[1]"));
    CHECK_THAT(scene_error(scene("{}", R"([{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}])")),
               Catch::Contains("scene.shapes[0].material"));
    CHECK_THAT(
        scene_error(scene(
            "{}",
            R"([{"type": "quad", "origin": [0, 0, 0], "edge_u": [1, 0, 0], "edge_v": [2, 0, 0], "emission": 1}])")),
        Catch::Contains("degenerate"));
    CHECK_THAT(scene_error(R"({"camera": {"position": [0, 0, 0], "look_at": [0, 0, 0]}, "materials": {}, "shapes": [)" +
                           light + "]}"),
               Catch::Contains("scene.camera.look_at"));
    CHECK_THAT(scene_error(scene(R"({"m": {"type": "lambert"}})",
                                 R"([{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}])")),
               Catch::Contains("no light"));
    CHECK_THROWS_AS(lsr::load_scene("/nonexistent/scene.json"), lsr::SceneError);
}

namespace {

/// Every value of E has a distinct name that parses back to it; an unknown name does not parse.
template <lsr::NamedEnum E>
void check_names(std::initializer_list<E> all) {
    std::vector<std::string> seen;
    for (const E e : all) {
        const std::string n(lsr::to_string(e));
        INFO(n);
        CHECK(n != "?");
        CHECK(lsr::parse<E>(n) == e);
        CHECK(std::find(seen.begin(), seen.end(), n) == seen.end());
        seen.push_back(n);
    }
    CHECK(seen.size() == lsr::EnumNames<E>::values.size());
    CHECK_FALSE(lsr::parse<E>("no such mode").has_value());
    CHECK_FALSE(lsr::parse<E>("").has_value());
}

}  // namespace

TEST_CASE("mode enums round-trip through their names", "[renderer]") {
    check_names({lsr::Integrator::pt, lsr::Integrator::mlt});
    check_names({lsr::SigmaSource::local, lsr::SigmaSource::global, lsr::SigmaSource::lobe, lsr::SigmaSource::median});
    check_names({localsigma::GlobalFit::ndf_moment, localsigma::GlobalFit::least_squares});
    check_names({lsr::SmallStep::retrace, lsr::SmallStep::hslt});
    check_names({localsigma::hslt::VertexClass::glossy, localsigma::hslt::VertexClass::diffuse});
    check_names({lsr::GlobalSigmaSource::fit, lsr::GlobalSigmaSource::scene});
    CHECK(lsr::join_names(lsr::EnumNames<lsr::Integrator>::values) == "pt, mlt");
    CHECK(lsr::join_names(lsr::EnumNames<lsr::Integrator>::values, "|") == "pt|mlt");
}

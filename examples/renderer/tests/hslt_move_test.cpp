// The HSLT move's deterministic parts (hslt_move.hpp) against independent values: the camera's
// film map against central differences of Camera::film_point and against the closed-form film
// density; the Newton walk reaching its target and walking back; and the determinant
// |∂(u, x_2 … x_{k−1})/∂h| that enters the acceptance against a dense determinant of central
// differences taken through the walk itself.
#include "hslt_move.hpp"
#include "scene.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

namespace {

namespace hs = localsigma::hslt;
using lsr::V2;
using lsr::V3;
using Vec2 = localsigma::Vec2<double>;

// camera → glossy sphere → glossy floor → light; and camera → glossy cylinder band (inside) → disk light
const char* kScene =
    R"({"camera": {"position": [0, 1.0, 3.0], "look_at": [0, 0.3, 0], "fov_y_deg": 40, "width": 64, "height": 48},
  "max_depth": 4,
  "materials": {"shiny": {"bsdf": {"type": "beckmann", "alpha": 0.1}, "vertex": "glossy"},
                "floor": {"bsdf": {"type": "beckmann", "alpha": 0.3}, "vertex": "glossy"}},
  "shapes": [{"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "shiny"},
             {"type": "cylinder", "base": [1.4, 0, 0.2], "axis": [0, 1, 0], "radius": 0.4, "height": 0.6, "material": "shiny"},
             {"type": "quad", "origin": [-3, 0, 3], "edge_u": [6, 0, 0], "edge_v": [0, 0, -6], "material": "floor"},
             {"type": "disk", "center": [0, 2.5, 0.5], "normal": [0, -1, 0], "radius": 0.5, "emission": 5}]})";

/// A path from the camera through film point (fx, fy): mirror reflections until `bounces` surface
/// vertices exist, then the light's centre. Empty if a reflection misses.
lsr::Path mirror_path(const lsr::Scene& s, double fx, double fy, int bounces) {
    lsr::Path p;
    p.x = fx;
    p.y = fy;
    lsr::Ray r{s.camera.position, s.camera.direction(fx, fy)};
    for (int j = 0; j < bounces; ++j) {
        const auto hit = s.intersect(r);
        if (!hit || s.shapes[std::size_t(hit->shape)].is_light()) return {};
        p.v.push_back({hit->p, hit->n, hit->shape});
        const V3 n = glm::dot(hit->n, r.d) < 0 ? hit->n : -hit->n;
        r = lsr::Ray{hit->p, r.d - n * (2 * glm::dot(r.d, n))};
    }
    const int light = s.lights[0];
    const auto& disk = std::get<lsr::Disk>(s.shapes[std::size_t(light)].geometry);
    p.v.push_back({disk.center + V3(0.1, 0, 0.05), disk.normal, light});
    return p;
}

double dense_log_abs_det(std::vector<std::vector<double>> a) {
    const std::size_t n = a.size();
    double ld = 0;
    for (std::size_t c = 0; c < n; ++c) {
        std::size_t piv = c;
        for (std::size_t r = c + 1; r < n; ++r)
            if (std::abs(a[r][c]) > std::abs(a[piv][c])) piv = r;
        std::swap(a[c], a[piv]);
        if (a[c][c] == 0) return -INFINITY;
        ld += std::log(std::abs(a[c][c]));
        for (std::size_t r = c + 1; r < n; ++r) {
            const double f = a[r][c] / a[c][c];
            for (std::size_t k = c; k < n; ++k) a[r][k] -= f * a[c][k];
        }
    }
    return ld;
}

struct Fixture {
    lsr::Scene s = lsr::parse_scene(nlohmann::json::parse(kScene), ".");
    lsr::HsltOptions opt;
    lsr::HsltContext ctx{s,
                         opt,
                         hs::StepOptions{},
                         1.0,
                         [](const lsr::Material&, const V3&, const V3&) { return 0.1; },
                         [](const lsr::Material&) { return 0.1; },
                         {},
                         {}};
    std::vector<const lsr::Geometry*> geo(const lsr::Path& p) const {
        std::vector<const lsr::Geometry*> g;
        for (std::size_t j = 0; j + 1 < p.v.size(); ++j) g.push_back(&s.shapes[std::size_t(p.v[j].shape)].geometry);
        return g;
    }
};

/// Paths of 1 … 3 inner vertices found by mirror reflection over a grid of film points.
std::vector<lsr::Path> test_paths(const lsr::Scene& s) {
    std::vector<lsr::Path> out;
    for (int bounces = 1; bounces <= 3; ++bounces) {
        int found = 0;
        for (double fy = 2.5; fy < s.camera.height && found < 4; fy += 3.1)
            for (double fx = 2.5; fx < s.camera.width && found < 4; fx += 2.3) {
                lsr::Path p = mirror_path(s, fx, fy, bounces);
                if (p.v.empty()) continue;
                // keep paths on at least two different shapes when there are two or more inner vertices
                if (bounces >= 2 && p.v[0].shape == p.v[1].shape) continue;
                out.push_back(p);
                ++found;
                fx += 11;  // spread over the image
            }
    }
    return out;
}

}  // namespace

TEST_CASE("hslt: the film map is the derivative of the film point", "[renderer][hslt]") {
    Fixture f;
    const lsr::Camera& cam = f.s.camera;
    for (const V3 p : {V3(0.1, 0.4, 0.3), V3(-0.5, 0.0, -1.0), V3(0.7, 1.1, 0.2)}) {
        const V3 n = glm::normalize(V3(0.3, 1, 0.2));
        V3 s, t;
        lsr::tangents(n, s, t);
        const hs::Mat2 M = lsr::film_map(cam, p, s, t);
        const double e = 1e-6;
        for (int ax = 0; ax < 2; ++ax) {
            const V3 d = ax == 0 ? s : t;
            double x1, y1, x0, y0;
            REQUIRE(cam.film_point(glm::normalize(p + d * e - cam.position), x1, y1));
            REQUIRE(cam.film_point(glm::normalize(p - d * e - cam.position), x0, y0));
            CHECK(M[ax][0] == Approx((x1 - x0) / (2 * e)).epsilon(1e-6));
            CHECK(M[ax][1] == Approx((y1 - y0) / (2 * e)).epsilon(1e-6));
        }
        // |det| = (pixels per steradian)·|cos θ|/d², the film density the caustic move uses
        const V3 w = p - cam.position;
        const double d2 = glm::dot(w, w);
        const double expect =
            cam.film_per_solid_angle(w / std::sqrt(d2)) * std::abs(glm::dot(n, w)) / (d2 * std::sqrt(d2));
        CHECK(std::abs(glm::determinant(M)) == Approx(expect).epsilon(1e-10));
    }
}

TEST_CASE("hslt: the Newton walk reaches its target and walks back", "[renderer][hslt]") {
    Fixture f;
    const auto paths = test_paths(f.s);
    REQUIRE(paths.size() >= 6);
    int walked = 0;
    for (const lsr::Path& p : paths) {
        lsr::HsltCache c;
        REQUIRE(lsr::hslt_prepare(f.ctx, p, c));
        const std::size_t n = c.h.size();
        std::vector<Vec2> target = c.h, h;
        for (std::size_t j = 0; j < n; ++j) target[j] += Vec2(0.02 * double(j + 1), -0.015);
        auto sv = c.sv;
        auto uv = c.uv;
        int it = 0;
        const auto geo = f.geo(p);
        const auto r =
            lsr::manifold_walk(f.opt, f.s.camera.position, p.v.back().p, geo, c.orient, sv, uv, target, h, it);
        if (r != lsr::WalkResult::converged) continue;  // a step off a shape: allowed, but most must converge
        ++walked;
        CHECK(it <= 20);
        // the vertices lie on their shapes and have the target half vectors (recomputed independently)
        std::vector<Vec2> h_check(n);
        REQUIRE(hs::evaluate_chain(f.s.camera.position, sv, p.v.back().p, h_check, nullptr));
        for (std::size_t j = 0; j < n; ++j) {
            CHECK(glm::length(h_check[j] - target[j]) <= 1e-9);
            CHECK(glm::length(lsr::surface_point(*geo[j], lsr::surface_uv(*geo[j], sv[j].p)) - sv[j].p) < 1e-12);
        }
        // and back
        auto h_back = h;
        const auto back =
            lsr::manifold_walk(f.opt, f.s.camera.position, p.v.back().p, geo, c.orient, sv, uv, c.h, h_back, it);
        REQUIRE(back == lsr::WalkResult::converged);
        for (std::size_t j = 0; j < n; ++j) CHECK(glm::length(sv[j].p - c.sv[j].p) < 1e-8);
    }
    CHECK(walked >= int(paths.size()) - 2);
}

TEST_CASE("hslt: |d(u, x2 ... x_{k-1})/dh| against finite differences through the walk", "[renderer][hslt]") {
    Fixture f;
    f.opt.tolerance = 1e-13;
    const auto paths = test_paths(f.s);
    int checked = 0;
    for (const lsr::Path& p : paths) {
        lsr::HsltCache c;
        REQUIRE(lsr::hslt_prepare(f.ctx, p, c));
        const std::size_t n = c.h.size();
        const auto geo = f.geo(p);
        // coordinates of a path near p: film point, then the tangent coordinates of x_2 … x_{k−1}
        auto coords = [&](const std::vector<hs::SurfaceVertex>& sv) {
            std::vector<double> q;
            double fx, fy;
            f.s.camera.film_point(glm::normalize(sv[0].p - f.s.camera.position), fx, fy);
            q.push_back(fx);
            q.push_back(fy);
            for (std::size_t j = 1; j < n; ++j) {
                const auto F = hs::tangent_frame(c.sv[j]);
                q.push_back(glm::dot(sv[j].p - c.sv[j].p, F.s));
                q.push_back(glm::dot(sv[j].p - c.sv[j].p, F.t));
            }
            return q;
        };
        const double e = 1e-5;
        std::vector<std::vector<double>> A(2 * n, std::vector<double>(2 * n));
        bool ok = true;
        for (std::size_t k = 0; k < 2 * n && ok; ++k) {
            std::vector<double> qp, qm;
            for (const double sgn : {1.0, -1.0}) {
                std::vector<Vec2> target = c.h, h;
                target[k / 2][int(k % 2)] += sgn * e;
                auto sv = c.sv;
                auto uv = c.uv;
                int it = 0;
                ok = ok && lsr::manifold_walk(f.opt, f.s.camera.position, p.v.back().p, geo, c.orient, sv, uv, target,
                                              h, it) == lsr::WalkResult::converged;
                (sgn > 0 ? qp : qm) = coords(sv);
            }
            for (std::size_t r = 0; r < 2 * n; ++r) A[r][k] = (qp[r] - qm[r]) / (2 * e);
        }
        if (!ok) continue;
        ++checked;
        INFO("inner vertices " << n);
        CHECK(dense_log_abs_det(A) == Approx(c.log_det).margin(2e-4));
    }
    CHECK(checked >= int(paths.size()) - 2);
}

namespace {

/// The point where the ray from x_j leaves with half-vector slope h (frame facing x_{j−1}, type
/// ty) first hits the scene; NaN if it misses.
V3 trace_from(const lsr::Scene& s, const lsr::Path& p, int j, const Vec2& h, const hs::VertexType& ty) {
    const lsr::Vertex& v = p.v[std::size_t(j - 1)];
    const V3 prev = j == 1 ? s.camera.position : p.v[std::size_t(j - 2)].p;
    const V3 wi = glm::normalize(prev - v.p);
    const lsr::Frame fr = lsr::facing_frame(v, wi);
    const auto inv = hs::outgoing_from_slope(fr.to_local(wi), h, ty);
    const auto hit = inv.ok() ? s.intersect(lsr::Ray{v.p, fr.to_world(inv.o)}) : std::nullopt;
    return hit ? hit->p : V3(NAN);
}

}  // namespace

TEST_CASE("hslt break-up: the lens re-trace Jacobian against finite differences", "[renderer][hslt]") {
    // |∂x_{j+1}/∂h_j| with x_j and its incoming direction held (the lens sub-path's factor of
    // the acceptance, hslt_breakup.cpp) against the area of the parallelogram spanned by central
    // differences of the traced hit point in the two slope axes.
    Fixture f;
    f.ctx.opt.chain = lsr::HsltChain::breakup;
    int checked = 0;
    for (const lsr::Path& p : test_paths(f.s)) {
        lsr::HsltCache c;
        REQUIRE(lsr::hslt_prepare(f.ctx, p, c));
        REQUIRE(c.pmf.size() == c.h.size() + 1);
        double total = 0;
        for (const double q : c.pmf) total += q;
        CHECK(total == Approx(1.0));
        for (std::size_t j = 1; j < c.h.size(); ++j) {
            const double e = 1e-6;
            const Vec2 h = c.lens_h[j - 1];
            // the kept half vector reproduces the path
            CHECK(glm::length(trace_from(f.s, p, int(j), h, c.lens_type[j - 1]) - p.v[j].p) < 1e-9);
            V3 d[2];
            for (int a = 0; a < 2; ++a) {
                Vec2 hp = h, hm = h;
                hp[a] += e;
                hm[a] -= e;
                d[a] = (trace_from(f.s, p, int(j), hp, c.lens_type[j - 1]) -
                        trace_from(f.s, p, int(j), hm, c.lens_type[j - 1])) /
                       (2 * e);
            }
            const double fd = glm::length(glm::cross(d[0], d[1]));
            if (!std::isfinite(fd)) continue;
            ++checked;
            INFO("vertex " << j << " of " << c.h.size());
            CHECK(std::log(fd) == Approx(c.lens_log_jac[j - 1]).margin(1e-5));
        }
    }
    CHECK(checked >= 4);
}

TEST_CASE("hslt break-up: the light step's densities against finite differences", "[renderer][hslt]") {
    // On a sphere emitter (a chart that is not area-preserving) and a disk: the forward density
    // in area measure is N(z)/|∂y/∂z₁ × ∂y/∂z₂| for z ~ N(0, I₂) (central differences of the
    // mapped point), and the reverse density is the forward density of the step from y that
    // lands on x.
    const lsr::Geometry shapes[] = {lsr::Sphere{V3(0.3, 1.0, -0.2), 0.6},
                                    lsr::Disk{V3(0, 2, 0), glm::normalize(V3(0.2, -1, 0.1)), 0.5}};
    const V3 starts[] = {V3(0.3, 1.0, -0.2) + glm::normalize(V3(0.3, 0.8, 0.5)) * 0.6, V3(0, 2, 0)};
    for (int k = 0; k < 2; ++k) {
        const lsr::Geometry& g = shapes[k];
        const V3 x = k == 0 ? starts[0] : lsr::surface_point(std::get<lsr::Disk>(g), V2(0.1, -0.2));
        for (const double lambda : {2.0, 8.0})
            for (const Vec2 z : {Vec2(0.3, -0.8), Vec2(-1.1, 0.4), Vec2(0.05, 0.02)}) {
                const lsr::LightStep st = lsr::light_step(g, x, z, lambda);
                REQUIRE(st.ok);
                const double e = 1e-6;
                V3 d[2];
                for (int a = 0; a < 2; ++a) {
                    Vec2 zp = z, zm = z;
                    zp[a] += e;
                    zm[a] -= e;
                    d[a] = (lsr::light_step(g, x, zp, lambda).p - lsr::light_step(g, x, zm, lambda).p) / (2 * e);
                }
                const double log_pz = -glm::dot(z, z) / 2 - std::log(2 * std::numbers::pi);
                INFO("shape " << k << " lambda " << lambda);
                CHECK(st.log_forward == Approx(log_pz - std::log(glm::length(glm::cross(d[0], d[1])))).margin(1e-5));
                // the reverse step: from y, the standard normal that lands on x
                const double sl = std::sqrt(lsr::area(g) / (2 * std::numbers::pi)) / lambda;
                const auto F = hs::tangent_frame(lsr::surface_vertex(g, lsr::surface_uv(g, st.p), 1.0));
                const auto sv = lsr::surface_vertex(g, lsr::surface_uv(g, st.p), 1.0);
                const hs::Mat2 D(glm::dot(F.s, sv.dpdu), glm::dot(F.t, sv.dpdu), glm::dot(F.s, sv.dpdv),
                                 glm::dot(F.t, sv.dpdv));
                const Vec2 z_back = D * (-st.du) / sl;
                const lsr::LightStep back = lsr::light_step(g, st.p, z_back, lambda);
                REQUIRE(back.ok);
                CHECK(glm::length(back.p - x) < 1e-9);
                CHECK(back.log_forward == Approx(st.log_reverse).margin(1e-9));
                CHECK(back.log_reverse == Approx(st.log_forward).margin(1e-9));
            }
    }
}

TEST_CASE("hslt: the fused evaluation gives the plain contribution and hslt_prepare's sigma", "[renderer][hslt]") {
    // path_contribution with a fused f + σ hook: the same contribution as with eval (to rounding:
    // the hook's f is eval's), σ handed to hslt_prepare at every glossy vertex, and a cache
    // prepared from that hint equal to one prepared without it (σ computed at the same directions)
    Fixture fx;
    const auto sigma_of = [](const lsr::Material& m, const V3& i, const V3& o) {
        return localsigma::local_sigma(m.bsdf, i, o, localsigma::hslt::incident_slice()).sigma;
    };
    fx.ctx.sigma = sigma_of;
    int calls = 0;
    fx.ctx.fused = [&](const lsr::Material& m, const V3& i, const V3& o) {
        ++calls;
        return lsr::FusedVertex{m.bsdf.eval(i, o), sigma_of(m, i, o)};
    };
    int tested = 0;
    for (double u = 0.3; u < 0.7; u += 0.05)
        for (int bounces = 1; bounces <= 2; ++bounces) {
            const lsr::Path p = mirror_path(fx.s, u * 64, 0.55 * 48, bounces);
            if (p.v.empty()) continue;
            lsr::Rgb rgb_plain, rgb_fused;
            std::vector<double> sigma;
            const double plain = lsr::path_contribution(fx.s, p, rgb_plain);
            calls = 0;
            const double fused = lsr::path_contribution(fx.s, p, rgb_fused, fx.ctx.fused, sigma);
            if (!(plain > 0)) continue;
            CHECK(fused == plain);  // the hook's f is eval's here, so the product is the same
            CHECK(calls == bounces);
            REQUIRE(sigma.size() == std::size_t(bounces));
            for (double s : sigma) CHECK(std::isfinite(s));
            lsr::HsltCache with, without;
            const bool a = lsr::hslt_prepare(fx.ctx, p, with, &sigma);
            const bool b = lsr::hslt_prepare(fx.ctx, p, without);
            REQUIRE(a == b);
            if (!a) continue;
            for (std::size_t j = 0; j < with.steps.size(); ++j) CHECK(with.steps[j].sigma == without.steps[j].sigma);
            // and the hint is what it uses: a different one changes the steps
            std::vector<double> other(sigma.size(), 0.37);
            lsr::HsltCache forced;
            if (lsr::hslt_prepare(fx.ctx, p, forced, &other)) CHECK(forced.steps[0].sigma == 0.37);
            ++tested;
        }
    CHECK(tested >= 4);
}

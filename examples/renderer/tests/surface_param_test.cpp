// Differential geometry of the analytic shapes (surface_param.hpp) against independent values:
// the first and second derivatives of p(u, v) and the derivatives of n against central finite
// differences of the parametrisation, the normal against the intersection routine's normal, the
// point against a ray cast at it, and (u, v)(p) against the parameters p was made from.
#include "surface_param.hpp"
#include "geometry.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace {

using lsr::V2;
using lsr::V3;

double rel_err(const V3& a, const V3& b, double scale) { return glm::length(a - b) / std::max(scale, 1e-300); }

struct Case {
    std::string name;
    lsr::Geometry g;
    V2 lo, hi;  ///< box of (u, v) sampled (inside the domain)
};

std::vector<Case> cases() {
    const double pi = std::numbers::pi;
    std::vector<Case> c;
    c.push_back({"quad", lsr::Quad{V3(0.3, -1, 2), V3(1.5, 0.2, -0.1), V3(0.3, 0.1, 2.0)}, V2(0.01), V2(0.99)});
    c.push_back({"disk", lsr::Disk{V3(1, 2, -0.5), glm::normalize(V3(0.2, -0.5, 1)), 0.7}, V2(-0.49), V2(0.49)});
    c.push_back({"disk (normal −z)", lsr::Disk{V3(0), V3(0, 0, -1), 1.3}, V2(-0.9), V2(0.9)});
    c.push_back({"cylinder", lsr::Cylinder{V3(0.2, 0, 0.1), glm::normalize(V3(0.1, 1, -0.3)), 0.35, 0.8}, V2(-pi, 0.01),
                 V2(pi, 0.79)});
    c.push_back({"sphere", lsr::Sphere{V3(-0.85, 0.4, -0.2), 0.4}, V2(-pi, 0.05), V2(pi, pi - 0.05)});
    return c;
}

}  // namespace

TEST_CASE("shape parametrisations: derivatives against central finite differences", "[renderer][geometry]") {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const double h = 1e-5;
    for (const Case& c : cases()) {
        SECTION(c.name) {
            for (int k = 0; k < 200; ++k) {
                const V2 uv(c.lo.x + (c.hi.x - c.lo.x) * U(rng), c.lo.y + (c.hi.y - c.lo.y) * U(rng));
                if (!lsr::in_domain(c.g, uv)) continue;  // disk: the box corners
                const auto d = lsr::surface_differential(c.g, uv);
                const V2 du(h, 0), dv(0, h);
                auto P = [&](V2 q) { return lsr::surface_point(c.g, q); };
                auto D = [&](V2 q) { return lsr::surface_differential(c.g, q); };
                const double L = std::max(glm::length(d.dpdu), glm::length(d.dpdv));
                INFO(c.name << " at (" << uv.x << ", " << uv.y << ")");
                // point and first derivatives
                CHECK(rel_err(d.p, P(uv), 1.0) < 1e-14);
                CHECK(rel_err(d.dpdu, (P(uv + du) - P(uv - du)) / (2 * h), L) < 1e-8);
                CHECK(rel_err(d.dpdv, (P(uv + dv) - P(uv - dv)) / (2 * h), L) < 1e-8);
                // the normal: unit, orthogonal to the tangents, equal to the normal a ray cast at p reports
                CHECK(std::abs(glm::length(d.n) - 1) < 1e-12);
                CHECK(std::abs(glm::dot(d.n, d.dpdu)) < 1e-12 * L);
                CHECK(std::abs(glm::dot(d.n, d.dpdv)) < 1e-12 * L);
                const V3 from = d.p + d.n * 0.5 + d.dpdu * 0.1;  // outside, off the normal line
                const lsr::Ray ray{from, glm::normalize(d.p - from)};
                const auto hit = lsr::intersect(c.g, ray, 1e-9, 1e9);
                REQUIRE(hit);
                CHECK(glm::length(ray.o + ray.d * hit->t - d.p) < 1e-9);
                CHECK(glm::length(hit->n - d.n) < 1e-9);
                // derivatives of the normal
                CHECK(rel_err(d.dndu, (D(uv + du).n - D(uv - du).n) / (2 * h), 1.0) < 1e-8);
                CHECK(rel_err(d.dndv, (D(uv + dv).n - D(uv - dv).n) / (2 * h), 1.0) < 1e-8);
                // second derivatives
                CHECK(rel_err(d.d2pdu2, (D(uv + du).dpdu - D(uv - du).dpdu) / (2 * h), L) < 1e-8);
                CHECK(rel_err(d.d2pdudv, (D(uv + dv).dpdu - D(uv - dv).dpdu) / (2 * h), L) < 1e-8);
                CHECK(rel_err(d.d2pdudv, (D(uv + du).dpdv - D(uv - du).dpdv) / (2 * h), L) < 1e-8);
                CHECK(rel_err(d.d2pdv2, (D(uv + dv).dpdv - D(uv - dv).dpdv) / (2 * h), L) < 1e-8);
                // inverse: (u, v)(p(u, v)) = (u, v), the azimuths modulo 2π
                const V2 back = lsr::surface_uv(c.g, d.p);
                double eu = std::abs(back.x - uv.x);
                if (std::holds_alternative<lsr::Sphere>(c.g) || std::holds_alternative<lsr::Cylinder>(c.g))
                    eu = std::abs(std::remainder(back.x - uv.x, 2 * std::numbers::pi));
                CHECK(eu < 1e-10);
                CHECK(std::abs(back.y - uv.y) < 1e-10);
            }
        }
    }
}

TEST_CASE("shape parametrisations: the domain is the shape", "[renderer][geometry]") {
    // Points sampled uniformly by area (geometry.hpp) map into the domain and back onto themselves;
    // points just outside a bounded shape's boundary leave the domain.
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    for (const Case& c : cases()) {
        SECTION(c.name) {
            for (int k = 0; k < 500; ++k) {
                const auto a = lsr::sample_area(c.g, U(rng), U(rng));
                const V2 uv = lsr::surface_uv(c.g, a.p);
                CHECK(lsr::in_domain(c.g, uv));
                CHECK(glm::length(lsr::surface_point(c.g, uv) - a.p) < 1e-12);
                CHECK(glm::length(lsr::surface_differential(c.g, uv).n - a.n) < 1e-9);
            }
        }
    }
    const lsr::Quad q{V3(0), V3(1, 0, 0), V3(0, 1, 0)};
    CHECK_FALSE(lsr::in_domain(q, lsr::surface_uv(q, V3(1.001, 0.5, 0))));
    CHECK_FALSE(lsr::in_domain(q, lsr::surface_uv(q, V3(0.5, -0.001, 0))));
    const lsr::Disk k{V3(0), V3(0, 0, 1), 1};
    CHECK_FALSE(lsr::in_domain(k, lsr::surface_uv(k, V3(0.71, 0.71, 0))));
    CHECK(lsr::in_domain(k, lsr::surface_uv(k, V3(0.7, 0.7, 0))));
    const lsr::Cylinder cy{V3(0), V3(0, 0, 1), 1, 2};
    CHECK_FALSE(lsr::in_domain(cy, lsr::surface_uv(cy, V3(1, 0, 2.001))));
    CHECK_FALSE(lsr::in_domain(cy, lsr::surface_uv(cy, V3(0, 1, -0.001))));
}

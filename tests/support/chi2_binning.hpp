// localsigma tests — cells of the outgoing hemisphere for the sampling-vs-pdf χ² tests
// (tests/bsdf/sampling_test.cpp, tests/bsdf/ctd_test.cpp, tests/bsdf/layered_test.cpp).
//
//  * DirectionBinning: (cos θo, φo) cells, for Lambert and wide lobes.
//  * HalfSlopeBinning: cells in the stretched slope of the half vector h = normalize(i + o),
//    radius r = |(m̃x/sx, m̃y/sy)| mapped to g = r/(1 + r) ∈ [0, 1) and the azimuth; this
//    resolves lobes of any width at any incidence and still covers the whole hemisphere.
//    Expected counts use dω_o = 4(o·h) dω_h, dω_h = cos³θh d²m̃, d²m̃ = sx sy r dr dφ,
//    dr = dg/(1 − g)².
// Both integrate a pdf over each cell by an nsub × nsub midpoint rule; half-slope cells cut by
// the horizon of o are redone with 4× the sub-points (the cut makes the rule O(1/nsub)).
// chi2_test and the Šidák level are in test_support.hpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

#include "test_support.hpp"

namespace lstest {

namespace detail {
inline constexpr double kTwoPi = 2 * std::numbers::pi;

/// The cell of the azimuth of (x, y) among nphi equal cells of [0, 2π).
inline int azimuth_cell(double x, double y, int nphi) {
    double phi = std::atan2(y, x);
    if (phi < 0) phi += kTwoPi;
    return std::clamp(static_cast<int>(phi / kTwoPi * nphi), 0, nphi - 1);
}

/// The n1 × n2 values cell(a, b), stored at a·n2 + b.
template <class Cell>
std::vector<double> grid_cells(int n1, int n2, Cell&& cell) {
    std::vector<double> p(static_cast<std::size_t>(n1 * n2), 0.0);
    for (int a = 0; a < n1; ++a)
        for (int b = 0; b < n2; ++b) p[static_cast<std::size_t>(a * n2 + b)] = cell(a, b);
    return p;
}
}  // namespace detail

struct DirectionBinning {
    int nz = 12, nphi = 20, nsub = 12;

    int size() const { return nz * nphi; }
    int index(const V3& o) const {
        const int iz = std::clamp(static_cast<int>(o.z * nz), 0, nz - 1);
        return iz * nphi + detail::azimuth_cell(o.x, o.y, nphi);
    }
    /// ∫_cell pdf dω with dω = dz dφ.
    template <class Pdf>
    std::vector<double> probabilities(Pdf&& pdf) const {
        const double dz = 1.0 / nz, dp = detail::kTwoPi / nphi;
        return detail::grid_cells(nz, nphi, [&](int iz, int ip) {
            double s = 0;
            for (int a = 0; a < nsub; ++a)
                for (int b = 0; b < nsub; ++b) {
                    const double z = (iz + (a + 0.5) / nsub) * dz;
                    const double phi = (ip + (b + 0.5) / nsub) * dp;
                    const double r = std::sqrt(std::max(0.0, 1 - z * z));
                    s += pdf(V3(r * std::cos(phi), r * std::sin(phi), z));
                }
            return s * dz * dp / (nsub * nsub);
        });
    }
};

struct HalfSlopeBinning {
    V3 i;
    double sx = 0.1, sy = 0.1;
    int nr = 12, nphi = 20, nsub = 12;

    int size() const { return nr * nphi; }
    int index(const V3& o) const {
        const V3 h = unit(i + o);
        const double p = -h.x / h.z / sx, q = -h.y / h.z / sy;
        const double r = std::hypot(p, q);
        const double g = r / (1 + r);
        const int ir = std::clamp(static_cast<int>(g * nr), 0, nr - 1);
        return ir * nphi + detail::azimuth_cell(p, q, nphi);
    }
    /// The half vector at cell coordinates (g, φ), the reflected o, and the factor dω_o/(dg dφ)
    /// (0 where o is not in the upper hemisphere or i·h ≤ 0).
    V3 half_vector(double g, double phi, double& jacobian, V3& o) const {
        const double r = g / (1 - g), drdg = 1 / ((1 - g) * (1 - g));
        const double mx = sx * r * std::cos(phi), my = sy * r * std::sin(phi);
        const V3 h = unit(V3(-mx, -my, 1.0));
        o = mirror(i, h);
        const double ih = dot3(i, h);
        jacobian = (ih > 0 && o.z > 0) ? 4 * ih * h.z * h.z * h.z * sx * sy * r * drdg : 0.0;
        return h;
    }
    /// ∫_cell pdf dω_o by the midpoint rule (4× the sub-points on cells cut by the horizon).
    template <class Pdf>
    std::vector<double> probabilities(Pdf&& pdf) const {
        const double dg = 1.0 / nr, dp = detail::kTwoPi / nphi;
        return detail::grid_cells(nr, nphi, [&](int ir, int ip) {
            auto cell = [&](int n, bool& cut) {
                double s = 0;
                int inside = 0;
                for (int a = 0; a < n; ++a)
                    for (int b = 0; b < n; ++b) {
                        double jac;
                        V3 o;
                        half_vector((ir + (a + 0.5) / n) * dg, (ip + (b + 0.5) / n) * dp, jac, o);
                        if (jac > 0) {
                            s += pdf(o) * jac;
                            ++inside;
                        }
                    }
                cut = inside > 0 && inside < n * n;
                return s * dg * dp / (n * n);
            };
            bool cut = false;
            double v = cell(nsub, cut);
            if (cut) v = cell(4 * nsub, cut);
            return v;
        });
    }
};

/// Cells over the whole sphere of o, for models that transmit: DirectionBinning on the upper
/// hemisphere and on the mirror image of the lower one.
struct SphereBinning {
    DirectionBinning hemi;
    int size() const { return 2 * hemi.size(); }
    int index(const V3& o) const { return o.z > 0 ? hemi.index(o) : hemi.size() + hemi.index(V3(o.x, o.y, -o.z)); }
    template <class Pdf>
    std::vector<double> probabilities(Pdf&& pdf) const {
        std::vector<double> p = hemi.probabilities(pdf);
        const std::vector<double> lower = hemi.probabilities([&](const V3& o) { return pdf(V3(o.x, o.y, -o.z)); });
        p.insert(p.end(), lower.begin(), lower.end());
        return p;
    }
};

/// Pearson's χ² of n samples of m.sample(i, ·) against ∫_cell pdf dω over `bins`, plus one
/// cell for the samples sample() rejects, expected n·(1 − ∫pdf). `total_pdf` receives ∫pdf over
/// the hemisphere; `worst_pdf` the largest relative difference between the pdf sample() reports
/// and pdf(i, o) (checked on every 16th sample).
template <class M, class Binning>
Chi2Result sampling_chi2(const M& m, const V3& i, const Binning& bins, int n, std::uint64_t seed, double& total_pdf,
                         double& worst_pdf) {
    std::vector<double> observed(static_cast<std::size_t>(bins.size() + 1), 0.0);
    Rng rng(seed);
    worst_pdf = 0;
    for (int k = 0; k < n; ++k) {
        const auto smp = m.sample(i, rng.uniform(), rng.uniform(), rng.uniform());
        if (!smp) {
            observed.back() += 1;
            continue;
        }
        if (k % 16 == 0) worst_pdf = std::max(worst_pdf, rel_diff(smp->pdf, double(m.pdf(i, smp->o))));
        observed[static_cast<std::size_t>(bins.index(smp->o))] += 1;
    }
    std::vector<double> expected = bins.probabilities([&](const V3& o) { return double(m.pdf(i, o)); });
    total_pdf = 0;
    for (double& e : expected) {
        total_pdf += e;
        e *= n;
    }
    expected.push_back(std::max(0.0, 1 - total_pdf) * n);
    return chi2_test(observed, expected);
}

}  // namespace lstest

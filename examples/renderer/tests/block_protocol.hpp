// The renderer's statistical test protocol (examples/renderer/tests/unbiased_test.cpp,
// refraction_test.cpp): R runs with fixed, distinct seeds of a kSize² image give per block of
// kBlock² pixels the mean luminance over the runs and its standard error; two such sets are
// compared with Welch's t per block, mapped to χ²₁ values of the same tail and summed to a χ²
// over the blocks, and by the relMSE of the run averages against its noise-only expectation.
// R = 16 unless LSR_TEST_RUNS says otherwise; LSR_TEST_SEED_SHIFT is added to every seed.
#pragma once

#include "integrator.hpp"
#include "scene.hpp"

#include "student_t.hpp"     // tests/support: Welch t → χ²₁
#include "test_support.hpp"  // tests/support: χ² survival function

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

const int kRuns = std::getenv("LSR_TEST_RUNS") ? std::max(2, std::atoi(std::getenv("LSR_TEST_RUNS"))) : 16;
/// Added to every fixed seed (LSR_TEST_SEED_SHIFT; 0 in CTest): reruns a test on other seeds.
const std::uint64_t kSeedShift =
    std::getenv("LSR_TEST_SEED_SHIFT") ? std::stoull(std::getenv("LSR_TEST_SEED_SHIFT")) : 0;
constexpr int kSize = 16;  // image side
constexpr int kBlock = 4;  // block side → (16/4)² = 16 blocks

struct BlockMeans {
    std::vector<double> mean, se;
    lsr::Image average;
    std::vector<double> pixel_var_of_mean;  ///< per pixel and channel: run variance / R
    lsr::RenderStats first_stats;           ///< statistics of the first run
};

BlockMeans run(const lsr::Scene& scene, lsr::RenderOptions opt, std::uint64_t seed0) {
    const int nb = (kSize / kBlock) * (kSize / kBlock);
    std::vector<double> sum(std::size_t(nb), 0.0), sum2(std::size_t(nb), 0.0);
    BlockMeans r;
    r.average = lsr::Image(kSize, kSize);
    std::vector<double> ps(3 * kSize * kSize, 0.0), ps2(3 * kSize * kSize, 0.0);
    for (int k = 0; k < kRuns; ++k) {
        opt.seed = seed0 + std::uint64_t(k);
        lsr::RenderStats st;
        const lsr::Image img =
            opt.integrator == lsr::Integrator::pt ? lsr::render_pt(scene, opt, st) : lsr::render_mlt(scene, opt, st);
        if (k == 0) r.first_stats = st;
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
        const double var = std::max(0.0, (sum2[std::size_t(b)] / kRuns - m * m) * kRuns / (kRuns - 1));
        r.mean.push_back(m);
        r.se.push_back(std::sqrt(var / kRuns));
    }
    return r;
}

struct Verdict {
    double chi2 = 0, p = 1;
    int dof = 0;
    double relmse = 0, mean_delta_e = 0;
    double relmse_noise = 0;  ///< relMSE the two averages would have from their noise alone
};

Verdict compare(const BlockMeans& a, const BlockMeans& ref) {
    Verdict v;
    // Blocks with under 0.1 % of the mean block luminance are left out: MLT spends its samples
    // ∝ luminance, so such a block gets too few chain visits per run for the normal approximation
    // of its run mean (its run-to-run distribution is a rare-spike one).
    double mean_block = 0;
    for (double m : ref.mean) mean_block += m / double(ref.mean.size());
    for (std::size_t b = 0; b < a.mean.size(); ++b) {
        if (ref.mean[b] < 1e-3 * mean_block && a.mean[b] < 1e-3 * mean_block) continue;
        const double s2 = a.se[b] * a.se[b] + ref.se[b] * ref.se[b];
        if (std::getenv("LSR_TEST_VERBOSE"))
            std::printf("  block %2zu: %.5g ± %.2g  vs ref %.5g ± %.2g\n", b, a.mean[b], a.se[b], ref.mean[b],
                        ref.se[b]);
        if (!(s2 > 0)) {
            // both constant: they must agree exactly (e.g. black blocks)
            if (std::abs(a.mean[b] - ref.mean[b]) > 1e-12 * std::max(1.0, std::abs(ref.mean[b]))) v.chi2 += 1e6;
            continue;
        }
        // Welch's t with the Welch–Satterthwaite degrees of freedom, mapped to the χ²₁ value of
        // the same tail probability (the run variances are estimates: plain z² would be
        // anti-conservative with R = 16 runs).
        const double t = (a.mean[b] - ref.mean[b]) / std::sqrt(s2);
        const double va = a.se[b] * a.se[b], vr = ref.se[b] * ref.se[b];
        const double nu = (va + vr) * (va + vr) / (va * va / (kRuns - 1) + vr * vr / (kRuns - 1));
        v.chi2 += lstest::chi2_1_of_p(lstest::student_two_sided(t, nu));
        ++v.dof;
    }
    v.p = v.dof > 0 ? lstest::chi2_sf(v.chi2, v.dof) : (v.chi2 > 0 ? 0.0 : 1.0);
    const lsr::CompareOptions co{};
    const auto e = lsr::compare(a.average, ref.average, co);
    v.relmse = e.relmse;
    // Unbiased estimates: E[(ā − r̄)²] = Var(ā) + Var(r̄) per pixel and channel, so the relMSE
    // of the averages has the noise-only expectation mean[(Var ā + Var r̄)/(r̄² + ε)].
    for (std::size_t q = 0; q < a.pixel_var_of_mean.size(); ++q) {
        const double r = ref.average.rgb[q];
        v.relmse_noise += (a.pixel_var_of_mean[q] + ref.pixel_var_of_mean[q]) / (r * r + co.relmse_epsilon);
    }
    v.relmse_noise /= double(a.pixel_var_of_mean.size());
    v.mean_delta_e = e.mean_delta_e;
    return v;
}

void report(const char* what, const Verdict& v) {
    std::printf("%-36s chi2 %7.2f dof %2d  p %-9.3g relMSE %.3g = %.2f x noise-only %.3g, mean dE %.3f\n", what, v.chi2,
                v.dof, v.p, v.relmse, v.relmse / v.relmse_noise, v.relmse_noise, v.mean_delta_e);
}

}  // namespace

// localsigma-merl-accuracy: bake Beckmann conductors into MERL tables, read them back through the
// interpolated lookup and compare local σ from the table with the analytic σ of the model, by
// region of (θh, θd). Prints the Markdown tables of docs/merl.md ("σ accuracy").
//
//   localsigma-merl-accuracy [samples_per_cell]      (default 400)
//
// Configurations with θi or θo above 80° are reported separately ("grazing"): there the
// interpolation stencil reaches samples below the horizon (no data, counted as 0).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <localsigma/bsdf/merl.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

constexpr double kDeg = std::numbers::pi / 180;
const double kCos80 = std::cos(80 * kDeg);

struct Stat {
    std::vector<double> e;
    int failed = 0;
    void add(double x) { e.push_back(x); }
    std::string cell() {
        if (e.empty()) return failed ? "fail " + std::to_string(failed) : "—";
        std::sort(e.begin(), e.end());
        char b[64];
        std::snprintf(b, sizeof b, "%.1e / %.1e", e[e.size() / 2], e.back());
        std::string s = b;
        if (failed) s += " (" + std::to_string(failed) + " not ok)";
        return s;
    }
};

}  // namespace

int main(int argc, char** argv) {
    const int n = argc > 1 ? std::max(1, std::atoi(argv[1])) : 400;
    const Fresnel<double> nickel = Fresnel<double>::conductor({1.99, 1.73, 1.61}, {3.74, 3.30, 2.99});
    const double th_edges[] = {0, 0.5, 5, 30, 60, 80};
    const double td_edges[] = {0, 30, 60, 80};
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> U(0, 1);
    for (double alpha : {0.05, 0.1, 0.3}) {
        const Beckmann<double> model(alpha, nickel);
        const MerlBsdf<double> table(bake_merl<double>(model));
        {
            // value error of both lookups, θi, θo ≤ 80°, θh ≤ 60°, f > 1e-6·f(peak)
            Stat ei, en;
            Vec3<double> pi_, po;
            from_half_diff({0.0, 0.0, 0.0, 0.0}, pi_, po);
            const double peak = model.eval(pi_, po).y;
            const MerlBsdf<double> nearest = table.with_lookup(MerlLookup::nearest);
            for (int k = 0; k < 40 * n; ++k) {
                Vec3<double> i, o;
                from_half_diff(
                    {U(rng) * 60 * kDeg, 2 * std::numbers::pi * U(rng), U(rng) * 80 * kDeg, std::numbers::pi * U(rng)},
                    i, o);
                if (!(i.z > kCos80 && o.z > kCos80)) continue;
                const double f = model.eval(i, o).y;
                if (!(f > 1e-6 * peak)) continue;
                ei.add(std::abs(table.eval(i, o).y / f - 1));
                en.add(std::abs(nearest.eval(i, o).y / f - 1));
            }
            std::printf(
                "\nalpha = %g: relative error of f (G channel), theta_h <= 60 deg, f > 1e-6 f(peak): "
                "interpolated %s, nearest %s (median / max)\n",
                alpha, ei.cell().c_str(), en.cell().c_str());
        }
        for (Slice slice : {Slice::difference, Slice::incident}) {
            const Method method = slice == Slice::difference ? Method::analytic : Method::dual;
            std::printf("\nalpha = %g, %s slice (%s): median / max relative error of sigma; f > 1e-200\n\n", alpha,
                        std::string(to_string(slice)).c_str(), std::string(to_string(method)).c_str());
            std::printf("| θh \\ θd |");
            for (int b = 0; b + 1 < 4; ++b) std::printf(" %g–%g° |", td_edges[b], td_edges[b + 1]);
            std::printf("\n|---|---|---|---|\n");
            for (int a = 0; a + 1 < 6; ++a) {
                std::printf("| %g–%g° |", th_edges[a], th_edges[a + 1]);
                for (int b = 0; b + 1 < 4; ++b) {
                    Stat st;
                    for (int k = 0; k < n; ++k) {
                        const double th = (th_edges[a] + (th_edges[a + 1] - th_edges[a]) * U(rng)) * kDeg;
                        const double td = (td_edges[b] + (td_edges[b + 1] - td_edges[b]) * U(rng)) * kDeg;
                        Vec3<double> i, o;
                        from_half_diff({th, 2 * std::numbers::pi * U(rng), td, std::numbers::pi * U(rng)}, i, o);
                        if (!(i.z > kCos80 && o.z > kCos80)) continue;
                        if (!(model.eval(i, o).y > 1e-200)) continue;
                        SigmaOptions opt;
                        opt.slice = slice;
                        const LocalSigma ra = local_sigma(model, i, o, opt);
                        const LocalSigma rt = local_sigma(table, i, o, method, opt);
                        if (ra.status != Status::ok) continue;  // the model itself has no local Gaussian here
                        if (rt.status != Status::ok) {
                            ++st.failed;
                            continue;
                        }
                        st.add(std::abs(rt.sigma / ra.sigma - 1));
                    }
                    std::printf(" %s |", st.cell().c_str());
                }
                std::printf("\n");
            }
            // grazing: max(θi, θo) in (80°, 88°]
            Stat g;
            for (int k = 0; k < 20 * n; ++k) {
                Vec3<double> i, o;
                from_half_diff({U(rng) * 80 * kDeg, 0.0, U(rng) * 89 * kDeg, std::numbers::pi * U(rng)}, i, o);
                const double zmin = std::min(i.z, o.z);
                if (!(zmin > std::cos(88 * kDeg) && zmin <= kCos80)) continue;
                if (!(model.eval(i, o).y > 1e-200)) continue;
                SigmaOptions opt;
                opt.slice = slice;
                const LocalSigma ra = local_sigma(model, i, o, opt);
                const LocalSigma rt = local_sigma(table, i, o, method, opt);
                if (ra.status != Status::ok) continue;
                if (rt.status != Status::ok) {
                    ++g.failed;
                    continue;
                }
                g.add(std::abs(rt.sigma / ra.sigma - 1));
            }
            std::printf("\ngrazing, max(θi, θo) in 80–88°: %s\n", g.cell().c_str());
        }
    }
    return 0;
}

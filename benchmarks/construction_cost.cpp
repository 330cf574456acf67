// localsigma-bench-construct: what building a model costs, against one evaluation of it.
//
// Some models integrate themselves once, at construction: RoughDielectric fits its
// energy-compensation tables (docs/math.md §7.6: 1 − E_a and T_a at 16 Chebyshev nodes per side,
// each a visible-normal quadrature), Layered fits the coat's directional albedo and, with internal
// reflections, the returned light X(μ) (docs/layered.md), and Ctd fits L(μ) for its diffraction
// loss (docs/ctd.md §4.2; the EPD's Λ table is shared per p and built once per process, so the
// rows here measure the per-instance work only). This benchmark times each construction and one
// eval(i, o) of the object built, and prints the two side by side with their ratio: how many
// evaluations one construction costs. A renderer that builds materials per scene, not per ray,
// pays it once per material.
//
// Recommended invocation (a quiet machine, one pinned core, a Release build: benchmarks/CMakeLists.txt):
//   taskset -c 1 localsigma-bench-construct --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <localsigma/bsdf/ctd.hpp>
#include <localsigma/bsdf/dielectric.hpp>
#include <localsigma/bsdf/layered.hpp>
#include <localsigma/localsigma.hpp>

#include "bench_support.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

using namespace localsigma;

namespace {

using lsbench::Config;
/// 1024 fixed configurations in the upper hemisphere (cos θ ≥ 0.05); for the dielectric every
/// second o is mirrored below the surface (transmission).
constexpr std::uint64_t kConfigSeed = 0x636f6e73;

/// One model: how to build it, and whether its eval rows use transmission configurations.
struct Row {
    std::string name;
    std::function<void(benchmark::State&)> construct, eval;
};

template <class Make>
Row row(std::string name, Make make, bool transmission = false) {
    Row r;
    r.name = std::move(name);
    r.construct = [make](benchmark::State& state) {
        for (auto _ : state) {
            auto m = make();
            benchmark::DoNotOptimize(&m);
            benchmark::ClobberMemory();
        }
    };
    r.eval = [make, transmission](benchmark::State& state) {
        const auto m = make();
        const auto& c = lsbench::fixed_configs<kConfigSeed>();
        std::size_t k = 0;
        for (auto _ : state) {
            const Config& x = c[k & 1023];
            const Vec3<double> o = transmission && (k & 1) ? Vec3<double>(x.o.x, x.o.y, -x.o.z) : x.o;
            ++k;
            benchmark::DoNotOptimize(m.eval(x.i, o));
        }
    };
    return r;
}

std::vector<Row> rows() {
    using Dist = MicrofacetDistribution;
    const auto lambert = std::make_shared<const Lambert<double>>(Rgb<double>(0.5, 0.4, 0.3));
    const auto copper = std::make_shared<const Ggx<double>>(
        GgxDistribution<double>{0.2, 0.2}, Fresnel<double>::conductor({0.27, 0.68, 1.22}, {3.61, 2.63, 2.29}));
    std::vector<Row> r;
    r.push_back(row(
        "dielectric beckmann 0.2", [] { return RoughDielectric<double>(0.2, 1.5, Dist::beckmann); }, true));
    r.push_back(row(
        "dielectric ggx 0.2", [] { return RoughDielectric<double>(0.2, 1.5, Dist::ggx); }, true));
    r.push_back(row(
        "dielectric ggx 0.2, off",
        [] {
            return RoughDielectric<double>(0.2, 1.5, Dist::ggx, Masking::height_correlated, MultipleScattering::off);
        },
        true));
    r.push_back(row("coat over lambert", [lambert] { return Layered<double, Lambert<double>>(lambert, 0.1, 1.5); }));
    r.push_back(row("coat over ggx copper", [copper] { return Layered<double, Ggx<double>>(copper, 0.1, 1.5); }));
    r.push_back(row("coat over ggx copper, off", [copper] {
        return Layered<double, Ggx<double>>(copper, 0.1, 1.5, Rgb<double>(0), 0.0, false, InternalReflections::off);
    }));
    r.push_back(row("ctd glossy_plastic", [] { return Ctd<double>(ctd_presets::glossy_plastic<double>()); }));
    r.push_back(row("ctd polished_aluminium", [] { return Ctd<double>(ctd_presets::polished_aluminium<double>()); }));
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    const std::vector<Row> all = rows();
    for (const Row& r : all) {
        benchmark::RegisterBenchmark(("construct/" + r.name).c_str(), r.construct)->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("eval/" + r.name).c_str(), r.eval);
    }
    benchmark::Initialize(&argc, argv);
    // the per-process caches (the EPD's Λ tables) are built here, before anything is timed
    (void)Ctd<double>(ctd_presets::glossy_plastic<double>());
    (void)Ctd<double>(ctd_presets::polished_aluminium<double>());
    lsbench::CpuNsReporter rep;
    benchmark::RunSpecifiedBenchmarks(&rep);
    std::printf("\nconstruction against one eval (CPU time):\n");
    std::printf("  %-28s %14s %10s %14s\n", "model", "construct µs", "eval ns", "construct/eval");
    for (const Row& r : all) {
        const double c = rep.ns["construct/" + r.name], e = rep.ns["eval/" + r.name];
        if (c > 0 && e > 0) std::printf("  %-28s %14.3f %10.1f %14.1f\n", r.name.c_str(), c / 1e3, e, c / e);
    }
    return 0;
}

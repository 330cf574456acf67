// localsigma-bench-merl: ns per MERL table lookup (nearest, interpolated) and per local σ on the
// table (analytic, dual, finite differences), with the ratio σ/lookup printed side by side at
// the end (docs/merl.md). The table is a Beckmann α = 0.1 baked at start-up (≈ 0.3 s).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <localsigma/bsdf/merl.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

#include "bench_support.hpp"

using namespace localsigma;

namespace {

using lsbench::Config;
constexpr std::uint64_t kConfigSeed = 0x6d65726c;

const std::shared_ptr<const MerlTable<double>>& table() {
    static const auto t = std::make_shared<const MerlTable<double>>(bake_merl<double>(Beckmann<double>(0.1)));
    return t;
}

void lookup(benchmark::State& state, MerlLookup mode) {
    const MerlBsdf<double> m(table(), mode);
    const auto& c = lsbench::fixed_configs<kConfigSeed>();
    std::size_t k = 0;
    for (auto _ : state) {
        const Config& x = c[k++ & 1023];
        benchmark::DoNotOptimize(m.eval(x.i, x.o));
    }
}

void sigma(benchmark::State& state, Method method) {
    const MerlBsdf<double> m(table(), MerlLookup::interpolated);
    const auto& c = lsbench::fixed_configs<kConfigSeed>();
    std::size_t k = 0;
    for (auto _ : state) {
        const Config& x = c[k++ & 1023];
        benchmark::DoNotOptimize(local_sigma(m, x.i, x.o, method).sigma);
    }
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::RegisterBenchmark("lookup/nearest", lookup, MerlLookup::nearest);
    benchmark::RegisterBenchmark("lookup/interpolated", lookup, MerlLookup::interpolated);
    benchmark::RegisterBenchmark("sigma/analytic", sigma, Method::analytic);
    benchmark::RegisterBenchmark("sigma/dual", sigma, Method::dual);
    benchmark::RegisterBenchmark("sigma/finite_difference", sigma, Method::finite_difference);
    benchmark::Initialize(&argc, argv);
    (void)table();  // bake before timing
    lsbench::CpuNsReporter rep;
    benchmark::RunSpecifiedBenchmarks(&rep);
    const double li = rep.ns["lookup/interpolated"], ln = rep.ns["lookup/nearest"];
    std::printf("\nMERL table (Beckmann 0.1 baked), CPU ns per call:\n");
    std::printf("  lookup nearest %.1f, interpolated %.1f\n", ln, li);
    for (const char* m : {"analytic", "dual", "finite_difference"}) {
        const double s = rep.ns[std::string("sigma/") + m];
        std::printf("  sigma %-17s %8.1f ns  = %5.2f x interpolated lookup\n", m, s, li > 0 ? s / li : 0.0);
    }
    return 0;
}

// Shared by the small benchmarks (merl_cost.cpp, construction_cost.cpp): a fixed set of
// configurations and a console reporter that keeps each benchmark's CPU time per iteration.
#pragma once

#include <benchmark/benchmark.h>

#include <localsigma/core/vector.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace lsbench {

struct Config {
    localsigma::Vec3<double> i, o;
};

/// n configurations (i, o), both in the upper hemisphere with cos θ uniform in [0.05, 1] and φ
/// uniform, drawn by std::mt19937_64 from `seed`: the same set on every run and every machine.
inline std::vector<Config> hemisphere_configs(std::uint64_t seed, std::size_t n = 1024) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    auto dir = [&] {
        const double z = 0.05 + 0.95 * u(rng), phi = 6.283185307179586 * u(rng), r = std::sqrt(1 - z * z);
        return localsigma::Vec3<double>(r * std::cos(phi), r * std::sin(phi), z);
    };
    std::vector<Config> v;
    while (v.size() < n) {
        const localsigma::Vec3<double> i = dir();
        v.push_back({i, dir()});
    }
    return v;
}

/// hemisphere_configs(Seed), built once per process (so a benchmark's loop only reads it).
template <std::uint64_t Seed>
const std::vector<Config>& fixed_configs() {
    static const std::vector<Config> c = hemisphere_configs(Seed);
    return c;
}

/// The console output, plus ns[name]: CPU ns per iteration of each benchmark, the median of the
/// repetitions when there are some, else the single run (whatever the benchmark's display unit).
class CpuNsReporter : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        benchmark::ConsoleReporter::ReportRuns(runs);
        for (const auto& r : runs)
            if (r.run_type == Run::RT_Iteration || r.aggregate_name == "median")
                ns[r.run_name.function_name] =
                    r.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(r.time_unit) * 1e9;
    }
    std::map<std::string, double> ns;
};

}  // namespace lsbench

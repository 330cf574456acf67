// localsigma-bench-python-baseline: the C++ loop that localsigma's Python module runs for
// Material.local_sigma (python/localsigma_module.cpp, local_sigma_batch), here without Python:
// the same material text, the same directions (read from a file the driver writes), the same
// stores into six result arrays. benchmarks/python_sigma.py runs it next to the module and
// prints both times and their ratio (docs/python.md, "Speed").
//
// Usage: localsigma-bench-python-baseline CONFIGS.bin MATERIAL_JSON [METHOD] [Google Benchmark flags]
//   CONFIGS.bin: int64 n, then n x 3 float64 wi, then n x 3 float64 wo (little-endian).
#include <localsigma/io/material_json.hpp>
#include <localsigma/localsigma.hpp>

#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

namespace ls = localsigma;

struct Configs {
    std::vector<double> wi, wo;
    std::int64_t n = 0;
};

Configs read_configs(const std::string& path) {
    Configs c;
    std::ifstream in(path, std::ios::binary);
    if (!in.read(reinterpret_cast<char*>(&c.n), sizeof c.n) || c.n <= 0 || c.n > (std::int64_t(1) << 28))
        throw std::runtime_error(path + ": expected an int64 row count in (0, 2^28]");
    c.wi.resize(std::size_t(c.n) * 3);
    c.wo.resize(std::size_t(c.n) * 3);
    if (!in.read(reinterpret_cast<char*>(c.wi.data()), std::streamsize(c.wi.size() * sizeof(double))) ||
        !in.read(reinterpret_cast<char*>(c.wo.data()), std::streamsize(c.wo.size() * sizeof(double))))
        throw std::runtime_error(path + ": truncated");
    return c;
}

ls::Method method_of(const std::string& s) {
    if (s == "best") return ls::best_method<ls::AnyBsdf<double>>();
    if (s == "analytic") return ls::Method::analytic;
    if (s == "dual") return ls::Method::dual;
    if (s == "finite_difference") return ls::Method::finite_difference;
    throw std::runtime_error("unknown method " + s);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::cerr << "usage: localsigma-bench-python-baseline CONFIGS.bin MATERIAL_JSON [METHOD] [benchmark flags]\n";
        return 2;
    }
    Configs c;
    ls::AnyBsdf<double> model;
    ls::Method method = ls::best_method<ls::AnyBsdf<double>>();
    int first_flag = 3;
    try {
        c = read_configs(argv[1]);
        model = ls::parse_material(std::string_view(argv[2]));
        if (argc > 3 && std::string(argv[3]).rfind("--", 0) != 0) {
            method = method_of(argv[3]);
            first_flag = 4;
        }
    } catch (const std::exception& e) {
        std::cerr << "localsigma-bench-python-baseline: " << e.what() << "\n";
        return 2;
    }
    const ls::CheckedSigmaOptions opt = ls::SigmaOptions{}.checked();
    const std::size_t n = std::size_t(c.n);
    std::vector<double> sigma(n), raw(n), k(n), ln_k(n), t(n);
    std::vector<std::uint8_t> status(n);

    benchmark::RegisterBenchmark("cpp_local_sigma_loop", [&](benchmark::State& state) {
        for (auto _ : state) {
            const double *pi = c.wi.data(), *po = c.wo.data();
            for (std::size_t r = 0; r < n; ++r) {
                const ls::LocalSigma s =
                    ls::local_sigma(model, ls::Vec3<double>(pi[3 * r], pi[3 * r + 1], pi[3 * r + 2]),
                                    ls::Vec3<double>(po[3 * r], po[3 * r + 1], po[3 * r + 2]), method, opt);
                sigma[r] = s.sigma;
                raw[r] = s.sigma2_raw;
                k[r] = s.k;
                ln_k[r] = s.ln_k;
                t[r] = s.t;
                status[r] = static_cast<std::uint8_t>(s.status);
            }
            benchmark::DoNotOptimize(sigma.data());
            benchmark::ClobberMemory();
        }
        state.SetItemsProcessed(state.iterations() * std::int64_t(n));
    })->Unit(benchmark::kMillisecond);

    // Google Benchmark sees the program name and the flags after the positional arguments.
    std::vector<char*> args{argv[0]};
    for (int a = first_flag; a < argc; ++a) args.push_back(argv[a]);
    int bargc = int(args.size());
    benchmark::Initialize(&bargc, args.data());
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    // a checksum, so that the stores cannot be dropped and the driver can compare with the module
    double sum = 0;
    for (std::size_t r = 0; r < n; ++r) sum += sigma[r];
    std::printf("checksum_sigma %.17g\n", sum);
    return 0;
}

// localsigma — cost of local σ relative to one BSDF evaluation.
//
// For each model (Lambert, Beckmann with conductor Fresnel and height-correlated masking, GGX
// with dielectric Fresnel, the bare Beckmann NDF, a Lambert + Beckmann mixture and the same
// Beckmann behind AnyBsdf; the CTD preset glossy_plastic — EPD, diffraction and
// plastic diffuse — and a rough dielectric coat over the copper Beckmann, with and without
// internal reflections, and a coated plastic, with and without) this measures the CPU
// time of one `eval(i, o)` in double and of one
// `local_sigma` with each method (analytic, dual, finite_difference) on the default
// SigmaOptions (difference slice, slope measure). Every benchmark cycles through the same fixed
// array of kConfigs random valid configurations (fixed seed), so that branch prediction and
// caching see realistic inputs and nothing can be constant-folded (the CTD and coat rows use
// their own array, drawn from the same stream, so that the core rows' configurations are those
// of the earlier measurements). After the run a table of
// σ-cost / eval-cost with PASS/MISS against the targets (analytic ≤ 1.3×, dual ≤ 2×,
// finite_difference ≤ 3×) is printed. docs/performance.md has the measured figures.
//
// Recommended invocation (a quiet machine, one pinned core):
//   taskset -c 1 localsigma-bench-sigma --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// With repetitions the table is printed twice, from the median and from the minimum of the
// repetitions; without, from the single run. LOCALSIGMA_BENCH_ITERATIONS=N fixes the iteration
// count (for benchmarks/callgrind_counts.sh).
#include <benchmark/benchmark.h>

#include <localsigma/bsdf/ctd.hpp>
#include <localsigma/bsdf/layered.hpp>
#include <localsigma/localsigma.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace ls = localsigma;

namespace {

/// Number of configurations cycled through (a power of two: the index wraps with a mask).
constexpr std::size_t kConfigs = 1024;
static_assert((kConfigs & (kConfigs - 1)) == 0);
constexpr std::uint64_t kSeed = 0x10ca15164aULL;
/// Directions closer to the horizon than this (z below) are not drawn.
constexpr double kMinCos = 0.02;

struct Config {
    ls::Vec3<double> i, o;
};

/// splitmix64 (Steele, Lea, Flood 2014): the same stream with every standard library.
class SplitMix64 {
public:
    explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, 1).
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

private:
    std::uint64_t state_;
};

/// Uniform on the upper hemisphere (z uniform in [0, 1), by Archimedes).
ls::Vec3<double> uniform_hemisphere(double u1, double u2) {
    const double z = u1;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = 2.0 * std::numbers::pi * u2;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

// ---- the models -----------------------------------------------------------------------------

/// Copper, complex IOR at ~(650, 550, 450) nm (the usual RGB values of pbrt/Mitsuba scenes).
ls::Fresnel<double> copper() {
    return ls::Fresnel<double>::conductor(ls::Rgb<double>(0.200, 0.924, 1.102), ls::Rgb<double>(3.912, 2.452, 2.142));
}

struct Models {
    ls::Lambert<double> lambert{ls::Rgb<double>(0.6, 0.5, 0.4)};
    ls::Beckmann<double> beckmann{0.3, copper(), ls::Masking::height_correlated};
    ls::Ggx<double> ggx{0.2, ls::Fresnel<double>::dielectric(1.5), ls::Masking::height_correlated};
    ls::BeckmannNdf<double> beckmann_ndf{0.3};
    ls::Mixture<double> mixture{{{0.4, ls::Lobe<double>(ls::Lambert<double>(ls::Rgb<double>(0.6, 0.5, 0.4)))},
                                 {0.6, ls::Lobe<double>(ls::Beckmann<double>(0.3, copper()))}}};
    ls::AnyBsdf<double> any_beckmann{ls::Beckmann<double>(0.3, copper(), ls::Masking::height_correlated)};
    // CTD and Layered (docs/ctd.md, docs/layered.md)
    /// CTD preset glossy_plastic: EPD β = 0.08, p = 0.8, dielectric η = 1.5, diffraction σs = 4 nm,
    /// b = 1.5 µm, c = 3, plastic diffuse ρd = (0.6, 0.08, 0.05).
    ls::Ctd<double> ctd{ls::ctd_presets::glossy_plastic<double>()};
    /// A Beckmann coat α = 0.05, η = 1.5, absorption (0.2, 0.4, 0.8) × thickness 0.5, over the
    /// copper Beckmann α = 0.3 above.
    ls::Layered<double, ls::Beckmann<double>> coat{
        std::make_shared<const ls::Beckmann<double>>(0.3, copper(), ls::Masking::height_correlated), 0.05, 1.5,
        ls::Rgb<double>(0.2, 0.4, 0.8), 0.5};
    /// The same coat in the single-scattering form (internal reflections dropped).
    ls::Layered<double, ls::Beckmann<double>> coat_single{
        std::make_shared<const ls::Beckmann<double>>(0.3, copper(), ls::Masking::height_correlated),
        0.05,
        1.5,
        ls::Rgb<double>(0.2, 0.4, 0.8),
        0.5,
        false,
        ls::InternalReflections::off};
    /// Coated plastic: a Beckmann coat α = 0.1, η = 1.5 over Lambert (0.8, 0.3, 0.2), with internal
    /// reflections (the default: the exact series over a Lambertian) and without.
    ls::Layered<double, ls::Lambert<double>> plastic{
        std::make_shared<const ls::Lambert<double>>(ls::Rgb<double>(0.8, 0.3, 0.2)), 0.1, 1.5};
    ls::Layered<double, ls::Lambert<double>> plastic_single{
        std::make_shared<const ls::Lambert<double>>(ls::Rgb<double>(0.8, 0.3, 0.2)),
        0.1,
        1.5,
        ls::Rgb<double>(0.0),
        0.0,
        false,
        ls::InternalReflections::off};
};

const Models& models() {
    static const Models m;
    return m;
}

constexpr std::array<ls::Method, 3> kMethods{ls::Method::analytic, ls::Method::dual, ls::Method::finite_difference};

/// A configuration is kept when every model has f > 0 there and every method of every model
/// returns a fitted σ (status ok or clamped): the benchmark then times the fitting path.
template <class M>
bool valid_for(const M& model, const Config& c) {
    const ls::Rgb<double> f = model.eval(c.i, c.o);
    if (!(f.x + f.y + f.z > std::numeric_limits<double>::min())) return false;
    for (const ls::Method method : kMethods)
        if (!ls::local_sigma(model, c.i, c.o, method).ok()) return false;
    return true;
}

struct ConfigSet {
    std::vector<Config> configs;
    std::size_t rejected = 0;
};

/// kConfigs draws from the seeded stream that pass `keep`.
template <class Keep>
ConfigSet draw_configs(Keep&& keep) {
    ConfigSet s;
    SplitMix64 rng(kSeed);
    s.configs.reserve(kConfigs);
    while (s.configs.size() < kConfigs) {
        const double a = rng.uniform(), b = rng.uniform(), c = rng.uniform(), d = rng.uniform();
        const Config cfg{uniform_hemisphere(a, b), uniform_hemisphere(c, d)};
        if (cfg.i.z >= kMinCos && cfg.o.z >= kMinCos && keep(cfg))
            s.configs.push_back(cfg);
        else
            ++s.rejected;
    }
    return s;
}

/// The configurations of the core models (Lambert … AnyBsdf).
const ConfigSet& config_set() {
    static const ConfigSet set = draw_configs([](const Config& cfg) {
        const Models& m = models();
        return valid_for(m.lambert, cfg) && valid_for(m.beckmann, cfg) && valid_for(m.ggx, cfg) &&
               valid_for(m.beckmann_ndf, cfg) && valid_for(m.mixture, cfg) && valid_for(m.any_beckmann, cfg);
    });
    return set;
}

/// The configurations of the coated-plastic rows (both forms): the same stream, filtered by them.
const ConfigSet& config_set_plastic();

/// The configurations of the CTD and coat rows: the same stream, filtered by those two models
/// (a separate array, so that adding them did not change the core rows' inputs).
const ConfigSet& config_set_issue3() {
    static const ConfigSet set = draw_configs([](const Config& cfg) {
        const Models& m = models();
        return valid_for(m.ctd, cfg) && valid_for(m.coat, cfg);
    });
    return set;
}

const ConfigSet& config_set_plastic() {
    static const ConfigSet set = draw_configs([](const Config& cfg) {
        const Models& m = models();
        return valid_for(m.plastic, cfg) && valid_for(m.plastic_single, cfg);
    });
    return set;
}

/// The rows of the tables, in table order: f(name, model, configuration set) for each.
template <class F>
void for_each_model(F&& f) {
    const Models& m = models();
    f("Lambert", m.lambert, config_set());
    f("Beckmann", m.beckmann, config_set());
    f("Ggx", m.ggx, config_set());
    f("BeckmannNdf", m.beckmann_ndf, config_set());
    f("Mixture", m.mixture, config_set());
    f("AnyBsdf", m.any_beckmann, config_set());
    f("CtdPlastic", m.ctd, config_set_issue3());
    f("CoatOnCopper", m.coat, config_set_issue3());
    f("CoatCuSingle", m.coat_single, config_set_issue3());
    f("CoatPlastic", m.plastic, config_set_plastic());
    f("CoatPlSingle", m.plastic_single, config_set_plastic());
}

// ---- the benchmarks -------------------------------------------------------------------------

/// Hide a pointer's value from the optimiser (so that what it points to is run-time data).
/// Not benchmark::DoNotOptimize(p): with GCC 12 at -O3, libbenchmark 1.7.1's "+m,r" constraint
/// for pointer-sized lvalues lost the pointer here (the loop read through a null pointer).
template <class T>
T* opaque(T* p) {
    __asm__ __volatile__("" : "+r"(p));
    return p;
}

/// The loop alone: fetch a configuration and hand it to DoNotOptimize.
void bench_overhead(benchmark::State& state) {
    const Config* cfg = opaque(config_set().configs.data());
    std::size_t k = 0;
    for (auto _ : state) {
        Config c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        benchmark::DoNotOptimize(c);
    }
}

template <class M>
void bench_eval(benchmark::State& state, const M* model, const ConfigSet* set) {
    const Config* cfg = opaque(set->configs.data());
    model = opaque(model);  // the model is data, not a compile-time constant
    std::size_t k = 0;
    for (auto _ : state) {
        const Config& c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        ls::Rgb<double> f = model->eval(c.i, c.o);
        benchmark::DoNotOptimize(f);
    }
}

template <ls::Method Method, class M>
void bench_sigma(benchmark::State& state, const M* model, const ConfigSet* set) {
    const Config* cfg = opaque(set->configs.data());
    model = opaque(model);
    ls::SigmaOptions opt{};  // the defaults, but read at run time as a caller's options would be
    benchmark::DoNotOptimize(opt);
    std::size_t k = 0;
    for (auto _ : state) {
        const Config& c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        ls::LocalSigma r = ls::local_sigma(*model, c.i, c.o, Method, opt);
        benchmark::DoNotOptimize(r);
    }
}

/// local_sigma<Method> with options validated once outside the loop (SigmaOptions::checked()).
template <ls::Method Method, class M>
void bench_sigma_checked(benchmark::State& state, const M* model, const ConfigSet* set) {
    const Config* cfg = opaque(set->configs.data());
    model = opaque(model);
    ls::SigmaOptions opt{};
    benchmark::DoNotOptimize(opt);
    const ls::CheckedSigmaOptions checked = opt.checked();
    std::size_t k = 0;
    for (auto _ : state) {
        const Config& c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        ls::LocalSigma r = ls::local_sigma<Method>(*model, c.i, c.o, checked);
        benchmark::DoNotOptimize(r);
    }
}

const char* method_key(ls::Method m) {
    switch (m) {
        case ls::Method::analytic:
            return "analytic";
        case ls::Method::dual:
            return "dual";
        case ls::Method::finite_difference:
            return "fd";
    }
    return "?";
}

/// The registered model names, in table order.
std::vector<std::string>& model_names() {
    static std::vector<std::string> names;
    return names;
}

/// ns per call, and the "min" aggregate next to mean/median/stddev/cv when repeated. With
/// LOCALSIGMA_BENCH_ITERATIONS=N in the environment every benchmark runs exactly N iterations
/// (one run, no calibration): what benchmarks/callgrind_counts.sh needs to count instructions.
benchmark::internal::Benchmark* configure(benchmark::internal::Benchmark* b) {
    b->Unit(benchmark::kNanosecond)->ComputeStatistics("min", [](const std::vector<double>& v) {
        return *std::min_element(v.begin(), v.end());
    });
    if (const char* n = std::getenv("LOCALSIGMA_BENCH_ITERATIONS")) {
        const long long iterations = std::atoll(n);
        if (iterations > 0) b->Iterations(iterations);
    }
    return b;
}

/// Registers the four cells of one table row, in this order: "<prefix>eval/<row>" running
/// eval(state), then "<prefix><method key>/<row>" for the methods of kMethods running
/// sigma(state, std::integral_constant<ls::Method, method>{}).
template <class Eval, class Sigma>
void register_row(const std::string& prefix, const std::string& row, Eval eval, Sigma sigma) {
    configure(benchmark::RegisterBenchmark((prefix + "eval/" + row).c_str(), eval));
    [&]<std::size_t... K>(std::index_sequence<K...>) {
        (configure(benchmark::RegisterBenchmark(
             (prefix + method_key(kMethods[K]) + "/" + row).c_str(),
             [sigma](benchmark::State& s) { sigma(s, std::integral_constant<ls::Method, kMethods[K]>{}); })),
         ...);
    }
    (std::make_index_sequence<kMethods.size()>{});
}

template <class M>
void register_model(const std::string& name, const M& model, const ConfigSet& set = config_set()) {
    model_names().push_back(name);
    const M* p = &model;
    const ConfigSet* cs = &set;
    register_row(
        "", name, [p, cs](benchmark::State& s) { bench_eval(s, p, cs); },
        [p, cs](benchmark::State& s, auto method) { bench_sigma<decltype(method)::value>(s, p, cs); });
}

// ---- fused f + σ (eval_with_sigma) against eval alone, double and float ----------------------

/// The four models of the fused cells in float (the same parameter values, rounded to float).
struct FloatModels {
    ls::Beckmann<float> beckmann{0.3f, copper_f(), ls::Masking::height_correlated};
    ls::Ggx<float> ggx{0.2f, ls::Fresnel<float>::dielectric(1.5f), ls::Masking::height_correlated};
    ls::Ctd<float> ctd{ls::ctd_presets::glossy_plastic<float>()};
    ls::Layered<float, ls::Beckmann<float>> coat{
        std::make_shared<const ls::Beckmann<float>>(0.3f, copper_f(), ls::Masking::height_correlated), 0.05f, 1.5f,
        ls::Rgb<float>(0.2f, 0.4f, 0.8f), 0.5f};
    // the lean rows' other models (the same parameters as their double rows)
    ls::BeckmannNdf<float> beckmann_ndf{0.3f};
    ls::Mixture<float> mixture{{{0.4f, ls::Lobe<float>(ls::Lambert<float>(ls::Rgb<float>(0.6f, 0.5f, 0.4f)))},
                                {0.6f, ls::Lobe<float>(ls::Beckmann<float>(0.3f, copper_f()))}}};
    ls::AnyBsdf<float> any_beckmann{ls::Beckmann<float>(0.3f, copper_f(), ls::Masking::height_correlated)};
    ls::RoughDielectric<float> glass{0.2f, 1.5f, ls::MicrofacetDistribution::ggx};
    static ls::Fresnel<float> copper_f() {
        return ls::Fresnel<float>::conductor(ls::Rgb<float>(0.200f, 0.924f, 1.102f),
                                             ls::Rgb<float>(3.912f, 2.452f, 2.142f));
    }
};

const FloatModels& float_models() {
    static const FloatModels m;
    return m;
}

struct ConfigF {
    ls::Vec3<float> i, o;
};

/// A configuration set's directions rounded to float (what a float renderer passes).
const std::vector<ConfigF>& float_configs(const ConfigSet& set) {
    static std::map<const ConfigSet*, std::vector<ConfigF>> cache;
    auto& v = cache[&set];
    if (v.empty())
        for (const Config& c : set.configs) v.push_back({ls::vec_cast<float>(c.i), ls::vec_cast<float>(c.o)});
    return v;
}

/// eval alone, on directions of the scalar R (the model's own scalar for a float renderer).
template <class M, class C>
void bench_eval_of(benchmark::State& state, const M* model, const std::vector<C>* set) {
    const C* cfg = opaque(set->data());
    model = opaque(model);
    std::size_t k = 0;
    for (auto _ : state) {
        const C& c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        auto f = model->eval(c.i, c.o);
        benchmark::DoNotOptimize(f);
    }
}

/// eval_with_sigma<Method>: f and σ from one call.
template <ls::Method Method, class M, class C>
void bench_fused(benchmark::State& state, const M* model, const std::vector<C>* set) {
    const C* cfg = opaque(set->data());
    model = opaque(model);
    ls::SigmaOptions opt{};
    benchmark::DoNotOptimize(opt);
    const ls::CheckedSigmaOptions checked = opt.checked();  // validated once, as a renderer would
    std::size_t k = 0;
    for (auto _ : state) {
        const C& c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        auto r = ls::eval_with_sigma<Method>(*model, c.i, c.o, checked);
        benchmark::DoNotOptimize(r);
    }
}

/// The fused rows, "<model>/<scalar>", in table order.
std::vector<std::string>& fused_names() {
    static std::vector<std::string> names;
    return names;
}

template <class M, class C>
void register_fused(const std::string& row, const M& model, const std::vector<C>& set) {
    fused_names().push_back(row);
    const M* p = &model;
    const std::vector<C>* cs = &set;
    register_row(
        "fused-", row, [p, cs](benchmark::State& s) { bench_eval_of(s, p, cs); },
        [p, cs](benchmark::State& s, auto method) { bench_fused<decltype(method)::value>(s, p, cs); });
}

// ---- the lean forms: σ alone and the unit entry (assume_unit), analytic ----------------------

/// eval_with_sigma_only<analytic>(assume_unit, …) (fused = true) or local_sigma_only (σ alone):
/// the closed forms where the model has them (SliceDerivativeBsdf), no k, no normalisation.
template <bool fused, class M, class C>
void bench_lean(benchmark::State& state, const M* model, const std::vector<C>* set, bool incident = false) {
    const C* cfg = opaque(set->data());
    model = opaque(model);
    ls::SigmaOptions opt{};
    if (incident) opt.slice = ls::Slice::incident;  // what the HSLT renderer asks (i held)
    benchmark::DoNotOptimize(opt);
    const ls::CheckedSigmaOptions checked = opt.checked();
    std::size_t k = 0;
    for (auto _ : state) {
        const C& c = cfg[k];
        k = (k + 1) & (kConfigs - 1);
        if constexpr (fused) {
            auto r = ls::eval_with_sigma_only<ls::Method::analytic>(ls::assume_unit, *model, c.i, c.o, checked);
            benchmark::DoNotOptimize(r);
        } else {
            auto r = ls::local_sigma_only<ls::Method::analytic>(ls::assume_unit, *model, c.i, c.o, checked);
            benchmark::DoNotOptimize(r);
        }
    }
}

/// The lean rows, "<model>/<scalar>", in table order (each also has its fused-eval cell).
std::vector<std::string>& lean_names() {
    static std::vector<std::string> names;
    return names;
}

template <class M, class C>
void register_lean(const std::string& row, const M& model, const std::vector<C>& set, bool with_eval) {
    lean_names().push_back(row);
    const M* p = &model;
    const std::vector<C>* cs = &set;
    if (with_eval)
        configure(benchmark::RegisterBenchmark(("fused-eval/" + row).c_str(),
                                               [p, cs](benchmark::State& s) { bench_eval_of(s, p, cs); }));
    configure(benchmark::RegisterBenchmark(("lean-fused/" + row).c_str(),
                                           [p, cs](benchmark::State& s) { bench_lean<true>(s, p, cs); }));
    configure(benchmark::RegisterBenchmark(("lean-sigma/" + row).c_str(),
                                           [p, cs](benchmark::State& s) { bench_lean<false>(s, p, cs); }));
    configure(benchmark::RegisterBenchmark(("lean-incident/" + row).c_str(),
                                           [p, cs](benchmark::State& s) { bench_lean<true>(s, p, cs, true); }));
}

/// The goal of the lean fused call: ≤ 1.6× one eval for GGX, ≤ 1.3× for the others.
double lean_target(const std::string& row) { return row.rfind("Ggx", 0) == 0 ? 1.6 : 1.3; }

// ---- the summary ----------------------------------------------------------------------------

/// The console reporter, also collecting the CPU time per call (ns) of every benchmark: with
/// repetitions the "median" and "min" aggregates, without them the single run (used for both).
/// CPU time, not real time: the benchmark is single-threaded, so on an idle machine the two are
/// equal, and on a shared one real time also counts the time the thread waited for a core.
class SummaryReporter : public benchmark::ConsoleReporter {
public:
    SummaryReporter() : benchmark::ConsoleReporter(OO_Tabular) {}

    void ReportRuns(const std::vector<Run>& runs) override {
        benchmark::ConsoleReporter::ReportRuns(runs);
        for (const Run& r : runs) {
            if (r.error_occurred) continue;
            const std::string& name = r.run_name.function_name;
            if (r.run_type == Run::RT_Aggregate) {
                repetitions_ = std::max<std::int64_t>(repetitions_, r.repetitions);
                if (r.aggregate_unit == benchmark::kPercentage)
                    stats_[r.aggregate_name][name] = r.cpu_accumulated_time;  // a ratio (cv), not a time
                else
                    stats_[r.aggregate_name][name] = r.GetAdjustedCPUTime() * ns_per_unit(r.time_unit);
            } else {
                single_[name] = r.GetAdjustedCPUTime() * ns_per_unit(r.time_unit);
            }
        }
    }

    /// ns per call by statistic ("median" or "min"), NaN when the benchmark did not run.
    double ns(const std::string& stat, const std::string& name) const {
        if (const auto s = stats_.find(stat); s != stats_.end())
            if (const auto it = s->second.find(name); it != s->second.end()) return it->second;
        if (const auto it = single_.find(name); it != single_.end() && repetitions_ <= 1) return it->second;
        return std::numeric_limits<double>::quiet_NaN();
    }
    /// Coefficient of variation over the repetitions (NaN without repetitions).
    double cv(const std::string& name) const { return repetitions_ > 1 ? ns("cv", name) : std::nan(""); }
    std::int64_t repetitions() const { return repetitions_; }

private:
    static double ns_per_unit(benchmark::TimeUnit u) {
        switch (u) {
            case benchmark::kNanosecond:
                return 1;
            case benchmark::kMicrosecond:
                return 1e3;
            case benchmark::kMillisecond:
                return 1e6;
            case benchmark::kSecond:
                return 1e9;
        }
        return 1;
    }
    std::map<std::string, std::map<std::string, double>> stats_;
    std::map<std::string, double> single_;
    std::int64_t repetitions_ = 0;
};

double target_of(ls::Method m) {
    switch (m) {
        case ls::Method::analytic:
            return 1.3;
        case ls::Method::dual:
            return 2.0;
        case ls::Method::finite_difference:
            return 3.0;
    }
    return 0;
}

/// One " ns (ratio× PASS|MISS) |" cell: the method's ns s against eval's e, PASS where the ratio
/// is within target_of(method) (counted in pass/miss); "-" where either time is missing.
void print_ratio_cell(double s, double e, ls::Method method, int& pass, int& miss) {
    char cell[64];
    if (!std::isfinite(s) || !std::isfinite(e)) {
        std::snprintf(cell, sizeof cell, "-");
    } else {
        const double ratio = s / e;
        const bool ok = ratio <= target_of(method);
        (ok ? pass : miss)++;
        std::snprintf(cell, sizeof cell, "%8.2f (%6.2fx %s)", s, ratio, ok ? "PASS" : "MISS");
    }
    std::printf(" %-24s |", cell);
}

/// Max relative deviation of σ(dual) and σ(fd) from σ(analytic) over the configurations: a
/// check that the three timed paths compute the same thing.
template <class M>
void print_agreement(const std::string& name, const M& model, const ConfigSet& set = config_set()) {
    double dual_dev = 0, fd_dev = 0;
    for (const Config& c : set.configs) {
        const double sa = ls::local_sigma(model, c.i, c.o, ls::Method::analytic).sigma;
        const double sd = ls::local_sigma(model, c.i, c.o, ls::Method::dual).sigma;
        const double sf = ls::local_sigma(model, c.i, c.o, ls::Method::finite_difference).sigma;
        dual_dev = std::max(dual_dev, std::abs(sd / sa - 1));
        fd_dev = std::max(fd_dev, std::abs(sf / sa - 1));
    }
    std::printf("  %-13s max |sigma_dual/sigma_analytic - 1| = %.1e   max |sigma_fd/sigma_analytic - 1| = %.1e\n",
                name.c_str(), dual_dev, fd_dev);
}

/// The table `model | eval ns | analytic ns (x) | dual ns (x) | fd ns (x)` for one statistic.
void print_table(const SummaryReporter& rep, const std::string& stat) {
    std::printf("| %-13s | %8s | %-24s | %-24s | %-24s |\n", "model", "eval ns", "analytic ns (x)", "dual ns (x)",
                "fd ns (x)");
    std::printf("|%s|%s:|%s|%s|%s|\n", std::string(15, '-').c_str(), std::string(9, '-').c_str(),
                std::string(26, '-').c_str(), std::string(26, '-').c_str(), std::string(26, '-').c_str());
    int pass = 0, miss = 0;
    for (const std::string& model : model_names()) {
        const double e = rep.ns(stat, "eval/" + model);
        bool any = std::isfinite(e);
        for (const ls::Method method : kMethods)
            any = any || std::isfinite(rep.ns(stat, std::string(method_key(method)) + "/" + model));
        if (!any) continue;  // filtered out
        if (std::isfinite(e))
            std::printf("| %-13s | %8.2f |", model.c_str(), e);
        else
            std::printf("| %-13s | %8s |", model.c_str(), "-");
        for (const ls::Method method : kMethods)
            print_ratio_cell(rep.ns(stat, std::string(method_key(method)) + "/" + model), e, method, pass, miss);
        std::printf("\n");
    }
    std::printf("%d PASS, %d MISS\n", pass, miss);
}

/// The fused table: per model, double and float side by side, eval ns and
/// eval_with_sigma ns (× eval) for each method, PASS/MISS against the same targets.
void print_fused_table(const SummaryReporter& rep, const std::string& stat) {
    std::printf("| %-20s | %8s | %-24s | %-24s | %-24s |\n", "model/scalar", "eval ns", "fused analytic ns (x)",
                "fused dual ns (x)", "fused fd ns (x)");
    std::printf("|%s|%s:|%s|%s|%s|\n", std::string(22, '-').c_str(), std::string(9, '-').c_str(),
                std::string(26, '-').c_str(), std::string(26, '-').c_str(), std::string(26, '-').c_str());
    int pass = 0, miss = 0;
    for (const std::string& row : fused_names()) {
        const double e = rep.ns(stat, "fused-eval/" + row);
        if (!std::isfinite(e)) continue;
        std::printf("| %-20s | %8.2f |", row.c_str(), e);
        for (const ls::Method method : kMethods)  // e is finite here
            print_ratio_cell(rep.ns(stat, "fused-" + std::string(method_key(method)) + "/" + row), e, method, pass,
                             miss);
        std::printf("\n");
    }
    std::printf("%d PASS, %d MISS\n", pass, miss);
}

/// The lean table: eval, the fused call (eval_with_sigma<analytic>), the lean fused call
/// (eval_with_sigma_only<analytic>, assume_unit) and σ alone (local_sigma_only), × eval; the
/// last column is the lean fused call on the incident slice (the HSLT renderer's options).
void print_lean_table(const SummaryReporter& rep, const std::string& stat) {
    std::printf("| %-20s | %8s | %-18s | %-26s | %-18s | %-18s |\n", "model/scalar", "eval ns", "fused ns (x)",
                "lean fused ns (x, goal)", "sigma alone ns (x)", "incident slice (x)");
    std::printf("|%s|%s:|%s|%s|%s|%s|\n", std::string(22, '-').c_str(), std::string(9, '-').c_str(),
                std::string(20, '-').c_str(), std::string(28, '-').c_str(), std::string(20, '-').c_str(),
                std::string(20, '-').c_str());
    int pass = 0, miss = 0;
    for (const std::string& row : lean_names()) {
        const double e = rep.ns(stat, "fused-eval/" + row);
        if (!std::isfinite(e)) continue;
        const double fu = rep.ns(stat, "fused-analytic/" + row), le = rep.ns(stat, "lean-fused/" + row),
                     so = rep.ns(stat, "lean-sigma/" + row), in = rep.ns(stat, "lean-incident/" + row);
        // the fixed cost (Lambert) and the models without a goal of their own
        const bool is_lambert = !(row.rfind("Beckmann/", 0) == 0 || row.rfind("Ggx", 0) == 0 ||
                                  row.rfind("Ctd", 0) == 0 || row.rfind("CoatOnCopper", 0) == 0);
        const bool ok = le / e <= lean_target(row);
        if (!is_lambert) (ok ? pass : miss)++;
        char fused_cell[64] = "-";
        if (std::isfinite(fu)) std::snprintf(fused_cell, sizeof fused_cell, "%8.2f (%5.2fx)", fu, fu / e);
        std::printf("| %-20s | %8.2f | %-18s | %8.2f (%5.2fx %-4s %3.1f) | %8.2f (%5.2fx) | %8.2f (%5.2fx) |\n",
                    row.c_str(), e, fused_cell, le, le / e, is_lambert ? "" : (ok ? "PASS" : "MISS"), lean_target(row),
                    so, so / e, in, in / e);
    }
    std::printf("%d PASS, %d MISS\n", pass, miss);
}

void print_summary(const SummaryReporter& rep) {
    const ConfigSet& set = config_set();
    const bool repeated = rep.repetitions() > 1;
    std::printf("\nlocalsigma: local_sigma cost relative to one eval(i, o) (double)\n");
    std::printf(
        "  default SigmaOptions (difference slice, slope measure); %zu configurations "
        "(seed 0x%llx, %zu draws rejected) cycled\n",
        set.configs.size(), static_cast<unsigned long long>(kSeed), set.rejected);
    std::printf(
        "  CtdPlastic (CTD glossy_plastic: diffraction + diffuse) and CoatOnCopper (coat a 0.05, eta 1.5\n"
        "  over the copper Beckmann; CoatCuSingle: the same without internal reflections): their own %zu\n"
        "  configurations (same seed, %zu draws rejected); CoatPlastic, CoatPlSingle (coat a 0.1, eta 1.5\n  over "
        "Lambert, with and without): %zu\n"
        "  (%zu rejected)\n",
        config_set_issue3().configs.size(), config_set_issue3().rejected, config_set_plastic().configs.size(),
        config_set_plastic().rejected);
    std::printf("  targets: analytic <= %.1fx, dual <= %.1fx, finite_difference <= %.1fx one eval\n",
                target_of(ls::Method::analytic), target_of(ls::Method::dual), target_of(ls::Method::finite_difference));
    const std::string primary = repeated ? "median" : "single";
    const double loop = rep.ns(primary == "single" ? "median" : primary, "overhead/loop");
    if (std::isfinite(loop))
        std::printf("  loop overhead (fetch a configuration): %.2f ns, included in every cell\n", loop);

    if (repeated) {
        std::printf("\nCPU time per call, median of %lld repetitions:\n\n", static_cast<long long>(rep.repetitions()));
        print_table(rep, "median");
        double worst = 0;
        std::string worst_name;
        for (const std::string& model : model_names())
            for (const char* key : {"eval", "analytic", "dual", "fd"}) {
                const std::string n = std::string(key) + "/" + model;
                if (const double c = rep.cv(n); std::isfinite(c) && c > worst) {
                    worst = c;
                    worst_name = n;
                }
            }
        if (!worst_name.empty())
            std::printf("largest coefficient of variation over the repetitions: %.1f%% (%s)\n", 100 * worst,
                        worst_name.c_str());
        std::printf("\nCPU time per call, minimum of %lld repetitions (least disturbed):\n\n",
                    static_cast<long long>(rep.repetitions()));
        print_table(rep, "min");
    } else {
        std::printf("\nCPU time per call, single run (--benchmark_repetitions=5 for medians and minima):\n\n");
        print_table(rep, "median");
    }

    if (!fused_names().empty()) {
        std::printf(
            "\nf and sigma from one call (eval_with_sigma<method>) against eval alone, double and float models\n"
            "(float: the model's parameters and the directions in float, eval in float; the estimator in double):\n\n");
        print_fused_table(rep, "median");
        if (repeated) {
            std::printf("\nthe same, minimum of the repetitions:\n\n");
            print_fused_table(rep, "min");
        }
    }

    if (!lean_names().empty()) {
        std::printf(
            "\nthe lean forms (analytic, assume_unit, options checked once): eval_with_sigma_only and\n"
            "local_sigma_only against eval alone and the fused eval_with_sigma:\n\n");
        print_lean_table(rep, "median");
        if (repeated) {
            std::printf("\nthe same, minimum of the repetitions:\n\n");
            print_lean_table(rep, "min");
        }
    }

    std::printf("\nagreement of the methods on these configurations (sanity check, not timed):\n");
    for_each_model(
        [](const char* name, const auto& model, const ConfigSet& configs) { print_agreement(name, model, configs); });
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

    (void)config_set();  // draw the configurations before any timing
    (void)config_set_issue3();
    (void)config_set_plastic();
    const Models& m = models();
    configure(benchmark::RegisterBenchmark("overhead/loop", bench_overhead));
    for_each_model([](const char* name, const auto& model, const ConfigSet& set) { register_model(name, model, set); });
    // The fixed cost of a σ call with the options checked once (Lambert's jets are constants).
    configure(benchmark::RegisterBenchmark("analytic-checked/Lambert", [&m](benchmark::State& s) {
        bench_sigma_checked<ls::Method::analytic>(s, &m.lambert, &config_set());
    }));
    static const std::vector<Config>& core = config_set().configs;
    static const std::vector<Config>& extra = config_set_issue3().configs;
    const FloatModels& mf = float_models();
    register_fused("Beckmann/double", m.beckmann, core);
    register_fused("Beckmann/float", mf.beckmann, float_configs(config_set()));
    register_fused("Ggx/double", m.ggx, core);
    register_fused("Ggx/float", mf.ggx, float_configs(config_set()));
    register_fused("CtdPlastic/double", m.ctd, extra);
    register_fused("CtdPlastic/float", mf.ctd, float_configs(config_set_issue3()));
    register_fused("CoatOnCopper/double", m.coat, extra);
    register_fused("CoatOnCopper/float", mf.coat, float_configs(config_set_issue3()));
    register_lean("Lambert/double", m.lambert, core, true);
    register_lean("Beckmann/double", m.beckmann, core, false);
    register_lean("Beckmann/float", mf.beckmann, float_configs(config_set()), false);
    register_lean("Ggx/double", m.ggx, core, false);
    register_lean("Ggx/float", mf.ggx, float_configs(config_set()), false);
    register_lean("CtdPlastic/double", m.ctd, extra, false);
    register_lean("CtdPlastic/float", mf.ctd, float_configs(config_set_issue3()), false);
    register_lean("CoatOnCopper/double", m.coat, extra, false);
    register_lean("CoatOnCopper/float", mf.coat, float_configs(config_set_issue3()), false);
    // the other models (no goal of their own): the NDF lobe's closed form, a mixture (its lobes'
    // jets), an AnyBsdf holding the Beckmann (one visit, then the Beckmann's closed form)
    register_lean("BeckmannNdf/double", m.beckmann_ndf, core, true);
    register_lean("BeckmannNdf/float", mf.beckmann_ndf, float_configs(config_set()), true);
    register_lean("Mixture/double", m.mixture, core, true);
    register_lean("Mixture/float", mf.mixture, float_configs(config_set()), true);
    register_lean("AnyBsdf/double", m.any_beckmann, core, true);
    register_lean("AnyBsdf/float", mf.any_beckmann, float_configs(config_set()), true);
    // a rough dielectric (GGX α 0.2, η 1.5, energy-compensated), on the reflection configurations
    static const ls::RoughDielectric<double> glass{0.2, 1.5, ls::MicrofacetDistribution::ggx};
    register_lean("RoughDielectric/double", glass, core, true);
    register_lean("RoughDielectric/float", mf.glass, float_configs(config_set()), true);

    SummaryReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    print_summary(reporter);
    benchmark::Shutdown();
    return 0;
}

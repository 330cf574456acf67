// localsigma example renderer — throughput per core: path-traced samples/s (pt) and mutations/s
// (mlt with local and with global σ, retrace small step; the HSLT small step with local and with
// global σ, whole path and break-up chains, and break-up with the lobe draw) on every built-in scene, one thread,
// and the cost ratios printed side by side. Every iteration is a fresh render: the lobe draw's
// MERL bins are fitted inside the timed loop, as a short render pays them.
//
// Each benchmark iteration renders a 32×32 image (pt: 4 spp; mlt: 16 mutations per pixel after a
// 2000-sample bootstrap, whose time is excluded with manual timing). Items = paths or mutations,
// so Google Benchmark prints items_per_second = per-core throughput.
//   localsigma-bench-renderer --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "integrator.hpp"
#include "scene.hpp"

#include <cstdio>
#include <map>
#include <memory>
#include <string>

namespace {

const lsr::Scene& scene(const std::string& name) {
    static std::map<std::string, std::unique_ptr<lsr::Scene>> cache;
    auto& s = cache[name];
    if (!s) {
        s = std::make_unique<lsr::Scene>(lsr::load_scene(name));
        s->camera.width = s->camera.height = 32;
        s->camera.finalize();
    }
    return *s;
}

lsr::RenderOptions options() {
    return {.threads = 1, .spp = 4, .mutations_per_pixel = 16, .bootstrap = 2000, .progress = false};
}

void pt(benchmark::State& st, std::string name) {
    const lsr::Scene& s = scene(name);
    lsr::RenderOptions o = options();
    double items = 0;
    for (auto _ : st) {
        lsr::RenderStats rs;
        o.seed += 1;
        benchmark::DoNotOptimize(lsr::render_pt(s, o, rs));
        items += rs.samples;
    }
    st.SetItemsProcessed(std::int64_t(items));
}

void mlt(benchmark::State& st, std::string name, lsr::SigmaSource mode, lsr::SmallStep small, lsr::HsltChain chain,
         bool lobes, bool shadow) {
    const lsr::Scene& s = scene(name);
    lsr::RenderOptions o = options();
    o.integrator = lsr::Integrator::mlt;
    o.sigma = mode;
    o.small_step = small;
    o.hslt.chain = chain;
    o.hslt.lobes = lobes;
    o.sigma_shadow = shadow;
    double items = 0;
    for (auto _ : st) {
        lsr::RenderStats rs;
        o.seed += 1;
        benchmark::DoNotOptimize(lsr::render_mlt(s, o, rs));
        st.SetIterationTime(rs.seconds - rs.bootstrap_seconds);
        items += rs.samples;
    }
    st.SetItemsProcessed(std::int64_t(items));
}

class Summary : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        benchmark::ConsoleReporter::ReportRuns(runs);
        for (const auto& r : runs)
            if (r.run_type == Run::RT_Iteration || r.aggregate_name == "median") {
                const auto it = r.counters.find("items_per_second");
                if (it != r.counters.end()) rate[r.run_name.function_name] = it->second;
            }
    }
    std::map<std::string, double> rate;
};

/// The mlt cells per scene, in the order they run (the name is the benchmark's prefix).
struct MltCell {
    const char* name;
    lsr::SigmaSource sigma;
    lsr::SmallStep small;
    lsr::HsltChain chain;
    bool lobes, shadow;
};
using lsr::HsltChain, lsr::SigmaSource, lsr::SmallStep;
constexpr MltCell kMltCells[] = {
    {"mlt_global", SigmaSource::global, SmallStep::retrace, HsltChain::whole, false, false},
    {"mlt_local", SigmaSource::local, SmallStep::retrace, HsltChain::whole, false, false},
    {"mlt_hslt_local", SigmaSource::local, SmallStep::hslt, HsltChain::whole, false, false},
    {"mlt_hslt_global", SigmaSource::global, SmallStep::hslt, HsltChain::whole, false, false},
    {"mlt_hslt_breakup_global", SigmaSource::global, SmallStep::hslt, HsltChain::breakup, false, false},
    {"mlt_hslt_shadow", SigmaSource::global, SmallStep::hslt, HsltChain::whole, false, true},
    {"mlt_hslt_breakup_shadow", SigmaSource::global, SmallStep::hslt, HsltChain::breakup, false, true},
    {"mlt_hslt_breakup_local", SigmaSource::local, SmallStep::hslt, HsltChain::breakup, false, false},
    {"mlt_hslt_breakup_lobes", SigmaSource::local, SmallStep::hslt, HsltChain::breakup, true, false},
};

}  // namespace

int main(int argc, char** argv) {
    const auto& names = lsr::builtin_scene_names();
    for (const auto& n : names) {
        benchmark::RegisterBenchmark(("pt/" + n).c_str(), pt, n)->Unit(benchmark::kMillisecond);
        for (const MltCell& m : kMltCells)
            benchmark::RegisterBenchmark((std::string(m.name) + "/" + n).c_str(), mlt, n, m.sigma, m.small, m.chain,
                                         m.lobes, m.shadow)
                ->UseManualTime()
                ->Unit(benchmark::kMillisecond);
    }
    benchmark::Initialize(&argc, argv);
    for (const auto& n : names) (void)scene(n);  // load (and bake MERL tables) before timing
    Summary rep;
    benchmark::RunSpecifiedBenchmarks(&rep);
    std::printf("\nPer-core throughput (one thread), 32x32, built-in scenes:\n");
    std::printf("  %-8s %14s %16s %16s %22s %16s %22s %18s %22s %18s %22s\n", "scene", "pt paths/s", "mlt global mut/s",
                "mlt local mut/s", "local/global cost per mutation", "hslt local mut/s",
                "hslt/retrace cost per mutation (local)", "break-up mut/s", "break-up/whole cost per mutation",
                "lobe draw mut/s", "lobe draw/local cost per mutation");
    for (const auto& n : names) {
        const double p = rep.rate["pt/" + n], g = rep.rate["mlt_global/" + n], l = rep.rate["mlt_local/" + n];
        const double h = rep.rate["mlt_hslt_local/" + n], b = rep.rate["mlt_hslt_breakup_local/" + n];
        const double lb = rep.rate["mlt_hslt_breakup_lobes/" + n];
        std::printf("  %-8s %14.0f %16.0f %16.0f %22.3f %16.0f %22.3f %18.0f %22.3f %18.0f %22.3f\n", n.c_str(), p, g,
                    l, l > 0 ? g / l : 0.0, h, h > 0 ? l / h : 0.0, b, b > 0 ? h / b : 0.0, lb, lb > 0 ? b / lb : 0.0);
    }
    // the cost of local σ in the HSLT move, two ways (goal ≤ 1.05):
    //  - local/global: mutations/s with global σ over those with local σ, as a run pays it; the
    //    two chains visit different states (other step sizes: other walks, other rejections);
    //  - shadow/global: the global chain with the local σ also computed and discarded
    //    (--sigma-shadow): the same states, so the ratio is the cost of computing σ alone
    std::printf("\nHSLT move, cost per mutation of local sigma (goal <= 1.05):\n");
    std::printf("  %-12s %14s %12s %13s %16s %15s %16s\n", "scene", "global mut/s", "local/global", "shadow/global",
                "break-up global", "b-u local/glob", "b-u shadow/glob");
    const auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
    for (const auto& n : names) {
        const double hg = rep.rate["mlt_hslt_global/" + n], hl = rep.rate["mlt_hslt_local/" + n];
        const double hs = rep.rate["mlt_hslt_shadow/" + n];
        const double bg = rep.rate["mlt_hslt_breakup_global/" + n], bl = rep.rate["mlt_hslt_breakup_local/" + n];
        const double bs = rep.rate["mlt_hslt_breakup_shadow/" + n];
        std::printf("  %-12s %14.0f %12.3f %13.3f %16.0f %15.3f %16.3f\n", n.c_str(), hg, ratio(hg, hl), ratio(hg, hs),
                    bg, ratio(bg, bl), ratio(bg, bs));
    }
    return 0;
}

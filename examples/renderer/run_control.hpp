// localsigma example renderer — what both integrators share to run: wall clock, threads,
// interruption and the range of path lengths counted (docs/renderer.md §3).
#pragma once

#include "render_options.hpp"
#include "scene.hpp"

#include <chrono>
#include <thread>
#include <vector>

namespace lsr::detail {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

inline int resolve_threads(int t) {
    if (t > 0) return t;
    const unsigned h = std::thread::hardware_concurrency();
    return h ? int(h) : 1;
}

struct DepthRange {
    int k_min, k_max;  ///< path lengths (vertices after the camera) counted
};
inline DepthRange depth_range(const Scene& s, const RenderOptions& opt) {
    const int depth = opt.max_depth > 0 ? opt.max_depth : s.max_depth;
    return {opt.indirect_only ? 3 : 1, depth + 1};
}

inline bool stop_requested(const RenderOptions& opt) {
    return opt.interrupt && opt.interrupt->load(std::memory_order_relaxed);
}

/// True once the render should end early: interrupted, or past its time budget.
inline bool out_of_time(const RenderOptions& opt, Clock::time_point t0) {
    return stop_requested(opt) || (opt.time_budget > 0 && seconds_since(t0) > opt.time_budget);
}

/// Runs f(t) for t = 0 … n − 1 on n threads (t = 0 on the calling thread) and joins them.
template <class F>
void run_threads(int n, F&& f) {
    std::vector<std::thread> pool;
    for (int t = 1; t < n; ++t) pool.emplace_back([&f, t] { f(t); });
    f(0);
    for (auto& th : pool) th.join();
}

}  // namespace lsr::detail

// localsigma example renderer — how well an MLT chain mixes (docs/renderer.md §5.10): the
// expected squared jump distance of the small steps (Pasarica & Gelman 2010, "Adaptively scaling
// the Metropolis algorithm using expected squared jumped distance", Statistica Sinica 20), the
// integrated autocorrelation time of the chain's film position and luminance by batch means
// (Geyer 1992, "Practical Markov chain Monte Carlo", Statistical Science 7(4), §3.2), and how the
// small steps' acceptance, jump and wall time distribute over the σ of the state.
//
// None of these needs a reference image: they describe the chain, not the estimate.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace lsr {

/// Integrated autocorrelation time τ of a scalar series by batch means over batch sizes
/// B = 2^k (every k at once, in O(1) amortised per value): with s_k² the sample variance of the
/// means of the n_k complete batches of size 2^k, τ(2^k) = 2^k·s_k²/s_0², which tends to τ as B
/// grows past a few τ. `iat()` reads it at the largest B with at least `min_batches` batches.
class BatchMeans {
public:
    static constexpr int levels = 40;
    static constexpr std::uint64_t min_batches = 100;

    void add(double v);
    /// τ at the largest batch size with at least min_batches batches (1 for a series too short or
    /// constant: no correlation can be seen); NaN if nothing was added.
    double iat() const;
    /// The batch size iat() was read at.
    std::uint64_t batch_size() const;
    std::uint64_t count() const { return n_[0]; }
    /// τ(2^k) for every level with at least min_batches batches (for plots and checks).
    std::vector<double> iat_curve() const;

private:
    double variance(int k) const;
    std::array<std::uint64_t, levels> n_{};
    std::array<double, levels> mean_{}, m2_{};  ///< Welford: mean and Σ(x − mean)² per level
    std::array<double, levels> carry_{};
    std::array<bool, levels> has_{};
};

/// Per σ bin of the state, what the small steps from it did (bins of log10 σ over [−5, 2)).
struct SigmaBinStats {
    static constexpr int bins = 140;              ///< 0.05 decades each
    std::array<std::uint64_t, bins + 1> steps{};  ///< the last entry: states with no glossy inner vertex
    std::array<double, bins + 1> accept{}, jump_film{};
    /// Wall time of every 16th small step (a clock read costs a sizeable part of a cheap step) and
    /// how many were timed: shares and per-step times from this sample.
    std::array<double, bins + 1> seconds{};
    std::array<std::uint64_t, bins + 1> timed{};
    static constexpr std::uint64_t time_every = 16;
    static int bin_of(double sigma);  ///< `bins` for a non-finite or non-positive σ
};

/// The mixing counters of one chain (RenderStats holds one per chain).
struct MixingStats {
    std::uint64_t iterations = 0, small_steps = 0;
    double jump_film = 0;      ///< Σ a·|Δu|² over small steps (pixels²; a the acceptance probability)
    double jump_film_all = 0;  ///< the same over every step, large ones included
    struct PerClass {
        std::uint64_t vertices = 0;  ///< inner-vertex visits of the HSLT move's proposals
        double jump_h = 0;           ///< Σ a·|Δh_j|² (slope units²)
        double jump_h_rel = 0;       ///< Σ a·|Δh_j|²/σ_j² (in units of the vertex's σ, glossy only)
    } glossy, diffuse;
    /// Valid HSLT proposals by the ratio r = σ_min(y)/σ_min(x) of the smallest σ at a glossy inner
    /// vertex, in five classes r < 1/4, [1/4, 1/2), [1/2, 2], (2, 4], > 4: how often the chain is
    /// offered, and accepts, a move between a narrow and a broad σ.
    static constexpr int ratio_classes = 5;
    std::array<std::uint64_t, ratio_classes> ratio_proposals{};
    std::array<double, ratio_classes> ratio_accept{};
    static int ratio_class(double r);
    BatchMeans film_x, film_y, luminance;
    /// Holding times: chain iterations spent in runs of one state (no accepted move), by run
    /// length in powers of two (bin k: runs of [2^k, 2^(k+1)) iterations), weighted by the length,
    /// so that bin k is the share of the chain's time spent in such runs. A trapped chain shows
    /// as time in the long runs.
    static constexpr int holding_bins = 32;
    std::array<std::uint64_t, holding_bins> holding{};
    std::uint64_t longest_hold = 0, current_hold = 0;
    void end_hold();  ///< closes the current run (called on an accepted move and at the end)
    SigmaBinStats by_sigma;
    double seconds = 0;     ///< the chain's wall time (mutations only, burn-in included)
    double step_scale = 1;  ///< the HSLT step factor the chain ran with (adapted during burn-in)
};

/// The --stats object of the mixing diagnostics over all chains (docs/renderer.md §5.10).
nlohmann::json mixing_json(const std::vector<MixingStats>& chains, int threads);

}  // namespace lsr

// localsigma example renderer — the mixing diagnostics (mixing.hpp).
#include "mixing.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

namespace lsr {

void BatchMeans::add(double v) {
    // a level-k value is the mean of 2^k consecutive inputs; two of them make one of level k + 1
    double x = v;
    for (int k = 0; k < levels; ++k) {
        // Welford's update of the level's mean and Σ(x − mean)²
        ++n_[k];
        const double d = x - mean_[k];
        mean_[k] += d / double(n_[k]);
        m2_[k] += d * (x - mean_[k]);
        if (!has_[k]) {
            carry_[k] = x;
            has_[k] = true;
            return;
        }
        x = 0.5 * (carry_[k] + x);
        has_[k] = false;
    }
}

double BatchMeans::variance(int k) const { return n_[k] > 1 ? m2_[k] / double(n_[k] - 1) : 0.0; }

std::uint64_t BatchMeans::batch_size() const {
    int k = 0;
    while (k + 1 < levels && n_[k + 1] >= min_batches) ++k;
    return std::uint64_t(1) << k;
}

double BatchMeans::iat() const {
    if (n_[0] == 0) return std::numeric_limits<double>::quiet_NaN();
    const double v0 = variance(0);
    const std::uint64_t b = batch_size();
    if (!(v0 > 0) || b == 1) return 1.0;
    const int k = int(std::log2(double(b)) + 0.5);
    return double(b) * variance(k) / v0;
}

std::vector<double> BatchMeans::iat_curve() const {
    std::vector<double> out;
    const double v0 = variance(0);
    for (int k = 0; k < levels && n_[k] >= min_batches; ++k)
        out.push_back(v0 > 0 ? double(std::uint64_t(1) << k) * variance(k) / v0 : 1.0);
    return out;
}

int SigmaBinStats::bin_of(double sigma) {
    if (!(sigma > 0) || !std::isfinite(sigma)) return bins;
    const double t = (std::log10(sigma) + 5.0) / 7.0 * bins;
    return std::clamp(int(t), 0, bins - 1);
}

int MixingStats::ratio_class(double r) {
    if (r < 0.25) return 0;
    if (r < 0.5) return 1;
    if (r <= 2) return 2;
    if (r <= 4) return 3;
    return 4;
}

void MixingStats::end_hold() {
    if (current_hold == 0) return;
    const int k = std::min(holding_bins - 1, int(std::bit_width(current_hold)) - 1);
    holding[std::size_t(k)] += current_hold;
    longest_hold = std::max(longest_hold, current_hold);
    current_hold = 0;
}

namespace {

double per(double a, double b) { return b > 0 ? a / b : 0.0; }
double bin_edge(int k) { return std::pow(10.0, -5.0 + 7.0 * double(k) / SigmaBinStats::bins); }

}  // namespace

nlohmann::json mixing_json(const std::vector<MixingStats>& chains, int threads) {
    nlohmann::json j;
    MixingStats t;  // the sums over chains (BatchMeans are per chain)
    nlohmann::json per_chain = nlohmann::json::array();
    double ess_film = 0, ess_lum = 0, iat_film = 0, iat_lum = 0, chain_seconds = 0;
    int counted = 0;
    for (const MixingStats& c : chains) {
        t.iterations += c.iterations;
        t.small_steps += c.small_steps;
        t.jump_film += c.jump_film;
        t.jump_film_all += c.jump_film_all;
        for (auto [a, b] : {std::pair{&t.glossy, &c.glossy}, std::pair{&t.diffuse, &c.diffuse}}) {
            a->vertices += b->vertices;
            a->jump_h += b->jump_h;
            a->jump_h_rel += b->jump_h_rel;
        }
        for (int k = 0; k < MixingStats::holding_bins; ++k) t.holding[std::size_t(k)] += c.holding[std::size_t(k)];
        t.longest_hold = std::max(t.longest_hold, c.longest_hold);
        for (int k = 0; k < MixingStats::ratio_classes; ++k) {
            t.ratio_proposals[std::size_t(k)] += c.ratio_proposals[std::size_t(k)];
            t.ratio_accept[std::size_t(k)] += c.ratio_accept[std::size_t(k)];
        }
        for (int k = 0; k <= SigmaBinStats::bins; ++k) {
            t.by_sigma.steps[std::size_t(k)] += c.by_sigma.steps[std::size_t(k)];
            t.by_sigma.seconds[std::size_t(k)] += c.by_sigma.seconds[std::size_t(k)];
            t.by_sigma.timed[std::size_t(k)] += c.by_sigma.timed[std::size_t(k)];
            t.by_sigma.accept[std::size_t(k)] += c.by_sigma.accept[std::size_t(k)];
            t.by_sigma.jump_film[std::size_t(k)] += c.by_sigma.jump_film[std::size_t(k)];
        }
        if (c.iterations == 0) continue;
        const double tf = 0.5 * (c.film_x.iat() + c.film_y.iat()), tl = c.luminance.iat();
        const double secs = std::max(c.seconds, 1e-9);
        per_chain.push_back({{"iterations", c.iterations},
                             {"seconds", c.seconds},
                             {"iat_film", tf},
                             {"iat_luminance", tl},
                             {"batch_size", c.film_x.batch_size()},
                             {"step_scale", c.step_scale},
                             {"ess_film_per_second", double(c.iterations) / tf / secs},
                             {"ess_luminance_per_second", double(c.iterations) / tl / secs}});
        ess_film += double(c.iterations) / tf;
        ess_lum += double(c.iterations) / tl;
        chain_seconds += secs;
        iat_film += tf;
        iat_lum += tl;
        ++counted;
    }
    j["small_step_esjd_film"] = per(t.jump_film, double(t.small_steps));
    j["esjd_film_all_steps"] = per(t.jump_film_all, double(t.iterations));
    for (auto [name, pc] : {std::pair{"glossy", &t.glossy}, std::pair{"diffuse", &t.diffuse}}) {
        j[name] = {{"vertices", pc->vertices}, {"esjd_h", per(pc->jump_h, double(pc->vertices))}};
        if (pc == &t.glossy) j[name]["esjd_h_over_sigma2"] = per(pc->jump_h_rel, double(pc->vertices));
    }
    j["iat_film"] = counted ? iat_film / counted : 0.0;
    j["iat_luminance"] = counted ? iat_lum / counted : 0.0;
    // the chains' effective samples over their wall time: Σ seconds over `threads` chains at a time
    const double wall = chain_seconds / std::max(1, threads);
    j["ess_film_per_second"] = wall > 0 ? ess_film / wall : 0.0;
    j["ess_luminance_per_second"] = wall > 0 ? ess_lum / wall : 0.0;
    j["chains"] = per_chain;
    // the share of the chain's time in runs of at least 2^k iterations without an accepted move
    double held = 0;
    for (auto h : t.holding) held += double(h);
    nlohmann::json hold = nlohmann::json::object();
    double tail = 0;
    for (int k = MixingStats::holding_bins - 1; k >= 0; --k) {
        tail += double(t.holding[std::size_t(k)]);
        if (k % 2 == 0 && k >= 4 && k <= 16) hold["at_least_" + std::to_string(1u << k)] = per(tail, held);
    }
    j["time_in_runs"] = hold;
    j["longest_run"] = t.longest_hold;

    // the small steps from states with a glossy inner vertex, by deciles of the state's smallest
    // σ (whole bins: a decile that one bin fills alone is merged into that bin's group)
    const SigmaBinStats& s = t.by_sigma;
    double total_steps = 0, total_seconds = 0;
    for (int k = 0; k <= SigmaBinStats::bins; ++k) total_seconds += s.seconds[std::size_t(k)];
    for (int k = 0; k < SigmaBinStats::bins; ++k) total_steps += double(s.steps[std::size_t(k)]);
    int last_bin = -1;  // the last bin with a step
    for (int k = 0; k < SigmaBinStats::bins; ++k)
        if (s.steps[std::size_t(k)] > 0) last_bin = k;
    nlohmann::json deciles = nlohmann::json::array();
    double cum = 0;
    int start = -1;
    double steps = 0, seconds = 0, timed = 0, accept = 0, jump = 0;
    for (int k = 0; k < SigmaBinStats::bins; ++k) {
        const auto q = std::size_t(k);
        if (s.steps[q] == 0) continue;
        if (start < 0) start = k;
        steps += double(s.steps[q]);
        seconds += s.seconds[q];
        timed += double(s.timed[q]);
        accept += s.accept[q];
        jump += s.jump_film[q];
        const double before = cum;
        cum += double(s.steps[q]);
        // close the group when the cumulative share crosses the next tenth (or at the last bin)
        if (std::floor(10 * cum / total_steps + 1e-12) > std::floor(10 * before / total_steps + 1e-12) ||
            k == last_bin) {
            deciles.push_back({{"sigma_from", bin_edge(start)},
                               {"sigma_to", bin_edge(k + 1)},
                               {"step_share", per(steps, total_steps)},
                               {"time_share", per(seconds, total_seconds)},
                               {"acceptance", per(accept, steps)},
                               {"esjd_film", per(jump, steps)},
                               {"microseconds_per_step", 1e6 * per(seconds, timed)}});
            start = -1;
            steps = seconds = timed = accept = jump = 0;
        }
    }
    j["sigma_deciles"] = deciles;
    nlohmann::json ratio = nlohmann::json::array();
    double valid = 0;
    for (auto n : t.ratio_proposals) valid += double(n);
    constexpr std::array<const char*, MixingStats::ratio_classes> names{"below 1/4", "1/4 to 1/2", "1/2 to 2", "2 to 4",
                                                                        "above 4"};
    for (std::size_t k = 0; k < names.size(); ++k)
        ratio.push_back({{"sigma_ratio", names[k]},
                         {"proposal_share", per(double(t.ratio_proposals[k]), valid)},
                         {"acceptance", per(t.ratio_accept[k], double(t.ratio_proposals[k]))}});
    j["sigma_ratio_classes"] = ratio;
    const auto none = std::size_t(SigmaBinStats::bins);
    j["no_glossy_vertex"] = {{"steps", s.steps[none]},
                             {"time_share", per(s.seconds[none], total_seconds)},
                             {"acceptance", per(s.accept[none], double(s.steps[none]))},
                             {"esjd_film", per(s.jump_film[none], double(s.steps[none]))}};
    return j;
}

}  // namespace lsr

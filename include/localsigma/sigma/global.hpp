// localsigma — one global Beckmann roughness per material: the "single Gaussian" baseline
// the local estimate is compared against (Holzschuch et al. 2016, Fig. 2).
//
// The fit (docs/math.md §6): on the slope-space lobe of the material seen at a fixed θd
// (default 0, i.e. i = o = h, the retro-reflection slice where every microfacet lobe peaks),
// sample t_k = t_max·(k/N)², k = 1…N along φh = 0 and φh = π/2, and fit
//   ln m(t_k) ≈ c − t_k²/σ²        (m = the chosen measure, slope by default)
// by weighted least squares in u = t², weights w_k = m_k·t_k·Δt_k (the lobe's slope-space mass).
// For a Beckmann NDF lobe ln m is exactly affine in u and the fit returns α to rounding; for any
// other material it is the Gaussian that best explains the lobe's mass.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <limits>
#include <vector>

#include "../bsdf/concepts.hpp"
#include "options.hpp"

namespace localsigma {

struct GlobalFitOptions {
    Measure measure = Measure::slope;
    double theta_d = 0;  ///< fixed difference angle θd (radians, [0, π/2))
    double t_max = 3;    ///< largest tan θh sampled
    int samples = 512;   ///< N per azimuth
    Rgb<double> channel_weights{kLuminanceR, kLuminanceG, kLuminanceB};
    double sigma_min = 1e-5, sigma_max = 100;
};

struct GlobalSigma {
    double sigma = 0;
    double ln_k = -std::numeric_limits<double>::infinity();  ///< fitted ln k at t = 0
    Status status = Status::ok;  ///< ok, clamped_*, not_decreasing, zero_value, invalid_options
    int samples_used = 0;
};

template <Bsdf M>
GlobalSigma global_sigma(const M& model, const GlobalFitOptions& opt = {}) {
    GlobalSigma r;
    const auto& w = opt.channel_weights;
    if (!(opt.samples >= 2 && opt.samples <= 1'000'000) || !(opt.t_max > 0) || !std::isfinite(opt.t_max) ||
        !(opt.theta_d >= 0 && opt.theta_d < 1.5707963267948966) || !(opt.sigma_min > 0) ||
        !(opt.sigma_max >= opt.sigma_min) || !std::isfinite(opt.sigma_max) || !(w.x >= 0 && w.y >= 0 && w.z >= 0) ||
        !(w.x + w.y + w.z > 0) || !std::isfinite(w.x + w.y + w.z)) {
        r.status = Status::invalid_options;
        r.sigma = 1;
        return r;
    }
    struct Pt {
        double u, y, w;
    };
    std::vector<Pt> pts;
    pts.reserve(2 * static_cast<std::size_t>(opt.samples));
    for (double phi_h : {0.0, 1.5707963267948966}) {
        for (int k = 1; k <= opt.samples; ++k) {
            const double s = double(k) / opt.samples, ds = 1.0 / opt.samples;
            const double t = opt.t_max * s * s, dt = opt.t_max * 2 * s * ds;
            Vec3<double> i, o;
            from_half_diff({std::atan(t), phi_h, opt.theta_d, 1.5707963267948966}, i, o);
            if (!(i.z > 0 && o.z > 0)) continue;
            const Rgb<double> f = model.eval(i, o);
            double m = f.x * w.x + f.y * w.y + f.z * w.z;
            if (opt.measure == Measure::slope) {
                const double c2 = 1 / (1 + t * t);
                m *= c2 * c2;
            }
            if (!std::isfinite(m) || !(m > std::numeric_limits<double>::min())) continue;
            pts.push_back({t * t, std::log(m), m * t * dt});
        }
    }
    r.samples_used = static_cast<int>(pts.size());
    if (pts.size() < 2) {
        r.status = Status::zero_value;
        r.sigma = opt.sigma_max;
        return r;
    }
    // Weighted least squares y ≈ c + b·u, two-pass for stability.
    double sw = 0, su = 0, sy = 0;
    for (const auto& p : pts) {
        sw += p.w;
        su += p.w * p.u;
        sy += p.w * p.y;
    }
    const double mu = su / sw, my = sy / sw;
    double suu = 0, suy = 0;
    for (const auto& p : pts) {
        suu += p.w * (p.u - mu) * (p.u - mu);
        suy += p.w * (p.u - mu) * (p.y - my);
    }
    const double b = suu > 0 ? suy / suu : 0;
    if (!(b < 0) || !std::isfinite(b)) {
        r.status = Status::not_decreasing;
        r.sigma = opt.sigma_max;
        r.ln_k = my;
        return r;
    }
    double sigma = std::sqrt(-1 / b);
    r.status = Status::ok;
    if (!(sigma >= opt.sigma_min)) {
        sigma = opt.sigma_min;
        r.status = Status::clamped_min;
    }
    if (!(sigma <= opt.sigma_max)) {
        sigma = opt.sigma_max;
        r.status = Status::clamped_max;
    }
    r.sigma = sigma;
    r.ln_k = my - b * mu;
    return r;
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

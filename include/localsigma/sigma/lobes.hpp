// localsigma — the lobe view of a BSDF at (i, o): up to K (weight, σ) pairs, one per component
// that contributes to f(i, o), the weights its share of f and σ its own local Beckmann roughness.
//
// Where one σ for the whole of f is a compromise — a narrow peak on a broad lobe, a coat over a
// rough base, a CTD core with its halo — the components tell a sampler what the one σ averages
// over: a Metropolis step can draw its σ from these weights instead of taking the harmonic blend
// that the local σ of the sum is (docs/math.md §5.4, §5.7). The components, as in lobe_roughness
// (sigma/lobe.hpp), each with its contribution f_c(i, o) reduced to a scalar by the channel
// weights:
//
//   Lambert (and a CTD's diffuse term, a dielectric's energy-compensation lobe)  opt.diffuse
//   Beckmann, GGX, EPD (reflection or NDF lobe), RoughDielectric's Walter lobe
//                               local_sigma of the component at (i, o) (opt.method; a method the
//                               component lacks: finite differences)
//   Mixture                     each weighted lobe is a component
//   CTD                         the core: local σ of the EPD NDF lobe of the model's β, p (the
//                               D-shaped part of the specular term); the diffraction halo: its
//                               Gaussian width at the peak, 1/(b′√(2(c + 1))) (lobe.hpp); diffuse
//   Layered                     the coat's reflection: local σ of the coat; each component of the
//                               base at the refracted pair (i′, o′), its σ seen from outside by the
//                               refracted-lobe factor η(cos θi′ + cos θo′)/(cos θi + cos θo)
//                               (docs/layered.md §2), weighed by what it contributes outside
//   Principled                  the diffuse family (diffuse, retro-reflection, sheen) as one diffuse
//                               component; specular, clearcoat and transmission each with the local
//                               σ of the model reduced to it (Principled::only)
//   MERL table                  two local Gaussians fitted to the slope-space density f·cos⁴θh
//                               along the σ slice through (i, o) (detail::fit_two_gaussians): the
//                               weights their values at the configuration, σ their widths
//
// A component whose local estimate fails (status not ok) reports its nominal roughness
// (lobe_roughness's value for it). Components of weight 0 are dropped; beyond `capacity` the
// largest weights are kept. The weights sum to 1. When nothing contributes (a direction below the
// horizon, NaN input, f = 0) the result is one lobe of weight 1 with the first component's
// nominal roughness. Never NaN.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <span>
#include <variant>

#include "../core/slice.hpp"
#include "lobe.hpp"
#include "local_sigma.hpp"

namespace localsigma {

/// One component of the lobe view.
struct LocalLobe {
    double weight = 0;  ///< share of f(i, o), in (0, 1]
    double sigma = 0;   ///< the component's local Beckmann roughness (slope measure)
};

/// Up to `capacity` lobes, weights summing to 1.
class LocalLobes {
public:
    static constexpr std::size_t capacity = 8;
    std::size_t size() const { return n_; }
    const LocalLobe& operator[](std::size_t k) const { return lobes_[k]; }
    const LocalLobe* begin() const { return lobes_.data(); }
    const LocalLobe* end() const { return lobes_.data() + n_; }

    /// Adds a lobe of contribution c ≥ 0 (not yet normalised); past capacity it replaces the
    /// smallest one if c is larger.
    void add(double c, double sigma) {
        if (!(c > 0) || !std::isfinite(c) || !std::isfinite(sigma) || !(sigma > 0)) return;
        if (n_ < capacity) {
            lobes_[n_++] = {c, sigma};
            return;
        }
        auto smallest = std::min_element(lobes_.begin(), lobes_.end(),
                                         [](const LocalLobe& a, const LocalLobe& b) { return a.weight < b.weight; });
        if (c > smallest->weight) *smallest = {c, sigma};
    }
    /// Weights to shares; with nothing added, one lobe of weight 1 and σ = fallback.
    void normalise(double fallback) {
        double total = 0;
        for (std::size_t k = 0; k < n_; ++k) total += lobes_[k].weight;
        if (!(total > 0) || !std::isfinite(total)) {
            n_ = 1;
            lobes_[0] = {1.0, fallback > 0 && std::isfinite(fallback) ? fallback : 1.0};
            return;
        }
        for (std::size_t k = 0; k < n_; ++k) lobes_[k].weight /= total;
    }

private:
    std::array<LocalLobe, capacity> lobes_{};
    std::size_t n_ = 0;
};

struct LocalLobesOptions {
    /// How a component's σ is estimated; a method the component lacks falls back to finite differences.
    Method method = Method::dual;
    /// The slice and measure of every component's σ (the HSLT perturbation's: i held).
    SigmaOptions sigma{.slice = Slice::incident};
    double diffuse = 1000;  ///< σ reported for a diffuse component (the HSLT authors' effective roughness)
    Rgb<double> channel_weights{kLuminanceR, kLuminanceG, kLuminanceB};
    /// MERL: samples of the slope-space density along the slice for the two-Gaussian fit.
    int table_samples = 48;
};

namespace detail {

/// The best fit g(t) ≈ A₁·exp(−t²/σ₁²) + A₂·exp(−t²/σ₂²), A ≥ 0, σ₁ ≤ σ₂, of samples (t_k, g_k),
/// in relative least squares (weights 1/(g_k + 10⁻³·max g)²): the amplitudes are linear, so for
/// each pair of widths on a log grid (0.002 … 3, 64 values) the 2×2 normal equations give them
/// (a negative one: the best single Gaussian of the pair instead), and the pair of least residual
/// wins; the widths are then refined by a golden-section search in ln σ on each in turn. A₂ = 0
/// when one Gaussian fits best. ok = false without two positive samples.
struct TwoGaussians {
    double a1 = 0, s1 = 0, a2 = 0, s2 = 0;
    bool ok = false;
};

/// exp(−x²/s²) for the fit's Gaussians: 0 below e^−700 without calling exp (whose underflow
/// path is slow, and the fit evaluates ~10⁴ of them mostly in the far tails).
inline double gauss_tail(double x, double s) {
    const double a = x * x / (s * s);
    return a > 700 ? 0.0 : std::exp(-a);
}

inline double two_gaussian_amplitudes(std::span<const double> t, std::span<const double> g, std::span<const double> w,
                                      double s1, double s2, double& a1, double& a2) {
    double m11 = 0, m12 = 0, m22 = 0, b1 = 0, b2 = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
        const double e1 = gauss_tail(t[k], s1), e2 = gauss_tail(t[k], s2);
        m11 += w[k] * e1 * e1;
        m12 += w[k] * e1 * e2;
        m22 += w[k] * e2 * e2;
        b1 += w[k] * e1 * g[k];
        b2 += w[k] * e2 * g[k];
    }
    const double det = m11 * m22 - m12 * m12;
    a1 = a2 = 0;
    if (det > 1e-14 * m11 * m22) {
        a1 = (m22 * b1 - m12 * b2) / det;
        a2 = (m11 * b2 - m12 * b1) / det;
    }
    if (!(a1 >= 0 && a2 >= 0)) {  // the better of the two single Gaussians
        const double c1 = m11 > 0 ? std::max(0.0, b1 / m11) : 0.0, c2 = m22 > 0 ? std::max(0.0, b2 / m22) : 0.0;
        const double r1 = -c1 * b1, r2 = -c2 * b2;  // residual up to the common Σ w g²
        if (r1 <= r2) {
            a1 = c1;
            a2 = 0;
        } else {
            a1 = 0;
            a2 = c2;
        }
    }
    double r = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
        const double d = g[k] - a1 * gauss_tail(t[k], s1) - a2 * gauss_tail(t[k], s2);
        r += w[k] * d * d;
    }
    return r;
}

inline TwoGaussians fit_two_gaussians(std::span<const double> t, std::span<const double> g) {
    TwoGaussians out;
    double gmax = 0;
    int positive = 0;
    for (std::size_t k = 0; k < g.size(); ++k)
        if (std::isfinite(g[k]) && std::isfinite(t[k]) && g[k] > 0) {
            gmax = std::max(gmax, g[k]);
            ++positive;
        }
    if (positive < 2 || t.size() != g.size() || t.size() > 256) return out;
    std::array<double, 256> wbuf{};
    const std::span<double> w(wbuf.data(), t.size());
    for (std::size_t k = 0; k < t.size(); ++k) {
        const double gk = std::isfinite(g[k]) && g[k] > 0 ? g[k] : 0.0;
        w[k] = std::isfinite(t[k]) ? 1 / ((gk + 1e-3 * gmax) * (gk + 1e-3 * gmax)) : 0.0;
    }
    // g with non-finite or negative samples as 0 (their weight is set above)
    std::array<double, 256> gbuf{};
    std::array<double, 256> tbuf{};
    for (std::size_t k = 0; k < t.size(); ++k) {
        gbuf[k] = std::isfinite(g[k]) && g[k] > 0 ? g[k] : 0.0;
        tbuf[k] = std::isfinite(t[k]) ? t[k] : 0.0;
    }
    const std::span<const double> gs(gbuf.data(), t.size()), ts(tbuf.data(), t.size());
    constexpr int grid = 64;
    const double lo = std::log(0.002), hi = std::log(3.0);
    // the grid's Gaussians at the samples, and the normal equations' sums, once
    std::array<double, grid> m_pp{}, b_p{};
    std::array<std::array<double, grid>, grid> m_pq{};
    double gg = 0;
    {
        std::array<double, 256 * grid> e;  // (filled below for the n samples)
        const std::size_t n = t.size();
        for (int p = 0; p < grid; ++p) {
            const double sp = std::exp(lo + (hi - lo) * p / (grid - 1));
            for (std::size_t k = 0; k < n; ++k) e[std::size_t(p) * n + k] = gauss_tail(ts[k], sp);
        }
        for (std::size_t k = 0; k < n; ++k) gg += w[k] * gs[k] * gs[k];
        for (int p = 0; p < grid; ++p)
            for (int q = p; q < grid; ++q) {
                double m = 0;
                for (std::size_t k = 0; k < n; ++k) m += w[k] * e[std::size_t(p) * n + k] * e[std::size_t(q) * n + k];
                m_pq[std::size_t(p)][std::size_t(q)] = m;
            }
        for (int p = 0; p < grid; ++p) {
            double b = 0;
            for (std::size_t k = 0; k < n; ++k) b += w[k] * e[std::size_t(p) * n + k] * gs[k];
            b_p[std::size_t(p)] = b;
            m_pp[std::size_t(p)] = m_pq[std::size_t(p)][std::size_t(p)];
        }
    }
    // residual Σw(g − a₁e₁ − a₂e₂)² = Σwg² − 2(a₁b₁ + a₂b₂) + a₁²m₁₁ + 2a₁a₂m₁₂ + a₂²m₂₂, amplitudes ≥ 0
    const auto pair_residual = [&](int p, int q) {
        const double m11 = m_pp[std::size_t(p)], m22 = m_pp[std::size_t(q)], m12 = m_pq[std::size_t(p)][std::size_t(q)];
        const double b1 = b_p[std::size_t(p)], b2 = b_p[std::size_t(q)];
        const double det = m11 * m22 - m12 * m12;
        double a1 = -1, a2 = -1;
        if (p != q && det > 1e-14 * m11 * m22) {
            a1 = (m22 * b1 - m12 * b2) / det;
            a2 = (m11 * b2 - m12 * b1) / det;
        }
        if (!(a1 >= 0 && a2 >= 0)) {
            const double c1 = m11 > 0 ? std::max(0.0, b1 / m11) : 0.0, c2 = m22 > 0 ? std::max(0.0, b2 / m22) : 0.0;
            return gg - std::max(c1 * b1, c2 * b2);
        }
        return gg - 2 * (a1 * b1 + a2 * b2) + a1 * a1 * m11 + 2 * a1 * a2 * m12 + a2 * a2 * m22;
    };
    double best = std::numeric_limits<double>::infinity(), l1 = lo, l2 = hi;
    for (int p = 0; p < grid; ++p)
        for (int q = p; q < grid; ++q) {
            const double r = pair_residual(p, q);
            if (r < best) {
                best = r;
                l1 = lo + (hi - lo) * p / (grid - 1);
                l2 = lo + (hi - lo) * q / (grid - 1);
            }
        }
    // refine each width by golden section within one grid step either side, twice in turn (on
    // direct residuals)
    const double h = (hi - lo) / (grid - 1);
    const auto residual = [&](double x1, double x2) {
        double a1 = 0, a2 = 0;
        return two_gaussian_amplitudes(ts, gs, w, std::exp(x1), std::exp(x2), a1, a2);
    };
    best = residual(l1, l2);
    for (int round = 0; round < 2; ++round)
        for (int which = 0; which < 2; ++which) {
            double a = (which == 0 ? l1 : l2) - h, b = (which == 0 ? l1 : l2) + h;
            const double phi = 0.5 * (std::sqrt(5.0) - 1);
            for (int it = 0; it < 30; ++it) {
                const double c = b - phi * (b - a), d = a + phi * (b - a);
                const double rc = which == 0 ? residual(c, l2) : residual(l1, c);
                const double rd = which == 0 ? residual(d, l2) : residual(l1, d);
                if (rc < rd)
                    b = d;
                else
                    a = c;
            }
            const double x = 0.5 * (a + b);
            const double r = which == 0 ? residual(x, l2) : residual(l1, x);
            if (r < best) {
                best = r;
                (which == 0 ? l1 : l2) = x;
            }
        }
    double a1 = 0, a2 = 0;
    two_gaussian_amplitudes(ts, gs, w, std::exp(l1), std::exp(l2), a1, a2);
    out.s1 = std::exp(l1);
    out.s2 = std::exp(l2);
    out.a1 = a1;
    out.a2 = a2;
    if (out.s1 > out.s2) {
        std::swap(out.s1, out.s2);
        std::swap(out.a1, out.a2);
    }
    out.ok = (out.a1 > 0 || out.a2 > 0) && std::isfinite(out.a1) && std::isfinite(out.a2);
    return out;
}

/// How a component's own σ and contribution map to the outside of enclosing coats.
struct LobesFrame {
    Rgb<double> scale{1.0, 1.0, 1.0};
    double sigma_factor = 1;
};

inline double lobes_reduce(const Rgb<double>& f, const LobesFrame& fr, const LocalLobesOptions& opt) {
    const auto& w = opt.channel_weights;
    return f.x * fr.scale.x * w.x + f.y * fr.scale.y * w.y + f.z * fr.scale.z * w.z;
}

/// A component's local σ at (i, o), or `nominal` where the estimate fails.
template <Bsdf M>
double component_sigma(const M& m, const Vec3<double>& i, const Vec3<double>& o, double nominal,
                       const LocalLobesOptions& opt) {
    LocalSigma s = local_sigma(m, i, o, opt.method, opt.sigma);
    if (s.status == Status::unsupported_method) s = local_sigma(m, i, o, Method::finite_difference, opt.sigma);
    return s.ok() ? s.sigma : nominal;
}

template <class T>
void lobes_of(const Lambert<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    ch.add(lobes_reduce(to_double_rgb(m.eval(i, o)), fr, opt), opt.diffuse);
}
template <class T, template <class> class D>
void lobes_of(const MicrofacetReflection<T, D>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const double a = 0.5 * double(m.distribution.alpha_x + m.distribution.alpha_y);
    ch.add(lobes_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.sigma_factor * component_sigma(m, i, o, a, opt));
}
template <class T, template <class> class D>
void lobes_of(const NdfLobe<T, D>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const double a = 0.5 * double(m.distribution.alpha_x + m.distribution.alpha_y);
    ch.add(lobes_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.sigma_factor * component_sigma(m, i, o, a, opt));
}
template <class T>
void lobes_of(const EpdNdfLobe<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const double a = epd_moment_alpha(double(m.distribution.beta), double(m.distribution.p));
    ch.add(lobes_reduce(to_double_rgb(m.eval(i, o)), fr, opt), fr.sigma_factor * component_sigma(m, i, o, a, opt));
}

template <class T>
void lobes_of(const Ctd<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr, const LocalLobesOptions& opt,
              LocalLobes& ch) {
    const auto& p = m.params();
    const double beta = double(p.beta), shape = double(p.p);
    const EpdNdfLobe<double> core(beta, shape);
    ch.add(lobes_reduce(to_double_rgb(m.specular_term(i, o)), fr, opt),
           fr.sigma_factor *
               component_sigma(core, vec_cast<double>(i), vec_cast<double>(o), epd_moment_alpha(beta, shape), opt));
    if (p.sigma_s > 0)  // the halo's Gaussian width at its peak (lobe.hpp)
        ch.add(lobes_reduce(to_double_rgb(m.diffraction_term(i, o)), fr, opt),
               fr.sigma_factor * ctd_halo_alpha(p, opt.channel_weights));
    ch.add(lobes_reduce(to_double_rgb(m.diffuse_term(i, o)), fr, opt), opt.diffuse);
}

template <class T>
void lobes_of(const Mixture<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    for (const auto& c : m.components()) {
        LobesFrame f = fr;
        f.scale = f.scale * double(c.weight);
        std::visit([&](const auto& l) { lobes_of(l, i, o, f, opt, ch); }, c.lobe);
    }
}

template <class T>
void lobes_of(const RoughDielectric<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const Rgb<double> comp = to_double_rgb(m.eval_compensation(i, o));
    const double a = 0.5 * double(m.alpha_x() + m.alpha_y());
    ch.add(lobes_reduce(to_double_rgb(m.eval(i, o)) - comp, fr, opt),
           fr.sigma_factor * component_sigma(m, vec_cast<double>(i), vec_cast<double>(o), a, opt));
    ch.add(lobes_reduce(comp, fr, opt), opt.diffuse);
}

/// The principled model: the diffuse family (Burley diffuse, retro-reflection, sheen) as one
/// diffuse component; the specular lobe, the clearcoat and the transmission each with the local σ
/// of the model reduced to that component (Principled::only).
template <class T>
void lobes_of(const Principled<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const auto& d = m.specular_lobe().distribution;
    const double a = 0.5 * double(d.alpha_x + d.alpha_y);
    const Vec3<double> id = vec_cast<double>(i), od = vec_cast<double>(o);
    const auto component = [&](PrincipledLobe l, double nominal) {
        const Principled<T> c = m.only(l);
        const double f = lobes_reduce(to_double_rgb(c.eval(i, o)), fr, opt);
        if (f > 0) ch.add(f, fr.sigma_factor * component_sigma(c, id, od, nominal, opt));
    };
    component(PrincipledLobe::specular, a);
    component(PrincipledLobe::clearcoat, double(m.clearcoat_alpha()));
    component(PrincipledLobe::transmission, a);
    ch.add(lobes_reduce(to_double_rgb(m.diffuse_term(i, o)), fr, opt), opt.diffuse);
}

/// The slope-space density f·cos⁴θh along the σ slice through (i, o), fitted by two Gaussians.
template <class T>
void lobes_of(const MerlBsdf<T>& m, const Vec3<double>& i, const Vec3<double>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const double f0 = lobes_reduce(to_double_rgb(m.eval(i, o)), fr, opt);
    if (!(f0 > 0) || !std::isfinite(f0)) {
        ch.add(0, opt.diffuse);  // (no contribution: local_lobes falls back to lobe_roughness)
        return;
    }
    // where the fit fails: the table's one local σ (finite differences), else its global fit
    const auto nominal_sigma = [&] {
        const LocalSigma s = local_sigma(m, i, o, Method::finite_difference, opt.sigma);
        return fr.sigma_factor * (s.ok() ? s.sigma : lobe_roughness(m, i, o));
    };
    const SliceFrame sf = make_slice_frame(i, o);
    const double th0 = std::atan(sf.t);
    // t from 0 to t0 + 1 (θh ≤ 85°), denser near 0, where a narrow peak sits
    const int n = std::clamp(opt.table_samples, 8, 256);
    const double t_max = std::min(sf.t + 1.0, std::tan(85.0 * std::numbers::pi / 180));
    std::array<double, 256> ts{}, gs{};
    for (int k = 0; k < n; ++k) {
        const double u = double(k) / double(n - 1);
        const double t = t_max * u * u;
        const double e = std::atan(t) - th0;
        const auto p = slice_point(sf, opt.sigma.slice, std::cos(e), std::sin(e));
        ts[std::size_t(k)] = t;
        const double c2 = 1 / (1 + t * t);
        const double v = p.i.z > 0 && p.o.z > 0 ? lobes_reduce(to_double_rgb(m.eval(p.i, p.o)), fr, opt) : 0.0;
        gs[std::size_t(k)] = opt.sigma.measure == Measure::slope ? v * c2 * c2 : v;
    }
    const TwoGaussians fit = fit_two_gaussians(std::span<const double>(ts.data(), std::size_t(n)),
                                               std::span<const double>(gs.data(), std::size_t(n)));
    if (!fit.ok) {
        ch.add(f0, nominal_sigma());
        return;
    }
    // each Gaussian's share of f at the configuration
    const double t0 = sf.t;
    const double c1 = fit.a1 * gauss_tail(t0, fit.s1), c2 = fit.a2 * gauss_tail(t0, fit.s2);
    if (!(c1 + c2 > 0)) {
        ch.add(f0, nominal_sigma());
        return;
    }
    ch.add(f0 * c1 / (c1 + c2), fr.sigma_factor * fit.s1);
    ch.add(f0 * c2 / (c1 + c2), fr.sigma_factor * fit.s2);
}

template <class T>
void lobes_of(const AnyBsdf<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch);

template <class T, class Base>
void lobes_of(const Layered<T, Base>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    const Rgb<T> coat = std::visit(
        [&](const auto& c) {
            const Rgb<T> f_coat = c.eval(i, o);
            const double a = 0.5 * double(c.distribution.alpha_x + c.distribution.alpha_y);
            ch.add(lobes_reduce(to_double_rgb(f_coat), fr, opt),
                   fr.sigma_factor * component_sigma(c, vec_cast<double>(i), vec_cast<double>(o), a, opt));
            return f_coat;
        },
        m.coat());
    const SeenThroughCoat<T> v = seen_through_coat(m, i, o, coat);  // (lobe.hpp)
    LobesFrame f = fr;
    for (int c = 0; c < 3; ++c) f.scale[c] = fr.scale[c] * v.transmission[c];
    f.sigma_factor = fr.sigma_factor * v.roughness_factor;
    lobes_of(m.base(), v.ip, v.op, f, opt, ch);
}

/// A blend's two models, each with its share of the sum.
template <class T, class M>
void lobes_of(const Blend<T, M>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    LobesFrame f = fr;
    f.scale = fr.scale * (1 - double(m.weight()));
    lobes_of(m.first(), i, o, f, opt, ch);
    f.scale = fr.scale * double(m.weight());
    lobes_of(m.second(), i, o, f, opt, ch);
}

template <class T>
void lobes_of(const AnyBsdf<T>& m, const Vec3<T>& i, const Vec3<T>& o, const LobesFrame& fr,
              const LocalLobesOptions& opt, LocalLobes& ch) {
    std::visit([&](const auto& x) { lobes_of(x, i, o, fr, opt, ch); }, m.variant());
}

}  // namespace detail

/// The lobe view of `model` at (i, o) (header comment): up to LocalLobes::capacity (weight, σ)
/// pairs, weights summing to 1, never NaN. Overloads for every model of AnyBsdf and AnyBsdf
/// itself. Directions as eval takes them (shading frame, away from the surface).
template <class M>
LocalLobes local_lobes(const M& model, const Vec3<double>& i, const Vec3<double>& o,
                       const LocalLobesOptions& opt = {}) {
    LocalLobes lobes;
    if (std::isfinite(i.x + i.y + i.z + o.x + o.y + o.z))
        detail::lobes_of(model, i, o, detail::LobesFrame{}, opt, lobes);
    // no contribution (or NaN input): one lobe of weight 1, the model's nominal roughness
    lobes.normalise(lobes.size() == 0 ? lobe_roughness(model, i, o) : 1.0);
    return lobes;
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma example renderer — the σ modes (sigma_modes.hpp).
#include "sigma_modes.hpp"

#include <localsigma/hslt/step_size.hpp>
#include <localsigma/sigma/lobe.hpp>
#include <localsigma/sigma/local_sigma.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <unordered_map>
#include <variant>

namespace lsr {

namespace ls = localsigma;
namespace hs = localsigma::hslt;

namespace {

/// The first MERL table in the material's tree (through coats; mixtures hold no tables).
const ls::MerlBsdf<double>* find_table(const ls::AnyBsdf<double>& b) {
    if (const auto* t = std::get_if<ls::MerlBsdf<double>>(&b.variant())) return t;
    if (const auto* l = std::get_if<ls::Layered<double, ls::AnyBsdf<double>>>(&b.variant()))
        return find_table(l->base());
    return nullptr;
}

}  // namespace

class TableLobeCache {
public:
    static constexpr int bins_i = 32, bins_phi = 32, bins_h = 8;
    /// The fit of a bin: its lobes and the centre's tan θh (weights are re-evaluated from it).
    struct Entry {
        ls::LocalLobes lobes;
        double t_centre = 0;
        bool fitted = false;  ///< false: the centre is not a valid configuration (fit (i, o) directly)
    };
    /// The entry of bin `key` of material m, computed by `fit` on first use.
    template <class Fit>
    Entry get(std::size_t m, std::uint32_t key, const Fit& fit) {
        const std::uint64_t k = (std::uint64_t(m) << 32) | key;
        {
            std::lock_guard lock(mutex_);
            if (const auto it = map_.find(k); it != map_.end()) return it->second;
        }
        const Entry e = fit();  // outside the lock: a bin fitted twice gives the same entry
        std::lock_guard lock(mutex_);
        return map_.emplace(k, e).first->second;
    }

private:
    std::mutex mutex_;
    std::unordered_map<std::uint64_t, Entry> map_;
};

SigmaModeTable resolve_sigma_modes(const Scene& scene, ls::GlobalFit fit) {
    SigmaModeTable t;
    t.table_lobes = std::make_shared<TableLobeCache>();
    const std::size_t n = scene.materials.size();
    t.global.resize(n);
    t.table.assign(n, std::numeric_limits<double>::quiet_NaN());
    t.median.assign(n, std::numeric_limits<double>::quiet_NaN());
    t.median_samples.assign(n, 0);
    ls::GlobalFitOptions g;
    g.fit = fit;
    for (std::size_t m = 0; m < n; ++m) {
        const Material& mat = scene.materials[m];
        // the scene loader fitted with the default (ndf_moment); another fit is computed here
        const bool given = mat.global_sigma_source == GlobalSigmaSource::scene;
        t.global[m] =
            given || fit == ls::GlobalFit::ndf_moment ? mat.global_sigma : ls::global_sigma(mat.bsdf, g).sigma;
        if (const auto* table = find_table(mat.bsdf))
            t.table[m] = table == std::get_if<ls::MerlBsdf<double>>(&mat.bsdf.variant())
                             ? t.global[m]
                             : ls::global_sigma(*table, g).sigma;
    }
    return t;
}

namespace {
/// --sigma local at a vertex (and the --sigma-shadow measurement).
/// With f given: f = bsdf.eval(i, o) from the same call (eval_with_sigma_only), σ bit for bit
/// the one without it.
double local_mode_sigma(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, std::size_t m,
                        const V3& i, const V3& o, Rgb* f = nullptr) {
    const auto& bsdf = scene.materials[m].bsdf;
    // a failed estimate: the material's global σ (hslt::step_sigma), or with --sigma-fallback max
    // the estimator's own σ_max (the trap docs/results.md measures)
    if (opt.sigma_fallback_max) {
        if (f) *f = bsdf.eval(i, o);
        return ls::local_sigma(bsdf, i, o, opt.sigma_method, opt.sigma_options).sigma;
    }
    // σ alone with the options checked once; the unit entry when the directions are unit (the
    // walk's and the path's directions are normalised; a degenerate segment is not)
    std::optional<ls::CheckedSigmaOptions> own;
    const ls::CheckedSigmaOptions& ck = t.checked ? *t.checked : own.emplace(opt.sigma_options.checked());
    const auto unit = [](const V3& v) { return std::abs(glm::dot(v, v) - 1) <= 1e-9; };  // false for NaN
    const bool u = unit(i) && unit(o);
    if (f) {
        const auto r = u ? ls::eval_with_sigma_only(ls::assume_unit, bsdf, i, o, opt.sigma_method, ck)
                         : ls::eval_with_sigma_only(bsdf, i, o, opt.sigma_method, ck);
        *f = r.f;
        return hs::step_sigma(r.sigma, t.global[m]);
    }
    if (u)
        return hs::vertex_sigma(ls::assume_unit, hs::SigmaMode::local, bsdf, i, o, t.global[m], opt.sigma_method, ck);
    return hs::vertex_sigma(hs::SigmaMode::local, bsdf, i, o, t.global[m], opt.sigma_method, ck);
}

/// The mode's σ, without the shadow computation.
double mode_sigma_plain(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, std::size_t m,
                        const V3& i, const V3& o) {
    switch (opt.sigma) {
        case SigmaSource::global:
            return hs::vertex_sigma(hs::SigmaMode::global, scene.materials[m].bsdf, i, o, t.global[m], opt.sigma_method,
                                    opt.sigma_options);
        case SigmaSource::median:
            return t.median[m];
        case SigmaSource::lobe: {
            ls::LobeRoughnessOptions lo;
            lo.table_sigma = t.table[m];
            lo.channel_weights = opt.sigma_options.channel_weights;
            return ls::lobe_roughness(scene.materials[m].bsdf, i, o, lo);
        }
        case SigmaSource::local:
            break;
    }
    return local_mode_sigma(t, opt, scene, m, i, o);
}
}  // namespace

double mode_sigma(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material, const V3& i,
                  const V3& o) {
    const std::size_t m = std::size_t(material);
    if (opt.sigma_shadow && opt.sigma != SigmaSource::local) {            // the local σ's cost, its value unused
        volatile double sink = local_mode_sigma(t, opt, scene, m, i, o);  // kept: a volatile store
        (void)sink;
    }
    return mode_sigma_plain(t, opt, scene, m, i, o);
}

double mode_sigma_with_f(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material,
                         const V3& i, const V3& o, Rgb& f) {
    const std::size_t m = std::size_t(material);
    if (opt.sigma == SigmaSource::local) return local_mode_sigma(t, opt, scene, m, i, o, &f);
    if (!opt.sigma_shadow) {
        f = scene.materials[m].bsdf.eval(i, o);
        return mode_sigma(t, opt, scene, material, i, o);
    }
    // --sigma-shadow where f and σ are fused: f from the fused local call (what a local run pays),
    // its σ discarded; the mode's own σ without a second shadow computation
    volatile double sink = local_mode_sigma(t, opt, scene, m, i, o, &f);
    (void)sink;
    return mode_sigma_plain(t, opt, scene, m, i, o);
}

ls::LocalLobes mode_lobes(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material,
                          const V3& i, const V3& o) {
    const Material& mat = scene.materials[std::size_t(material)];
    ls::LocalLobesOptions lo;
    lo.method = opt.sigma_method;
    lo.sigma = opt.sigma_options;
    lo.diffuse = opt.hslt.diffuse_sigma;
    lo.channel_weights = opt.sigma_options.channel_weights;
    const bool table = std::holds_alternative<ls::MerlBsdf<double>>(mat.bsdf.variant());
    const bool valid = i.z > 0 && o.z > 0 && std::isfinite(i.x + i.y + i.z + o.x + o.y + o.z);
    if (!table || !valid || !t.table_lobes) return ls::local_lobes(mat.bsdf, i, o, lo);
    // the bin: θi, the azimuth of h from i's (|Δφ| ∈ [0, π], the table is isotropic and the slice
    // of i held is the vertical plane of h), θh
    const V3 h = glm::normalize(i + o);
    const double hxy = std::hypot(h.x, h.y), ixy = std::hypot(i.x, i.y);
    const double th_i = std::acos(std::clamp(i.z, -1.0, 1.0)), th_h = std::atan2(hxy, h.z);
    const double dphi =
        hxy > 1e-12 && ixy > 1e-12 ? std::acos(std::clamp((h.x * i.x + h.y * i.y) / (hxy * ixy), -1.0, 1.0)) : 0.0;
    using C = TableLobeCache;
    const auto bin = [](double v, double range, int n) { return std::clamp(int(v / range * n), 0, n - 1); };
    const int bi = bin(th_i, std::numbers::pi / 2, C::bins_i), bp = bin(dphi, std::numbers::pi, C::bins_phi),
              bh = bin(th_h, std::numbers::pi / 2, C::bins_h);
    const std::uint32_t key = std::uint32_t((bi * C::bins_phi + bp) * C::bins_h + bh);
    const C::Entry e = t.table_lobes->get(std::size_t(material), key, [&] {
        C::Entry r;
        const double ti = (bi + 0.5) * (std::numbers::pi / 2) / C::bins_i,
                     ph = (bp + 0.5) * std::numbers::pi / C::bins_phi,
                     tc = (bh + 0.5) * (std::numbers::pi / 2) / C::bins_h;
        const V3 ic(std::sin(ti), 0, std::cos(ti));
        const V3 hc(std::sin(tc) * std::cos(ph), std::sin(tc) * std::sin(ph), std::cos(tc));
        const V3 oc = hc * (2 * glm::dot(ic, hc)) - ic;
        if (!(oc.z > 1e-6)) return r;
        r.lobes = ls::local_lobes(mat.bsdf, ic, glm::normalize(oc), lo);
        r.t_centre = std::tan(tc);
        r.fitted = true;
        return r;
    });
    if (!e.fitted) return ls::local_lobes(mat.bsdf, i, o, lo);
    // the Gaussians' weights at this tan θh: w_k ∝ w_k(centre)·exp(−(t² − t_c²)/σ_k²)
    const double t0 = hxy / h.z;
    std::array<double, ls::LocalLobes::capacity> lw{};
    double hi = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < e.lobes.size(); ++k) {
        const double s = e.lobes[k].sigma;
        lw[k] = std::log(e.lobes[k].weight) - (t0 * t0 - e.t_centre * e.t_centre) / (s * s);
        hi = std::max(hi, lw[k]);
    }
    ls::LocalLobes out;
    for (std::size_t k = 0; k < e.lobes.size(); ++k) out.add(std::exp(lw[k] - hi), e.lobes[k].sigma);
    out.normalise(e.lobes[0].sigma);
    return out;
}

void set_medians(SigmaModeTable& t, std::vector<std::vector<double>> samples) {
    samples.resize(t.median.size());
    for (std::size_t m = 0; m < t.median.size(); ++m) {
        std::vector<double>& v = samples[m];
        t.median_samples[m] = v.size();
        if (v.empty()) {
            t.median[m] = t.global[m];
            continue;
        }
        const auto mid = v.begin() + std::ptrdiff_t((v.size() - 1) / 2);
        std::nth_element(v.begin(), mid, v.end());
        t.median[m] = *mid;
    }
}

}  // namespace lsr

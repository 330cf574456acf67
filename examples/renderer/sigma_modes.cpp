// localsigma example renderer — the σ modes (sigma_modes.hpp).
#include "sigma_modes.hpp"

#include <localsigma/hslt/step_size.hpp>
#include <localsigma/sigma/lobe.hpp>
#include <localsigma/sigma/local_sigma.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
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

SigmaModeTable resolve_sigma_modes(const Scene& scene, ls::GlobalFit fit) {
    SigmaModeTable t;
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

double mode_sigma(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material, const V3& i,
                  const V3& o) {
    const std::size_t m = std::size_t(material);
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
    // a failed estimate: the material's global σ (hslt::step_sigma), or with --sigma-fallback max
    // the estimator's own σ_max (the trap docs/results.md measures)
    if (opt.sigma_fallback_max)
        return ls::local_sigma(scene.materials[m].bsdf, i, o, opt.sigma_method, opt.sigma_options).sigma;
    return hs::vertex_sigma(hs::SigmaMode::local, scene.materials[m].bsdf, i, o, t.global[m], opt.sigma_method,
                            opt.sigma_options);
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

// localsigma example renderer — where the half-vector step's σ comes from (`--sigma`,
// docs/renderer.md §5.9): the local σ of the BSDF at the vertex, or one of three baselines.
//
//   global  one σ per material: the scene's "global_sigma", else the library's global fit
//           (localsigma::global_sigma with --global-fit, default ndf_moment; docs/math.md §6)
//   lobe    the nominal roughness of the lobe responsible for f(i, o) (localsigma::lobe_roughness:
//           the component with the largest contribution; 1000 for a diffuse one), what the HSLT
//           authors' renderer uses; a MERL table inside the material counts with its global fit
//   median  one σ per material chosen with hindsight: the median local σ of a probe run before
//           the chains start (SigmaModeTable::median, filled by render_mlt)
//   local   localsigma::local_sigma at (i, o) with --slice/--measure/--sigma-method
#pragma once

#include "render_options.hpp"
#include "scene.hpp"

#include <localsigma/sigma/global.hpp>
#include <localsigma/sigma/lobes.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "geometry.hpp"

namespace lsr {

/// The lobe views of MERL tables, fitted per bin of the configuration (mode_lobes); shared by
/// the render's threads.
class TableLobeCache;

/// Per material, what the modes need, resolved once per render.
struct SigmaModeTable {
    std::shared_ptr<TableLobeCache> table_lobes;  ///< mode_lobes' fits (created by resolve_sigma_modes)
    std::vector<double> global;                   ///< σ of --sigma global
    /// --sigma lobe: the roughness of the (first) MERL table inside the material: the material's
    /// global σ when the material is the table itself, else the table's own fit; NaN: no table.
    std::vector<double> table;
    std::vector<double> median;                 ///< σ of --sigma median (NaN until the probe ran)
    std::vector<std::uint64_t> median_samples;  ///< probe samples behind it (0: fell back to global)
    /// The run's σ options checked once (SigmaOptions::checked()), set by the renderer; without
    /// it mode_sigma checks RenderOptions::sigma_options per call.
    std::optional<localsigma::CheckedSigmaOptions> checked;
};

/// The global and table values of every material of the scene for the given fit (materials whose
/// scene entry gives "global_sigma" keep it).
SigmaModeTable resolve_sigma_modes(const Scene& scene, localsigma::GlobalFit fit);

/// σ at a vertex of material `material` (index into scene.materials) with local directions i, o.
double mode_sigma(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material, const V3& i,
                  const V3& o);

/// The same with f = bsdf.eval(i, o) of the material from the same call where the mode is local
/// (eval_with_sigma_only; σ bit for bit mode_sigma's), else from eval.
double mode_sigma_with_f(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material,
                         const V3& i, const V3& o, Rgb& f);

/// The lobe view at a vertex of material `material` with local directions i, o (the HSLT move's
/// lobe draw, HsltOptions::lobes): localsigma::local_lobes with the run's σ method and options,
/// a diffuse component at HsltOptions::diffuse_sigma. A material that is a MERL table itself is
/// fitted once per bin of (θi, the half vector's azimuth from i's, θh) — 32 × 32 × 8 bins, the
/// fit of the bin's centre — and the two Gaussians' weights are then evaluated at this
/// configuration's tan θh: a deterministic function of (i, o), as the Metropolis ratio needs, at
/// the price of one fit (about 0.1 ms) per bin visited.
localsigma::LocalLobes mode_lobes(const SigmaModeTable& t, const RenderOptions& opt, const Scene& scene, int material,
                                  const V3& i, const V3& o);

/// Fills t.median from the probe's local σ values per material: the lower median (element
/// ⌊(n − 1)/2⌋ of the sorted values); a material without samples falls back to its global σ.
void set_medians(SigmaModeTable& t, std::vector<std::vector<double>> samples);

}  // namespace lsr

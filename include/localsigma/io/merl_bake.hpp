// localsigma — tabulate any model into a MERL table ("baking"), e.g. to test the table code
// against the model's own σ or to hand an analytic material to MERL-format tools.
//
// Every bin (ih, id, ip) is evaluated at its sample position (the bin's lower edge, as the
// interpolated lookup assumes: θh = (ih/90)²·π/2, θd = id°, φd = ip°) with φh = 0 (the table is
// isotropic: an anisotropic model is sampled along φh = 0 only), and stored as raw = f/scale.
// Configurations with a direction at or below the horizon get `no_data` (−1 by default, the
// format's "no data" marker). A non-finite model value throws std::domain_error naming the bin.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "../bsdf/concepts.hpp"
#include "merl.hpp"

namespace localsigma {

struct MerlBakeOptions {
    double no_data = -1.0;  ///< raw value stored where i or o is at or below the horizon
    double phi_h = 0.0;     ///< azimuth of h at which the model is sampled
};

template <class T = double, Bsdf M>
MerlTable<T> bake_merl(const M& model, const MerlBakeOptions& opt = {}) {
    if (!std::isfinite(opt.no_data) || !std::isfinite(opt.phi_h))
        throw std::invalid_argument("localsigma::bake_merl: no_data and phi_h must be finite");
    std::vector<T> raw(merl::kValues);
    for (int ih = 0; ih < merl::kThetaHRes; ++ih) {
        const double theta_h = merl::theta_h_sample(ih);
        for (int id = 0; id < merl::kThetaDRes; ++id) {
            const double theta_d = merl::theta_d_sample(id);
            for (int ip = 0; ip < merl::kPhiDRes; ++ip) {
                Vec3<double> i, o;
                from_half_diff({theta_h, opt.phi_h, theta_d, merl::phi_d_sample(ip)}, i, o);
                const std::size_t b = merl::bin(ih, id, ip);
                if (!(i.z > 0 && o.z > 0)) {
                    for (int c = 0; c < 3; ++c)
                        raw[static_cast<std::size_t>(c) * merl::kBins + b] = static_cast<T>(opt.no_data);
                    continue;
                }
                const Rgb<double> f = model.eval(i, o);
                for (int c = 0; c < 3; ++c) {
                    const double v = f[c] / merl::kScale[static_cast<std::size_t>(c)];
                    const T stored = static_cast<T>(v);
                    if (!std::isfinite(v) || !std::isfinite(stored))
                        throw std::domain_error("localsigma::bake_merl: non-finite value at bin (theta_h " +
                                                std::to_string(ih) + ", theta_d " + std::to_string(id) + ", phi_d " +
                                                std::to_string(ip) + ")");
                    raw[static_cast<std::size_t>(c) * merl::kBins + b] = stored;
                }
            }
        }
    }
    return MerlTable<T>(std::move(raw));
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

// localsigma example renderer — render statistics (docs/renderer.md §3).
#include "render_options.hpp"

#include <cmath>

namespace lsr {

double SigmaStats::quantile(double q) const {
    if (count == 0) return 0;
    const double target = q * double(count);
    double acc = 0;
    for (std::size_t b = 0; b < log_hist.size(); ++b) {
        acc += double(log_hist[b]);
        if (acc >= target) return std::pow(10.0, -5.0 + 7.0 * (double(b) + 0.5) / double(log_hist.size()));
    }
    return std::pow(10.0, 2.0);
}

}  // namespace lsr

// localsigma example renderer — the pinhole camera: film point ↔ direction and the film Jacobian
// (docs/renderer.md §2).
#pragma once

#include "geometry.hpp"

namespace lsr {

/// Pinhole camera. Film coordinates (x, y) ∈ [0, W) × [0, H) pixels, y down.
struct Camera {
    V3 position{0}, forward{0, 0, -1}, right{1, 0, 0}, up{0, 1, 0};
    double fov_y_deg = 40;
    int width = 256, height = 256;
    double tan_half = 0;  ///< tan(fov_y/2)
    double focal_px = 0;  ///< film distance in pixels: H/(2 tan(fov_y/2))

    void finalize();
    /// Unit direction through film point (x, y).
    V3 direction(double x, double y) const;
    /// Film point of a direction (false if behind the camera).
    bool film_point(const V3& d, double& x, double& y) const;
    /// dA_film/dω at direction d: focal_px²/cos³θ (pixels per steradian).
    double film_per_solid_angle(const V3& d) const;
    /// True if the film point lies on the film [0, W) × [0, H).
    bool on_film(double x, double y) const { return x >= 0 && x < width && y >= 0 && y < height; }
};

}  // namespace lsr

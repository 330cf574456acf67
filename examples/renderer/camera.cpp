// localsigma example renderer — the pinhole camera (docs/renderer.md §2).
#include "camera.hpp"

#include <cmath>
#include <numbers>

namespace lsr {

void Camera::finalize() {
    tan_half = std::tan(fov_y_deg * std::numbers::pi / 360.0);
    focal_px = height / (2.0 * tan_half);
}

V3 Camera::direction(double x, double y) const {
    const V3 d = forward * focal_px + right * (x - 0.5 * width) + up * (0.5 * height - y);
    return glm::normalize(d);
}

bool Camera::film_point(const V3& d, double& x, double& y) const {
    const double c = glm::dot(d, forward);
    if (!(c > 0)) return false;
    const double s = focal_px / c;
    x = 0.5 * width + glm::dot(d, right) * s;
    y = 0.5 * height - glm::dot(d, up) * s;
    return true;
}

// The film at distance focal_px: dA_film = focal_px² dω / cos³θ (the inverse-square law and the
// film's obliquity, cos θ = d·forward).
double Camera::film_per_solid_angle(const V3& d) const {
    const double c = glm::dot(d, forward);
    return focal_px * focal_px / (c * c * c);
}

}  // namespace lsr

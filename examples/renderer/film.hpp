// localsigma example renderer — the film: per-pixel RGB accumulation in double precision, MLT
// splatting, and the conversion to an Image (docs/renderer.md §4–§5).
#pragma once

#include "image.hpp"
#include "scene.hpp"

#include <cstddef>
#include <vector>

namespace lsr {

class Film {
public:
    Film(int width, int height);

    int width() const { return width_; }
    int height() const { return height_; }
    std::size_t pixel_count() const { return std::size_t(width_) * std::size_t(height_); }

    /// Adds c to pixel q = y·W + x.
    void add(std::size_t q, const Rgb& c) {
        acc_[3 * q] += c.x;
        acc_[3 * q + 1] += c.y;
        acc_[3 * q + 2] += c.z;
    }
    /// Adds c·k to the pixel holding film point (x, y) (clamped to the film).
    void splat(double x, double y, const Rgb& c, double k);
    /// Adds another film of the same size, pixel by pixel.
    void add(const Film& other);

    /// Every pixel times `scale`.
    Image to_image(double scale) const;
    /// Pixel q divided by count[q] (0 where count[q] = 0).
    Image to_image(const std::vector<double>& count) const;

private:
    int width_, height_;
    std::vector<double> acc_;  ///< 3 doubles per pixel, row-major, top row first
};

}  // namespace lsr

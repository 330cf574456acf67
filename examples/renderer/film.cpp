// localsigma example renderer — the film (docs/renderer.md §4–§5).
#include "film.hpp"

#include <algorithm>

namespace lsr {

Film::Film(int width, int height)
    : width_(width), height_(height), acc_(3 * std::size_t(width) * std::size_t(height), 0.0) {}

void Film::splat(double x, double y, const Rgb& c, double k) {
    const int px = std::min(width_ - 1, std::max(0, int(x)));
    const int py = std::min(height_ - 1, std::max(0, int(y)));
    const std::size_t q = std::size_t(py) * std::size_t(width_) + std::size_t(px);
    acc_[3 * q] += c.x * k;
    acc_[3 * q + 1] += c.y * k;
    acc_[3 * q + 2] += c.z * k;
}

void Film::add(const Film& other) {
    for (std::size_t q = 0; q < acc_.size(); ++q) acc_[q] += other.acc_[q];
}

namespace {
template <class Weight>
Image convert(int width, int height, const std::vector<double>& acc, Weight weight) {
    Image img(width, height);
    const std::size_t n = std::size_t(width) * std::size_t(height);
    for (std::size_t q = 0; q < n; ++q) {
        const double w = weight(q);
        for (int c = 0; c < 3; ++c) img.rgb[3 * q + std::size_t(c)] = float(acc[3 * q + std::size_t(c)] * w);
    }
    return img;
}
}  // namespace

Image Film::to_image(double scale) const {
    return convert(width_, height_, acc_, [scale](std::size_t) { return scale; });
}

Image Film::to_image(const std::vector<double>& count) const {
    return convert(width_, height_, acc_, [&count](std::size_t q) { return count[q] > 0 ? 1.0 / count[q] : 0.0; });
}

}  // namespace lsr

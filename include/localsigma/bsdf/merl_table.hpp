// localsigma — a MERL BRDF table in memory (Matusik, Pfister, Brand, McMillan 2003, "A data-driven
// reflectance model", ACM TOG 22(3)): the table's layout, its reference indexing and MerlTable<T>.
// This is what the model (bsdf/merl.hpp) evaluates; reading and writing files in the MERL format
// is io/merl.hpp's, baking a model into a table io/merl_bake.hpp's.
//
// Layout: 3 channels × 90 × 90 × 180 raw values (θh, θd, φd resolutions), channel-major: all R,
// then all G, then all B. Bin of (ih, id, ip) within a channel: ip + 180·(id + 90·ih).
// BRDF value = raw value × scale, scales R 1/1500, G 1.15/1500, B 1.66/1500. Negative raw values
// mean "no data" (below the horizon or not measured).
// Index mapping of the reference reader (MERL's BRDFRead.cpp; pbrt-v2's measured.cpp uses the same):
//   θh: i = int(sqrt((θh/(π/2))·90·90)), non-linear, θh ≤ 0 → 0, clamped to [0, 89]
//   θd: j = int(θd/(π/2)·90) clamped to [0, 89]
//   φd: φd < 0 → φd + π (reciprocity + isotropy fold); k = int(φd/π·360/2) clamped to [0, 179]
// The functions in namespace merl reproduce that arithmetic operation for operation, so indices
// are bit-compatible with the reference (tests/bsdf/merl_test.cpp checks it).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "../core/half_vector.hpp"

namespace localsigma {

namespace merl {

inline constexpr int kThetaHRes = 90;                                                  ///< θh bins
inline constexpr int kThetaDRes = 90;                                                  ///< θd bins
inline constexpr int kPhiDRes = 180;                                                   ///< φd bins over [0, π)
inline constexpr std::size_t kBins = std::size_t(kThetaHRes) * kThetaDRes * kPhiDRes;  ///< per channel: 1,458,000
inline constexpr std::size_t kValues = 3 * kBins;                                      ///< 4,374,000
/// Raw value → BRDF value (sr⁻¹), per channel R, G, B.
inline constexpr std::array<double, 3> kScale{1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0};
/// kScale[c] as a function (device code cannot index a host constexpr array at run time).
LOCALSIGMA_HOST_DEVICE constexpr double scale(int c) {
    return c == 0 ? 1.0 / 1500.0 : c == 1 ? 1.15 / 1500.0 : 1.66 / 1500.0;
}

inline constexpr double kPi = std::numbers::pi;  // == the reference's M_PI literal as a double

/// Reference θh index (non-linear): int(sqrt((θh/(π/2))·90·90)), θh ≤ 0 (and NaN) → 0, ≥ 89 → 89.
LOCALSIGMA_HOST_DEVICE inline int theta_h_index(double theta_h) {
    if (!(theta_h > 0.0)) return 0;
    const double deg = (theta_h / (kPi / 2.0)) * kThetaHRes;
    const double x = std::sqrt(deg * kThetaHRes);
    if (!(x < kThetaHRes - 1)) return kThetaHRes - 1;  // clamp before the cast (no UB for huge x)
    return static_cast<int>(x);
}
/// Reference θd index: int(θd/(π/2)·90) clamped to [0, 89] (NaN → 0).
LOCALSIGMA_HOST_DEVICE inline int theta_d_index(double theta_d) {
    const double x = theta_d / (kPi * 0.5) * kThetaDRes;
    if (!(x > 0.0)) return 0;
    if (!(x < kThetaDRes - 1)) return kThetaDRes - 1;
    return static_cast<int>(x);
}
/// Reference φd index: φd < 0 → φd + π, then int(φd/π·360/2) clamped to [0, 179] (NaN → 0).
LOCALSIGMA_HOST_DEVICE inline int phi_d_index(double phi_d) {
    if (phi_d < 0.0) phi_d += kPi;
    const double x = phi_d / kPi * (2 * kPhiDRes) / 2;
    if (!(x > 0.0)) return 0;
    if (!(x < kPhiDRes - 1)) return kPhiDRes - 1;
    return static_cast<int>(x);
}
/// Bin within a channel: ip + 180·(id + 90·ih).
LOCALSIGMA_HOST_DEVICE constexpr std::size_t bin(int ih, int id, int ip) {
    return static_cast<std::size_t>(ip) +
           static_cast<std::size_t>(kPhiDRes) *
               (static_cast<std::size_t>(id) + std::size_t(kThetaDRes) * static_cast<std::size_t>(ih));
}

/// Sample positions of bin (ih, id, ip): its lower edge, i.e. the coordinate the reference
/// floor() maps to the bin's index exactly (docs/merl.md, "Sample positions").
/// θh_i = (i/90)²·π/2, θd_j = j·π/180, φd_k = k·π/180.
LOCALSIGMA_HOST_DEVICE constexpr double theta_h_sample(int ih) {
    const double r = double(ih) / kThetaHRes;
    return r * r * (kPi / 2);
}
LOCALSIGMA_HOST_DEVICE constexpr double theta_d_sample(int id) { return double(id) * (kPi / 2) / kThetaDRes; }
LOCALSIGMA_HOST_DEVICE constexpr double phi_d_sample(int ip) { return double(ip) * kPi / kPhiDRes; }

/// Rusinkiewicz angles computed exactly as the reference reader does (its
/// std_coords_to_half_diff_coords, from vectors instead of spherical angles): h = (i + o)/2
/// normalised by its length, θh = acos(h_z), φh = atan2(h_y, h_x); d = rotations of normalize(i)
/// by −φh about z and −θh about y, each by the reference's Rodrigues arithmetic.
/// i and o are used as given for h (the reference adds its un-normalised vectors there).
LOCALSIGMA_HOST_DEVICE inline HalfDiff reference_half_diff(const Vec3<double>& in, const Vec3<double>& out) {
    auto normalize_ref = [](double* v) {
        const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        v[0] = v[0] / len;
        v[1] = v[1] / len;
        v[2] = v[2] / len;
    };
    // out = v cos + axis (axis·v)(1 − cos) + (axis × v) sin, in the reference's order of operations
    auto rotate_ref = [](const double* v, const double* axis, double angle, double* r) {
        const double c = std::cos(angle), s = std::sin(angle);
        r[0] = v[0] * c;
        r[1] = v[1] * c;
        r[2] = v[2] * c;
        double tmp = axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2];
        tmp = tmp * (1.0 - c);
        r[0] += axis[0] * tmp;
        r[1] += axis[1] * tmp;
        r[2] += axis[2] * tmp;
        const double cr[3] = {axis[1] * v[2] - axis[2] * v[1], axis[2] * v[0] - axis[0] * v[2],
                              axis[0] * v[1] - axis[1] * v[0]};
        r[0] += cr[0] * s;
        r[1] += cr[1] * s;
        r[2] += cr[2] * s;
    };
    double inv[3] = {in.x, in.y, in.z};
    normalize_ref(inv);
    double half[3] = {(in.x + out.x) / 2.0, (in.y + out.y) / 2.0, (in.z + out.z) / 2.0};
    normalize_ref(half);
    HalfDiff a;
    a.theta_h = std::acos(half[2]);
    a.phi_h = std::atan2(half[1], half[0]);
    const double normal[3] = {0.0, 0.0, 1.0}, binormal[3] = {0.0, 1.0, 0.0};
    double tmp[3], diff[3];
    rotate_ref(inv, normal, -a.phi_h, tmp);
    rotate_ref(tmp, binormal, -a.theta_h, diff);
    a.theta_d = std::acos(diff[2]);
    a.phi_d = std::atan2(diff[1], diff[0]);
    return a;
}

/// Bin of a configuration by the reference lookup (isotropic: φh ignored).
LOCALSIGMA_HOST_DEVICE inline std::size_t reference_bin(const Vec3<double>& in, const Vec3<double>& out) {
    const HalfDiff a = reference_half_diff(in, out);
    return bin(theta_h_index(a.theta_h), theta_d_index(a.theta_d), phi_d_index(a.phi_d));
}

}  // namespace merl

/// A MERL table in memory: 3 channels × 90 × 90 × 180 raw values (unscaled, as in the file),
/// channel-major, stored as T = double (exact) or float (half the memory; rounds each value).
template <class T = double>
class MerlTable {
    static_assert(std::is_same_v<T, float> || std::is_same_v<T, double>, "MerlTable stores float or double");

public:
    using value_type = T;

    /// An empty table (no data; MerlBsdf and write_merl reject it).
    MerlTable() = default;
    /// Take ownership of raw values (size must be 3·90·90·180; throws std::invalid_argument).
    explicit MerlTable(std::vector<T> raw) : data_(std::move(raw)) {
        if (data_.size() != merl::kValues)
            throw std::invalid_argument("localsigma::MerlTable: expected " + std::to_string(merl::kValues) +
                                        " raw values (3 x 90 x 90 x 180), got " + std::to_string(data_.size()));
    }
    /// A full table with every raw value equal to `value`.
    static MerlTable filled(T value) { return MerlTable(std::vector<T>(merl::kValues, value)); }

    bool empty() const noexcept { return data_.empty(); }
    static constexpr int theta_h_res() { return merl::kThetaHRes; }
    static constexpr int theta_d_res() { return merl::kThetaDRes; }
    static constexpr int phi_d_res() { return merl::kPhiDRes; }

    /// Raw value of channel c (0 = R, 1 = G, 2 = B) at a bin (merl::bin).
    T raw(int c, std::size_t bin) const { return data_[static_cast<std::size_t>(c) * merl::kBins + bin]; }
    T& raw(int c, std::size_t bin) { return data_[static_cast<std::size_t>(c) * merl::kBins + bin]; }
    T raw(int c, int ih, int id, int ip) const { return raw(c, merl::bin(ih, id, ip)); }
    T& raw(int c, int ih, int id, int ip) { return raw(c, merl::bin(ih, id, ip)); }
    /// BRDF value (raw × scale; negative = no data is returned as is).
    double value(int c, std::size_t bin) const {
        return double(raw(c, bin)) * merl::kScale[static_cast<std::size_t>(c)];
    }
    /// The whole channel-major array (3·n values, or none when empty).
    const std::vector<T>& data() const noexcept { return data_; }
    const T* channel(int c) const { return data_.data() + static_cast<std::size_t>(c) * merl::kBins; }

    /// Bytes held: the value array plus the object itself (35.0 MB as double, 17.5 MB as float).
    std::size_t memory_bytes() const noexcept { return data_.capacity() * sizeof(T) + sizeof(*this); }
    /// Number of negative ("no data") raw values.
    std::size_t count_negative() const {
        return static_cast<std::size_t>(std::count_if(data_.begin(), data_.end(), [](T v) { return v < T(0); }));
    }

    friend bool operator==(const MerlTable& a, const MerlTable& b) { return a.data_ == b.data_; }

private:
    std::vector<T> data_;
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

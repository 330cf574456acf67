// localsigma — a MERL measured BRDF table as a model (Matusik et al. 2003; bsdf/merl_table.hpp has
// the table, io/merl.hpp reads and writes it in the MERL file format). docs/merl.md has the
// design, the measured interpolation error and σ accuracy.
//
// Two lookups:
//  - MerlLookup::nearest: the reference reader's lookup, bit for bit (its Rusinkiewicz arithmetic
//    and floor() indexing, merl::reference_bin). Piecewise constant: every derivative is 0, so
//    local σ of a nearest-bin table is `not_decreasing` — it exists to reproduce the reference.
//  - MerlLookup::interpolated (default): C¹ along θh, continuous everywhere:
//      * sample position of every bin = its lower edge (θh_i = (i/90)²·π/2, θd_j = j°, φd_k = k°),
//        the coordinate the reference maps to that bin; so θh = 0 and θd = 0 are samples and both
//        lookups agree at the samples;
//      * linear in θd and in φd (periodic: φd = 180° is φd = 0°), blending the four neighbouring
//        θh-columns; on the first θd cell [0°, 1°] the θd weight is (θd/1°)², so that f is even
//        (no corner) through d = n; negative ("no data") raw values count as 0;
//      * along θh: a cubic Hermite in the variable θh itself on the non-uniform grid θh_i, applied
//        to ln f (log domain), node slopes from the three-point parabola (third-order,
//        "non-uniform Catmull–Rom") limited by Hyman's monotonicity filter (slope clipped to
//        3·min of the adjacent secants, 0 at extrema). Interpolating in θh, not in the index
//        x = 90·sqrt(2θh/π), keeps dθh/dx = 2θh/x out of the derivative, which is what makes
//        df/dt finite and continuous at t → 0; the log domain keeps f > 0 and represents a
//        Gaussian-like lobe ln f ≈ c − tan²θh/σ² with an O(h²)-accurate slope independent of the
//        lobe width; the limiter stops spurious extrema between noisy samples.
//      * θh < 0 is the mirror image (f(−θh, θd, φd) = f(θh, θd, φd + π), the same table bin after
//        the φd fold), so the slope at θh = 0 is 0 and the interpolant is even through h = n;
//        beyond the last sample (88.02°) f is held constant (slope 0 at the last node).
//      * 0/no-data samples enter the log domain as ln(DBL_MIN) (FLT_MIN for float scalars): f falls
//        to exactly 0 at such a sample and is 0 where both bracketing θh samples have no data.
// Derivatives: `eval<S>` runs on Dual numbers (Method::dual); the Rusinkiewicz angles are
// computed with guards for h = n (θh = 0) and d = n (θd = 0), where acos/atan2/sqrt of duals are
// singular: at the pole the direction h moves in replaces φh (see merl_angles). `eval_jet`
// (Method::analytic) gives the exact derivative of the interpolant on the difference slice, where
// θd, φd are fixed and θh = θh0 + ε; on the incident slice (and for any jet along which θd or φd
// move) it falls back to the dual path.
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "../core/slice.hpp"
#include "merl_table.hpp"
#include "sampling.hpp"

namespace localsigma {

enum class MerlLookup {
    nearest,       ///< the reference reader's nearest-lower-bin lookup (piecewise constant)
    interpolated,  ///< linear in θd, φd; monotone cubic Hermite of ln f in θh (C¹ along θh)
};

constexpr const char* to_string(MerlLookup l) { return l == MerlLookup::nearest ? "nearest" : "interpolated"; }

/// Rusinkiewicz angles of an isotropic table: θh, θd ∈ [0, π/2], φd folded to [0, π].
template <Scalar S>
struct MerlAngles {
    S theta_h, theta_d, phi_d;
};

namespace detail::merl_interp {

/// |(x, y)|; where the value is exactly 0 the derivative parts are the right derivative
/// (|(x(ε), y(ε))| for ε → 0+), recursively for nested duals, so that no 0/0 appears.
template <std::floating_point F>
LOCALSIGMA_HOST_DEVICE F norm2(F x, F y) {
    return std::sqrt(x * x + y * y);
}
template <class T>
LOCALSIGMA_HOST_DEVICE Dual<T> norm2(const Dual<T>& x, const Dual<T>& y) {
    Dual<T> r;
    r.v = norm2(x.v, y.v);
    if (value_of(r.v) > 0)
        r.d = (x.v * x.d + y.v * y.d) / r.v;
    else
        r.d = norm2(x.d, y.d);
    return r;
}

template <std::floating_point F>
LOCALSIGMA_HOST_DEVICE bool all_zero(F x) {
    return x == 0;
}
template <class T>
LOCALSIGMA_HOST_DEVICE bool all_zero(const Dual<T>& x) {
    return all_zero(x.v) && all_zero(x.d);
}

/// Azimuth of the leading non-vanishing Taylor term of (x(ε), y(ε)): atan2 of the values, or of
/// the first derivatives if both values are 0, and so on; 0 if everything is 0.
template <std::floating_point F>
LOCALSIGMA_HOST_DEVICE double leading_azimuth(F y, F x) {
    return (y == 0 && x == 0) ? 0.0 : std::atan2(double(y), double(x));
}
template <class T>
LOCALSIGMA_HOST_DEVICE double leading_azimuth(const Dual<T>& y, const Dual<T>& x) {
    if (value_of(y) != 0 || value_of(x) != 0) return std::atan2(double(value_of(y)), double(value_of(x)));
    return leading_azimuth(y.d, x.d);
}

/// atan2(y, x) with the value at (0, 0) taken from the leading-order direction and zero
/// derivatives there (they multiply ∂f/∂φ, which vanishes where this is used: θh = 0 or θd = 0).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE S azimuth(const S& y, const S& x) {
    if (value_of(y) != 0 || value_of(x) != 0) return atan2(y, x);
    return S(leading_azimuth(y, x));
}

/// Whether a slice jet's angle changes along the slice (first or second derivative above 1e-9).
LOCALSIGMA_HOST_DEVICE inline bool moves(const Dual<double>& x) { return std::abs(x.d) > 1e-9; }
LOCALSIGMA_HOST_DEVICE inline bool moves(const Dual<Dual<double>>& x) {
    return std::abs(x.v.d) > 1e-9 || std::abs(x.d.d) > 1e-9;
}

/// θh of the samples: (i/90)²·π/2, i = 0…89.
inline constexpr std::array<double, merl::kThetaHRes> kThetaHNodes = [] {
    std::array<double, merl::kThetaHRes> a{};
    for (int k = 0; k < merl::kThetaHRes; ++k) a[static_cast<std::size_t>(k)] = merl::theta_h_sample(k);
    return a;
}();
/// θh of sample k: the table on the host, computed in device code (which cannot index a host
/// constexpr array at run time); the same double either way (two exact-rounded products).
LOCALSIGMA_HOST_DEVICE inline double theta_h_node(int k) {
#if defined(__CUDA_ARCH__)
    return merl::theta_h_sample(k);
#else
    return kThetaHNodes[static_cast<std::size_t>(k)];
#endif
}

/// Node slope of the log-domain Hermite: three-point parabola through (θ−, g−), (θ, g), (θ+, g+),
/// limited by Hyman's filter (|s| ≤ 3·min(|Δ−|, |Δ+|), s = 0 unless Δ−, Δ+ have one sign).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE S limited_slope(const S& gm, const S& g0, const S& gp, double hm, double hp) {
    const S dm = (g0 - gm) / S(hm), dp = (gp - g0) / S(hp);
    const double a = double(value_of(dm)), b = double(value_of(dp));
    if (!(a * b > 0)) return S(0);
    const S t = (dm * S(hp) + dp * S(hm)) / S(hm + hp);
    const S lim = std::abs(a) < std::abs(b) ? S(3) * abs(dm) : S(3) * abs(dp);
    if (std::abs(double(value_of(t))) <= double(value_of(lim))) return t;
    return a > 0 ? lim : -lim;
}

}  // namespace detail::merl_interp

/// Rusinkiewicz angles (θh, θd, φd folded to [0, π]) of (i, o) for any scalar, built to be
/// differentiable everywhere the BRDF is: d = R_z(−φh)·M·i with M the minimal rotation taking h
/// to n (smooth at h = n), θ = atan2(|xy|, z) with the guarded norm, φd = atan2(h_x d_y − h_y d_x,
/// h_x d_x + h_y d_y) (φh enters only through h_xy/|h_xy|, whose scale cancels). Where
/// |h_xy| < 1e-12 (h = n to rounding) the value of h_xy is snapped to 0 and the direction h moves in
/// (its derivative) stands for φh, as the slice frame does (docs/conventions.md §3); for plain
/// numbers at h = n, φh = 0 as in the reference. Directions must be unit and above the horizon.
template <Scalar S>
LOCALSIGMA_HOST_DEVICE MerlAngles<S> merl_angles(const Vec3<S>& i, const Vec3<S>& o) {
    namespace mi = detail::merl_interp;
    using B = base_scalar_t<S>;
    const Vec3<S> h = normalize(i + o);
    S hx = h.x, hy = h.y;
    if (std::hypot(double(value_of(hx)), double(value_of(hy))) < 1e-12) {
        set_value(hx, B(0));
        set_value(hy, B(0));
    }
    MerlAngles<S> a;
    a.theta_h = atan2(mi::norm2(hx, hy), h.z);
    // dm = M·i = i c + k×i + k (k·i)/(1 + c), k = h×n = (h_y, −h_x, 0), c = h_z
    const S c = h.z;
    const S q = (hy * i.x - hx * i.y) / (S(1) + c);
    const S dx = i.x * c - hx * i.z + hy * q;
    const S dy = i.y * c - hy * i.z - hx * q;
    const S dz = i.z * c + hx * i.x + hy * i.y;
    a.theta_d = atan2(mi::norm2(dx, dy), dz);
    S phi = (mi::all_zero(hx) && mi::all_zero(hy)) ? mi::azimuth(dy, dx)  // φh = 0 convention
                                                   : mi::azimuth(hx * dy - hy * dx, hx * dx + hy * dy);
    if (value_of(phi) < 0) phi = phi + S(std::numbers::pi_v<B>);
    a.phi_d = phi;
    return a;
}

/// The lookups of a MERL table over values the caller owns: a non-owning view (pointer and
/// lookup), trivially copyable, whose evaluation is host and device code (LOCALSIGMA_HOST_DEVICE).
/// For a CUDA kernel, copy MerlTable::data() (merl::kValues values of T, channel-major: channel c,
/// bin b at data[c·merl::kBins + b]) to device memory and view it there; MerlBsdf is the owning
/// model on the host (its eval is this class's). A view of no data (nullptr) evaluates to 0.
template <class T = double>
class MerlView {
public:
    MerlView() = default;
    /// data: merl::kValues values in MerlTable's layout, alive while the view is used.
    LOCALSIGMA_HOST_DEVICE explicit MerlView(const T* data, MerlLookup lookup = MerlLookup::interpolated)
        : data_(data), lookup_(lookup) {}

    LOCALSIGMA_HOST_DEVICE const T* data() const noexcept { return data_; }
    LOCALSIGMA_HOST_DEVICE MerlLookup lookup() const noexcept { return lookup_; }

    /// f(i, o), no cosine (docs/conventions.md); 0 at or below the horizon.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0) || data_ == nullptr) return Rgb<S>(S(0));
        if (lookup_ == MerlLookup::nearest) {
            const Rgb<double> f = eval_nearest(vec_cast<double>(i), vec_cast<double>(o));
            return {S(f.x), S(f.y), S(f.z)};
        }
        const MerlAngles<S> a = merl_angles(i, o);
        return interpolate(a.theta_h, a.theta_d, a.phi_d);
    }

    /// The reference lookup: raw value of merl::reference_bin(i, o) × scale, no-data as 0.
    LOCALSIGMA_HOST_DEVICE Rgb<double> eval_nearest(const Vec3<double>& i, const Vec3<double>& o) const {
        if (data_ == nullptr) return Rgb<double>(0.0);
        const std::size_t b = merl::reference_bin(i, o);
        return {positive_scaled(0, b), positive_scaled(1, b), positive_scaled(2, b)};
    }

    /// f at Rusinkiewicz angles (φd any real: folded modulo π), with this model's lookup.
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> eval_angles(const S& theta_h, const S& theta_d, const S& phi_d) const {
        using B = base_scalar_t<S>;
        if (data_ == nullptr) return Rgb<S>(S(0));
        const double pi = std::numbers::pi;
        S phi = phi_d - S(B(std::floor(double(value_of(phi_d)) / pi) * pi));
        if (lookup_ == MerlLookup::nearest) {
            const std::size_t b =
                merl::bin(merl::theta_h_index(double(value_of(theta_h))),
                          merl::theta_d_index(double(value_of(theta_d))), merl::phi_d_index(double(value_of(phi))));
            return {S(positive_scaled(0, b)), S(positive_scaled(1, b)), S(positive_scaled(2, b))};
        }
        return interpolate(theta_h, theta_d, phi);
    }

    /// Method::analytic: on the difference slice θd, φd are fixed and θh = θh0 + ε exactly, so the
    /// jets are those of the interpolant in θh (exact); on the incident slice, and for the nearest
    /// lookup, the dual path eval<J>.
    template <class J>
    LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j) const {
        if (lookup_ == MerlLookup::nearest || !j.cos_d_constant) return eval(j.p.i, j.p.o);
        if (!(value_of(j.p.i.z) > 0 && value_of(j.p.o.z) > 0)) return Rgb<J>(J(0));
        // angles of the configuration (values; the jet's direction of motion fixes φd at h = n)
        const MerlAngles<J> a = merl_angles(j.p.i, j.p.o);
        // A jet that is not a true difference slice (θd or φd move, e.g. a configuration derived
        // by another model) takes the dual path.
        if (detail::merl_interp::moves(a.theta_d) || detail::merl_interp::moves(a.phi_d)) return eval(j.p.i, j.p.o);
        const double theta_h0 = std::atan(std::sqrt(value_of(j.u)));
        J theta;
        if constexpr (is_dual_v<typename J::value_type>)
            theta = J(typename J::value_type(theta_h0, 1.0), typename J::value_type(1.0, 0.0));
        else
            theta = J(theta_h0, 1.0);
        return interpolate(theta, J(value_of(a.theta_d)), J(value_of(a.phi_d)));
    }

    /// The interpolated lookup at angles θh ≥ 0, θd ∈ [0, π/2], φd ∈ [0, π] (see the header).
    template <Scalar S>
    LOCALSIGMA_HOST_DEVICE Rgb<S> interpolate(const S& theta_h_in, const S& theta_d, const S& phi_d) const {
        namespace mi = detail::merl_interp;
        using B = base_scalar_t<S>;
        if (data_ == nullptr) return Rgb<S>(S(0));
        constexpr int nh = merl::kThetaHRes, nd = merl::kThetaDRes, np = merl::kPhiDRes;
        const double deg = 180.0 / std::numbers::pi;
        // θd: linear between j0 and j0 + 1, clamped to the last sample (89°)
        S xd = theta_d * S(B(deg));
        const double xdv = double(value_of(xd));
        if (!(xdv >= 0)) xd = S(0);  // (a value of exactly 0 keeps its derivatives)
        if (xdv >= nd - 1) xd = S(B(nd - 1));
        const int j0 = std::clamp(static_cast<int>(std::floor(double(value_of(xd)))), 0, nd - 2);
        // On the first cell [0°, 1°] the weight is quadratic, (θd/1°)²: f is even in θd through
        // d = n (θd → −θd is φd → φd + π, the same bin), and a linear weight would put a corner there.
        const S wd = j0 == 0 ? xd * xd : xd - S(B(j0));
        // φd: linear, periodic (node 180 is node 0)
        S xp = phi_d * S(B(deg));
        const double xpv = double(value_of(xp));
        if (!(xpv >= 0)) xp = S(0);
        if (xpv > np) xp = S(B(np));
        const int k0 = std::clamp(static_cast<int>(std::floor(double(value_of(xp)))), 0, np - 1);
        const int k1 = (k0 + 1) % np;
        const S wp = xp - S(B(k0));
        const S w00 = (S(1) - wd) * (S(1) - wp), w10 = wd * (S(1) - wp), w01 = (S(1) - wd) * wp, w11 = wd * wp;
        // the blended θh-column at node ih, channel c (no data counts as 0)
        auto column = [&](int c, int ih) {
            return S(B(positive_raw(c, merl::bin(ih, j0, k0)))) * w00 +
                   S(B(positive_raw(c, merl::bin(ih, j0 + 1, k0)))) * w10 +
                   S(B(positive_raw(c, merl::bin(ih, j0, k1)))) * w01 +
                   S(B(positive_raw(c, merl::bin(ih, j0 + 1, k1)))) * w11;
        };
        // θh: interval [θ_i0, θ_i0+1] on the sample grid (θh < 0 is the mirror image)
        const S theta_h = value_of(theta_h_in) < 0 ? -theta_h_in : theta_h_in;
        const double th = double(value_of(theta_h));
        Rgb<S> f(S(0));
        if (th >= mi::theta_h_node(nh - 1)) {  // beyond the last sample: constant
            for (int c = 0; c < 3; ++c) f[c] = column(c, nh - 1) * S(B(merl::scale(c)));
            return f;
        }
        int i0 = std::clamp(static_cast<int>(nh * std::sqrt(std::max(0.0, th) / (std::numbers::pi / 2))), 0, nh - 2);
        while (i0 < nh - 2 && th >= mi::theta_h_node(i0 + 1)) ++i0;
        while (i0 > 0 && th < mi::theta_h_node(i0)) --i0;
        const int ilo = std::max(i0 - 1, 0), ihi = std::min(i0 + 2, nh - 1);
        const double ta = mi::theta_h_node(i0), tb = mi::theta_h_node(i0 + 1);
        const double hstep = tb - ta;
        const S s = (theta_h - S(B(ta))) / S(B(hstep));
        const S s2 = s * s, s3 = s2 * s;
        const S h00 = S(2) * s3 - S(3) * s2 + S(1), h10 = s3 - S(2) * s2 + s, h01 = S(3) * s2 - S(2) * s3,
                h11 = s3 - s2;
        const B floor_v = std::numeric_limits<B>::min();
        for (int c = 0; c < 3; ++c) {
            S v[4] = {S(0), S(0), S(0), S(0)};
            for (int k = ilo; k <= ihi; ++k) v[k - i0 + 1] = column(c, k);
            if (!(value_of(v[1]) > 0) && !(value_of(v[2]) > 0)) continue;  // no data on either side: 0
            S g[4] = {S(0), S(0), S(0), S(0)};
            for (int k = ilo; k <= ihi; ++k) {
                const S& x = v[k - i0 + 1];
                g[k - i0 + 1] = value_of(x) > floor_v ? log(x) : S(std::log(floor_v));
            }
            auto slope = [&](int k) -> S {  // node k ∈ {i0, i0 + 1}
                if (k == 0 || k == nh - 1) return S(0);
                return mi::limited_slope(g[k - i0], g[k - i0 + 1], g[k - i0 + 2],
                                         mi::theta_h_node(k) - mi::theta_h_node(k - 1),
                                         mi::theta_h_node(k + 1) - mi::theta_h_node(k));
            };
            const S sa = slope(i0), sb = slope(i0 + 1);
            const S gi = g[1] * h00 + sa * S(B(hstep)) * h10 + g[2] * h01 + sb * S(B(hstep)) * h11;
            if (!(value_of(gi) > std::log(floor_v))) continue;  // at a no-data node: exactly 0
            f[c] = exp(gi) * S(B(merl::scale(c)));
        }
        return f;
    }

protected:
    LOCALSIGMA_HOST_DEVICE double positive_raw(int c, std::size_t b) const {
        const double v = double(data_[static_cast<std::size_t>(c) * merl::kBins + b]);
        return v > 0 ? v : 0.0;
    }
    LOCALSIGMA_HOST_DEVICE double positive_scaled(int c, std::size_t b) const {
        return positive_raw(c, b) * merl::scale(c);
    }

    const T* data_ = nullptr;
    MerlLookup lookup_ = MerlLookup::interpolated;
};

/// A MERL table as a BSDF. T is the table's storage (double or float). Holds the table by
/// shared_ptr: copies are cheap and share the 35 MB (17.5 MB as float) of data. Evaluation is
/// MerlView's (view()); sampling and the table's ownership are host code.
template <class T = double>
class MerlBsdf : public MerlView<T> {
public:
    using table_type = MerlTable<T>;

    explicit MerlBsdf(MerlTable<T> table, MerlLookup lookup = MerlLookup::interpolated)
        : MerlBsdf(std::make_shared<const MerlTable<T>>(std::move(table)), lookup) {}
    /// Throws std::invalid_argument for a null or empty table.
    explicit MerlBsdf(std::shared_ptr<const MerlTable<T>> table, MerlLookup lookup = MerlLookup::interpolated)
        : MerlView<T>(checked(table).data().data(), lookup), table_(std::move(table)) {}

    const MerlTable<T>& table() const noexcept { return *table_; }
    const std::shared_ptr<const MerlTable<T>>& shared_table() const noexcept { return table_; }
    /// The lookups over this model's (host) table.
    const MerlView<T>& view() const noexcept { return *this; }
    /// The same table with another lookup (shares the data).
    MerlBsdf with_lookup(MerlLookup l) const { return MerlBsdf(table_, l); }
    /// Bytes of the table (shared between copies).
    std::size_t memory_bytes() const noexcept { return table_->memory_bytes(); }

    /// Cosine-weighted hemisphere sampling (a valid proposal for any table), pdf = cos θo/π.
    std::optional<BsdfSample> sample(const Vec3<double>& i, double u1, double u2, double /*u_lobe*/ = 0) const {
        if (!(i.z > 0)) return std::nullopt;
        const Vec3<double> o = sample_cosine_hemisphere(u1, u2);
        if (!(o.z > 0)) return std::nullopt;
        const double p = o.z / std::numbers::pi;
        return BsdfSample{o, this->eval(i, o) * (o.z / p), p};
    }
    double pdf(const Vec3<double>& i, const Vec3<double>& o) const {
        return (i.z > 0 && o.z > 0) ? o.z / std::numbers::pi : 0.0;
    }

private:
    static const MerlTable<T>& checked(const std::shared_ptr<const MerlTable<T>>& t) {
        if (!t || t->empty()) throw std::invalid_argument("localsigma::MerlBsdf: empty MERL table");
        return *t;
    }

    std::shared_ptr<const MerlTable<T>> table_;
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

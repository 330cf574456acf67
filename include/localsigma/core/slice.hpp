// localsigma — the σ slice: the one-parameter family of configurations along which t = tan θh
// moves while "everything else" stays fixed. docs/math.md §3 has the derivation and a figure.
//
// Both slices rotate the half vector h in its vertical plane: h(ε) = R_a(ε)·h with the
// horizontal axis a = n×h/|n×h|, so θh(ε) = θh + ε and φh is constant.
//  - Slice::difference (default): (i, o) rotate rigidly with h, i(ε) = R_a(ε)·i, o(ε) = R_a(ε)·o.
//    The difference vector d = R_y(−θh)R_z(−φh)·i is unchanged, i.e. (θd, φd, φh) are fixed and
//    only θh moves: the Rusinkiewicz slice. Symmetric in i and o, hence σ(i, o) = σ(o, i).
//  - Slice::incident: i is held, o(ε) = reflect(i, h(ε)) — what a half-vector perturbation with
//    the previous path vertex held does (HSLT, Kaplanyan et al. 2014).
// For a transmitting model (TransmissiveBsdf) h is the generalised half vector of the
// configuration (make_slice_frame with an index): the difference slice rotates (i, o) rigidly
// with it (i·h, o·h and φh fixed), the incident slice holds i and refracts it through h(ε).
// Rotation by Rodrigues' formula R(ε)v = v cos ε + (a×v) sin ε + a(a·v)(1 − cos ε). Seeding
// (cos ε, sin ε) with dual numbers gives the tangent (a×i, a×o) at first order and the exact
// second derivative at second order — no trigonometric round trip through angles.
#pragma once

#include "config.hpp"
#if LOCALSIGMA_CXX20

#include <cmath>

#include "half_vector.hpp"
#include "vector.hpp"

namespace localsigma {

enum class Slice { difference, incident };

/// The slice's geometry at ε = 0 (double precision; directions unit and above the horizon).
struct SliceFrame {
    Vec3<double> i, o, h;
    Vec3<double> a;  ///< rotation axis, horizontal, ⟂ h
    Vec3<double> a_x_i, a_x_o, a_x_h;
    double t = 0;      ///< tan θh ≥ 0
    double cos_h = 1;  ///< cos θh
    /// Transmission (i and o on opposite sides): h is the generalised half vector
    /// normalize(i + eta·o) oriented to h.z > 0, eta = η_o/η_i (make_slice_frame with an index).
    bool refraction = false;
    double eta = 1;
};

namespace detail {
/// |h_xy| below this counts as h = n (t = 0).
inline constexpr double kNormalHalfVectorEpsilon = 1e-12;
}  // namespace detail

namespace detail {
/// a×v for a horizontal a (a.z = 0): cross(a, v) without the products with a.z = 0, which IEEE
/// arithmetic cannot drop by itself (equal to cross(a, v) up to the sign of zero components).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Vec3<double> cross_horizontal(const Vec3<double>& a, const Vec3<double>& v) {
    return {a.y * v.z, -(a.x * v.z), a.x * v.y - a.y * v.x};
}
}  // namespace detail

/// Build the slice frame of a valid configuration (unit i, o with z > 0).
/// At h = n the axis is undefined; we tilt h towards the azimuth of i (so φd = 0 in the
/// Rusinkiewicz sense), which makes σ invariant under rotations about n; if i = n too, a = ŷ.
namespace detail {
/// The frame of (i, o) whose (generalised) half vector is s/|s| (s.z > 0).
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SliceFrame slice_frame_from(const Vec3<double>& i, const Vec3<double>& o,
                                                                     const Vec3<double>& s) {
    SliceFrame f;
    f.i = i;
    f.o = o;
    f.h = s * (1.0 / std::sqrt(dot(s, s)));                      // half_vector(i, o), inline
    const double sh = std::sqrt(f.h.x * f.h.x + f.h.y * f.h.y);  // |h| = 1: no over/underflow
    if (sh > detail::kNormalHalfVectorEpsilon) {
        const double inv_sh = 1.0 / sh;
        f.a = Vec3<double>(-f.h.y * inv_sh, f.h.x * inv_sh, 0.0);
        f.t = sh / f.h.z;
    } else {
        const double si = std::hypot(i.x, i.y);
        f.a = si > detail::kNormalHalfVectorEpsilon ? Vec3<double>(-i.y / si, i.x / si, 0.0)
                                                    : Vec3<double>(0.0, 1.0, 0.0);
        f.h = Vec3<double>(0.0, 0.0, 1.0);
        f.t = 0;
    }
    f.cos_h = f.h.z;
    f.a_x_i = detail::cross_horizontal(f.a, f.i);
    f.a_x_o = detail::cross_horizontal(f.a, f.o);
    f.a_x_h = detail::cross_horizontal(f.a, f.h);
    return f;
}
}  // namespace detail

LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SliceFrame make_slice_frame(const Vec3<double>& i, const Vec3<double>& o) {
    return detail::slice_frame_from(i, o, i + o);
}

/// The frame of a model that also transmits (TransmissiveBsdf), for unit i, o with z ≠ 0 on
/// either side; eta = n_below/n_above of the interface. Both above: as above. Both below (a
/// reflection inside the medium): h = −normalize(i + o). Opposite sides (transmission): h is the
/// generalised half vector normalize(i + e·o), e = η_o/η_i (eta for i above, 1/eta below),
/// oriented to h.z > 0 (Walter et al. 2007, Eq. 16); the frame records e and `refraction`. A
/// horizontal h (h.z = 0) gives t = ∞, which the estimators report as a failure status.
LOCALSIGMA_HOST_DEVICE inline SliceFrame make_slice_frame(const Vec3<double>& i, const Vec3<double>& o, double eta) {
    const bool refraction = (i.z > 0) != (o.z > 0);
    const double e = refraction ? (i.z > 0 ? eta : 1.0 / eta) : 1.0;
    Vec3<double> s = i + o * e;
    if (s.z < 0) s = -s;
    SliceFrame f = detail::slice_frame_from(i, o, s);
    f.refraction = refraction;
    f.eta = e;
    return f;
}

/// A point on the slice, as vectors of scalar S: (i(ε), o(ε), h(ε)). The caller passes
/// c = cos ε and s = sin ε (seeded duals, or plain numbers for finite differences).
template <Scalar S>
struct SlicePoint {
    Vec3<S> i, o, h;
};

template <Scalar S>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Vec3<S> rotate_about_axis(const Vec3<double>& v, const Vec3<double>& a_x_v,
                                                                   double a_dot_v, const Vec3<double>& a, const S& c,
                                                                   const S& s) {
    // R(ε)v = v cos ε + (a×v) sin ε + a(a·v)(1 − cos ε)
    const S one_minus_c = S(1) - c;
    return {S(v.x) * c + S(a_x_v.x) * s + S(a.x * a_dot_v) * one_minus_c,
            S(v.y) * c + S(a_x_v.y) * s + S(a.y * a_dot_v) * one_minus_c,
            S(v.z) * c + S(a_x_v.z) * s + S(a.z * a_dot_v) * one_minus_c};
}

namespace detail {
/// The refraction of i through the microfacet normal m (unit, either orientation) with relative
/// index e = η_o/η_i: o = −i/e + (c/e − sign(c)·cos θt)·m, c = i·m, cos²θt = 1 − (1 − c²)/e²
/// (Walter et al. 2007, Eq. 40, written for the unnormalised facet side). NaN past the critical
/// angle (the estimators report it as non_finite).
template <Scalar S>
LOCALSIGMA_HOST_DEVICE Vec3<S> refract_through(const Vec3<S>& i, const Vec3<S>& m, double e) {
    const S c = dot(i, m);
    const S cos_t = sqrt(S(1) - (S(1) - c * c) / S(e * e));
    const S k = c / S(e) - (value_of(c) > 0 ? cos_t : -cos_t);
    return i * S(-1.0 / e) + m * k;
}
}  // namespace detail

template <Scalar S>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SlicePoint<S> slice_point(const SliceFrame& f, Slice slice, const S& c,
                                                                   const S& s) {
    SlicePoint<S> p;
    // a ⟂ h, so R(ε)h = h cos ε + (a×h) sin ε.
    p.h = Vec3<S>(S(f.h.x) * c + S(f.a_x_h.x) * s, S(f.h.y) * c + S(f.a_x_h.y) * s, S(f.h.z) * c + S(f.a_x_h.z) * s);
    if (slice == Slice::difference) {
        p.i = rotate_about_axis(f.i, f.a_x_i, dot(f.a, f.i), f.a, c, s);
        p.o = rotate_about_axis(f.o, f.a_x_o, dot(f.a, f.o), f.a, c, s);
    } else {
        p.i = Vec3<S>(S(f.i.x), S(f.i.y), S(f.i.z));
        p.o = f.refraction ? detail::refract_through(p.i, p.h, f.eta) : reflect(p.i, p.h);
        if constexpr (is_dual_v<S>) {
            // At ε = 0 the jet must sit exactly on the caller's configuration: reflect(i, h)
            // rounds differently from o, and at t → 0 that shifts h_xy by ε_mach·|i_xy|,
            // i.e. t by a relative ε_mach·|i_xy|/t. Keep the derivative parts, restore the value.
            set_value(p.o.x, f.o.x);
            set_value(p.o.y, f.o.y);
            set_value(p.o.z, f.o.z);
        }
    }
    return p;
}

/// The first-order tangents of a reflection slice at ε = 0, for closed-form derivatives in double
/// (a model's eval_d1): i′ = a×i, o′ = a×o on the difference slice, where cos θd = i·h is fixed;
/// i′ = 0, o′ = 2((i·h′)h + (i·h)h′) with h′ = a×h on the incident slice (o = reflect(i, h)),
/// where cos θd′ = i·h′.
struct SliceTangents {
    Vec3<double> di, d_o;
    double cos_d, d_cos_d;  ///< cos θd = i·h and its derivative
};
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SliceTangents reflection_slice_tangents(const SliceFrame& f, Slice slice) {
    const double cd = dot(f.i, f.h);
    if (slice == Slice::difference) return {f.a_x_i, f.a_x_o, cd, 0.0};
    const double dcd = dot(f.i, f.a_x_h);
    return {Vec3<double>(0.0), (f.h * dcd + f.a_x_h * cd) * 2.0, cd, dcd};
}

/// A jet of order 1 (J = Dual<double>) or 2 (J = Dual<Dual<double>>) from its value and its
/// first two derivatives (d2 is dropped at first order).
template <class J>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE constexpr J make_jet(double v, double d1, double d2) {
    if constexpr (is_dual_v<typename J::value_type>)
        return J(Dual<double>(v, d1), Dual<double>(d1, d2));
    else
        return J(v, d1);
}

/// The jet of R(ε)v at ε = 0 in closed form: R(0)v = v, (R v)′ = a×v, (R v)″ = a(a·v) − v. The
/// same numbers as rotate_about_axis with seeded (cos ε, sin ε), without the dual arithmetic on
/// the seeds' known zeros and ones.
template <class J>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE Vec3<J> rotation_jet(const Vec3<double>& v, const Vec3<double>& a_x_v,
                                                              const Vec3<double>& a) {
    const double ad = dot(a, v);
    return {make_jet<J>(v.x, a_x_v.x, a.x * ad - v.x), make_jet<J>(v.y, a_x_v.y, a.y * ad - v.y),
            make_jet<J>(v.z, a_x_v.z, a.z * ad - v.z)};
}

/// slice_point(f, slice, c, s) with (c, s) seeded at ε = 0 (seed_first/seed_second), in closed
/// form: bit for bit the same jets.
template <class J>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SlicePoint<J> seeded_slice_point(const SliceFrame& f, Slice slice) {
    SlicePoint<J> p;
    // a ⟂ h: (R h)″ = −h
    p.h = Vec3<J>(make_jet<J>(f.h.x, f.a_x_h.x, -f.h.x), make_jet<J>(f.h.y, f.a_x_h.y, -f.h.y),
                  make_jet<J>(f.h.z, f.a_x_h.z, -f.h.z));
    if (slice == Slice::difference) {
        p.i = rotation_jet<J>(f.i, f.a_x_i, f.a);
        p.o = rotation_jet<J>(f.o, f.a_x_o, f.a);
    } else {
        p.i = Vec3<J>(J(f.i.x), J(f.i.y), J(f.i.z));
        p.o = f.refraction ? detail::refract_through(p.i, p.h, f.eta) : reflect(p.i, p.h);
        set_value(p.o.x, f.o.x);  // as in slice_point: the jet sits exactly on the configuration
        set_value(p.o.y, f.o.y);
        set_value(p.o.z, f.o.z);
    }
    return p;
}

/// (cos ε, sin ε) at ε = 0 seeded for first derivatives: cos = 1 + 0ε, sin = 0 + 1ε.
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr void seed_first(Dual<T>& c, Dual<T>& s) {
    c = Dual<T>(T(1), T(0));
    s = Dual<T>(T(0), T(1));
}
/// Seeded for second derivatives: cos ε = 1 − ε²/2, sin ε = ε + O(ε³), as Dual<Dual<T>>
/// with value part (x, x′) and derivative part (x′, x″).
template <class T>
LOCALSIGMA_HOST_DEVICE constexpr void seed_second(Dual<Dual<T>>& c, Dual<Dual<T>>& s) {
    c = Dual<Dual<T>>(Dual<T>(T(1), T(0)), Dual<T>(T(0), T(-1)));
    s = Dual<Dual<T>>(Dual<T>(T(0), T(1)), Dual<T>(T(1), T(0)));
}

}  // namespace localsigma

namespace localsigma {

/// Jets (value, first and — for J = Dual<Dual<double>> — second derivative in ε) of the slice
/// geometry, all in closed form: the vectors by the seeded Rodrigues rotation, and
/// u = tan²(θh + ε) with u′ = 2t(1 + t²), u″ = 2(1 + t²)(1 + 3t²). φh is constant on both
/// slices. This is what a model's analytic `eval_jet` consumes.
template <class J>
struct SliceJet {
    Slice slice = Slice::difference;
    /// cos θd = i·h is constant along the jet (the difference slice); models may then treat
    /// factors of cos θd (Fresnel) as constants. False for the incident slice and for derived
    /// jets such as the refracted configuration under a coating.
    bool cos_d_constant = true;
    SlicePoint<J> p;  ///< i(ε), o(ε), h(ε)
    J u;              ///< tan²θh
    double cos_phi_h = 1, sin_phi_h = 0;
};

template <class J>
LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE SliceJet<J> make_slice_jet(const SliceFrame& f, Slice slice) {
    SliceJet<J> j;
    j.slice = slice;
    j.cos_d_constant = slice == Slice::difference;
    j.p = seeded_slice_point<J>(f, slice);
    const double t = f.t, t2 = t * t;
    j.u = make_jet<J>(t2, 2 * t * (1 + t2), 2 * (1 + t2) * (1 + 3 * t2));
    j.cos_phi_h = f.a.y;
    j.sin_phi_h = -f.a.x;
    return j;
}

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

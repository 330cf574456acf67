// localsigma — what a type must provide to get local σ, by method (docs/conventions.md §4).
//
//  Bsdf<M>                   m.eval(i, o) -> Rgb<double> for Vec3<double>: finite differences.
//  DualDifferentiableBsdf<M> the same eval also for Dual<double> and Dual<Dual<double>>:
//                            the dual method (write eval once, templated on the scalar).
//  AnalyticBsdf<M>           m.eval_jet(SliceJet<J>) -> Rgb<J> for the first- and second-order
//                            jets: the model's closed-form derivatives along the slice.
//  SliceDerivativeBsdf<M>    m.eval_d1(SliceFrame, Slice) -> SliceValue1: f and df/dε at the
//                            frame's configuration from per-factor closed forms (optional; the
//                            first-order path of local_sigma_only / eval_with_sigma_only, analytic).
//  SlopeHessianBsdf<M>       m.slope_log_hessian(i, s) -> SlopeLogJet2: ln(f·cos⁴θh), its gradient and
//                            Hessian in the half vector's slope s with i held, in closed form
//                            (optional; Method::analytic of local_covariance).
//  SamplableBsdf<M>          m.sample(i, u1, u2, u_lobe) -> optional<BsdfSample>, m.pdf(i, o).
//  TransmissiveBsdf<M>       m.transmission_eta() -> double: the model also transmits (directions
//                            on both sides of the surface are valid for the σ estimators).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <concepts>
#include <optional>

#include "../core/slice.hpp"
#include "sampling.hpp"

namespace localsigma {

using Dual1 = Dual<double>;
using Dual2 = Dual<Dual<double>>;

template <class M, class S>
concept EvaluableWith = requires(const M& m, const Vec3<S>& v) {
    { m.eval(v, v) } -> std::same_as<Rgb<S>>;
};

template <class M>
concept Bsdf = EvaluableWith<M, double>;

template <class M>
concept DualDifferentiableBsdf = Bsdf<M> && EvaluableWith<M, Dual1> && EvaluableWith<M, Dual2>;

/// m.eval_jet(SliceJet<J>) -> Rgb<J>: the analytic jets of one order.
template <class M, class J>
concept JetEvaluableWith = requires(const M& m, const SliceJet<J>& j) {
    { m.eval_jet(j) } -> std::same_as<Rgb<J>>;
};

template <class M>
concept AnalyticBsdf = Bsdf<M> && JetEvaluableWith<M, Dual1> && JetEvaluableWith<M, Dual2>;

/// f and its first derivative along the slice at ε = 0 (per channel), in double.
struct SliceValue1 {
    Rgb<double> f{0.0}, df{0.0};
};

/// m.eval_d1(const SliceFrame&, Slice) -> SliceValue1: the model's first-order closed form along
/// either slice, sharing the eval's intermediate values (bsdf/microfacet_reflection.hpp).
template <class M>
concept SliceDerivativeBsdf = Bsdf<M> && requires(const M& m, const SliceFrame& f, Slice s) {
    { m.eval_d1(f, s) } -> std::same_as<SliceValue1>;
};

/// ln m, m = f·cos⁴θh (the slope measure), as a function of the slope s = (h_x, h_y)/h_z of the
/// half vector (the sign convention of hslt/half_vector_space.hpp; h = normalize(s_x, s_y, 1)) with i held (o follows h): f at s, the gradient and the Hessian of ln m in s.
/// For models whose channels are proportional (every channel the same function of (i, o) up to
/// a constant factor), so that ln of any weighted sum of the channels has these derivatives.
struct SlopeLogJet2 {
    Rgb<double> f{0.0};
    Vec2<double> grad{0.0};
    Mat2 hess{0.0};
};

/// m.slope_log_hessian(const Vec3<double>& i, const Vec2<double>& s) -> SlopeLogJet2: the
/// closed-form second-order jet of ln(f·cos⁴θh) in slope space (bsdf/ndf_lobe.hpp).
template <class M>
concept SlopeHessianBsdf = Bsdf<M> && requires(const M& m, const Vec3<double>& i, const Vec2<double>& s) {
    { m.slope_log_hessian(i, s) } -> std::same_as<SlopeLogJet2>;
};

/// sample/pdf with directions and random numbers of the model's parameter scalar T.
template <class M, class T>
concept SamplableWith = requires(const M& m, const Vec3<T>& v, T u) {
    { m.sample(v, u, u, u) } -> std::same_as<std::optional<BsdfSample>>;
    { m.pdf(v, v) } -> std::convertible_to<T>;
};

template <class M>
concept SamplableBsdf = SamplableWith<M, double>;

/// A BSDF that may transmit (bsdf/dielectric.hpp): m.transmission_eta() is the relative index
/// η = n_below/n_above of its interface, or 0 when the object does not transmit (an AnyBsdf
/// holding a reflection model). For η > 0 the σ estimators accept directions below the surface
/// and slice along the generalised half vector (docs/conventions.md §3).
template <class M>
concept TransmissiveBsdf = Bsdf<M> && requires(const M& m) {
    { m.transmission_eta() } -> std::convertible_to<double>;
};

namespace detail {

LOCALSIGMA_BEGIN_MODEL_CALLS
/// The one place where the library's host-and-device templates (the estimators of
/// sigma/local_sigma.hpp, LayeredCoat's base in layered.hpp, MixtureView's lobes in mixture.hpp)
/// call a model. Compiled by nvcc, a model whose eval, eval_jet or transmission_eta is not
/// LOCALSIGMA_HOST_DEVICE is an error here ("calling a __host__ function from a __host__
/// __device__ function"), and the instantiation chain below it names this struct, the member and
/// the model: mark that member of the model LOCALSIGMA_HOST_DEVICE (core/config.hpp,
/// LOCALSIGMA_BEGIN_MODEL_CALLS; docs/custom_bsdf.md, "Your model on the GPU").
struct model_call_needs_LOCALSIGMA_HOST_DEVICE {
    template <class M, class... A>
    LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE static auto eval(const M& m, const A&... a) {
        return m.eval(a...);
    }
    template <class M, class J>
    LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE static auto eval_jet(const M& m, const SliceJet<J>& j) {
        return m.eval_jet(j);
    }
    template <class M>
    LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE static SliceValue1 eval_d1(const M& m, const SliceFrame& f, Slice s) {
        return m.eval_d1(f, s);
    }
    template <class M>
    LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE static SlopeLogJet2 slope_log_hessian(const M& m, const Vec3<double>& i,
                                                                                   const Vec2<double>& s) {
        return m.slope_log_hessian(i, s);
    }
    template <class M>
    LOCALSIGMA_HOST_DEVICE LOCALSIGMA_INLINE static double transmission_eta(const M& m) {
        return double(m.transmission_eta());
    }
};
LOCALSIGMA_END_MODEL_CALLS

using model_call = model_call_needs_LOCALSIGMA_HOST_DEVICE;

/// The result of a host-only model's eval in device code: a link error (core/config.hpp,
/// localsigma_host_only_model_in_device_code), never a value.
template <class R>
LOCALSIGMA_HOST_DEVICE R host_only_model_in_device_code() {
#if LOCALSIGMA_DEVICE_PASS
    localsigma_host_only_model_in_device_code();
#endif
    return R{};
}

}  // namespace detail

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

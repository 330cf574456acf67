// localsigma — a weighted sum of lobes, f = Σ w_j f_j (e.g. diffuse + glossy).
//
// Sampling picks lobe j with probability w_j/Σw and the pdf is the one-sample MIS mixture
// Σ (w_j/Σw)·pdf_j (Veach 1997, §9.2.4), so the weight f·cos/pdf is that of the whole sum.
//
// Mixture<T> sums the built-in lobes Lambert, Beckmann and GGX; Mixture<T, Extra...> adds any
// other types, a user's own included (docs/custom_bsdf.md). Each operation exists when every
// lobe type has it: eval for a scalar S when every lobe evaluates in S (so the dual method
// needs every lobe templated on the scalar), eval_jet when every lobe is analytic, sample/pdf
// when every lobe samples in T.
//
// Mixture owns its components (std::vector) and is host code; MixtureView evaluates the same sum
// over components the caller owns (for device code: a copy of components() in device memory).
#pragma once

#include "../core/config.hpp"
#if LOCALSIGMA_CXX20

#include <optional>
#include <stdexcept>
#include <variant>
#include <vector>

#include "concepts.hpp"
#include "lambert.hpp"
#include "microfacet_reflection.hpp"

namespace localsigma {

template <class T = double>
using Lobe = std::variant<Lambert<T>, Beckmann<T>, Ggx<T>>;

namespace detail {

/// lobe.eval(i, o) / lobe.eval_jet(j) of the alternative a variant holds, by its index (std::visit
/// is host code: it throws for a valueless variant, which a variant of trivially copyable lobes
/// never is; here a valueless variant gives 0).
template <std::size_t I = 0, class V, Scalar S>
LOCALSIGMA_HOST_DEVICE Rgb<S> lobe_eval(const V& v, const Vec3<S>& i, const Vec3<S>& o) {
    if constexpr (I + 1 < std::variant_size_v<V>) {
        if (v.index() != I) return lobe_eval<I + 1>(v, i, o);
    }
    if (const auto* l = std::get_if<I>(&v)) return model_call::eval(*l, i, o);
    return Rgb<S>(S(0));
}
template <std::size_t I = 0, class V, class J>
LOCALSIGMA_HOST_DEVICE Rgb<J> lobe_eval_jet(const V& v, const SliceJet<J>& j) {
    if constexpr (I + 1 < std::variant_size_v<V>) {
        if (v.index() != I) return lobe_eval_jet<I + 1>(v, j);
    }
    if (const auto* l = std::get_if<I>(&v)) return model_call::eval_jet(*l, j);
    return Rgb<J>(J(0));
}

}  // namespace detail

/// One weighted lobe of a Mixture<T, Extra...>.
template <class T, class... Extra>
struct MixtureComponent {
    T weight;
    std::variant<Lambert<T>, Beckmann<T>, Ggx<T>, Extra...> lobe;
};

/// f = Σ w_j f_j over components the caller owns: a non-owning view (pointer and count), whose
/// eval and eval_jet are host and device functions. For a CUDA kernel, copy
/// Mixture::components() to device memory (the components are trivially copyable when every
/// lobe type is: the built-ins are) and view them there; Mixture is the owning model on the host
/// (its eval is this class's).
template <class T = double, class... Extra>
class MixtureView {
public:
    using Component = MixtureComponent<T, Extra...>;

    MixtureView() = default;
    LOCALSIGMA_HOST_DEVICE MixtureView(const Component* components, std::size_t count)
        : components_(components), count_(count) {}

    LOCALSIGMA_HOST_DEVICE const Component* data() const { return components_; }
    LOCALSIGMA_HOST_DEVICE std::size_t size() const { return count_; }

    template <Scalar S>
    requires(EvaluableWith<Extra, S>&&...) LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o)
    const {
        Rgb<S> f(S(0));
        for (std::size_t k = 0; k < count_; ++k)
            f += detail::lobe_eval(components_[k].lobe, i, o) * S(components_[k].weight);
        return f;
    }
    template <class J>
    requires(JetEvaluableWith<Extra, J>&&...) LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j)
    const {
        Rgb<J> f(J(0));
        for (std::size_t k = 0; k < count_; ++k)
            f += detail::lobe_eval_jet(components_[k].lobe, j) * J(components_[k].weight);
        return f;
    }

private:
    const Component* components_ = nullptr;
    std::size_t count_ = 0;
};

template <class T = double, class... Extra>
class Mixture {
public:
    /// The lobe types: the built-ins, then Extra... (for Mixture<T>, the same type as Lobe<T>).
    using LobeVariant = std::variant<Lambert<T>, Beckmann<T>, Ggx<T>, Extra...>;
    using Component = MixtureComponent<T, Extra...>;

    Mixture() = default;
    /// Weights must be finite and ≥ 0 with a positive sum; throws std::invalid_argument.
    explicit Mixture(std::vector<Component> components) : components_(std::move(components)) {
        T sum = 0;
        for (const auto& c : components_) {
            if (!(c.weight >= 0) || !std::isfinite(c.weight))
                throw std::invalid_argument("localsigma::Mixture: weights must be finite and >= 0");
            sum += c.weight;
        }
        if (!(sum > 0)) throw std::invalid_argument("localsigma::Mixture: weights must have a positive sum");
        weight_sum_ = sum;
    }

    const std::vector<Component>& components() const { return components_; }
    /// The evaluation over this model's (host) components.
    MixtureView<T, Extra...> view() const { return {components_.data(), components_.size()}; }

    // Host and device functions only so that the library's host-and-device templates accept a
    // Mixture from host code compiled by nvcc (bsdf/concepts.hpp, model_call); the device body is
    // a link error (detail::host_only_model_in_device_code): the components are in host memory.
    template <Scalar S>
    requires(EvaluableWith<Extra, S>&&...) LOCALSIGMA_HOST_DEVICE Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o)
    const {
#if LOCALSIGMA_DEVICE_PASS
        return detail::host_only_model_in_device_code<Rgb<S>>();
#else
        return view().eval(i, o);
#endif
    }
    template <class J>
    requires(JetEvaluableWith<Extra, J>&&...) LOCALSIGMA_HOST_DEVICE Rgb<J> eval_jet(const SliceJet<J>& j)
    const {
#if LOCALSIGMA_DEVICE_PASS
        return detail::host_only_model_in_device_code<Rgb<J>>();
#else
        return view().eval_jet(j);
#endif
    }

    std::optional<BsdfSample> sample(const Vec3<T>& i, T u1, T u2, T u_lobe) const
        requires(SamplableWith<Extra, T>&&...) {
        if (!(i.z > 0) || components_.empty()) return std::nullopt;
        T acc = 0;
        std::size_t pick = components_.size() - 1;
        for (std::size_t k = 0; k < components_.size(); ++k) {
            acc += components_[k].weight / weight_sum_;
            if (u_lobe < acc) {
                pick = k;
                break;
            }
        }
        const auto s = std::visit([&](const auto& l) { return l.sample(i, u1, u2, T(0)); }, components_[pick].lobe);
        if (!s) return std::nullopt;
        const Vec3<T> o = vec_cast<T>(s->o);  // (BsdfSample holds double; the lobes were sampled in T)
        const T p = pdf(i, o);
        if (!(p > 0)) return std::nullopt;
        return BsdfSample{s->o, vec_cast<double>(eval(i, o)) * (s->o.z / double(p)), double(p)};
    }
    T pdf(const Vec3<T>& i, const Vec3<T>& o) const requires(SamplableWith<Extra, T>&&...) {
        T p = 0;
        for (const auto& c : components_)
            p += c.weight / weight_sum_ * std::visit([&](const auto& l) { return T(l.pdf(i, o)); }, c.lobe);
        return p;
    }

private:
    std::vector<Component> components_;
    T weight_sum_ = 1;
};

}  // namespace localsigma

#endif  // LOCALSIGMA_CXX20

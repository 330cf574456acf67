// Instantiates the templates of every public header for the model list (the alternatives of
// AnyBsdf<T>::Variant, T = float and double) with every σ method each supports, so that the
// warnings check (tests/packaging/header_check.cmake) sees the template bodies a consumer would
// compile. Nothing here runs; main() only keeps the instantiations from being discarded.
#pragma once

#include <cstddef>
#include <sstream>
#include <utility>
#include <variant>

namespace localsigma_header_check {

using namespace localsigma;
using namespace localsigma::hslt;

template <class M>
void instantiate_model(const M& m, double& sink) {
    const Vec3<double> i(0.1, 0.2, 0.97), o(-0.2, 0.1, 0.97);
    const Vec3<float> fi(0.1f, 0.2f, 0.97f), fo(-0.2f, 0.1f, 0.97f);
    sink += m.eval(i, o).x + double(m.eval(fi, fo).y);
    sink += local_sigma(m, i, o).sigma + local_sigma(m, fi, fo).sigma;
    sink += local_sigma(m, i, o, Method::finite_difference).sigma;
    if constexpr (DualDifferentiableBsdf<M>) sink += local_sigma(m, i, o, Method::dual).sigma;
    if constexpr (AnalyticBsdf<M>) sink += local_sigma(m, i, o, Method::analytic).sigma;
    sink += global_sigma(m).sigma;
    sink += vertex_sigma(SigmaMode::local, m, i, o, 0.1);
    if constexpr (SamplableBsdf<M>) {
        using T = std::remove_cvref_t<decltype(m.pdf(i, o))>;
        const auto s = m.sample(i, T(0.25), T(0.625), T(0.5));
        sink += s ? s->pdf : 0.0;
        sink += double(m.pdf(i, o));
    }
}

template <class T, std::size_t... K>
void instantiate_alternatives(double& sink, std::index_sequence<K...>) {
    using V = typename AnyBsdf<T>::Variant;
    (
        [&] {
            using M = std::variant_alternative_t<K, V>;
            if constexpr (std::is_default_constructible_v<M>) {
                instantiate_model(M{}, sink);
            } else {
                // models without a default (they own data or a base): only take the address of
                // the instantiation, no object is built
                void (*f)(const M&, double&) = &instantiate_model<M>;
                sink += f != nullptr ? 1.0 : 0.0;
            }
        }(),
        ...);
}

inline double instantiate_all() {
    double sink = 0;
    instantiate_alternatives<double>(sink, std::make_index_sequence<std::variant_size_v<AnyBsdf<double>::Variant>>());
    instantiate_alternatives<float>(sink, std::make_index_sequence<std::variant_size_v<AnyBsdf<float>::Variant>>());
    void (*fd)(const AnyBsdf<double>&, double&) = &instantiate_model<AnyBsdf<double>>;
    void (*ff)(const AnyBsdf<float>&, double&) = &instantiate_model<AnyBsdf<float>>;
    sink += (fd != nullptr) + (ff != nullptr);
    // io: MERL read/write/bake in both storages
    std::stringstream ss;
    MerlTable<float> (*rf)(std::istream&, const MerlReadOptions&, const std::string&) = &read_merl<float>;
    MerlTable<double> (*rd)(std::istream&, const MerlReadOptions&, const std::string&) = &read_merl<double>;
    void (*wf)(const MerlTable<float>&, std::ostream&, const std::string&) = &write_merl<float>;
    void (*wd)(const MerlTable<double>&, std::ostream&, const std::string&) = &write_merl<double>;
    MerlTable<float> (*bf)(const Beckmann<double>&, const MerlBakeOptions&) = &bake_merl<float, Beckmann<double>>;
    sink += (rf != nullptr) + (rd != nullptr) + (wf != nullptr) + (wd != nullptr) + (bf != nullptr);
    // hslt
    const auto step = step_from_sigma(0.1);
    sink += step.s + perturb(Vec2<double>(0.1, 0.2), 0.05, 0.3, 0.7).x;
    return sink;
}

}  // namespace localsigma_header_check

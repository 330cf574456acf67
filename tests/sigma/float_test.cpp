// Every built-in model in float as well as double, with every σ method it supports.
//
// The model list is the list of alternatives of AnyBsdf<T>::Variant (bsdf/any.hpp): a model added
// there is covered here automatically, and this file stops compiling (a static_assert in
// `instance`) until it has a test instance below.
//
// What is compared, model by model, on 64 fixed random configurations:
//  - eval<float> of M<float> on float directions against eval<double> of M<double> with the same
//    parameters on the same directions (the parameters are chosen exactly representable in float,
//    so the models are the same function and the difference is float arithmetic alone);
//  - local_sigma of M<float> against local_sigma of M<double>, for each method the type
//    supports: the estimator works in double on the model's parameters (docs/conventions.md §5),
//    so the two agree to the float rounding of the few parameter products the model forms in T;
//  - local_sigma on float directions (Vec3<float>) against the same directions converted to
//    double by the caller (bit for bit: the conversion is exact);
//  - sample() of M<float>: pdf and weight against M<double>'s pdf and eval at the sampled o;
//  - eval_with_sigma<method> (f and σ in one call) against local_sigma<method> (σ bit for bit)
//    and eval at the normalised directions (f to 1e-12 in double, 1e-5 for the float model).
// Tolerances (float: 24-bit significand, ε = 2^-23 ≈ 1.2e-7):
//  - f: relative 1e-5 + 8·u·ε, u = tan²θh/α_min² (α_min = 1/8, the smallest roughness below)
//    bounds the exponent of the lobe: an evaluation chain of ~50 float operations loses
//    ~50·ε/2 ≈ 3e-6 relative, and exp(−u) amplifies the rounding of u by u (measured: ≤ 2e-6);
//  - σ: relative 1e-5 (double arithmetic on float-rounded parameter products);
//  - sampling pdf/weight: relative 1e-3 (o is a float direction; pdf and f move by ~u·ε_f·10).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <tuple>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

template <class>
inline constexpr bool kNoInstance = false;

// ---- one test instance per model, for T = float and T = double, with float-exact parameters ----
template <class M>
M instance(std::type_identity<M>) {
    static_assert(kNoInstance<M>, "tests/sigma/float_test.cpp: add a test instance for this AnyBsdf alternative");
    return M{};
}
template <class T>
Fresnel<T> gold() {  // float-exact values near gold's complex IOR
    return Fresnel<T>::conductor({T(0.125), T(0.375), T(1.4375)}, {T(4), T(2.375), T(1.625)});
}
template <class T>
Lambert<T> instance(std::type_identity<Lambert<T>>) {
    return Lambert<T>(Rgb<T>(T(0.625), T(0.5), T(0.375)));
}
template <class T>
Beckmann<T> instance(std::type_identity<Beckmann<T>>) {
    return Beckmann<T>(BeckmannDistribution<T>{T(0.25), T(0.375)}, gold<T>());
}
template <class T>
Ggx<T> instance(std::type_identity<Ggx<T>>) {
    return Ggx<T>(T(0.1875), Fresnel<T>::dielectric(T(1.5)), Masking::separable);
}
template <class T>
BeckmannNdf<T> instance(std::type_identity<BeckmannNdf<T>>) {
    return BeckmannNdf<T>(T(0.3125));
}
template <class T>
GgxNdf<T> instance(std::type_identity<GgxNdf<T>>) {
    return GgxNdf<T>(GgxDistribution<T>{T(0.125), T(0.25)});
}
template <class T>
Mixture<T> instance(std::type_identity<Mixture<T>>) {
    return Mixture<T>({{T(0.25), Lambert<T>(Rgb<T>(T(0.75)))},
                       {T(0.5), Beckmann<T>(T(0.1875), Fresnel<T>::schlick(Rgb<T>(T(0.875), T(0.625), T(0.25))))},
                       {T(0.25), Ggx<T>(T(0.375), gold<T>())}});
}
template <class T>
Layered<T, AnyBsdf<T>> instance(std::type_identity<Layered<T, AnyBsdf<T>>>) {
    auto base = std::make_shared<const AnyBsdf<T>>(Ggx<T>(T(0.25), gold<T>()));
    return Layered<T, AnyBsdf<T>>(base, T(0.125), T(1.5), Rgb<T>(T(0.5), T(1), T(2)), T(0.25));
}
template <class T>
Ctd<T> instance(std::type_identity<Ctd<T>>) {
    return Ctd<T>(CtdParams<T>{.beta = T(0.125),
                               .p = T(0.75),
                               .fresnel = Fresnel<T>::dielectric(T(1.5)),
                               .sigma_s = T(0.0078125),
                               .corr_b = T(2),
                               .corr_c = T(2.25),
                               .wavelength = Rgb<T>(T(0.625), T(0.53125), T(0.46875)),
                               .diffuse = Rgb<T>(T(0.5), T(0.125), T(0.0625))});
}
template <class T>
RoughDielectric<T> instance(std::type_identity<RoughDielectric<T>>) {
    return RoughDielectric<T>(T(0.25), T(0.125), T(1.5), MicrofacetDistribution::ggx, Masking::height_correlated);
}
template <class T>
Blend<T, AnyBsdf<T>> instance(std::type_identity<Blend<T, AnyBsdf<T>>>) {
    auto a = std::make_shared<const AnyBsdf<T>>(Lambert<T>(Rgb<T>(T(0.5), T(0.25), T(0.125))));
    auto b = std::make_shared<const AnyBsdf<T>>(Ggx<T>(T(0.25), gold<T>()));
    return Blend<T, AnyBsdf<T>>(a, b, T(0.75));
}
template <class T>
Principled<T> instance(std::type_identity<Principled<T>>) {
    return Principled<T>(PrincipledParams<T>{.base_color = Rgb<T>(T(0.75), T(0.5), T(0.25)),
                                             .metallic = T(0.25),
                                             .roughness = T(0.5),
                                             .anisotropic = T(0.5),
                                             .specular = T(0.5),
                                             .specular_tint = T(0.25),
                                             .sheen = T(0.5),
                                             .clearcoat = T(0.5),
                                             .clearcoat_gloss = T(0.5),
                                             .specular_transmission = T(0.25)});
}
/// A table baked from a Beckmann conductor, rounded to float once; both storages hold those values.
const std::vector<float>& merl_raw() {
    static const std::vector<float> raw = [] {
        const MerlTable<float> t = bake_merl<float>(Beckmann<double>(0.25, gold<double>()));
        std::vector<float> v(merl::kValues);
        for (int c = 0; c < 3; ++c)
            for (std::size_t b = 0; b < merl::kBins; ++b) v[std::size_t(c) * merl::kBins + b] = t.raw(c, b);
        return v;
    }();
    return raw;
}
template <class T>
MerlBsdf<T> instance(std::type_identity<MerlBsdf<T>>) {
    return MerlBsdf<T>(MerlTable<T>(std::vector<T>(merl_raw().begin(), merl_raw().end())));
}

// ---- the model list: the alternatives of AnyBsdf<T>::Variant ----
template <std::size_t K>
using Alternative = std::integral_constant<std::size_t, K>;
template <std::size_t... K>
std::tuple<Alternative<K>...> alternatives(std::index_sequence<K...>);
using ModelList = decltype(alternatives(std::make_index_sequence<std::variant_size_v<AnyBsdf<double>::Variant>>()));

template <class T, std::size_t K>
using ModelAt = std::variant_alternative_t<K, typename AnyBsdf<T>::Variant>;

/// Calls fn(std::integral_constant<Method, m>) for every method M supports (compile-time dispatch).
template <class M, class Fn>
void for_each_supported_method(Fn&& fn) {
    fn(std::integral_constant<Method, Method::finite_difference>());
    if constexpr (DualDifferentiableBsdf<M>) fn(std::integral_constant<Method, Method::dual>());
    if constexpr (AnalyticBsdf<M>) fn(std::integral_constant<Method, Method::analytic>());
}

/// A fixed set of configurations with f ≥ 1e-6·(max f over the set), directions |z| ≥ 0.15 (o below
/// the surface only for a transmitting model).
template <class Md>
std::vector<std::pair<Vec3<float>, Vec3<float>>> configurations(const Md& md) {
    std::mt19937 rng(20261218);
    std::uniform_real_distribution<double> u(0, 1);
    auto dir = [&] {
        const double z = 0.15 + 0.85 * u(rng), phi = 2 * std::numbers::pi * u(rng), r = std::sqrt(1 - z * z);
        return Vec3<float>(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z));
    };
    std::vector<std::pair<Vec3<float>, Vec3<float>>> all;
    std::vector<double> lum;
    for (int k = 0; k < 512; ++k) {
        Vec3<float> i = dir(), o = dir();
        if (k % 2 == 0) {  // half of them near the specular peak, where σ is sensitive
            const Vec3<double> h = normalize(vec_cast<double>(i) + Vec3<double>(0, 0, 1.2));
            o = vec_cast<float>(
                reflect(vec_cast<double>(i), normalize(h + Vec3<double>(0.1 * u(rng), 0.1 * u(rng), 0))));
            if (!(o.z > 0.15f)) continue;
        }
        if constexpr (TransmissiveBsdf<Md>) {  // a quarter of them transmitted (bsdf/dielectric.hpp)
            if (k % 4 == 1) {
                const Vec3<double> m = normalize(Vec3<double>(0.2 * u(rng) - 0.1, 0.2 * u(rng) - 0.1, 1.0));
                o = vec_cast<float>(detail::refract_through(vec_cast<double>(i), m, md.transmission_eta()));
                if (!(o.z < -0.15f)) continue;
            }
        }
        const Rgb<double> f = md.eval(vec_cast<double>(i), vec_cast<double>(o));
        all.emplace_back(i, o);
        lum.push_back(f.x * kLuminanceR + f.y * kLuminanceG + f.z * kLuminanceB);
    }
    const double peak = *std::max_element(lum.begin(), lum.end());
    std::vector<std::pair<Vec3<float>, Vec3<float>>> kept;
    for (std::size_t k = 0; k < all.size() && kept.size() < 64; ++k)
        if (lum[k] >= 1e-6 * peak) kept.push_back(all[k]);
    return kept;
}

}  // namespace

TEMPLATE_LIST_TEST_CASE("float: every built-in model and method in float as in double", "[float][sigma]", ModelList) {
    using Md = ModelAt<double, TestType::value>;
    using Mf = ModelAt<float, TestType::value>;
    STATIC_REQUIRE(Bsdf<Mf>);
    STATIC_REQUIRE(DualDifferentiableBsdf<Mf> == DualDifferentiableBsdf<Md>);
    STATIC_REQUIRE(AnalyticBsdf<Mf> == AnalyticBsdf<Md>);
    STATIC_REQUIRE(SamplableBsdf<Mf>);
    // The model's own eval in every scalar (convention §2).
    STATIC_REQUIRE(EvaluableWith<Mf, float>);
    STATIC_REQUIRE(EvaluableWith<Md, float>);

    const Md md = instance(std::type_identity<Md>());
    const Mf mf = instance(std::type_identity<Mf>());
    const auto configs = configurations(md);
    REQUIRE(configs.size() >= 32);

    int sigma_checked = 0;
    for (const auto& [fi, fo] : configs) {
        const Vec3<double> di = vec_cast<double>(fi), dout = vec_cast<double>(fo);
        CAPTURE(di.x, di.y, di.z, dout.x, dout.y, dout.z);

        // f in float arithmetic against f in double arithmetic
        const Rgb<float> ff = mf.eval(fi, fo);
        const Rgb<double> fd = md.eval(di, dout);
        const Vec3<double> h = normalize(di + dout);
        const double u = (h.x * h.x + h.y * h.y) / (h.z * h.z) / (0.125 * 0.125);  // bound on the lobe exponent
        for (int c = 0; c < 3; ++c) {
            CAPTURE(c, double(ff[c]), fd[c]);
            CHECK(std::abs(double(ff[c]) - fd[c]) <= (1e-5 + 8 * u * 1.2e-7) * std::abs(fd[c]) + 1e-30);
        }
        // the double evaluation of the float model: the same function up to T-rounded products
        const Rgb<double> fdf = mf.eval(di, dout);
        for (int c = 0; c < 3; ++c) CHECK(std::abs(fdf[c] - fd[c]) <= 1e-5 * std::abs(fd[c]) + 1e-300);

        for (const Method method : {Method::analytic, Method::dual, Method::finite_difference}) {
            if (!supports<Md>(method)) continue;
            CAPTURE(to_string(method));
            const LocalSigma sd = local_sigma(md, di, dout, method);
            const LocalSigma sf = local_sigma(mf, di, dout, method);
            const LocalSigma sff = local_sigma(mf, fi, fo, method);  // float directions
            CAPTURE(sd.sigma, sf.sigma, to_string(sd.status), to_string(sf.status));
            CHECK(sf.status == sd.status);
            CHECK(std::abs(sf.sigma - sd.sigma) <= 1e-5 * sd.sigma);
            CHECK(sff.sigma == sf.sigma);
            CHECK(sff.status == sf.status);
            ++sigma_checked;
        }

        // f and σ from one call: σ bit for bit that of local_sigma<method>, f the model's eval at
        // the normalised directions (the jets' value parts: equal to rounding), in both scalars
        for_each_supported_method<Md>([&](auto tag) {
            constexpr Method method = decltype(tag)::value;
            CAPTURE(to_string(method));
            const auto fs = eval_with_sigma<method>(md, di, dout);
            const LocalSigma ref = local_sigma<method>(md, di, dout);
            CHECK(fs.sigma.sigma == ref.sigma);
            CHECK(fs.sigma.status == ref.status);
            const Rgb<double> fe = md.eval(normalize(di), normalize(dout));
            for (int c = 0; c < 3; ++c) CHECK(std::abs(fs.f[c] - fe[c]) <= 1e-12 * std::abs(fe[c]) + 1e-300);
            const auto ffs = eval_with_sigma<method>(mf, fi, fo);
            STATIC_REQUIRE(std::is_same_v<decltype(ffs.f), Rgb<float>>);
            CHECK(ffs.sigma.sigma == local_sigma<method>(mf, fi, fo).sigma);
            for (int c = 0; c < 3; ++c) CHECK(std::abs(double(ffs.f[c]) - fe[c]) <= 1e-5 * std::abs(fe[c]) + 1e-30);
        });
    }
    CHECK(sigma_checked >= 32);

    // sampling in float: pdf and weight agree with the double model at the sampled direction
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> uf(0, 1);
    int samples = 0;
    for (const auto& [fi, fo] : configs) {
        (void)fo;
        const auto s = mf.sample(fi, uf(rng), uf(rng), uf(rng));
        if (!s) continue;
        const Vec3<double> di = vec_cast<double>(fi);
        const double pd = double(md.pdf(di, s->o));
        CAPTURE(s->pdf, pd);
        CHECK(std::abs(s->pdf - pd) <= 1e-3 * pd);
        const Rgb<double> w = md.eval(di, s->o) * (std::abs(s->o.z) / pd);  // |cos θo|: o may be transmitted
        for (int c = 0; c < 3; ++c) CHECK(std::abs(s->weight[c] - w[c]) <= 1e-3 * std::abs(w[c]) + 1e-12);
        ++samples;
    }
    CHECK(samples >= 16);
}

TEST_CASE("float: AnyBsdf<float> holds a coat over a float model and evaluates like AnyBsdf<double>",
          "[float][sigma]") {
    const AnyBsdf<float> af(instance(std::type_identity<Layered<float, AnyBsdf<float>>>()));
    const AnyBsdf<double> ad(instance(std::type_identity<Layered<double, AnyBsdf<double>>>()));
    const Vec3<float> i(0.3f, 0.1f, 0.9486833f), o(-0.25f, -0.05f, 0.96695398f);
    const LocalSigma sf = local_sigma(af, i, o), sd = local_sigma(ad, vec_cast<double>(i), vec_cast<double>(o));
    REQUIRE(sd.ok());
    CHECK(sf.status == sd.status);
    CHECK(std::abs(sf.sigma - sd.sigma) <= 1e-5 * sd.sigma);
}

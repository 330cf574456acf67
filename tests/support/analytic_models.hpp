// localsigma tests — one instance of every analytic alternative of AnyBsdf, with parameters
// that exercise anisotropy, a conductor and a dielectric Fresnel, separable masking, a mixture
// with a diffuse lobe, a coat with absorption, the CTD and a rough dielectric. Shared by the
// σ-alone and the covariance tests (MERL tables take the finite-difference path; their tests
// bake their own tables).
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include <localsigma/localsigma.hpp>

namespace localsigma::test {

inline Fresnel<double> gold_fresnel() {
    return Fresnel<double>::conductor({0.143, 0.374, 1.442}, {3.983, 2.386, 1.603});
}

inline std::vector<std::pair<const char*, AnyBsdf<double>>> analytic_models() {
    std::vector<std::pair<const char*, AnyBsdf<double>>> v;
    v.emplace_back("lambert", Lambert<double>(Rgb<double>(0.6, 0.5, 0.4)));
    v.emplace_back("beckmann", Beckmann<double>(BeckmannDistribution<double>{0.05, 0.3}, gold_fresnel()));
    v.emplace_back("ggx", Ggx<double>(0.2, Fresnel<double>::dielectric(1.5), Masking::separable));
    v.emplace_back("beckmann_ndf", BeckmannNdf<double>(0.3));
    v.emplace_back("ggx_ndf", GgxNdf<double>(GgxDistribution<double>{0.1, 0.25}));
    v.emplace_back("mixture",
                   Mixture<double>({{0.4, Lambert<double>(Rgb<double>(0.5))}, {0.6, Beckmann<double>(0.2)}}));
    v.emplace_back("coat", Layered<double, AnyBsdf<double>>(
                               std::make_shared<const AnyBsdf<double>>(Ggx<double>(0.25, gold_fresnel())), 0.1, 1.5,
                               Rgb<double>(0.5, 1, 2), 0.25));
    v.emplace_back("ctd", Ctd<double>(ctd_presets::glossy_plastic<double>()));
    v.emplace_back("glass", RoughDielectric<double>(0.25, 1.5, MicrofacetDistribution::ggx));
    return v;
}

}  // namespace localsigma::test

// lobe_roughness of a MERL table (sigma/lobe.hpp): the table's global fit, or the value given.
#include <catch2/catch.hpp>

#include <cmath>

#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

TEST_CASE("lobe roughness of a table: its global fit", "[merl][sigma][lobe]") {
    const MerlBsdf<double> table(bake_merl<double>(BeckmannNdf<double>(0.2)));
    Vec3<double> i, o;
    from_half_diff({0.3, 0.1, 0.5, 1.0}, i, o);
    LobeRoughnessOptions opt;
    // the baked Beckmann NDF lobe: both fits return α (the least-squares fit to 1e-4 on the table,
    // tests/sigma/merl_test.cpp)
    CHECK(lobe_roughness(table, i, o, opt) == Approx(0.2).epsilon(1e-3));
    opt.table_fit.fit = GlobalFit::ndf_moment;
    CHECK(lobe_roughness(AnyBsdf<>(table), i, o, opt) == global_sigma_ndf_moment(table).sigma);
    opt.table_sigma = 0.05;
    CHECK(lobe_roughness(table, i, o, opt) == 0.05);
}

TEST_CASE("ndf_moment of a baked two-lobe table is the model's", "[merl][sigma][global][moment]") {
    // the experiment's ring material (examples/scenes/ring.json): 0.6·Beckmann 0.02 + 0.4·Beckmann 0.3
    // (any conductor Fresnel: F(1) is a constant factor on the back-scattering slice)
    const Fresnel<double> gold = Fresnel<double>::conductor({0.18, 0.42, 1.37}, {3.42, 2.35, 1.77});
    const Mixture<double> ring({{0.6, Beckmann<double>(0.02, gold)}, {0.4, Beckmann<double>(0.3, gold)}});
    const MerlBsdf<double> table(bake_merl<double>(ring));
    const double model = global_sigma_ndf_moment(ring).sigma, baked = global_sigma_ndf_moment(table).sigma;
    INFO("model " << model << ", table " << baked);
    CHECK(std::abs(baked / model - 1) < 1e-3);  // measured 3e-5
    // and the closed form of the mixture (masking is negligible at these slopes)
    CHECK(std::abs(model / std::sqrt(0.6 * 0.02 * 0.02 + 0.4 * 0.3 * 0.3) - 1) < 1e-3);
}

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
    // tests/merl/sigma_test.cpp)
    CHECK(lobe_roughness(table, i, o, opt) == Approx(0.2).epsilon(1e-3));
    opt.table_fit.fit = GlobalFit::ndf_moment;
    CHECK(lobe_roughness(AnyBsdf<>(table), i, o, opt) == global_sigma_ndf_moment(table).sigma);
    opt.table_sigma = 0.05;
    CHECK(lobe_roughness(table, i, o, opt) == 0.05);
}

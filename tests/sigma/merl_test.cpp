// Local and global σ of MERL tables baked from analytic models and read back (docs/merl.md,
// "σ accuracy"): the table's σ against the model's own analytic σ, every method, both slices.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "../support/merl_test_support.hpp"
#include "../support/test_support.hpp"

using namespace localsigma;
using namespace lsmerl;

namespace {

constexpr double kDeg = std::numbers::pi / 180;

const Beckmann<double>& conductor() {
    static const Beckmann<double> m = beckmann_conductor(0.1);
    return m;
}

/// The baked table (the first test case checks that it survives the MERL file format bit for bit,
/// so σ of the read-back table is σ of this one).
const MerlBsdf<double>& conductor_table() {
    static const MerlBsdf<double> t(bake_merl<double>(conductor()));
    return t;
}

struct Errors {
    std::vector<double> e;
    int not_ok = 0;
    double max() const { return e.empty() ? 0.0 : *std::max_element(e.begin(), e.end()); }
    double quantile(double q) {
        if (e.empty()) return 0.0;
        std::sort(e.begin(), e.end());
        return e[static_cast<std::size_t>(q * double(e.size() - 1))];
    }
};

/// Relative σ errors of the table against the model over a region of (θh, θd) in degrees,
/// configurations with θi, θo ≤ 80° and f > 1e-200 where the model has a local Gaussian.
template <class M>
Errors sigma_errors(const M& model, const MerlBsdf<double>& table, double th0, double th1, double td0, double td1,
                    Slice slice, Method method, int n, std::uint64_t seed) {
    lstest::Rng rng(seed);
    Errors r;
    const double zmin = std::cos(80 * kDeg);
    for (int k = 0; k < n; ++k) {
        Vec3<double> i, o;
        from_half_diff({rng.uniform(th0, th1) * kDeg, rng.uniform(0, 2 * std::numbers::pi),
                        rng.uniform(td0, td1) * kDeg, rng.uniform(0, std::numbers::pi)},
                       i, o);
        if (!(i.z > zmin && o.z > zmin) || !(model.eval(i, o).y > 1e-200)) continue;
        SigmaOptions opt;
        opt.slice = slice;
        const LocalSigma ra = local_sigma(model, i, o, opt);
        if (ra.status != Status::ok) continue;
        const LocalSigma rt = local_sigma(table, i, o, method, opt);
        if (rt.status != Status::ok) {
            ++r.not_ok;
            continue;
        }
        r.e.push_back(std::abs(rt.sigma / ra.sigma - 1));
    }
    return r;
}

}  // namespace

TEST_CASE("baked Beckmann conductor read back: sigma within the stated tolerance (difference slice)", "[merl][sigma]") {
    // Tolerances (docs/merl.md): the measured maxima are 4e-4, 2.5e-3 and 4e-3 (docs tool,
    // 400 samples per cell; here 300 per region).
    {
        StringSink sink;
        {
            std::ostream out(&sink);
            write_merl(conductor_table().table(), out, "conductor.binary");
        }
        MemBuf buf(sink.str());
        std::istream in(&buf);
        REQUIRE(read_merl<double>(in, {}, "conductor.binary") == conductor_table().table());
    }
    struct Region {
        double th0, th1, td0, td1, tol;
    };
    for (const Region& g : {Region{0, 30, 0, 60, 1e-3}, Region{0, 5, 60, 80, 5e-3}, Region{30, 60, 0, 80, 5e-3},
                            Region{60, 75, 0, 50, 1e-2}}) {
        Errors e = sigma_errors(conductor(), conductor_table(), g.th0, g.th1, g.td0, g.td1, Slice::difference,
                                Method::analytic, 300, 11);
        INFO("theta_h " << g.th0 << "-" << g.th1 << " theta_d " << g.td0 << "-" << g.td1 << ": " << e.e.size()
                        << " samples, max " << e.max() << ", median " << e.quantile(0.5));
        CHECK(e.e.size() > 30);
        CHECK(e.not_ok == 0);
        CHECK(e.max() < g.tol);
    }
    // h = n exactly (t = 0, the curvature form): the log-domain Hermite is exact for ln f ≈ c − kθ²
    for (double td : {0.0, 0.2, 0.5, 0.9}) {
        Vec3<double> i, o;
        from_half_diff({0.0, 0.0, td, 0.4}, i, o);
        const LocalSigma ra = local_sigma(conductor(), i, o), rt = local_sigma(conductor_table(), i, o);
        REQUIRE(rt.status == Status::ok);
        CHECK(std::abs(rt.sigma / ra.sigma - 1) < 1e-4);
    }
}

TEST_CASE("sigma of a table: analytic, dual and finite differences agree", "[merl][sigma]") {
    lstest::Rng rng(5);
    int n = 0;
    for (int k = 0; k < 400; ++k) {
        Vec3<double> i, o;
        from_half_diff(
            {rng.uniform(0, 60) * kDeg, rng.uniform(0, 6.28), rng.uniform(0, 70) * kDeg, rng.uniform(0, 3.14)}, i, o);
        if (!(i.z > 0.2 && o.z > 0.2) || !(conductor().eval(i, o).y > 1e-200)) continue;
        const LocalSigma a = local_sigma(conductor_table(), i, o, Method::analytic);
        const LocalSigma d = local_sigma(conductor_table(), i, o, Method::dual);
        const LocalSigma f = local_sigma(conductor_table(), i, o, Method::finite_difference);
        REQUIRE(a.status == Status::ok);
        REQUIRE(d.status == Status::ok);
        REQUIRE(f.status == Status::ok);
        CHECK(std::abs(d.sigma / a.sigma - 1) < 1e-8);
        CHECK(std::abs(f.sigma / a.sigma - 1) < 1e-4);
        ++n;
    }
    CHECK(n > 200);
}

TEST_CASE("baked Beckmann conductor: incident slice (theta_d, phi_d move: linear interpolation)", "[merl][sigma]") {
    // Away from t → 0 the incident slice is as accurate as the difference slice; near t = 0 the
    // curvature along θd is lost inside a linear cell (docs/merl.md): looser, stated as quantiles.
    Errors mid = sigma_errors(conductor(), conductor_table(), 5, 60, 0, 60, Slice::incident, Method::dual, 300, 21);
    INFO("5-60 deg: median " << mid.quantile(0.5) << " q90 " << mid.quantile(0.9) << " max " << mid.max());
    CHECK(mid.quantile(0.5) < 1e-3);
    CHECK(mid.quantile(0.9) < 5e-3);
    Errors low = sigma_errors(conductor(), conductor_table(), 0, 5, 0, 60, Slice::incident, Method::dual, 300, 22);
    INFO("0-5 deg: median " << low.quantile(0.5) << " q90 " << low.quantile(0.9) << " max " << low.max());
    CHECK(low.quantile(0.5) < 5e-3);
    CHECK(low.quantile(0.9) < 5e-2);
    Errors fd =
        sigma_errors(conductor(), conductor_table(), 5, 60, 0, 60, Slice::incident, Method::finite_difference, 200, 23);
    CHECK(fd.quantile(0.5) < 1e-3);
}

TEST_CASE("global sigma of baked tables recovers alpha (generic fit, unchanged)", "[merl][sigma][global]") {
    // sigma/global.hpp samples θd = 0 and fits ln(f cos⁴θh) against tan²θh: it works on a table
    // as on any model.
    const BeckmannNdf<double> ndf(0.2);
    const MerlBsdf<double> table(bake_merl<double>(ndf));
    const GlobalSigma g = global_sigma(table);
    REQUIRE(g.status == Status::ok);
    CHECK(std::abs(g.sigma / 0.2 - 1) < 1e-4);
    CHECK(std::abs(global_sigma(ndf).sigma / 0.2 - 1) < 1e-9);
    // the nearest lookup (piecewise constant in bins up to 2° wide at t = 3) is biased but close
    const GlobalSigma gn = global_sigma(table.with_lookup(MerlLookup::nearest));
    REQUIRE(gn.status == Status::ok);
    CHECK(std::abs(gn.sigma / 0.2 - 1) < 0.03);
    // full BRDF: the table's fit matches the model's (≈ α/√(1 − α²), docs/math.md §6)
    const GlobalSigma gm = global_sigma(conductor()), gt = global_sigma(conductor_table());
    CHECK(std::abs(gt.sigma / gm.sigma - 1) < 1e-3);
    CHECK(std::abs(gm.sigma / (0.1 / std::sqrt(1 - 0.01)) - 1) < 0.02);
}

TEST_CASE("two-lobe nickel-like table: local sigma follows the lobes, the global fit sits between",
          "[merl][sigma][nickel]") {
    const Mixture<double> model = nickel_like();
    const MerlBsdf<double> table(bake_merl<double>(model));
    const double theta_d = 20 * kDeg;
    auto at = [&](double t, const auto& m) {
        Vec3<double> i, o;
        from_half_diff({std::atan(t), 0.0, theta_d, std::numbers::pi / 2}, i, o);
        return local_sigma(m, i, o);
    };
    // Inside each lobe the table's σ is within 2e-3 of the model's; in the transition (t ≈ 0.1,
    // where the narrow lobe's share of f falls from 90 % to 5 % within a few θh bins) the
    // interpolation error of the mixing reaches 4 % (measured 4.2e-2 at t = 0.1).
    for (auto [t, tol] : {std::pair{0.0, 2e-3},
                          {0.02, 2e-3},
                          {0.05, 2e-3},
                          {0.08, 5e-2},
                          {0.1, 5e-2},
                          {0.13, 5e-2},
                          {0.2, 2e-3},
                          {0.4, 2e-3},
                          {0.6, 2e-3}}) {
        const LocalSigma a = at(t, model), b = at(t, table);
        INFO("t = " << t << ": model " << a.sigma << ", table " << b.sigma);
        REQUIRE(b.status == Status::ok);
        CHECK(std::abs(b.sigma / a.sigma - 1) < tol);
    }
    const double s1 = at(0.02, table).sigma, s2 = at(0.6, table).sigma;
    const GlobalSigma g = global_sigma(table);
    CHECK(std::abs(g.sigma / global_sigma(model).sigma - 1) < 2e-3);
    CHECK(s1 < 0.045);  // near the peak: the narrow lobe (α = 0.035)
    CHECK(s2 > 0.2);    // in the tail: the wide lobe (α = 0.25)
    CHECK(s1 < g.sigma);
    CHECK(g.sigma < s2);
}

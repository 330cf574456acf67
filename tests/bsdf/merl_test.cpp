// MERL lookups: the reference nearest-bin indexing (bit-compatible, hand-computed indices) and the
// interpolated lookup (through the samples, C¹ along θh, continuous, no NaN at the poles).
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <random>

#include "../support/merl_test_support.hpp"
#include "../support/test_support.hpp"

using namespace localsigma;
using namespace lsmerl;

namespace {

constexpr double kPi = std::numbers::pi;

/// An independent transcription of the published reader's lookup, from spherical angles
/// (θi, φi, θo, φo) as its lookup_brdf_val takes them, to the bin index.
std::size_t published_bin(double theta_in, double phi_in, double theta_out, double phi_out) {
    auto unit = [](double* v) {
        const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (int k = 0; k < 3; ++k) v[k] = v[k] / l;
    };
    auto rot = [](const double* v, const double* ax, double ang, double* r) {
        const double c = std::cos(ang), s = std::sin(ang);
        for (int k = 0; k < 3; ++k) r[k] = v[k] * c;
        const double t = (ax[0] * v[0] + ax[1] * v[1] + ax[2] * v[2]) * (1.0 - c);
        for (int k = 0; k < 3; ++k) r[k] += ax[k] * t;
        r[0] += (ax[1] * v[2] - ax[2] * v[1]) * s;
        r[1] += (ax[2] * v[0] - ax[0] * v[2]) * s;
        r[2] += (ax[0] * v[1] - ax[1] * v[0]) * s;
    };
    const double iz = std::cos(theta_in), ip = std::sin(theta_in), ix = ip * std::cos(phi_in),
                 iy = ip * std::sin(phi_in);
    const double oz = std::cos(theta_out), op = std::sin(theta_out), ox = op * std::cos(phi_out),
                 oy = op * std::sin(phi_out);
    double in[3] = {ix, iy, iz};
    unit(in);
    double half[3] = {(ix + ox) / 2.0, (iy + oy) / 2.0, (iz + oz) / 2.0};
    unit(half);
    const double th = std::acos(half[2]), ph = std::atan2(half[1], half[0]);
    const double n[3] = {0, 0, 1}, b[3] = {0, 1, 0};
    double t[3], d[3];
    rot(in, n, -ph, t);
    rot(t, b, -th, d);
    const double td = std::acos(d[2]);
    double pd = std::atan2(d[1], d[0]);
    // indices, each exactly as published
    int ih = 0;
    if (th > 0) {
        const double x = std::sqrt(th / (kPi / 2.0) * 90 * 90);
        ih = std::min(static_cast<int>(x), 89);
    }
    int id = static_cast<int>(td / (kPi * 0.5) * 90);
    id = std::clamp(id, 0, 89);
    if (pd < 0) pd += kPi;
    int ipd = static_cast<int>(pd / kPi * 360 / 2);
    ipd = std::clamp(ipd, 0, 179);
    return std::size_t(ipd) + 180 * (std::size_t(id) + 90 * std::size_t(ih));
}

const Beckmann<double>& conductor_model() {
    static const Beckmann<double> b = beckmann_conductor(0.2);
    return b;
}

const MerlBsdf<double>& conductor_table() {
    static const MerlBsdf<double> m(baked(conductor_model()));
    return m;
}

}  // namespace

TEST_CASE("MerlBsdf satisfies the concepts of every sigma method", "[merl][lookup]") {
    STATIC_REQUIRE(AnalyticBsdf<MerlBsdf<double>>);
    STATIC_REQUIRE(DualDifferentiableBsdf<MerlBsdf<double>>);
    STATIC_REQUIRE(SamplableBsdf<MerlBsdf<double>>);
    STATIC_REQUIRE(AnalyticBsdf<MerlBsdf<float>>);
    STATIC_REQUIRE(SamplableBsdf<MerlBsdf<float>>);
    CHECK_THROWS_AS(MerlBsdf<double>(MerlTable<double>()), std::invalid_argument);
    CHECK_THROWS_AS(MerlBsdf<double>(std::shared_ptr<const MerlTable<double>>()), std::invalid_argument);
}

TEST_CASE("reference indices on hand-computed cases", "[merl][lookup][nearest]") {
    // θh = 0.5 rad: 90·sqrt(0.5/(π/2)) = 50.777 → 50;  θd = 0.3 rad: 0.3/(π/2)·90 = 17.19 → 17;
    // φd = −0.5 rad → −0.5 + π = 2.6416 rad = 151.35° → 151.  Bin 151 + 180·(17 + 90·50) = 813211.
    CHECK(merl::theta_h_index(0.5) == 50);
    CHECK(merl::theta_d_index(0.3) == 17);
    CHECK(merl::phi_d_index(-0.5) == 151);
    CHECK(merl::bin(50, 17, 151) == 813211);
    // θh = 1° → 90·sqrt(1/90) = 9.487 → 9; θd = π/4 → exactly 45; φd = π/2 → exactly 90.
    CHECK(merl::theta_h_index(kPi / 180) == 9);
    CHECK(merl::theta_d_index(kPi / 4) == 45);
    CHECK(merl::phi_d_index(kPi / 2) == 90);
    CHECK(merl::bin(9, 45, 90) == 153990);
    // edges and clamps: θh ≤ 0 → 0, θh = π/2 → 90 → 89, θd = π/2 → 89, φd = π → 180 → 179,
    // φd = −π → 0, NaN → 0 (the published code would convert NaN to int: undefined)
    CHECK(merl::theta_h_index(0.0) == 0);
    CHECK(merl::theta_h_index(-0.1) == 0);
    CHECK(merl::theta_h_index(kPi / 2) == 89);
    CHECK(merl::theta_h_index(10.0) == 89);
    CHECK(merl::theta_d_index(kPi / 2) == 89);
    CHECK(merl::theta_d_index(-1e-3) == 0);
    CHECK(merl::phi_d_index(kPi) == 179);
    CHECK(merl::phi_d_index(-kPi) == 0);
    CHECK(merl::phi_d_index(0.0) == 0);
    CHECK(merl::theta_h_index(std::nan("")) == 0);
    CHECK(merl::theta_d_index(std::nan("")) == 0);
    CHECK(merl::phi_d_index(std::nan("")) == 0);
    // θh index is non-linear: bin i starts at θh = (i/90)²·90°; just inside each bin
    for (int i : {1, 2, 10, 45, 88}) {
        CHECK(merl::theta_h_index(merl::theta_h_sample(i) * (1 + 1e-9)) == i);
        CHECK(merl::theta_h_index(merl::theta_h_sample(i) * (1 - 1e-9)) == i - 1);
    }
}

TEST_CASE("nearest lookup returns the published bin's value (index-coded table)", "[merl][lookup][nearest]") {
    const MerlBsdf<double> m(index_coded_table(), MerlLookup::nearest);
    // The hand-computed case above as a configuration (φh arbitrary: the table is isotropic).
    Vec3<double> i, o;
    from_half_diff({0.5, 1.1, 0.3, -0.5}, i, o);
    CHECK(merl::reference_bin(i, o) == 813211);
    const Rgb<double> f = m.eval(i, o);
    CHECK(f.x == 813211.0 * merl::kScale[0]);
    CHECK(f.y == 813211.25 * merl::kScale[1]);
    CHECK(f.z == 813211.5 * merl::kScale[2]);
    from_half_diff({kPi / 180, -2.0, kPi / 4 + 0.003, kPi / 2 + 0.002}, i, o);
    CHECK(merl::reference_bin(i, o) == 153990);
    // i = o = n: θh = θd = 0, φh = atan2(0, 0) = 0, φd = 0 → bin 0
    CHECK(merl::reference_bin({0, 0, 1}, {0, 0, 1}) == 0);
    CHECK(m.eval(Vec3<double>(0, 0, 1), Vec3<double>(0, 0, 1)).x == 0.0);
    // eval_angles with the nearest lookup folds φd modulo π
    CHECK(m.eval_angles(0.5, 0.3, -0.5).x == 813211.0 * merl::kScale[0]);
    CHECK(m.eval_angles(0.5, 0.3, -0.5 + 4 * kPi).x == 813211.0 * merl::kScale[0]);
}

TEST_CASE("nearest indexing is bit-compatible with the published reader", "[merl][lookup][nearest]") {
    lstest::Rng rng(20250404);
    int mismatches_core = 0;
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
        const double ti = std::acos(rng.uniform()), pi_ = rng.uniform(-kPi, kPi);
        const double to = std::acos(rng.uniform()), po = rng.uniform(-kPi, kPi);
        // the vectors exactly as the published code builds them
        const Vec3<double> i(std::sin(ti) * std::cos(pi_), std::sin(ti) * std::sin(pi_), std::cos(ti));
        const Vec3<double> o(std::sin(to) * std::cos(po), std::sin(to) * std::sin(po), std::cos(to));
        const std::size_t expected = published_bin(ti, pi_, to, po);
        REQUIRE(merl::reference_bin(i, o) == expected);
        // the library's own (differently rounded) Rusinkiewicz angles agree except at bin edges
        const HalfDiff a = to_half_diff(i, o);
        if (merl::bin(merl::theta_h_index(a.theta_h), merl::theta_d_index(a.theta_d), merl::phi_d_index(a.phi_d)) !=
            expected)
            ++mismatches_core;
    }
    CHECK(mismatches_core < n / 1000);
}

TEST_CASE("templated Rusinkiewicz angles: values match to_half_diff, derivatives match the slices", "[merl][lookup]") {
    lstest::Rng rng(99);
    for (int k = 0; k < 5000; ++k) {
        const Vec3<double> i = lstest::uniform_hemisphere(rng), o = lstest::uniform_hemisphere(rng);
        const HalfDiff r = to_half_diff(i, o);
        const MerlAngles<double> a = merl_angles(i, o);
        CHECK(std::abs(a.theta_h - r.theta_h) < 1e-9);
        CHECK(std::abs(a.theta_d - r.theta_d) < 1e-9);
        const double pd = r.phi_d < 0 ? r.phi_d + kPi : r.phi_d;
        const double dphi = std::abs(a.phi_d - pd);
        CHECK(std::min(dphi, kPi - dphi) < 1e-7 / std::max(1e-3, std::sin(r.theta_d)));
        // difference slice: θh' = 1, θd' = φd' = 0; incident slice: θh' = 1 as well
        const SliceFrame f = make_slice_frame(i, o);
        for (Slice s : {Slice::difference, Slice::incident}) {
            Dual1 c1, s1;
            seed_first(c1, s1);
            const SlicePoint<Dual1> p = slice_point(f, s, c1, s1);
            const MerlAngles<Dual1> d = merl_angles(p.i, p.o);
            CHECK(std::abs(d.theta_h.d - 1) < 1e-7);
            if (s == Slice::difference) {
                CHECK(std::abs(d.theta_d.d) < 1e-8);
                CHECK(std::abs(d.phi_d.d) < 1e-6 / std::max(1e-3, std::sin(r.theta_d) * std::sin(r.theta_h)));
            }
        }
    }
}

TEST_CASE("interpolated lookup passes through the samples, nearest returns them at bin centres", "[merl][lookup]") {
    const MerlBsdf<double>& m = conductor_table();
    const MerlBsdf<double> nearest = m.with_lookup(MerlLookup::nearest);
    const MerlTable<double>& t = m.table();
    int checked = 0;
    for (int ih : {0, 1, 2, 7, 30, 60, 88, 89})
        for (int id : {0, 1, 10, 45, 80, 89})
            for (int ip : {0, 1, 90, 179}) {
                const std::size_t b = merl::bin(ih, id, ip);
                if (!(t.raw(1, b) > 0)) continue;
                const Rgb<double> f =
                    m.eval_angles(merl::theta_h_sample(ih), merl::theta_d_sample(id), merl::phi_d_sample(ip));
                for (int c = 0; c < 3; ++c) {
                    INFO("bin " << ih << " " << id << " " << ip << " c " << c);
                    CHECK(lstest::rel_diff(f[c], t.value(c, b)) < 1e-12);
                }
                // the bin centre in index coordinates: (i + ½)²/90² ·π/2 etc.
                const double xh = (ih + 0.5) / 90.0;
                const Rgb<double> fn =
                    nearest.eval_angles(xh * xh * kPi / 2, (id + 0.5) * kPi / 180, (ip + 0.5) * kPi / 180);
                CHECK(fn.x == t.value(0, b));
                ++checked;
            }
    CHECK(checked > 100);
}

TEST_CASE("interpolated lookup is C1 along theta_h and continuous in theta_d, phi_d", "[merl][lookup]") {
    const MerlBsdf<double>& m = conductor_table();
    for (double td : {0.0, 0.25, 0.9})
        for (double pd : {0.0, 0.6, 2.0}) {
            for (int k : {1, 2, 5, 20, 40, 60, 87, 88, 89}) {
                const double th = merl::theta_h_sample(k);
                const double e = 1e-9 * std::max(th, 1e-3);
                const Rgb<Dual1> lo = m.eval_angles(Dual1(th - e, 1), Dual1(td), Dual1(pd));
                const Rgb<Dual1> hi = m.eval_angles(Dual1(th + e, 1), Dual1(td), Dual1(pd));
                INFO("node " << k << " theta_d " << td << " phi_d " << pd);
                CHECK(lstest::rel_diff(lo.y.v, hi.y.v, 1e-300) < 1e-6);
                // derivative continuous across the node (relative to the local scale f/θ-step)
                const double scale =
                    std::abs(lo.y.v) / (merl::theta_h_sample(std::min(k + 1, 89)) - merl::theta_h_sample(k - 1));
                CHECK(std::abs(lo.y.d - hi.y.d) <= 1e-5 * scale + 1e-300);
            }
        }
    // θd and φd nodes, and the φd wrap 180° ≡ 0°
    for (double th : {0.0, 0.05, 0.3}) {
        for (int j : {1, 2, 30, 89}) {
            const double td = merl::theta_d_sample(j);
            CHECK(lstest::rel_diff(m.eval_angles(th, td - 1e-10, 0.5).y, m.eval_angles(th, td + 1e-10, 0.5).y) < 1e-7);
        }
        CHECK(lstest::rel_diff(m.eval_angles(th, 0.5, kPi - 1e-10).y, m.eval_angles(th, 0.5, 1e-10).y) < 1e-7);
        CHECK(lstest::rel_diff(m.eval_angles(th, 0.5, 7 * kPi - 1e-10).y, m.eval_angles(th, 0.5, 1e-10).y) < 1e-7);
    }
}

TEST_CASE("reciprocity and isotropy of the table model", "[merl][lookup]") {
    const MerlBsdf<double>& m = conductor_table();
    lstest::Rng rng(7);
    for (int k = 0; k < 2000; ++k) {
        const Vec3<double> i = lstest::uniform_hemisphere(rng), o = lstest::uniform_hemisphere(rng);
        const double f = m.eval(i, o).y;
        CHECK(lstest::rel_diff(f, m.eval(o, i).y, 1e-300) < 1e-9);
        const double a = rng.uniform(0, 2 * kPi);
        CHECK(lstest::rel_diff(f, m.eval(lstest::rotate_about_z(i, a), lstest::rotate_about_z(o, a)).y, 1e-300) < 1e-8);
    }
}

TEST_CASE("no NaN anywhere near the poles h = n and d = n, any scalar, both slices", "[merl][lookup][poles]") {
    const MerlBsdf<double>& m = conductor_table();
    auto finite2 = [](const Rgb<Dual2>& f) {
        for (int c = 0; c < 3; ++c)
            if (!std::isfinite(f[c].v.v) || !std::isfinite(f[c].v.d) || !std::isfinite(f[c].d.v) ||
                !std::isfinite(f[c].d.d))
                return false;
        return true;
    };
    int configs = 0;
    for (double th : {0.0, 1e-14, 1e-9, 1e-5})
        for (double td : {0.0, 1e-13, 0.3, 1.2})
            for (double pd : {0.0, 0.7, kPi / 2, kPi - 1e-12})
                for (double ph : {0.0, 2.1}) {
                    Vec3<double> i, o;
                    from_half_diff({th, ph, td, pd}, i, o);
                    const SliceFrame f = make_slice_frame(i, o);
                    for (Slice s : {Slice::difference, Slice::incident}) {
                        Dual2 c2, s2;
                        seed_second(c2, s2);
                        const SlicePoint<Dual2> p = slice_point(f, s, c2, s2);
                        INFO("th " << th << " td " << td << " pd " << pd << " slice " << to_string(s));
                        CHECK(finite2(m.eval(p.i, p.o)));
                        CHECK(finite2(m.eval_jet(make_slice_jet<Dual2>(f, s))));
                        for (Method me : {Method::analytic, Method::dual, Method::finite_difference}) {
                            SigmaOptions opt;
                            opt.slice = s;
                            const LocalSigma r = local_sigma(m, i, o, me, opt);
                            const LocalSigma ref = local_sigma(conductor_model(), i, o, me, opt);
                            INFO("method " << to_string(me) << " status " << to_string(r.status) << " model "
                                           << to_string(ref.status));
                            // no NaN, and the table decides "decreasing or not" as the model does
                            // (on the incident slice the lobe can grow as h tilts: not_decreasing)
                            CHECK(std::isfinite(r.sigma));
                            CHECK(std::isfinite(r.sigma2_raw));
                            CHECK(r.status == ref.status);
                        }
                    }
                    ++configs;
                }
    CHECK(configs == 128);
    // i = o = n exactly, and plain float evaluation
    CHECK(std::isfinite(m.eval(Vec3<float>(0, 0, 1), Vec3<float>(0, 0, 1)).y));
    CHECK(local_sigma(m, {0, 0, 1}, {0, 0, 1}, Method::dual).status == Status::ok);
}

TEST_CASE("no-data bins count as zero, an all-no-data table has zero_value sigma", "[merl][lookup]") {
    const MerlBsdf<double> empty(MerlTable<double>::filled(-1.0));
    Vec3<double> i, o;
    from_half_diff({0.2, 0.0, 0.3, 1.0}, i, o);
    CHECK(empty.eval(i, o) == Rgb<double>(0.0));
    CHECK(empty.with_lookup(MerlLookup::nearest).eval(i, o) == Rgb<double>(0.0));
    CHECK(local_sigma(empty, i, o).status == Status::zero_value);
    // below the horizon: 0 for both lookups
    const MerlBsdf<double>& m = conductor_table();
    CHECK(m.eval(Vec3<double>(0.6, 0, 0.8), Vec3<double>(0.6, 0, -0.8)) == Rgb<double>(0.0));
    CHECK(m.with_lookup(MerlLookup::nearest).eval(Vec3<double>(0.6, 0, 0.8), Vec3<double>(0.6, 0, -0.8)) ==
          Rgb<double>(0.0));
}

TEST_CASE("nearest lookup has zero derivatives: its sigma is not_decreasing", "[merl][lookup][nearest]") {
    const MerlBsdf<double> nearest = conductor_table().with_lookup(MerlLookup::nearest);
    Vec3<double> i, o;
    from_half_diff({0.15, 0.0, 0.3, 1.0}, i, o);
    for (Method me : {Method::analytic, Method::dual}) {
        const LocalSigma r = local_sigma(nearest, i, o, me, SigmaOptions{.measure = Measure::bsdf});
        CHECK(r.status == Status::not_decreasing);
    }
}

TEST_CASE("float storage: same lookups within float rounding", "[merl][lookup]") {
    const MerlBsdf<float> mf(bake_merl<float>(beckmann_conductor(0.2)));
    CHECK(mf.memory_bytes() < conductor_table().memory_bytes() / 2 + 1024);
    lstest::Rng rng(3);
    for (int k = 0; k < 500; ++k) {
        Vec3<double> i, o;
        from_half_diff({rng.uniform(0, 1.0), 0.0, rng.uniform(0, 1.0), rng.uniform(0, kPi)}, i, o);
        if (!(i.z > 0 && o.z > 0)) continue;
        const double fd = conductor_table().eval(i, o).y, ff = mf.eval(i, o).y;
        if (fd < 1e-30) continue;
        CHECK(lstest::rel_diff(fd, ff) < 2e-6);
    }
    // σ: float rounding (6e-8) dominates only at t → 0, where the curvature comes from
    // f(θh_1) − f(θh_0) ≈ θh_1²/α²·f ≈ 1e-6 f (measured 1e-2 for α = 0.1, 0.12 for α = 0.3 at t = 0)
    for (double th : {0.0, 0.01, 0.1, 0.3}) {
        Vec3<double> i, o;
        from_half_diff({th, 0.0, 0.3, 1.0}, i, o);
        const LocalSigma a = local_sigma(conductor_model(), i, o), b = local_sigma(mf, i, o);
        REQUIRE(b.status == Status::ok);
        INFO("theta_h " << th << ": " << b.sigma << " vs " << a.sigma);
        CHECK(std::abs(b.sigma / a.sigma - 1) < (th == 0.0 ? 0.1 : 2e-4));
    }
}

TEST_CASE("cosine-weighted sampling of a table", "[merl][lookup]") {
    const MerlBsdf<double>& m = conductor_table();
    const Vec3<double> i = lstest::unit({0.3, 0.1, 0.9});
    const auto s = m.sample(i, 0.3, 0.7);
    REQUIRE(s);
    CHECK(s->o.z > 0);
    CHECK(s->pdf == Approx(m.pdf(i, s->o)));
    CHECK(s->weight.y == Approx(m.eval(i, s->o).y * kPi));
    CHECK_FALSE(m.sample(Vec3<double>(0, 0, -1), 0.3, 0.7));
}

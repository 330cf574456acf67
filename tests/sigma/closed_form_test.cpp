// Local σ against closed forms (docs/math.md §5): every method, both slices.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

const Method kMethods[] = {Method::analytic, Method::dual, Method::finite_difference};
const Slice kSlices[] = {Slice::difference, Slice::incident};

std::vector<double> t_grid() {
    std::vector<double> ts = {0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-4, 3e-4, 1e-3};
    for (int k = 1; k <= 60; ++k) ts.push_back(3.0 * k / 60.0);  // up to t = 3
    return ts;
}

/// A configuration with tan θh = t at the given (φh, θd, φd).
void config(double t, double phi_h, double theta_d, double phi_d, Vec3<double>& i, Vec3<double>& o) {
    from_half_diff({std::atan(t), phi_h, theta_d, phi_d}, i, o);
}

/// t as the library sees it (rounded from the vectors).
double t_of(const Vec3<double>& i, const Vec3<double>& o) { return make_slice_frame(i, o).t; }

/// f is representable at this configuration: the lobe value is a normal double.
template <class M>
bool representable(const M& m, const Vec3<double>& i, const Vec3<double>& o) {
    const double f = m.eval(i, o).y;
    return std::isfinite(f) && f > 1e3 * std::numeric_limits<double>::min();
}

/// The dual method on the incident slice sees o(ε) = reflect(i, h(ε)) and recomputes h from
/// i + o: the cos θh derivative then carries an absolute rounding error ~ε_mach, against a
/// signal 2t/σ². Stated bound (docs/math.md §4.3): relative error ≤ 4ε_mach·σ²/t.
double incident_dual_bound(Slice s, Method m, double sigma, double t) {
    if (s != Slice::incident || m != Method::dual || t <= 0) return 0;
    return 4 * std::numeric_limits<double>::epsilon() * sigma * sigma / t;
}

}  // namespace

TEST_CASE("Beckmann NDF in the slope measure: sigma = alpha for every t, method and slice", "[sigma][closed_form]") {
    // Tolerances: 1e-10 relative for analytic and dual, 1e-6 for finite differences.
    int checked = 0;
    for (double alpha : {0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0}) {
        const BeckmannNdf<> ndf(alpha);
        for (double t : t_grid()) {
            for (double theta_d : {0.0, 0.4, 1.0}) {
                Vec3<double> i, o;
                config(t, 0.7, theta_d, 1.1, i, o);
                if (i.z <= 0 || o.z <= 0 || !representable(ndf, i, o)) continue;
                for (Slice s : kSlices) {
                    for (Method m : kMethods) {
                        SigmaOptions opt;
                        opt.slice = s;
                        const LocalSigma r = local_sigma(ndf, i, o, m, opt);
                        INFO("alpha=" << alpha << " t=" << t << " theta_d=" << theta_d << " slice=" << to_string(s)
                                      << " method=" << to_string(m) << " status=" << to_string(r.status));
                        // An incident-slice neighbour may step out of the representable range
                        // (o below the horizon); only the difference slice must always succeed.
                        if (s == Slice::incident && r.status == Status::non_finite) continue;
                        REQUIRE(r.status == Status::ok);
                        const double tol = m == Method::finite_difference ? 1e-6 : 1e-10;
                        CHECK(std::abs(r.sigma / alpha - 1) <= std::max(tol, incident_dual_bound(s, m, alpha, t)));
                        ++checked;
                    }
                }
            }
        }
    }
    CHECK(checked > 2000);
}

TEST_CASE("GGX NDF in the slope measure: sigma^2 = (alpha^2 + t^2)/2", "[sigma][closed_form]") {
    // g = ln P22 = −2 ln(1 + t²/α²) + c, so σ² = −1/g_u = (α² + t²)/2 (docs/math.md §5.2).
    // Tolerances: analytic/dual 1e-10 (the curvature form below t_switch = 1e-9 has a relative
    // bias 2t²/α² < 2e-14); finite differences 1e-6 for t ≥ 1e-2 and 5e-4 below (second
    // differences with δ = ε^(1/4) ≈ 1.2e-4 against a lobe of width α ≥ 0.01: bias (δ/α)²/4, and
    // the curvature form's 2t²/α² at t < fd_t_switch = 1e-4).
    for (double alpha : {0.01, 0.03, 0.1, 0.3, 0.6, 1.0}) {
        const GgxNdf<> ndf(alpha);
        for (double t : t_grid()) {
            Vec3<double> i, o;
            config(t, 2.0, 0.5, 0.3, i, o);
            if (i.z <= 0 || o.z <= 0) continue;
            const double tt = t_of(i, o);
            const double expected = std::sqrt((alpha * alpha + tt * tt) / 2);
            for (Slice s : kSlices) {
                for (Method m : kMethods) {
                    SigmaOptions opt;
                    opt.slice = s;
                    const LocalSigma r = local_sigma(ndf, i, o, m, opt);
                    INFO("alpha=" << alpha << " t=" << t << " slice=" << to_string(s) << " method=" << to_string(m));
                    if (s == Slice::incident && r.status == Status::non_finite) continue;
                    REQUIRE(r.status == Status::ok);
                    const double tol = m != Method::finite_difference ? 1e-10 : (t >= 1e-2 ? 1e-6 : 5e-4);
                    CHECK(std::abs(r.sigma / expected - 1) <= std::max(tol, incident_dual_bound(s, m, expected, t)));
                }
            }
        }
    }
}

TEST_CASE("Beckmann D in the bsdf measure: sigma^2 = alpha^2 (1+t^2)/(1+t^2-2alpha^2)", "[sigma][closed_form]") {
    // ln D = −u/α² − 2 ln(1 + u) + c  ⇒  −1/g_u = α²(1 + u)/(1 + u − 2α²); not decreasing where
    // 1 + u ≤ 2α² (α > 1/√2 near t = 0): the documented fallback.
    for (double alpha : {0.05, 0.3, 0.6, 0.9}) {
        const BeckmannNdf<> ndf(alpha);
        for (double t : t_grid()) {
            Vec3<double> i, o;
            config(t, 0.0, 0.2, 0.0, i, o);
            if (i.z <= 0 || o.z <= 0 || !representable(ndf, i, o)) continue;
            const double u = std::pow(t_of(i, o), 2);
            const double den = 1 + u - 2 * alpha * alpha;
            for (Method m : kMethods) {
                SigmaOptions opt;
                opt.measure = Measure::bsdf;
                const LocalSigma r = local_sigma(ndf, i, o, m, opt);
                INFO("alpha=" << alpha << " t=" << t << " method=" << to_string(m)
                              << " status=" << to_string(r.status));
                if (den > 1e-3) {
                    REQUIRE(r.status == Status::ok);
                    const double expected = std::sqrt(alpha * alpha * (1 + u) / den);
                    CHECK(std::abs(r.sigma / expected - 1) <= (m == Method::finite_difference ? 1e-6 : 1e-10));
                } else if (den < -1e-3) {
                    CHECK(r.status == Status::not_decreasing);
                    CHECK(r.sigma == opt.sigma_max);
                }
            }
        }
    }
}

TEST_CASE("Lambert: slope measure sigma^2 = (1+t^2)/2, bsdf measure falls back", "[sigma][closed_form]") {
    // m = (R/π)·cos⁴θh = (R/π)(1 + u)^(−2)  ⇒  σ² = (1 + u)/2. In the bsdf measure f is flat in t.
    const Lambert<> lambert(Rgb<double>(0.7));
    for (double t : t_grid()) {
        Vec3<double> i, o;
        config(t, 0.3, 0.3, 0.5, i, o);
        if (i.z <= 0 || o.z <= 0) continue;
        const double u = std::pow(t_of(i, o), 2);
        for (Method m : kMethods) {
            INFO("t=" << t << " method=" << to_string(m));
            const LocalSigma r = local_sigma(lambert, i, o, m);
            REQUIRE(r.status == Status::ok);
            CHECK(std::abs(r.sigma / std::sqrt((1 + u) / 2) - 1) <= (m == Method::finite_difference ? 1e-6 : 1e-12));
            SigmaOptions bsdf;
            bsdf.measure = Measure::bsdf;
            const LocalSigma rb = local_sigma(lambert, i, o, m, bsdf);
            CHECK(rb.status == Status::not_decreasing);
            CHECK(rb.sigma == bsdf.sigma_max);
            CHECK(std::isfinite(rb.k));
        }
    }
}

TEST_CASE("Anisotropic Beckmann NDF: sigma along the slice is alpha(phi_h)", "[sigma][closed_form][anisotropic]") {
    // u_a = t²(cos²φh/αx² + sin²φh/αy²) and φh is constant on the slice, so
    // σ = 1/sqrt(cos²φh/αx² + sin²φh/αy²) (docs/math.md §5.3).
    const double ax = 0.05, ay = 0.3;
    const BeckmannNdf<> ndf(BeckmannDistribution<>{ax, ay});
    for (double phi_h = 0.1; phi_h < 6.2; phi_h += 0.37) {
        for (double t : {0.01, 0.05, 0.1, 0.3}) {
            Vec3<double> i, o;
            config(t, phi_h, 0.3, 1.0, i, o);
            const double c = std::cos(phi_h), s = std::sin(phi_h);
            const double expected = 1 / std::sqrt(c * c / (ax * ax) + s * s / (ay * ay));
            for (Method m : kMethods) {
                INFO("phi_h=" << phi_h << " t=" << t << " method=" << to_string(m));
                const LocalSigma r = local_sigma(ndf, i, o, m);
                if (r.status == Status::zero_value) continue;
                REQUIRE(r.status == Status::ok);
                CHECK(std::abs(r.sigma / expected - 1) <= (m == Method::finite_difference ? 1e-6 : 1e-10));
            }
        }
    }
}

namespace {
/// A user's own model, written once for any scalar: f = cosⁿθh. It satisfies Bsdf and
/// DualDifferentiableBsdf by its templated eval alone, so it gets σ by dual numbers and finite
/// differences; it has no eval_jet, so Method::analytic is reported as unsupported.
template <class T = double>
struct PowerCosine {
    T n = T(20);
    template <Scalar S>
    Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0)) return Rgb<S>(S(0));
        const Vec3<S> h = normalize(i + o);
        return Rgb<S>(pow(h.z, n));
    }
};
static_assert(DualDifferentiableBsdf<PowerCosine<>>);
static_assert(!AnalyticBsdf<PowerCosine<>>);
}  // namespace

TEST_CASE("A user model through the concept: cos^n lobe, sigma^2 = 2(1+t^2)/(n+4)", "[sigma][closed_form][concept]") {
    // m = cosⁿ⁺⁴θh = (1 + u)^(−(n+4)/2)  ⇒  g_u = −(n + 4)/(2(1 + u)).
    const PowerCosine<> lobe{30.0};
    for (double t : t_grid()) {
        Vec3<double> i, o;
        config(t, 1.0, 0.6, 2.0, i, o);
        if (i.z <= 0 || o.z <= 0) continue;
        const double u = std::pow(t_of(i, o), 2);
        const double expected = std::sqrt(2 * (1 + u) / (lobe.n + 4));
        for (Method m : {Method::dual, Method::finite_difference}) {
            INFO("t=" << t << " method=" << to_string(m));
            const LocalSigma r = local_sigma(lobe, i, o, m);
            REQUIRE(r.status == Status::ok);
            CHECK(std::abs(r.sigma / expected - 1) <= (m == Method::finite_difference ? 1e-6 : 1e-10));
        }
        CHECK(local_sigma(lobe, i, o, Method::analytic).status == Status::unsupported_method);
        CHECK(local_sigma(lobe, i, o).method == Method::dual);  // best_method
    }
}

namespace {
/// Two Beckmann NDFs in one lobe, f = w·D_a + (1 − w)·D_b: a narrow peak on a broad lobe (the
/// ring's two-lobe gold in the renderer's experiment). In the slope measure
/// m(u) = w·e^{−u/a²}/(πa²) + (1 − w)·e^{−u/b²}/(πb²), u = tan²θh.
struct TwoBeckmannNdf {
    double w = 0.6, a = 0.02, b = 0.3;
    template <Scalar S>
    Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        if (!(value_of(i.z) > 0 && value_of(o.z) > 0)) return Rgb<S>(S(0));
        const Vec3<S> h = normalize(i + o);
        return Rgb<S>(S(w) * BeckmannDistribution<double>{a, a}.D(h) +
                      S(1 - w) * BeckmannDistribution<double>{b, b}.D(h));
    }
    double slope_measure(double u) const {
        return w * std::exp(-u / (a * a)) / (M_PI * a * a) + (1 - w) * std::exp(-u / (b * b)) / (M_PI * b * b);
    }
};
}  // namespace

TEST_CASE("sigma over a neighbourhood (fd_step = delta): the secant Gaussian through theta_h +- delta",
          "[sigma][closed_form][neighbourhood]") {
    // With fd_step = δ the finite-difference method fits the Gaussian through the two points
    // θh ± δ of the slice instead of the tangent at θh: σ² = −Δu/Δg with Δu = u(θh + δ) − u(θh − δ),
    // Δg = ln m(θh + δ) − ln m(θh − δ) (docs/math.md §4.4). Closed forms: exactly α for one
    // Beckmann NDF whatever δ (g is affine in u); on two Beckmann lobes the secant of m(u) above,
    // which tends to the tangent (analytic) σ as δ → 0 and widens towards the broad lobe as δ grows.
    const BeckmannNdf<> one(0.05);
    const TwoBeckmannNdf two;
    int checked = 0;
    for (double delta : {1e-3, 0.01, 0.05, 0.2}) {
        for (double t : {1e-3, 0.01, 0.02, 0.05, 0.1, 0.3, 0.8}) {
            for (double theta_d : {0.0, 0.5}) {
                Vec3<double> i, o;
                config(t, 0.7, theta_d, 1.1, i, o);
                if (i.z <= 0 || o.z <= 0) continue;
                const double th = std::atan(t_of(i, o));
                if (th + delta >= M_PI / 2) continue;
                const SigmaOptions opt{.fd_step = delta};
                const LocalSigma r1 = local_sigma(one, i, o, Method::finite_difference, opt);
                INFO("delta=" << delta << " t=" << t << " theta_d=" << theta_d << " status=" << to_string(r1.status));
                REQUIRE(r1.status == Status::ok);
                CHECK(r1.sigma == Approx(0.05).epsilon(1e-9));
                const double up = std::pow(std::tan(th + delta), 2), um = std::pow(std::tan(th - delta), 2);
                const double mp = two.slope_measure(up), mm = two.slope_measure(um);
                if (!(mp > 1e-250) || !(mm > 1e-250)) continue;  // the narrow lobe's tail underflows
                const double secant = std::sqrt(-(up - um) / std::log(mp / mm));
                const LocalSigma r2 = local_sigma(two, i, o, Method::finite_difference, opt);
                REQUIRE(r2.status == Status::ok);
                CHECK(r2.sigma == Approx(secant).epsilon(1e-8));
                ++checked;
            }
        }
    }
    CHECK(checked > 40);
    // δ → 0: the secant tends to the tangent σ of the dual method; a wide δ sees the broad lobe
    Vec3<double> i, o;
    config(0.03, 0.7, 0.3, 1.1, i, o);
    const double tangent = local_sigma(two, i, o, Method::dual).sigma;
    CHECK(local_sigma(two, i, o, Method::finite_difference, SigmaOptions{.fd_step = 1e-5}).sigma ==
          Approx(tangent).epsilon(1e-4));
    const double wide = local_sigma(two, i, o, Method::finite_difference, SigmaOptions{.fd_step = 0.2}).sigma;
    CHECK(wide > 2 * tangent);
    // at θh ± 0.2 the narrow lobe has vanished at both ends: the secant is the broad lobe's α
    CHECK(wide == Approx(0.3).epsilon(1e-9));
}

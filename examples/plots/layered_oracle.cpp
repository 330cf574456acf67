// localsigma-layered-oracle: the tables and figure data of docs/layered.md.
//  §2  how far the refracted-lobe prediction σ_ext = η·α_b·(cos θi′ + cos θo′)/(cos θi + cos θo) is
//      from the local σ of a clear coat (α 0.01, η 1.5) over a Beckmann base, where the base lobe
//      dominates (worst relative deviation per (α_b, θi) over θh ∈ [−0.5, 0.5] rad, in-plane,
//      θo ≤ 0.9 rad), for the default model (internal reflections) and the single-scattering form.
//  §4  white furnace of a clear coat over a white Lambertian base, both forms (deterministic
//      half-vector quadrature of f·cos θo).
//  data files (written to the working directory) for docs/layered_coat.gp:
//      layered_albedo.dat  directional albedo against θi of a coat over a Lambertian and over rough
//                          copper: ours, the random walk through the same stack
//                          (tests/support/layer_walk.hpp, 2·10⁵ paths per angle) with its standard
//                          error, the walk with microfacet transmission (pbrt-v4's
//                          interface), and the single-scattering form
//      layered_sigma.dat   local σ and f along t = tan θh (θd = 20°, φd = 90°, difference slice,
//                          slope measure) of a coated plastic, both forms
//  --white-walk: only the table of docs/layered.md §4 comparing a clear coat over white Lambert
//      with the random walk through the microfacet interface (pbrt-v4's), 2·10⁵ paths per cell.
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <variant>

#include <localsigma/localsigma.hpp>

#include "../../tests/support/layer_walk.hpp"

using namespace localsigma;

namespace {

template <class M>
Rgb<double> albedo_of(const M& m, const Vec3<double>& i, double a_coat, double wb) {
    return lstest::coat_albedo(m, i, a_coat, wb, 16);
}

double lum(const Rgb<double>& c) { return kLuminanceR * c.x + kLuminanceG * c.y + kLuminanceB * c.z; }

void walk_albedo(const lstest::LayerWalk& w, const Vec3<double>& i, int n, double& mean, double& se) {
    std::mt19937_64 rng(11);
    double s = 0, s2 = 0;
    for (int k = 0; k < n; ++k)
        if (const auto e = w.sample(i, rng)) {
            const double x = lum(e->weight);
            s += x;
            s2 += x * x;
        }
    mean = s / n;
    se = std::sqrt(std::max(0.0, s2 / n - mean * mean) / n);
}

void prediction_table(InternalReflections mode) {
    const double eta = 1.5, a_coat = 0.01;
    std::printf(
        "\n%s\n| alpha_b | theta_i (rad) | worst (sigma/prediction - 1) | at theta_h (rad) |\n|---|---|---|---|\n",
        mode == InternalReflections::on ? "internal reflections (default)" : "single scattering");
    for (double a_base : {0.05, 0.1, 0.2, 0.3}) {
        auto base = std::make_shared<const Beckmann<>>(a_base);
        const Layered<double, Beckmann<>> m(base, a_coat, eta, Rgb<double>(0.0), 0.0, false, mode);
        const Layered<double, Beckmann<>> single(base, a_coat, eta, Rgb<double>(0.0), 0.0, false,
                                                 InternalReflections::off);
        for (double theta_i : {0.0, 0.3, 0.6, 0.8}) {
            double worst = 0, at = 0;
            int count = 0;
            const Vec3<double> i(std::sin(theta_i), 0, std::cos(theta_i));
            for (double th = -0.5; th <= 0.5; th += 0.005) {
                const Vec3<double> o = reflect(i, Vec3<double>(std::sin(th), 0, std::cos(th)));
                if (o.z < std::cos(0.9)) continue;
                const Vec3<double> ip = m.refract_in(i), op = m.refract_in(o);
                const double f_coat = std::visit([&](const auto& c) { return c.eval(i, o).y; }, m.coat());
                const double f_single = single.eval(i, o).y, f_ms = m.eval(i, o).y - f_single;
                const double f_base = f_single - f_coat;
                const double pred = eta * a_base * (ip.z + op.z) / (i.z + o.z);
                // the base lobe dominates the curvature (docs/math.md §5.4) and the flat internally
                // reflected term is ≤ 1 % of it
                if (!(f_coat / (a_coat * a_coat) < 1e-3 * f_base / (pred * pred)) || !(f_ms <= 0.01 * f_base)) continue;
                const double e = local_sigma(m, i, o, Method::analytic).sigma / pred - 1;
                ++count;
                if (std::abs(e) > std::abs(worst)) {
                    worst = e;
                    at = th;
                }
            }
            if (count == 0)
                std::printf("| %.2f | %.1f | — (no configuration where the base lobe dominates) | |\n", a_base,
                            theta_i);
            else
                std::printf("| %.2f | %.1f | %+.4f | %+.3f |\n", a_base, theta_i, worst, at);
        }
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc > 1 && std::string(argv[1]) == "--white-walk") {
        const auto white = std::make_shared<const Lambert<>>(Rgb<double>(1.0));
        std::printf(
            "| eta | coat alpha | theta_i | ours | walk, same interface | walk, microfacet transmission |\n"
            "|---|---|---|---|---|---|\n");
        for (double e : {1.3, 1.5, 1.7})
            for (double a : {0.01, 0.1, 0.3})
                for (double th : {0.0, 60.0, 80.0}) {
                    const Layered<double, Lambert<>> m(white, a, e);
                    lstest::LayerWalk w;
                    w.coats = {{e, a, false, Rgb<double>(0.0), 0.0}};
                    w.base = [white](const Vec3<double>& v, double u1, double u2, double u3) {
                        return white->sample(v, u1, u2, u3);
                    };
                    const Vec3<double> i(std::sin(th * std::numbers::pi / 180), 0,
                                         std::cos(th * std::numbers::pi / 180));
                    double m1, s1, m2, s2;
                    w.model_interface = true;
                    walk_albedo(w, i, 200000, m1, s1);
                    w.model_interface = false;
                    walk_albedo(w, i, 200000, m2, s2);
                    std::printf("| %.1f | %.2f | %.0f | %.4f | %.4f ± %.4f | %.4f ± %.4f |\n", e, a, th,
                                albedo_of(m, i, a, 1.0).y, m1, s1, m2, s2);
                }
        return 0;
    }
    prediction_table(InternalReflections::on);
    prediction_table(InternalReflections::off);

    std::printf("\n| coat alpha | eta | form | theta_i = 0 | 0.5 | 1.0 | 1.4 rad |\n|---|---|---|---|---|---|---|\n");
    const auto white = std::make_shared<const Lambert<>>(Rgb<double>(1.0));
    for (double a : {0.02, 0.2, 0.6})
        for (double e : {1.3, 1.5, 2.0})
            for (InternalReflections mode : {InternalReflections::on, InternalReflections::off}) {
                const Layered<double, Lambert<>> m(white, a, e, Rgb<double>(0.0), 0.0, false, mode);
                std::printf("| %.2f | %.1f | %s |", a, e, mode == InternalReflections::on ? "new" : "single");
                for (double theta_i : {0.0, 0.5, 1.0, 1.4})
                    std::printf(" %.4f |",
                                albedo_of(m, Vec3<double>(std::sin(theta_i), 0, std::cos(theta_i)), a, 1.0).y);
                std::printf("\n");
            }

    // Albedo against θi (luminance): coated plastic and coated rough copper.
    auto plastic_base = std::make_shared<const Lambert<>>(Rgb<double>(0.8, 0.3, 0.2));
    auto copper = std::make_shared<const Beckmann<>>(
        0.3, Fresnel<>::conductor(Rgb<double>(0.200, 0.924, 1.102), Rgb<double>(3.912, 2.452, 2.142)));
    const Layered<double, Lambert<>> plastic(plastic_base, 0.1, 1.5),
        plastic_old(plastic_base, 0.1, 1.5, Rgb<double>(0.0), 0.0, false, InternalReflections::off);
    const Layered<double, Beckmann<>> cu(copper, 0.05, 1.5),
        cu_old(copper, 0.05, 1.5, Rgb<double>(0.0), 0.0, false, InternalReflections::off);
    auto walk = [](double alpha, auto base, bool model) {
        lstest::LayerWalk w;
        w.coats = {{1.5, alpha, false, Rgb<double>(0.0), 0.0}};
        w.base = [base](const Vec3<double>& v, double u1, double u2, double u3) { return base->sample(v, u1, u2, u3); };
        w.model_interface = model;
        return w;
    };
    const lstest::LayerWalk wp = walk(0.1, plastic_base, true), wpr = walk(0.1, plastic_base, false),
                            wc = walk(0.05, copper, true), wcr = walk(0.05, copper, false);
    std::FILE* fa = std::fopen("layered_albedo.dat", "w");
    std::fprintf(fa,
                 "# theta_i_deg plastic: ours walk walk_se walk_microfacet single | copper: ours walk walk_se "
                 "walk_microfacet single (luminance)\n");
    const int n = 200000;
    for (double th = 0; th <= 80.01; th += 10) {
        const Vec3<double> i(std::sin(th * std::numbers::pi / 180), 0, std::cos(th * std::numbers::pi / 180));
        double m1, s1, m2, s2, m3, s3, m4, s4;
        walk_albedo(wp, i, n, m1, s1);
        walk_albedo(wpr, i, n, m2, s2);
        walk_albedo(wc, i, n, m3, s3);
        walk_albedo(wcr, i, n, m4, s4);
        std::fprintf(fa, "%g %.5f %.5f %.5f %.5f %.5f %.5f %.5f %.5f %.5f %.5f\n", th,
                     lum(albedo_of(plastic, i, 0.1, 1.0)), m1, s1, m2, lum(albedo_of(plastic_old, i, 0.1, 1.0)),
                     lum(albedo_of(cu, i, 0.05, 0.5)), m3, s3, m4, lum(albedo_of(cu_old, i, 0.05, 0.5)));
    }
    std::fclose(fa);

    // σ along t of a coated plastic (coat α 0.05, η 1.5 over Lambert (0.8, 0.3, 0.2)).
    const Layered<double, Lambert<>> cp(plastic_base, 0.05, 1.5),
        cp_old(plastic_base, 0.05, 1.5, Rgb<double>(0.0), 0.0, false, InternalReflections::off);
    std::FILE* fs = std::fopen("layered_sigma.dat", "w");
    std::fprintf(fs, "# t sigma_new sigma_single f_new f_single (luminance, sr^-1); status 0 = ok\n");
    const double td = 20 * std::numbers::pi / 180;
    for (double t = 0.0025; t <= 1.2; t += 0.0025) {
        const double thh = std::atan(t);
        auto rot = [&](const Vec3<double>& d) {
            return Vec3<double>(d.x * std::cos(thh) + d.z * std::sin(thh), d.y,
                                -d.x * std::sin(thh) + d.z * std::cos(thh));
        };
        const Vec3<double> i = rot({0, std::sin(td), std::cos(td)}), o = rot({0, -std::sin(td), std::cos(td)});
        const LocalSigma a = local_sigma(cp, i, o), b = local_sigma(cp_old, i, o);
        std::fprintf(fs, "%g %.6g %.6g %.6g %.6g %d %d\n", t, a.sigma, b.sigma, lum(cp.eval(i, o)),
                     lum(cp_old.eval(i, o)), int(a.status), int(b.status));
    }
    std::fclose(fs);
    return 0;
}

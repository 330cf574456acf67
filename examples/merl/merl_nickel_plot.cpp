// localsigma-merl-nickel: the data of docs/merl_nickel.png — a two-lobe "nickel-like" material
// (narrow + wide Beckmann lobe, as MERL nickel in Holzschuch et al. 2016, Fig. 2) baked into a
// MERL table, f along tan θh at θd = 0 read back from the table, the local Gaussians at two
// positions t1, t2 and the single global Gaussian (all in the bsdf measure: m = f, paper Eq. 3).
//
//   localsigma-merl-nickel OUTDIR [--write-merl FILE]
// writes OUTDIR/merl_nickel_curves.dat, OUTDIR/merl_nickel_samples.dat and OUTDIR/merl_nickel_params.gp
// (gnuplot variables for docs/merl_nickel.gp); --write-merl also writes the baked table.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>

#include <localsigma/bsdf/merl.hpp>
#include <localsigma/io/merl.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

int main(int argc, char** argv) {
    if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
        std::cerr << "usage: localsigma-merl-nickel OUTDIR [--write-merl FILE]\n";
        return argc < 2 ? 2 : 0;
    }
    const std::string dir = argv[1];
    // Nickel-like complex IOR (≈ 630/532/465 nm; illustrative) and the two lobes.
    const Fresnel<double> nickel = Fresnel<double>::conductor({1.99, 1.73, 1.61}, {3.74, 3.30, 2.99});
    const Mixture<double> model({{0.7, Beckmann<double>(0.035, nickel)}, {0.3, Beckmann<double>(0.25, nickel)}});
    MerlTable<double> baked = bake_merl<double>(model);
    if (argc >= 4 && std::strcmp(argv[2], "--write-merl") == 0) {
        try {
            write_merl(baked, std::string(argv[3]));
        } catch (const MerlError& e) {
            std::cerr << "localsigma-merl-nickel: " << e.what() << "\n";
            return 1;
        }
    }
    const MerlBsdf<double> table(std::move(baked));

    SigmaOptions opt;
    opt.measure = Measure::bsdf;
    auto config = [](double t, Vec3<double>& i, Vec3<double>& o) {
        from_half_diff({std::atan(t), 0.0, 0.0, 0.0}, i, o);
    };
    auto lum = [](const Rgb<double>& f) { return kLuminanceR * f.x + kLuminanceG * f.y + kLuminanceB * f.z; };
    const double t1 = 0.03, t2 = 0.35;
    Vec3<double> i, o;
    config(t1, i, o);
    const LocalSigma l1 = local_sigma(table, i, o, opt);
    config(t2, i, o);
    const LocalSigma l2 = local_sigma(table, i, o, opt);
    GlobalFitOptions gopt;
    gopt.measure = Measure::bsdf;
    const GlobalSigma g = global_sigma(table, gopt);
    if (!l1.ok() || !l2.ok() || g.status != Status::ok) {
        std::cerr << "localsigma-merl-nickel: a fit failed\n";
        return 1;
    }

    std::ofstream curves(dir + "/merl_nickel_curves.dat"), samples(dir + "/merl_nickel_samples.dat"),
        params(dir + "/merl_nickel_params.gp");
    if (!curves || !samples || !params) {
        std::cerr << "localsigma-merl-nickel: cannot write to " << dir << "\n";
        return 1;
    }
    curves << "# t  f_table(interpolated)  f_model  local(t1)  local(t2)  global   (luminance, sr^-1; theta_d = 0)\n";
    for (int k = 0; k <= 800; ++k) {
        const double t = 0.8 * k / 800.0;
        config(t, i, o);
        curves << t << ' ' << lum(table.eval(i, o)) << ' ' << lum(model.eval(i, o)) << ' '
               << l1.k * std::exp(-t * t / l1.sigma2) << ' ' << l2.k * std::exp(-t * t / l2.sigma2) << ' '
               << std::exp(g.ln_k - t * t / (g.sigma * g.sigma)) << '\n';
    }
    samples << "# t of the theta_h samples, table value there (luminance), theta_d = 0\n";
    for (int ih = 0; ih < merl::kThetaHRes; ++ih) {
        const double t = std::tan(merl::theta_h_sample(ih));
        if (t > 0.8) break;
        const std::size_t b = merl::bin(ih, 0, 0);
        samples << t << ' '
                << kLuminanceR * table.table().value(0, b) + kLuminanceG * table.table().value(1, b) +
                       kLuminanceB * table.table().value(2, b)
                << '\n';
    }
    params << "t1 = " << t1 << "\nt2 = " << t2 << "\ns1 = " << l1.sigma << "\ns2 = " << l2.sigma << "\nsg = " << g.sigma
           << "\nf1 = " << l1.k * std::exp(-t1 * t1 / l1.sigma2) << "\nf2 = " << l2.k * std::exp(-t2 * t2 / l2.sigma2)
           << "\n";
    std::printf("local sigma at t1 = %g: %.4f, at t2 = %g: %.4f; global sigma %.4f (bsdf measure)\n", t1, l1.sigma, t2,
                l2.sigma, g.sigma);
    return 0;
}

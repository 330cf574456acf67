// localsigma-lobe-plot: f and local σ against t = tan θh along the difference slice at a fixed
// (θd, φd), with the local Gaussians k·exp(−t²/σ²) at two positions and the single global
// Gaussian — the data behind the docs' lobe figures (docs/lobe_plot.gp renders them).
//
//   localsigma-lobe-plot --material '<json>|@file' --theta-d DEG [--phi-d DEG] --t1 T --t2 T
//                        [--t-max T] [--title TEXT] --out PREFIX
// writes PREFIX_curves.dat (t, f, gaussian at t1, gaussian at t2, global gaussian, σ(t) slope
// measure, σ(t) bsdf measure) and PREFIX_params.gp (t1, f1, s1, t2, f2, s2, sg, title).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <localsigma/io/material_json.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

[[noreturn]] void usage(const std::string& msg) {
    std::cerr << "localsigma-lobe-plot: " << msg << "\n"
              << "usage: localsigma-lobe-plot --material '<json>|@file' --theta-d DEG [--phi-d DEG] --t1 T --t2 T\n"
              << "                            [--t-max T] [--title TEXT] --out PREFIX\n";
    std::exit(2);
}

double number(const std::string& flag, const char* v) {
    char* end = nullptr;
    const double x = std::strtod(v, &end);
    if (!end || *end || !std::isfinite(x)) usage("bad number for " + flag + ": " + v);
    return x;
}

double luminance(const Rgb<double>& c) { return kLuminanceR * c.x + kLuminanceG * c.y + kLuminanceB * c.z; }

}  // namespace

int main(int argc, char** argv) {
    std::string material, out, title = "material";
    double theta_d = -1, phi_d = 0, t1 = -1, t2 = -1, t_max = 1.0;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        auto next = [&]() -> const char* {
            if (k + 1 >= argc) usage("missing value for " + a);
            return argv[++k];
        };
        if (a == "--material")
            material = next();
        else if (a == "--out")
            out = next();
        else if (a == "--title")
            title = next();
        else if (a == "--theta-d")
            theta_d = number(a, next());
        else if (a == "--phi-d")
            phi_d = number(a, next());
        else if (a == "--t1")
            t1 = number(a, next());
        else if (a == "--t2")
            t2 = number(a, next());
        else if (a == "--t-max")
            t_max = number(a, next());
        else if (a == "--help" || a == "-h")
            usage("help");
        else
            usage("unknown flag " + a);
    }
    if (material.empty() || out.empty() || !(theta_d >= 0 && theta_d < 90) || !(t1 >= 0) || !(t2 >= 0) || !(t_max > 0))
        usage("--material, --out, --theta-d in [0, 90), --t1, --t2 >= 0 and --t-max > 0 are required");
    if (material[0] == '@') {
        std::ifstream in(material.substr(1));
        if (!in) usage("cannot read " + material.substr(1));
        std::stringstream ss;
        ss << in.rdbuf();
        material = ss.str();
    }
    AnyBsdf<double> m;
    try {
        m = parse_material(material);
    } catch (const MaterialError& e) {
        usage(std::string("invalid --material: ") + e.what());
    }
    const double deg = 3.141592653589793 / 180;
    auto config = [&](double t, Vec3<double>& i, Vec3<double>& o) {
        from_half_diff({std::atan(t), 0.0, theta_d * deg, phi_d * deg}, i, o);
        return i.z > 0 && o.z > 0;
    };
    SigmaOptions bsdf;
    bsdf.measure = Measure::bsdf;
    auto gaussian_at = [&](double t, double& f, double& sigma, double& k) {
        Vec3<double> i, o;
        if (!config(t, i, o)) usage("t1/t2 put a direction below the horizon");
        f = luminance(m.eval(i, o));
        const LocalSigma r = local_sigma(m, i, o, bsdf);
        sigma = r.sigma;
        k = r.k;
    };
    double f1, s1, k1, f2, s2, k2;
    gaussian_at(t1, f1, s1, k1);
    gaussian_at(t2, f2, s2, k2);
    GlobalFitOptions gopt;
    gopt.measure = Measure::bsdf;
    gopt.theta_d = theta_d * deg;
    const GlobalSigma g = global_sigma(m, gopt);

    std::ofstream curves(out + "_curves.dat");
    curves << "# t f gauss_t1 gauss_t2 gauss_global sigma_slope sigma_bsdf\n";
    for (int n = 0; n <= 800; ++n) {
        const double t = t_max * n / 800;
        Vec3<double> i, o;
        if (!config(t, i, o)) break;
        const double f = luminance(m.eval(i, o));
        const LocalSigma rs = local_sigma(m, i, o);
        const LocalSigma rb = local_sigma(m, i, o, bsdf);
        curves << t << ' ' << f << ' ' << k1 * std::exp(-t * t / (s1 * s1)) << ' ' << k2 * std::exp(-t * t / (s2 * s2))
               << ' ' << std::exp(g.ln_k - t * t / (g.sigma * g.sigma)) << ' ' << rs.sigma << ' ' << rb.sigma << '\n';
    }
    std::ofstream params(out + "_params.gp");
    params << "t1 = " << t1 << "\nf1 = " << f1 << "\ns1 = " << s1 << "\nt2 = " << t2 << "\nf2 = " << f2
           << "\ns2 = " << s2 << "\nsg = " << g.sigma << "\ntmax = " << t_max << "\nthetad = " << theta_d
           << "\ntitle = \"" << title << "\"\n";
    std::printf("wrote %s_curves.dat and %s_params.gp: sigma(t1=%g) = %.4f, sigma(t2=%g) = %.4f, global = %.4f\n",
                out.c_str(), out.c_str(), t1, s1, t2, s2, g.sigma);
    return 0;
}

// localsigma-merl-bake: tabulate a JSON material (docs/materials.md) into a MERL file, or check a
// MERL file (docs/merl.md, "Tools").
//
//   localsigma-merl-bake --material JSON|@FILE --out FILE.binary
//   localsigma-merl-bake --info FILE.binary [--float]
//
// --info reads and validates the file, prints its memory, its no-data count and the local σ
// (interpolated lookup, analytic method, difference slice) at a few configurations plus the global
// σ. Exit status: 0 ok, 1 error (message on stderr), 2 usage.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <localsigma/bsdf/merl.hpp>
#include <localsigma/io/material_json.hpp>
#include <localsigma/io/merl.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/localsigma.hpp>

using namespace localsigma;

namespace {

int usage(int code) {
    (code ? std::cerr : std::cout) << "usage: localsigma-merl-bake --material JSON|@FILE --out FILE.binary\n"
                                      "       localsigma-merl-bake --info FILE.binary [--float]\n";
    return code;
}

template <class T>
int info(const std::string& path) {
    const MerlTable<T> t = read_merl<T>(path);
    const MerlBsdf<T> m(t);
    std::printf("%s: valid MERL table, %s storage, %.1f MB in memory, %zu no-data values\n", path.c_str(),
                sizeof(T) == 8 ? "double" : "float", double(m.memory_bytes()) / 1e6, t.count_negative());
    std::printf("%8s %8s %12s %10s %s\n", "theta_h", "theta_d", "f(lum)", "sigma", "status");
    for (double th_deg : {0.0, 2.0, 5.0, 10.0, 20.0, 40.0})
        for (double td_deg : {0.0, 30.0, 60.0}) {
            Vec3<double> i, o;
            from_half_diff(
                {th_deg * std::numbers::pi / 180, 0.0, td_deg * std::numbers::pi / 180, std::numbers::pi / 2}, i, o);
            const Rgb<double> f = m.eval(i, o);
            const LocalSigma r = local_sigma(m, i, o);
            std::printf("%8.1f %8.1f %12.5g %10.5f %s\n", th_deg, td_deg,
                        kLuminanceR * f.x + kLuminanceG * f.y + kLuminanceB * f.z, r.sigma,
                        std::string(to_string(r.status)).c_str());
        }
    const GlobalSigma g = global_sigma(m);
    std::printf("global sigma (theta_d = 0, slope measure): %.5f (%s)\n", g.sigma,
                std::string(to_string(g.status)).c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    std::string material, out, info_path;
    bool use_float = false;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        auto value = [&](std::string& dst) {
            if (k + 1 >= argc) return false;
            dst = argv[++k];
            return true;
        };
        if (a == "--help" || a == "-h") return usage(0);
        if (a == "--material") {
            if (!value(material)) return usage(2);
        } else if (a == "--out") {
            if (!value(out)) return usage(2);
        } else if (a == "--info") {
            if (!value(info_path)) return usage(2);
        } else if (a == "--float")
            use_float = true;
        else {
            std::cerr << "localsigma-merl-bake: unknown argument \"" << a << "\"\n";
            return usage(2);
        }
    }
    try {
        if (!info_path.empty()) return use_float ? info<float>(info_path) : info<double>(info_path);
        if (material.empty() || out.empty()) return usage(2);
        std::string text = material;
        if (!material.empty() && material[0] == '@') {
            std::ifstream f(material.substr(1));
            if (!f) {
                std::cerr << "localsigma-merl-bake: cannot read " << material.substr(1) << "\n";
                return 1;
            }
            std::ostringstream ss;
            ss << f.rdbuf();
            text = ss.str();
        }
        const AnyBsdf<double> model = parse_material(text);
        write_merl(bake_merl<double>(model), out);
        std::printf("wrote %s (%zu bytes)\n", out.c_str(), merl::kFileBytes);
        return 0;
    } catch (const MaterialError& e) {
        std::cerr << "localsigma-merl-bake: " << e.what() << "\n";
    } catch (const MerlError& e) {
        std::cerr << "localsigma-merl-bake: " << e.what() << "\n";
    } catch (const std::exception& e) {
        std::cerr << "localsigma-merl-bake: " << e.what() << "\n";
    }
    return 1;
}

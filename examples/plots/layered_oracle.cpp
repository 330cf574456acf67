// localsigma-layered-oracle: how far the refracted-lobe prediction
//   σ_ext = η·α_b·(cos θi′ + cos θo′)/(cos θi + cos θo)
// is from the local σ of a clear coat (α 0.01, η 1.5) over a Beckmann base, where the base lobe
// dominates — the table in docs/layered.md §2. Prints the worst relative deviation per (α_b, θi)
// over θh ∈ [−0.5, 0.5] rad (in-plane, θo ≤ 0.9 rad).
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <variant>

#include <localsigma/localsigma.hpp>

using namespace localsigma;

int main() {
    const double eta = 1.5, a_coat = 0.01;
    std::printf("| alpha_b | theta_i (rad) | worst (sigma/prediction - 1) | at theta_h (rad) |\n|---|---|---|---|\n");
    for (double a_base : {0.05, 0.1, 0.2, 0.3}) {
        const Layered<double, Beckmann<>> m(std::make_shared<const Beckmann<>>(a_base), a_coat, eta);
        for (double theta_i : {0.0, 0.3, 0.6, 0.8}) {
            double worst = 0, at = 0;
            const Vec3<double> i(std::sin(theta_i), 0, std::cos(theta_i));
            for (double th = -0.5; th <= 0.5; th += 0.005) {
                const Vec3<double> o = reflect(i, Vec3<double>(std::sin(th), 0, std::cos(th)));
                if (o.z < std::cos(0.9)) continue;
                const Vec3<double> ip = m.refract_in(i), op = m.refract_in(o);
                const double f_coat = std::visit([&](const auto& c) { return c.eval(i, o).y; }, m.coat());
                const double f_base = m.eval(i, o).y - f_coat;
                const double pred = eta * a_base * (ip.z + op.z) / (i.z + o.z);
                // the base dominates the curvature (docs/math.md §5.4)
                if (!(f_coat / (a_coat * a_coat) < 1e-3 * f_base / (pred * pred))) continue;
                const double e = local_sigma(m, i, o, Method::analytic).sigma / pred - 1;
                if (std::abs(e) > std::abs(worst)) {
                    worst = e;
                    at = th;
                }
            }
            std::printf("| %.2f | %.1f | %+.4f | %+.3f |\n", a_base, theta_i, worst, at);
        }
    }
    // White furnace of a clear coat over a white Lambertian base (no absorption): the albedo
    // ∫ f cos θo dω, by importance sampling (N = 10⁶, ± one standard error). The loss against 1
    // is the energy of the ignored internal reflections.
    std::printf("\n| coat alpha | eta | theta_i = 0 | 0.5 | 1.0 | 1.4 rad |\n|---|---|---|---|---|---|\n");
    const auto white = std::make_shared<const Lambert<>>(Rgb<double>(1.0));
    for (double a : {0.02, 0.2, 0.6}) {
        for (double e : {1.3, 1.5, 2.0}) {
            const Layered<double, Lambert<>> m(white, a, e);
            std::printf("| %.2f | %.1f |", a, e);
            for (double theta_i : {0.0, 0.5, 1.0, 1.4}) {
                const Vec3<double> i(std::sin(theta_i), 0, std::cos(theta_i));
                std::mt19937_64 rng(1);
                std::uniform_real_distribution<double> u(0, 1);
                double s = 0, s2 = 0;
                const int n = 1000000;
                for (int k = 0; k < n; ++k) {
                    const auto smp = m.sample(i, u(rng), u(rng), u(rng));
                    const double w = smp ? smp->weight.y : 0.0;
                    s += w;
                    s2 += w * w;
                }
                const double mean = s / n;
                std::printf(" %.4f ± %.4f |", mean, std::sqrt((s2 / n - mean * mean) / n));
            }
            std::printf("\n");
        }
    }
    return 0;
}

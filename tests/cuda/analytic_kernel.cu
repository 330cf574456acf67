// localsigma in CUDA device code: f and σ of every analytic model — Lambert, Beckmann, GGX, the
// bare Beckmann, GGX and EPD lobes, CTD, coats over a value base (LayeredValue, one stacked),
// mixtures (MixtureView, with a lobe type beyond the built-ins), MERL lookups from a
// caller-owned table (MerlView, both lookups), the principled BSDF (Principled, reflected and
// transmitted) and the rough dielectric (RoughDielectric, Beckmann
// and GGX, reflection and transmission with i on either side) — in float and double, with every
// method, and their local covariance (dual and finite differences), from a __global__ kernel (tests/CMakeLists.txt builds this file only when CMake finds a
// CUDA compiler).
//
//   test_cuda_analytic --host    the kernel's body (a LOCALSIGMA_HOST_DEVICE function) run on
//                                the host, compared with the ordinary host model called directly
//                                on the host (Layered for LayeredValue, Mixture for MixtureView,
//                                MerlBsdf for MerlView, the model itself otherwise): bit for bit
//                                (the same formulas, compiled once for the host).
//   test_cuda_analytic --device  the kernel on the GPU, on device copies of the tables (CTD and EPD
//                                Λ segments, mixture components, MERL values), compared with the
//                                host run of the body: σ and f (double) to 1e-9 relative (finite
//                                differences: 1e-7, they divide libm's last-bit differences by the
//                                step), f of the float models to 1e-5 (device and host libm differ
//                                by a few ulps; float f in float arithmetic). Exit code 77 (CTest:
//                                skipped) without a CUDA device.
#include <cuda_runtime.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <variant>
#include <vector>

#include <localsigma/bsdf/ctd.hpp>
#include <localsigma/bsdf/dielectric.hpp>
#include <localsigma/bsdf/epd.hpp>
#include <localsigma/bsdf/lambert.hpp>
#include <localsigma/bsdf/layered.hpp>
#include <localsigma/bsdf/merl.hpp>
#include <localsigma/bsdf/microfacet_reflection.hpp>
#include <localsigma/bsdf/mixture.hpp>
#include <localsigma/bsdf/ndf_lobe.hpp>
#include <localsigma/bsdf/principled.hpp>
#include <localsigma/io/merl_bake.hpp>
#include <localsigma/sigma/covariance.hpp>
#include <localsigma/sigma/local_sigma.hpp>

using namespace localsigma;

namespace {

constexpr int kConfigs = 64;
constexpr int kMethods = 3;

/// What one configuration yields for one model, per method (analytic, dual, fd): f (RGB, from
/// eval_with_sigma), σ, status; and f from the model's own eval in its scalar.
struct Result {
    double f[kMethods][3];
    double sigma[kMethods];
    int status[kMethods];
    double eval[3];
    double cov[2][3];  ///< local_covariance, dual (run-time form) and finite differences: Σ00, Σ01, Σ11
    int cov_status[2];
};

template <Method method, class M, class R>
LOCALSIGMA_HOST_DEVICE void one_method(const M& m, const Vec3<R>& i, const Vec3<R>& o, Result& r) {
    const auto fs = eval_with_sigma<method>(m, i, o);
    const int k = static_cast<int>(method);
    for (int c = 0; c < 3; ++c) r.f[k][c] = double(fs.f[c]);
    r.sigma[k] = fs.sigma.sigma;
    r.status[k] = static_cast<int>(fs.sigma.status);
}

/// The kernel's body: everything the device computes for configuration k.
template <class M, class R>
LOCALSIGMA_HOST_DEVICE void body(const M& m, const Vec3<R>* in_i, const Vec3<R>* in_o, Result* out, int k) {
    Result r{};
    one_method<Method::analytic>(m, in_i[k], in_o[k], r);
    one_method<Method::dual>(m, in_i[k], in_o[k], r);
    one_method<Method::finite_difference>(m, in_i[k], in_o[k], r);
    const Rgb<R> f = m.eval(in_i[k], in_o[k]);
    for (int c = 0; c < 3; ++c) r.eval[c] = double(f[c]);
    const LocalCovariance cov[2] = {local_covariance(m, in_i[k], in_o[k], Method::dual),
                                    local_covariance<Method::finite_difference>(m, in_i[k], in_o[k])};
    for (int j = 0; j < 2; ++j) {
        r.cov[j][0] = cov[j].cov[0][0];
        r.cov[j][1] = cov[j].cov[0][1];
        r.cov[j][2] = cov[j].cov[1][1];
        r.cov_status[j] = static_cast<int>(cov[j].status);
    }
    out[k] = r;
}

template <class M, class R>
__global__ void kernel(M m, const Vec3<R>* in_i, const Vec3<R>* in_o, Result* out, int n) {
    const int k = int(blockIdx.x * blockDim.x + threadIdx.x);
    if (k < n) body(m, in_i, in_o, out, k);
}

int failures = 0;
void check(bool ok, const char* model, const char* what, int k, double a, double b) {
    if (ok) return;
    if (++failures <= 20) std::printf("FAIL %s %s config %d: %.17g vs %.17g\n", model, what, k, a, b);
}
bool close(double a, double b, double rel) { return a == b || std::abs(a - b) <= rel * std::abs(b) + 1e-300; }

/// Fixed configurations: directions in float and double (the float ones rounded from the double).
template <class R>
std::vector<Vec3<R>> directions(unsigned seed) {
    std::vector<Vec3<R>> v;
    unsigned s = seed;
    auto u = [&] {
        s = s * 1664525u + 1013904223u;  // Numerical Recipes LCG: reproducible everywhere
        return double(s >> 8) / double(1u << 24);
    };
    for (int k = 0; k < kConfigs; ++k) {
        const double z = 0.2 + 0.8 * u(), phi = 6.283185307179586 * u(), r = std::sqrt(1 - z * z);
        v.push_back(Vec3<R>(R(r * std::cos(phi)), R(r * std::sin(phi)), R(z)));
    }
    return v;
}

/// Transmission configurations through a surface of relative index eta: o is the refraction of
/// i through a facet normal near n (so that f > 0), for even k with i above and o below, for odd k
/// the same pair exchanged (i below, o above).
template <class R>
void transmitted(double eta, std::vector<Vec3<R>>& in_i, std::vector<Vec3<R>>& in_o) {
    const std::vector<Vec3<double>> a = directions<double>(11u), b = directions<double>(29u);
    in_i.clear();
    in_o.clear();
    for (int k = 0; k < kConfigs; ++k) {
        const Vec3<double> m = normalize(Vec3<double>(0.3 * (b[k].x), 0.3 * (b[k].y), 1.0));
        const Vec3<double> t = detail::refract_through(a[k], m, eta);
        const bool swap = k % 2 == 1;
        in_i.push_back(vec_cast<R>(swap ? t : a[k]));
        in_o.push_back(vec_cast<R>(swap ? a[k] : t));
    }
}

/// An independent f where the reference shares the body's code: a mixture's f as the weighted sum
/// of its lobes, each called through std::visit (MixtureView dispatches by index).
template <class H, class R>
bool independent_f(const H&, const Vec3<R>&, const Vec3<R>&, Rgb<double>&) {
    return false;
}
template <class T, class... E, class R>
bool independent_f(const Mixture<T, E...>& m, const Vec3<R>& i, const Vec3<R>& o, Rgb<double>& f) {
    Rgb<R> sum(R(0));
    for (const auto& c : m.components())
        sum += std::visit([&](const auto& l) { return l.eval(i, o); }, c.lobe) * R(c.weight);
    f = Rgb<double>(double(sum.x), double(sum.y), double(sum.z));
    return true;
}

/// body_model: what the body computes with on the host; reference: the ordinary host model it
/// stands for; device_model: the body's model over device memory (used with --device only).
/// in_i, in_o: the configurations (kConfigs each).
template <class R, class M, class H>
void run_on(const char* name, const M& body_model, const H& reference, const M& device_model,
            const std::vector<Vec3<R>>& in_i, const std::vector<Vec3<R>>& in_o, bool device, bool& device_ran) {
    std::vector<Result> host(kConfigs);
    for (int k = 0; k < kConfigs; ++k) body(body_model, in_i.data(), in_o.data(), host.data(), k);
    if (!device) {
        // the body on the host against the library called directly
        int ok = 0;
        for (int k = 0; k < kConfigs; ++k) {
            const auto& m = reference;
            const LocalSigma ref[kMethods] = {local_sigma<Method::analytic>(m, in_i[k], in_o[k]),
                                              local_sigma<Method::dual>(m, in_i[k], in_o[k]),
                                              local_sigma<Method::finite_difference>(m, in_i[k], in_o[k])};
            const Rgb<R> f = m.eval(in_i[k], in_o[k]);
            for (int j = 0; j < kMethods; ++j) {
                check(host[k].sigma[j] == ref[j].sigma, name, "sigma (host body vs library)", k, host[k].sigma[j],
                      ref[j].sigma);
                check(host[k].status[j] == int(ref[j].status), name, "status", k, host[k].status[j],
                      int(ref[j].status));
            }
            for (int c = 0; c < 3; ++c)
                check(host[k].eval[c] == double(f[c]), name, "eval", k, host[k].eval[c], double(f[c]));
            const LocalCovariance cref[2] = {local_covariance(m, in_i[k], in_o[k], Method::dual),
                                             local_covariance<Method::finite_difference>(m, in_i[k], in_o[k])};
            for (int j = 0; j < 2; ++j) {
                const double ref_cov[3] = {cref[j].cov[0][0], cref[j].cov[0][1], cref[j].cov[1][1]};
                for (int c = 0; c < 3; ++c)
                    check(host[k].cov[j][c] == ref_cov[c], name, "covariance (host body vs library)", k,
                          host[k].cov[j][c], ref_cov[c]);
                check(host[k].cov_status[j] == int(cref[j].status), name, "covariance status", k, host[k].cov_status[j],
                      int(cref[j].status));
            }
            Rgb<double> fi;
            if (independent_f(reference, in_i[k], in_o[k], fi))
                for (int c = 0; c < 3; ++c)
                    check(host[k].eval[c] == fi[c], name, "eval (sum of the lobes)", k, host[k].eval[c], fi[c]);
            for (int j = 0; j < kMethods; ++j) ok += host[k].status[j] == int(Status::ok);
        }
        // (a σ that is a fallback, σ_max, compares equal trivially: say how many are estimates)
        std::printf("%-32s status ok in %3d of %d (configuration, method) pairs\n", name, ok, kConfigs * kMethods);
        return;
    }
    Vec3<R>*di = nullptr, *dout = nullptr;
    Result* dr = nullptr;
    const std::size_t bytes = sizeof(Vec3<R>) * kConfigs;
    if (cudaMalloc(&di, bytes) != cudaSuccess || cudaMalloc(&dout, bytes) != cudaSuccess ||
        cudaMalloc(&dr, sizeof(Result) * kConfigs) != cudaSuccess) {
        std::printf("FAIL %s: cudaMalloc\n", name);
        ++failures;
        return;
    }
    cudaMemcpy(di, in_i.data(), bytes, cudaMemcpyHostToDevice);
    cudaMemcpy(dout, in_o.data(), bytes, cudaMemcpyHostToDevice);
    kernel<<<1, kConfigs>>>(device_model, di, dout, dr, kConfigs);
    std::vector<Result> dev(kConfigs);
    const cudaError_t e = cudaMemcpy(dev.data(), dr, sizeof(Result) * kConfigs, cudaMemcpyDeviceToHost);
    cudaFree(di);
    cudaFree(dout);
    cudaFree(dr);
    if (e != cudaSuccess) {
        std::printf("FAIL %s: kernel: %s\n", name, cudaGetErrorString(e));
        ++failures;
        return;
    }
    device_ran = true;
    const double rel_f = sizeof(R) == 4 ? 1e-5 : 1e-9;
    for (int k = 0; k < kConfigs; ++k) {
        for (int j = 0; j < kMethods; ++j) {
            const double rel_sigma = j == int(Method::finite_difference) ? 1e-7 : 1e-9;
            check(close(dev[k].sigma[j], host[k].sigma[j], rel_sigma), name, "sigma (device vs host)", k,
                  dev[k].sigma[j], host[k].sigma[j]);
            check(dev[k].status[j] == host[k].status[j], name, "status (device vs host)", k, dev[k].status[j],
                  host[k].status[j]);
            for (int c = 0; c < 3; ++c)
                check(close(dev[k].f[j][c], host[k].f[j][c], 1e-9), name, "fused f (device vs host)", k, dev[k].f[j][c],
                      host[k].f[j][c]);
        }
        for (int c = 0; c < 3; ++c)
            check(close(dev[k].eval[c], host[k].eval[c], rel_f), name, "eval (device vs host)", k, dev[k].eval[c],
                  host[k].eval[c]);
        for (int j = 0; j < 2; ++j) {
            // second differences divide libm's last-bit differences by δ² ≈ 1.5e-8
            const double rel_cov = j == 1 ? 1e-6 : 1e-9;
            for (int c = 0; c < 3; ++c)
                check(close(dev[k].cov[j][c], host[k].cov[j][c], rel_cov) ||
                          std::abs(dev[k].cov[j][c] - host[k].cov[j][c]) <=
                              rel_cov * (std::abs(host[k].cov[j][0]) + std::abs(host[k].cov[j][2])),
                      name, "covariance (device vs host)", k, dev[k].cov[j][c], host[k].cov[j][c]);
            check(dev[k].cov_status[j] == host[k].cov_status[j], name, "covariance status (device vs host)", k,
                  dev[k].cov_status[j], host[k].cov_status[j]);
        }
    }
}

/// run_on over the fixed configurations above the surface.
template <class R, class M, class H>
void run(const char* name, const M& body_model, const H& reference, const M& device_model, bool device,
         bool& device_ran) {
    run_on<R>(name, body_model, reference, device_model, directions<R>(11u), directions<R>(29u), device, device_ran);
}

/// A copy of host memory on the device, freed with the object (nullptr when not device).
template <class E>
struct DeviceArray {
    E* ptr = nullptr;
    DeviceArray(const E* host, std::size_t n, bool device) {
        if (!device) return;
        if (cudaMalloc(&ptr, sizeof(E) * n) != cudaSuccess ||
            cudaMemcpy(ptr, host, sizeof(E) * n, cudaMemcpyHostToDevice) != cudaSuccess) {
            std::printf("FAIL: cudaMalloc/cudaMemcpy of %zu bytes\n", sizeof(E) * n);
            ++failures;
            ptr = nullptr;
        }
    }
    DeviceArray(const DeviceArray&) = delete;
    DeviceArray& operator=(const DeviceArray&) = delete;
    ~DeviceArray() {
        if (ptr) cudaFree(ptr);
    }
};

/// The same model on itself (the model has no tables): host, reference and device model are one.
template <class R, class M>
void run_plain(const char* name, const M& m, bool device, bool& ran) {
    run<R>(name, m, m, m, device, ran);
}

/// A model holding an EPD Λ view (Ctd, EpdNdfLobe): the device model reads a device copy of it.
template <class R, class M, class Repoint>
void run_epd(const char* name, const M& m, const EpdLambdaView& table, Repoint&& repoint, bool device, bool& ran) {
    const DeviceArray<EpdLambdaView::Segment> segs(table.coefficients(), table.segments(), device);
    run<R>(name, m, m, device ? repoint(m, segs.ptr) : m, device, ran);
}

/// Tables baked once per scalar: a Beckmann conductor as a MERL table.
template <class T>
const std::shared_ptr<const MerlTable<T>>& merl_table() {
    static const auto t = std::make_shared<const MerlTable<T>>(
        bake_merl<T>(Beckmann<double>(0.2, Fresnel<double>::conductor({0.143, 0.374, 1.442}, {3.983, 2.385, 1.603}))));
    return t;
}

template <class T>
void run_all(bool device, bool& ran) {
    const char* s = sizeof(T) == 4 ? "float" : "double";
    char n[64];
    auto name = [&](const char* model) {
        std::snprintf(n, sizeof n, "%s<%s>", model, s);
        return n;
    };
    const auto gold = Fresnel<T>::conductor({T(0.143), T(0.374), T(1.442)}, {T(3.983), T(2.385), T(1.603)});
    run_plain<T>(name("Lambert"), Lambert<T>(Rgb<T>(T(0.6), T(0.5), T(0.4))), device, ran);
    run_plain<T>(name("Beckmann"), Beckmann<T>(T(0.3), gold), device, ran);
    run_plain<T>(name("Ggx"), Ggx<T>(GgxDistribution<T>{T(0.2), T(0.35)}, Fresnel<T>::dielectric(T(1.5))), device, ran);
    run_plain<T>(name("BeckmannNdf"), BeckmannNdf<T>(T(0.25)), device, ran);
    run_plain<T>(name("GgxNdf"), GgxNdf<T>(T(0.15)), device, ran);

    // EPD lobe and CTD: the Λ segments in device memory
    const EpdNdfLobe<T> epd(T(0.2), T(0.7));
    run_epd<T>(
        name("EpdNdfLobe"), epd, epd.distribution.lambda_table(),
        [](EpdNdfLobe<T> m, const EpdLambdaView::Segment* c) {
            m.distribution = m.distribution.with_lambda_coefficients(c);
            return m;
        },
        device, ran);
    const Ctd<T> ctd(ctd_presets::glossy_plastic<T>());
    run_epd<T>(
        name("Ctd"), ctd, ctd.distribution().lambda_table(),
        [](const Ctd<T>& m, const EpdLambdaView::Segment* c) { return m.with_lambda_coefficients(c); }, device, ran);

    // coats: the base by value (Layered::by_value), one over a Lambertian base (exact series), one
    // GGX coat with absorption over a Beckmann base, and a coat over that coat
    const Layered<T, Lambert<T>> coated(std::make_shared<const Lambert<T>>(Rgb<T>(T(0.7), T(0.4), T(0.2))), T(0.1),
                                        T(1.5));
    const auto coated_v = coated.by_value();
    run<T>(name("Layered/Lambert"), coated_v, coated, coated_v, device, ran);
    const auto metal = std::make_shared<const Layered<T, Beckmann<T>>>(
        std::make_shared<const Beckmann<T>>(T(0.3), gold), T(0.05), T(1.6), Rgb<T>(T(0.5), T(1), T(2)), T(0.25), true);
    const auto metal_v = metal->by_value();
    run<T>(name("Layered/Beckmann"), metal_v, *metal, metal_v, device, ran);
    const Layered<T, Layered<T, Beckmann<T>>> stacked(metal, T(0.2), T(1.3));
    const auto stacked_v = stacked.by_value();
    run<T>(name("Layered/Layered"), stacked_v, stacked, stacked_v, device, ran);

    // a mixture with a lobe type beyond the built-ins: the components in device memory
    using Mix = Mixture<T, GgxNdf<T>>;
    const Mix mix({{T(0.3), Lambert<T>(Rgb<T>(T(0.5)))}, {T(0.5), Ggx<T>(T(0.1), gold)}, {T(0.2), GgxNdf<T>(T(0.4))}});
    {
        const DeviceArray<typename Mix::Component> comps(mix.components().data(), mix.components().size(), device);
        run<T>(name("MixtureView"), mix.view(), mix, MixtureView<T, GgxNdf<T>>(comps.ptr, mix.components().size()),
               device, ran);
    }

    // MERL lookups from a caller-owned table (the values in device memory)
    const auto& table = merl_table<T>();
    {
        const DeviceArray<T> values(table->data().data(), table->data().size(), device);
        for (MerlLookup l : {MerlLookup::interpolated, MerlLookup::nearest}) {
            const MerlBsdf<T> merl(table, l);
            std::snprintf(n, sizeof n, "MerlView<%s> %s", s, to_string(l));
            run<T>(n, merl.view(), merl, MerlView<T>(values.ptr, l), device, ran);
        }
    }

    // the rough dielectric (one model type; the distribution is chosen at run time): reflection
    // (both directions above) and transmission (one on each side)
    const RoughDielectric<T> glass(T(0.25), T(1.5));
    const RoughDielectric<T> water(T(0.2), T(0.35), T(1.33), MicrofacetDistribution::ggx, Masking::separable);
    for (const RoughDielectric<T>& m : {glass, water}) {
        const char* d = m.distribution() == MicrofacetDistribution::ggx ? "ggx" : "beckmann";
        std::snprintf(n, sizeof n, "RoughDielectric<%s> %s reflection", s, d);
        run_plain<T>(n, m, device, ran);
        std::vector<Vec3<T>> ti, to;
        transmitted<T>(m.transmission_eta(), ti, to);
        std::snprintf(n, sizeof n, "RoughDielectric<%s> %s transmission", s, d);
        run_on<T>(n, m, m, m, ti, to, device, ran);
    }

    // the principled BSDF: a car paint (clearcoat over metal), and every lobe with a share of
    // transmission, reflected and transmitted
    const Principled<T> paint(PrincipledParams<T>{.base_color = Rgb<T>(T(0.6), T(0.05), T(0.05)),
                                                  .metallic = T(0.9),
                                                  .roughness = T(0.35),
                                                  .clearcoat = T(1),
                                                  .clearcoat_gloss = T(0.9)});
    run_plain<T>(name("Principled paint"), paint, device, ran);
    const Principled<T> every(PrincipledParams<T>{.base_color = Rgb<T>(T(0.7), T(0.5), T(0.3)),
                                                  .metallic = T(0.3),
                                                  .roughness = T(0.4),
                                                  .anisotropic = T(0.5),
                                                  .specular_tint = T(0.5),
                                                  .sheen = T(0.5),
                                                  .clearcoat = T(0.5),
                                                  .clearcoat_gloss = T(0.5),
                                                  .specular_transmission = T(0.5)});
    run_plain<T>(name("Principled reflection"), every, device, ran);
    {
        std::vector<Vec3<T>> ti, to;
        transmitted<T>(every.transmission_eta(), ti, to);
        run_on<T>(name("Principled transmission"), every, every, every, ti, to, device, ran);
    }
}

}  // namespace

int main(int argc, char** argv) {
    const bool device = argc > 1 && std::strcmp(argv[1], "--device") == 0;
    if (device) {
        int count = 0;
        if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
            std::printf("no CUDA device: the kernel is not run (skipped)\n");
            return 77;
        }
    }
    bool ran = false;
    run_all<float>(device, ran);
    run_all<double>(device, ran);
    std::printf("%s: %d failures\n", device ? "device kernel vs host body" : "host body vs host library", failures);
    return failures == 0 ? 0 : 1;
}

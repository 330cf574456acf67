// localsigma in CUDA device code: f and σ of every device-capable analytic model (Lambert,
// Beckmann, GGX, the bare Beckmann and GGX NDF lobes), in float and double, with every method,
// from a __global__ kernel (tests/CMakeLists.txt builds this file only when CMake finds a CUDA
// compiler).
//
//   test_cuda_analytic --host    the kernel's body (a LOCALSIGMA_HOST_DEVICE function) run on
//                                the host, compared with the library called directly on the host:
//                                bit for bit (the same code, compiled once for the host).
//   test_cuda_analytic --device  the kernel on the GPU, compared with the host run of the body:
//                                σ and f (double) to 1e-9 relative, f of the float models to 1e-5
//                                (device and host libm differ by a few ulps; float f in float
//                                arithmetic). Exit code 77 (CTest: skipped) without a CUDA device.
#include <cuda_runtime.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include <localsigma/bsdf/lambert.hpp>
#include <localsigma/bsdf/microfacet_reflection.hpp>
#include <localsigma/bsdf/ndf_lobe.hpp>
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

template <class M, class R>
void run(const char* name, const M& m, bool device, bool& device_ran) {
    const std::vector<Vec3<R>> in_i = directions<R>(11u), in_o = directions<R>(29u);
    std::vector<Result> host(kConfigs);
    for (int k = 0; k < kConfigs; ++k) body(m, in_i.data(), in_o.data(), host.data(), k);
    if (!device) {
        // the body on the host against the library called directly
        for (int k = 0; k < kConfigs; ++k) {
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
        }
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
    kernel<<<1, kConfigs>>>(m, di, dout, dr, kConfigs);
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
            check(close(dev[k].sigma[j], host[k].sigma[j], 1e-9), name, "sigma (device vs host)", k, dev[k].sigma[j],
                  host[k].sigma[j]);
            check(dev[k].status[j] == host[k].status[j], name, "status (device vs host)", k, dev[k].status[j],
                  host[k].status[j]);
            for (int c = 0; c < 3; ++c)
                check(close(dev[k].f[j][c], host[k].f[j][c], 1e-9), name, "fused f (device vs host)", k, dev[k].f[j][c],
                      host[k].f[j][c]);
        }
        for (int c = 0; c < 3; ++c)
            check(close(dev[k].eval[c], host[k].eval[c], rel_f), name, "eval (device vs host)", k, dev[k].eval[c],
                  host[k].eval[c]);
    }
}

template <class T>
void run_all(bool device, bool& ran) {
    const char* s = sizeof(T) == 4 ? "float" : "double";
    char n[64];
    const auto gold = Fresnel<T>::conductor({T(0.143), T(0.374), T(1.442)}, {T(3.983), T(2.385), T(1.603)});
    std::snprintf(n, sizeof n, "Lambert<%s>", s);
    run<Lambert<T>, T>(n, Lambert<T>(Rgb<T>(T(0.6), T(0.5), T(0.4))), device, ran);
    std::snprintf(n, sizeof n, "Beckmann<%s>", s);
    run<Beckmann<T>, T>(n, Beckmann<T>(T(0.3), gold), device, ran);
    std::snprintf(n, sizeof n, "Ggx<%s>", s);
    run<Ggx<T>, T>(n, Ggx<T>(GgxDistribution<T>{T(0.2), T(0.35)}, Fresnel<T>::dielectric(T(1.5))), device, ran);
    std::snprintf(n, sizeof n, "BeckmannNdf<%s>", s);
    run<BeckmannNdf<T>, T>(n, BeckmannNdf<T>(T(0.25)), device, ran);
    std::snprintf(n, sizeof n, "GgxNdf<%s>", s);
    run<GgxNdf<T>, T>(n, GgxNdf<T>(T(0.15)), device, ran);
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

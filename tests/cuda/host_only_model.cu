// A model whose eval is not LOCALSIGMA_HOST_DEVICE, reached from a kernel through the library,
// must not compile (docs/custom_bsdf.md, "Your model on the GPU"; core/config.hpp,
// LOCALSIGMA_BEGIN_MODEL_CALLS). LOCALSIGMA_CASE selects what the kernel calls
// (tests/CMakeLists.txt, tests cuda_host_only_model_*):
//
//   0  the annotated twin: UserGgx with eval and eval_jet marked, through every estimator method,
//      eval_with_sigma, a MixtureView with it as an extra lobe type and a LayeredValue over it.
//      Built and run: on a CUDA device, σ and f from the kernel equal the host's (relative 1e-9);
//      exit code 77 (skipped) without a device.
//   1  local_sigma<Method::dual>, eval not marked             -> nvcc error (eval)
//   2  local_sigma<Method::finite_difference>, eval not marked -> nvcc error (eval)
//   3  local_sigma<Method::analytic>, eval_jet not marked      -> nvcc error (eval_jet)
//   4  eval_with_sigma, eval not marked                        -> nvcc error (eval)
//   5  a MixtureView with the unmarked model as a lobe type    -> nvcc error (eval_jet)
//   6  a LayeredValue over the unmarked model                  -> nvcc error (eval_jet)
//   7  the library's Mixture (host memory) in a kernel         -> ptxas: unresolved extern
//   8  the library's AnyBsdf in a kernel                       -> ptxas: unresolved extern
//   9  the library's Layered in a kernel                       -> ptxas: unresolved extern
#include <cuda_runtime.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <vector>

#include <localsigma/bsdf/any.hpp>
#include <localsigma/bsdf/layered.hpp>
#include <localsigma/bsdf/microfacet_reflection.hpp>
#include <localsigma/bsdf/mixture.hpp>
#include <localsigma/sigma/local_sigma.hpp>

#ifndef LOCALSIGMA_CASE
#define LOCALSIGMA_CASE 0
#endif

#if LOCALSIGMA_CASE == 0
#define USER_EVAL LOCALSIGMA_HOST_DEVICE
#define USER_EVAL_JET LOCALSIGMA_HOST_DEVICE
#elif LOCALSIGMA_CASE == 3
#define USER_EVAL LOCALSIGMA_HOST_DEVICE
#define USER_EVAL_JET
#else
#define USER_EVAL
#define USER_EVAL_JET
#endif

using namespace localsigma;

namespace user {

/// A user's model: a GGX lobe behind the user's own eval and eval_jet (the library's Ggx is host
/// and device code; only the user's annotation differs between the cases).
struct UserGgx {
    Ggx<double> lobe{0.3};

    template <Scalar S>
    USER_EVAL Rgb<S> eval(const Vec3<S>& i, const Vec3<S>& o) const {
        return lobe.eval(i, o);
    }
    template <class J>
    USER_EVAL_JET Rgb<J> eval_jet(const SliceJet<J>& j) const {
        return lobe.eval_jet(j);
    }
    std::optional<BsdfSample> sample(const Vec3<double>& i, double u1, double u2, double u_lobe) const {
        return lobe.sample(i, u1, u2, u_lobe);
    }
    double pdf(const Vec3<double>& i, const Vec3<double>& o) const { return lobe.pdf(i, o); }
};

}  // namespace user

using user::UserGgx;

#if LOCALSIGMA_CASE == 0

namespace {

constexpr int kMethods = 3;
constexpr int kModels = 3;  // the user model, a MixtureView over it, a LayeredValue over it

struct Result {
    double sigma[kModels][kMethods];
    double f[kModels][3];
};

using UserMixture = Mixture<double, UserGgx>;
using UserMixtureView = MixtureView<double, UserGgx>;
using UserLayered = Layered<double, UserGgx>;
using UserLayeredValue = LayeredValue<double, UserGgx>;

template <class M>
LOCALSIGMA_HOST_DEVICE void one_model(const M& m, const Vec3<double>& i, const Vec3<double>& o, double* sigma,
                                      double* f) {
    sigma[0] = local_sigma<Method::analytic>(m, i, o).sigma;
    sigma[1] = local_sigma<Method::dual>(m, i, o).sigma;
    sigma[2] = local_sigma<Method::finite_difference>(m, i, o).sigma;
    const auto fs = eval_with_sigma(m, i, o);
    for (int c = 0; c < 3; ++c) f[c] = fs.f[c];
}

LOCALSIGMA_HOST_DEVICE void body(const UserGgx& u, const UserMixtureView& mix, const UserLayeredValue& coat,
                                 const Vec3<double>& i, const Vec3<double>& o, Result& r) {
    one_model(u, i, o, r.sigma[0], r.f[0]);
    one_model(mix, i, o, r.sigma[1], r.f[1]);
    one_model(coat, i, o, r.sigma[2], r.f[2]);
}

__global__ void kernel(UserGgx u, UserMixtureView mix, UserLayeredValue coat, Vec3<double> i, Vec3<double> o,
                       Result* out) {
    body(u, mix, coat, i, o, *out);
}

bool close(double a, double b) { return std::abs(a - b) <= 1e-9 * std::abs(b) || (a == b); }

}  // namespace

int main() {
    const UserGgx u;
    const UserMixture mix(std::vector<UserMixture::Component>{{0.4, Lambert<double>{}}, {0.6, u}});
    const UserLayered layered(std::make_shared<const UserGgx>(u), 0.1, 1.5);
    const UserLayeredValue coat = layered.by_value();
    const Vec3<double> i(0.3, 0.1, 0.9), o(-0.2, 0.25, 0.8);

    Result host{};
    body(u, mix.view(), coat, i, o, host);
    for (int k = 0; k < kModels; ++k)
        for (int m = 0; m < kMethods; ++m)
            if (!(host.sigma[k][m] > 0 && host.sigma[k][m] < 1)) {
                std::printf("host sigma[%d][%d] = %g: not a rough lobe's\n", k, m, host.sigma[k][m]);
                return 1;
            }

    int count = 0;
    if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
        std::printf("no CUDA device: the kernel is not run (skipped)\n");
        return 77;
    }
    UserMixture::Component* d_components = nullptr;
    Result* d_out = nullptr;
    const std::size_t bytes = mix.components().size() * sizeof(UserMixture::Component);
    if (cudaMalloc(&d_components, bytes) != cudaSuccess || cudaMalloc(&d_out, sizeof(Result)) != cudaSuccess ||
        cudaMemcpy(d_components, mix.components().data(), bytes, cudaMemcpyHostToDevice) != cudaSuccess) {
        std::printf("cudaMalloc/cudaMemcpy failed\n");
        return 1;
    }
    kernel<<<1, 1>>>(u, UserMixtureView(d_components, mix.components().size()), coat, i, o, d_out);
    Result device{};
    const bool copied = cudaMemcpy(&device, d_out, sizeof(Result), cudaMemcpyDeviceToHost) == cudaSuccess;
    cudaFree(d_components);
    cudaFree(d_out);
    if (!copied) {
        std::printf("kernel failed: %s\n", cudaGetErrorString(cudaGetLastError()));
        return 1;
    }
    int failures = 0;
    for (int k = 0; k < kModels; ++k) {
        for (int m = 0; m < kMethods; ++m)
            if (!close(device.sigma[k][m], host.sigma[k][m])) {
                std::printf("model %d method %d: device sigma %.17g, host %.17g\n", k, m, device.sigma[k][m],
                            host.sigma[k][m]);
                ++failures;
            }
        for (int c = 0; c < 3; ++c)
            if (!close(device.f[k][c], host.f[k][c])) {
                std::printf("model %d channel %d: device f %.17g, host %.17g\n", k, c, device.f[k][c], host.f[k][c]);
                ++failures;
            }
    }
    std::printf("user model on the device vs the host: %d failures\n", failures);
    return failures == 0 ? 0 : 1;
}

#else  // the cases that must not compile

__global__ void kernel(UserGgx u, Vec3<double> i, Vec3<double> o, const MixtureComponent<double, UserGgx>* components,
                       const detail::LayeredCoat<double>* coat, const Mixture<double>* mixture,
                       const AnyBsdf<double>* any, const Layered<double, Ggx<double>>* layered, double* out) {
#if LOCALSIGMA_CASE == 1
    *out = local_sigma<Method::dual>(u, i, o).sigma;
#elif LOCALSIGMA_CASE == 2
    *out = local_sigma<Method::finite_difference>(u, i, o).sigma;
#elif LOCALSIGMA_CASE == 3
    *out = local_sigma<Method::analytic>(u, i, o).sigma;
#elif LOCALSIGMA_CASE == 4
    *out = eval_with_sigma<Method::dual>(u, i, o).sigma.sigma;
#elif LOCALSIGMA_CASE == 5
    *out = local_sigma(MixtureView<double, UserGgx>(components, 2), i, o).sigma;
#elif LOCALSIGMA_CASE == 6
    *out = local_sigma(LayeredValue<double, UserGgx>(u, *coat), i, o).sigma;
#elif LOCALSIGMA_CASE == 7
    *out = local_sigma(*mixture, i, o).sigma;
#elif LOCALSIGMA_CASE == 8
    *out = local_sigma(*any, i, o).sigma;
#elif LOCALSIGMA_CASE == 9
    *out = local_sigma(*layered, i, o).sigma;
#endif
    (void)u, (void)components, (void)coat, (void)mixture, (void)any, (void)layered;
}

int main() { return 0; }

#endif

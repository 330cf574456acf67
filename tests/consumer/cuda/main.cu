// Downstream CUDA consumer of localsigma: builds only if localsigma::localsigma gives a .cu
// source C++20 and the nvcc flags of docs/conventions.md §8. f and σ of a GGX lobe in a kernel,
// compared with the host on a machine with a CUDA device; the host run alone otherwise.
#include <cuda_runtime.h>

#include <cmath>
#include <cstdio>

#include <localsigma/localsigma.hpp>

static_assert(__cplusplus >= 202002L, "localsigma::localsigma must give CUDA sources C++20");

using namespace localsigma;

__global__ void sigma_kernel(Ggx<float> m, Vec3<double> i, Vec3<double> o, double* out) {
    const auto fs = eval_with_sigma(m, i, o);
    out[0] = fs.sigma.sigma;
    out[1] = local_sigma<Method::dual>(m, i, o).sigma;
    out[2] = double(fs.f.x);
}

int main() {
    const Ggx<float> m(0.3f);
    const Vec3<double> i(0.3, 0.1, 0.9), o(-0.2, 0.25, 0.8);
    const auto host = eval_with_sigma(m, i, o);
    const double host_dual = local_sigma<Method::dual>(m, i, o).sigma;
    if (!(host.sigma.status == Status::ok && host.sigma.sigma > 0 && host.sigma.sigma < 1)) {
        std::printf("unexpected host sigma %g\n", host.sigma.sigma);
        return 1;
    }
    int devices = 0;
    if (cudaGetDeviceCount(&devices) != cudaSuccess || devices == 0) {
        std::printf("localsigma consumer OK (CUDA, host only: sigma = %.6f)\n", host.sigma.sigma);
        return 0;
    }
    double* d = nullptr;
    double out[3] = {};
    if (cudaMalloc(&d, sizeof out) != cudaSuccess) return 1;
    sigma_kernel<<<1, 1>>>(m, i, o, d);
    const bool copied = cudaMemcpy(out, d, sizeof out, cudaMemcpyDeviceToHost) == cudaSuccess;
    cudaFree(d);
    const auto close = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::abs(b); };
    if (!copied || !close(out[0], host.sigma.sigma) || !close(out[1], host_dual) ||
        std::abs(out[2] - double(host.f.x)) > 1e-5 * std::abs(double(host.f.x))) {
        std::printf("device sigma %g, %g, f %g; host %g, %g, %g\n", out[0], out[1], out[2], host.sigma.sigma, host_dual,
                    double(host.f.x));
        return 1;
    }
    std::printf("localsigma consumer OK (CUDA, device sigma = host sigma = %.6f)\n", host.sigma.sigma);
    return 0;
}

// The device-path check of tests/cuda/analytic_kernel.cu can fail: compiled with that test's nvcc
// flags (tests/CMakeLists.txt), a LOCALSIGMA_HOST_DEVICE function template instantiated from a
// kernel that calls a host-only function must not compile (LOCALSIGMA_BREAK=1: test
// cuda_host_call_break, which expects nvcc's "calling a __host__ function" diagnostic), and the
// same code without that call must (LOCALSIGMA_BREAK=0: test cuda_host_call_ok, which also shows
// that LOCALSIGMA_HOST_DEVICE makes a function callable from a kernel).
#include <localsigma/core/config.hpp>

#include <cmath>

namespace {

double host_only_twice(double x) { return 2 * x; }  // no annotation: a host function

template <class T>
LOCALSIGMA_HOST_DEVICE T on_device_path(T x) {
#if LOCALSIGMA_BREAK
    return T(host_only_twice(double(x)));
#else
    return T(2) * std::sqrt(x * x);
#endif
}

}  // namespace

__global__ void kernel(float* f, double* d) {
    *f = on_device_path(*f);
    *d = on_device_path(*d);
}

int main() { return on_device_path(0.5) == 1.0 && host_only_twice(0.5) == 1.0 ? 0 : 1; }

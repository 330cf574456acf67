// localsigma — language check and portability macros, included first by every public header.
//
// Below C++20 the compiler stops with the one line below: every public header's body is inside
// `#if LOCALSIGMA_CXX20 ... #endif`, so no follow-up errors are produced.
#pragma once

#if defined(_MSVC_LANG) && _MSVC_LANG > __cplusplus
#define LOCALSIGMA_CPLUSPLUS _MSVC_LANG
#else
#define LOCALSIGMA_CPLUSPLUS __cplusplus
#endif

#if LOCALSIGMA_CPLUSPLUS >= 202002L
#define LOCALSIGMA_CXX20 1
#else
#define LOCALSIGMA_CXX20 0
#error \
    "localsigma requires C++20: compile with -std=c++20, nvcc: -std=c++20 --expt-relaxed-constexpr (CMake: link localsigma::localsigma, which requests cxx_std_20 for C++ and passes both nvcc flags to CUDA sources)"
#endif

/// Functions on the analytic path (core, the analytic models, the estimators) are host and
/// device functions under a CUDA compiler (nvcc, clang -x cuda) and plain functions otherwise.
/// GLM marks its own functions the same way (GLM_CUDA_FUNC_DEF). Not on a function defaulted on
/// its first declaration (`T() = default;`): nvcc gives it the execution spaces of its callers
/// and ignores the annotation with warning #20012.
#if defined(__CUDACC__)
#define LOCALSIGMA_HOST_DEVICE __host__ __device__
#else
#define LOCALSIGMA_HOST_DEVICE
#endif

/// 1 in nvcc's (and clang's) device compilation of a CUDA file, 0 in its host compilation and
/// in plain C++. The library's host-only models (AnyBsdf, Layered, Mixture) give their eval a
/// device body that only calls localsigma_host_only_model_in_device_code (declared below, defined
/// nowhere), so that the host-and-device templates calling a model accept them from host code.
#if defined(__CUDA_ARCH__)
#define LOCALSIGMA_DEVICE_PASS 1
#else
#define LOCALSIGMA_DEVICE_PASS 0
#endif

/// nvcc only. nvcc checks every instantiation of a host-and-device template, from a kernel and
/// from host code alike: a host function called from one is warning #20014 ("calling a __host__
/// function from a __host__ __device__ function is not allowed", with the instantiation chain)
/// and #20011 (the same, naming both functions), and the device code then treats the call as
/// unreachable. Under `#pragma nv_exec_check_disable` there is not even the warning: a kernel
/// calling local_sigma on a model whose eval is not LOCALSIGMA_HOST_DEVICE stored σ = σ_max in
/// every thread, nvcc exiting 0 with --Werror=all-warnings. Between LOCALSIGMA_BEGIN_MODEL_CALLS
/// and LOCALSIGMA_END_MODEL_CALLS both are errors: the pragmas act where the template is defined,
/// so they reach every instantiation of it and nothing else in the caller's code (all measured
/// with nvcc 13.0; tests/cuda/host_only_model.cu). bsdf/concepts.hpp puts the library's only
/// calls of a model's eval, eval_jet and transmission_eta there. A trait checked under
/// __CUDA_ARCH__ cannot do this: the device compilation instantiates the templates for host
/// callers too.
#if defined(__CUDACC__) && defined(__NVCC__)
#define LOCALSIGMA_BEGIN_MODEL_CALLS \
    _Pragma("nv_diagnostic push") _Pragma("nv_diag_error 20011") _Pragma("nv_diag_error 20014")
#define LOCALSIGMA_END_MODEL_CALLS _Pragma("nv_diagnostic pop")
#else
#define LOCALSIGMA_BEGIN_MODEL_CALLS
#define LOCALSIGMA_END_MODEL_CALLS
#endif

/// Around the library's #include of GLM headers (core/vector.hpp, hslt/manifold.hpp): GLM 0.9.9
/// marks its defaulted constructors and assignments GLM_CUDA_FUNC_DEF, which nvcc ignores with
/// warning #20012 (24 of them in every file that includes core/vector.hpp, nvcc 13.0). The
/// suppression applies to GLM's declarations only, wherever they are instantiated; the library's
/// own headers and the caller's code keep the warning.
#if defined(__CUDACC__) && defined(__NVCC__)
#define LOCALSIGMA_BEGIN_GLM_INCLUDES _Pragma("nv_diagnostic push") _Pragma("nv_diag_suppress 20012")
#define LOCALSIGMA_END_GLM_INCLUDES _Pragma("nv_diagnostic pop")
#else
#define LOCALSIGMA_BEGIN_GLM_INCLUDES
#define LOCALSIGMA_END_GLM_INCLUDES
#endif

#if LOCALSIGMA_DEVICE_PASS
/// Declared, never defined: a kernel that reaches a host-only model of the library (AnyBsdf,
/// Layered, Mixture: their storage is host memory) fails where its device code is linked, ptxas
/// or nvlink: "Unresolved extern function 'localsigma_host_only_model_in_device_code'" (a
/// PTX-only build compiles; its PTX calls the undefined function). nvcc's front end cannot tell a
/// kernel's instantiation from a host function's, so no compile-time check can single out the
/// device use; the device forms of these models are in docs/conventions.md §8.
extern "C" __device__ void localsigma_host_only_model_in_device_code();
#endif

/// Small helpers on the estimator's per-call path (option and direction checks, the slice frame,
/// the final σ) are forced inline, so that their arguments stay in registers instead of going
/// through memory at every call (docs/performance.md, "Fixed cost of σ, cut").
#if defined(__CUDACC__)
#define LOCALSIGMA_INLINE __forceinline__
#elif defined(__GNUC__) || defined(__clang__)
#define LOCALSIGMA_INLINE inline __attribute__((always_inline))
#elif defined(_MSC_VER)
#define LOCALSIGMA_INLINE __forceinline
#else
#define LOCALSIGMA_INLINE inline
#endif

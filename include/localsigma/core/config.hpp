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

/// Placed before a host-and-device function template that calls a model's eval/eval_jet (the
/// estimators, Layered's coat, MixtureView's lobes): a host-only model (Mixture, Layered, AnyBsdf,
/// MerlBsdf, a user's) then still works from host code compiled by nvcc, which otherwise reports
/// "calling a __host__ function from a __host__ __device__ function" for every such
/// instantiation (thrust and CUB do the same). Device code must still use device-capable models.
#if defined(__CUDACC__) && defined(__NVCC__)
#define LOCALSIGMA_EXEC_CHECK_DISABLE _Pragma("nv_exec_check_disable")
#else
#define LOCALSIGMA_EXEC_CHECK_DISABLE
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

// Compiled by the CTest tests unsupported_method_* (tests/packaging/header_check.cmake,
// MODE=expect_error): asking at compile time for a method the model lacks must fail with the
// library's static_assert message and nothing else. Not part of any build target.
#include <localsigma/localsigma.hpp>

namespace {
/// eval templated on the scalar: dual and finite differences, no eval_jet.
struct DualOnly {
    template <localsigma::Scalar S>
    localsigma::Rgb<S> eval(const localsigma::Vec3<S>& i, const localsigma::Vec3<S>& o) const {
        return localsigma::Rgb<S>(i.z * o.z);
    }
};
/// eval in double only: finite differences.
struct DoubleOnly {
    localsigma::Rgb<double> eval(const localsigma::Vec3<double>& i, const localsigma::Vec3<double>& o) const {
        return localsigma::Rgb<double>(i.z * o.z);
    }
};
}  // namespace

int main() {
    const localsigma::Vec3<double> i(0.1, 0.2, 0.97), o(-0.1, 0.0, 0.99);
#if LOCALSIGMA_CASE == 1
    return localsigma::local_sigma<localsigma::Method::analytic>(DualOnly{}, i, o).ok() ? 0 : 1;
#elif LOCALSIGMA_CASE == 2
    return localsigma::eval_with_sigma<localsigma::Method::dual>(DoubleOnly{}, i, o).sigma.ok() ? 0 : 1;
#else
    // the supported methods compile (the control case)
    return localsigma::local_sigma<localsigma::Method::dual>(DualOnly{}, i, o).ok() &&
                   localsigma::local_sigma(DoubleOnly{}, i, o).method == localsigma::Method::finite_difference
               ? 0
               : 1;
#endif
}

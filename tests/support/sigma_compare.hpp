// localsigma tests — bit-for-bit comparison of σ results (Catch2 REQUIREs): every field of a
// LocalSigma against another, and a SigmaOnly against the LocalSigma fields it shares. NaN equals
// NaN (a field that is NaN in both results is the same result).
#pragma once

#include <catch2/catch.hpp>

#include <cmath>

#include <localsigma/sigma/options.hpp>

namespace localsigma::test {

inline bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

inline void require_same(const LocalSigma& a, const LocalSigma& b) {
    REQUIRE(a.status == b.status);
    REQUIRE(a.method == b.method);
    REQUIRE(same(a.sigma, b.sigma));
    REQUIRE(same(a.sigma2, b.sigma2));
    REQUIRE(same(a.sigma2_raw, b.sigma2_raw));
    REQUIRE(same(a.k, b.k));
    REQUIRE(same(a.ln_k, b.ln_k));
    REQUIRE(same(a.t, b.t));
}

inline void require_same_sigma(const SigmaOnly& a, const LocalSigma& b) {
    REQUIRE(a.status == b.status);
    REQUIRE(a.method == b.method);
    REQUIRE(same(a.sigma, b.sigma));
    REQUIRE(same(a.sigma2, b.sigma2));
    REQUIRE(same(a.sigma2_raw, b.sigma2_raw));
    REQUIRE(same(a.t, b.t));
}

}  // namespace localsigma::test

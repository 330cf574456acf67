// localsigma example renderer — random numbers: the generator every integrator draws from and
// the Gaussian draws of the MLT moves (docs/renderer.md §4).
#pragma once

#include <localsigma/core/vector.hpp>

#include <cstdint>

namespace lsr {

/// xoshiro256++ (Blackman & Vigna 2019) seeded through splitmix64: the same stream everywhere.
class Rng {
public:
    explicit Rng(std::uint64_t seed, std::uint64_t stream = 0);
    std::uint64_t next();
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)

private:
    std::uint64_t s_[4];
};

/// Two independent standard normal numbers from two uniforms of rng (hslt::standard_normal2,
/// Box & Muller 1958): the first uniform drawn sets the angle, the second the radius.
localsigma::Vec2<double> gaussian2(Rng& rng);

}  // namespace lsr

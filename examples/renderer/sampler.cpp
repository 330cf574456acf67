// localsigma example renderer — random numbers (docs/renderer.md §4).
#include "sampler.hpp"

#include <localsigma/hslt/proposal.hpp>

namespace lsr {

namespace {
// splitmix64 and xoshiro256++: Blackman & Vigna 2019, "Scrambled linear pseudorandom number
// generators" (the reference implementations at prng.di.unimi.it).
std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

Rng::Rng(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t x = seed * 0xd1342543de82ef95ULL + stream;
    std::uint64_t y = splitmix64(x) ^ stream * 0x9e3779b97f4a7c15ULL;
    for (auto& s : s_) s = splitmix64(y);
}

std::uint64_t Rng::next() {
    const std::uint64_t r = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return r;
}

localsigma::Vec2<double> gaussian2(Rng& rng) {
    const double u_second = rng.uniform();
    const double u_first = rng.uniform();
    return localsigma::hslt::standard_normal2(u_first, u_second);
}

}  // namespace lsr

// camo - the library's own seeded random generator (same stream on every platform).
// SPDX-License-Identifier: MIT
//
// std::uniform_int_distribution and friends differ between standard libraries, so the library
// never uses them: every random choice goes through Rng, whose draws are defined here bit for bit
// (xoshiro256** seeded by splitmix64, Lemire's unbiased bounded integers, 53-bit doubles).
#ifndef CAMO_DETAIL_RANDOM_HPP
#define CAMO_DETAIL_RANDOM_HPP

#include "../config.hpp"

#include <cmath>
#include <cstdint>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

class Rng {
public:
    explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

    void reseed(std::uint64_t seed) {
        std::uint64_t x = seed;
        for (auto& w : s_) w = splitmix64(x);
    }

    /// A child generator for an independent sub-task (stream `k`), deterministic in (state, k).
    Rng fork(std::uint64_t k) const {
        Rng r(0);
        std::uint64_t x = s_[0] ^ (s_[3] * 0x9E3779B97F4A7C15ull) ^ (k * 0xD1B54A32D192ED03ull);
        for (auto& w : r.s_) w = splitmix64(x);
        return r;
    }

    /// Next 64 random bits.
    std::uint64_t next() {
        const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    /// Uniform integer in [0, n), unbiased; n == 0 gives 0.
    std::uint64_t below(std::uint64_t n) {
        if (n == 0) return 0;
        // Lemire's nearly-divisionless method with a 128-bit product built from 64-bit halves.
        std::uint64_t x = next();
        std::uint64_t hi, lo;
        mul128(x, n, hi, lo);
        if (lo < n) {
            const std::uint64_t threshold = (0 - n) % n;
            while (lo < threshold) {
                x = next();
                mul128(x, n, hi, lo);
            }
        }
        return hi;
    }

    /// Uniform integer in [lo, hi] (inclusive); requires lo <= hi.
    std::int64_t between(std::int64_t lo, std::int64_t hi) {
        const std::uint64_t span = static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
        if (span == ~std::uint64_t(0)) return static_cast<std::int64_t>(next());
        return static_cast<std::int64_t>(static_cast<std::uint64_t>(lo) + below(span + 1));
    }

    /// Uniform double in [0, 1) with 53 random bits.
    double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }

    /// Uniform double in [a, b).
    double uniform(double a, double b) { return a + (b - a) * uniform(); }

    /// Standard normal draw (Box-Muller). Uses libm, so use it for test data, not for decisions
    /// that must be bit-identical across platforms.
    double normal() {
        double u1 = uniform();
        while (u1 <= 0.0) u1 = uniform();
        const double u2 = uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
    }

private:
    static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    static std::uint64_t splitmix64(std::uint64_t& x) {
        std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    static void mul128(std::uint64_t a, std::uint64_t b, std::uint64_t& hi, std::uint64_t& lo) {
        const std::uint64_t a0 = a & 0xFFFFFFFFu, a1 = a >> 32, b0 = b & 0xFFFFFFFFu, b1 = b >> 32;
        const std::uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
        const std::uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFu) + (p10 & 0xFFFFFFFFu);
        lo = (mid << 32) | (p00 & 0xFFFFFFFFu);
        hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    }
    std::uint64_t s_[4];
};

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_RANDOM_HPP

/*
 * Random.h -- random numbers for the MPCD solvent.
 *
 * Two generators, both with a state that is a few plain integers, so a
 * checkpoint that stores them restarts bit-identically:
 *
 *  - Xoshiro256ss: xoshiro256** 1.0 (D. Blackman, S. Vigna, "Scrambled linear
 *    pseudorandom number generators", ACM TOMS 47, 36 (2021)); a sequential
 *    generator, seeded through SplitMix64 as the authors recommend. State: 4 x
 *    uint64 (getState/setState).
 *
 *  - Philox4x32 / CounterRNG: the counter-based Philox4x32-10 of J. K. Salmon et
 *    al., "Parallel random numbers: as easy as 1, 2, 3", SC'11 (Random123).
 *    A random block is a pure function of (key, counter); CounterRNG keys it by
 *    (seed) and counts by (draw, id, step, purpose). The MPCD code uses it per
 *    collision cell: the numbers a cell gets depend only on (seed, step, cell),
 *    never on how cells are split across threads, and the "state" to checkpoint
 *    is just (seed, step).
 *
 * Distributions (shared by both through RandomDistributions<G>):
 *  - uniform():   53-bit double in [0,1): (u64 >> 11) * 2^-53.
 *  - gaussian():  standard normal, Marsaglia polar method (G. Marsaglia,
 *                 T. A. Bray, SIAM Rev. 6, 260 (1964)); the second value is
 *                 cached and the cache is part of the saved state.
 *  - unitVector(): uniform on the unit sphere, Marsaglia, Ann. Math. Stat. 43,
 *                 645 (1972): (u,v) uniform in the unit disk, s = u^2 + v^2,
 *                 k = (2u sqrt(1-s), 2v sqrt(1-s), 1 - 2s). No trigonometry.
 *  - gamma(k):    Gamma(shape k, scale 1), Marsaglia & Tsang, ACM TOMS 26, 363
 *                 (2000); for k < 1 via Gamma(k+1) * u^(1/k).
 */
#ifndef VESICLE_MPCD_RANDOM_H_
#define VESICLE_MPCD_RANDOM_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace VesiclePlugin {
namespace mpcd {

/** SplitMix64 (Steele, Lea, Flood 2014): used to expand one seed into states. */
inline uint64_t splitmix64(uint64_t& s) {
    uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/** Distributions on top of any generator G that provides uint64_t next64(). */
template <class G>
class RandomDistributions {
public:
    /** Uniform double in [0,1) with 53 random bits. */
    double uniform() { return (self().next64() >> 11) * 0x1.0p-53; }

    /** Uniform double in (0,1]: safe for log(). */
    double uniformPositive() { return ((self().next64() >> 11) + 1) * 0x1.0p-53; }

    /** Standard normal deviate (Marsaglia polar method; pairs are cached). */
    double gaussian() {
        G& g = self();
        if (g.hasCachedGaussian_) {
            g.hasCachedGaussian_ = false;
            return g.cachedGaussian_;
        }
        double u, v, s;
        do {
            u = 2.0 * uniform() - 1.0;
            v = 2.0 * uniform() - 1.0;
            s = u * u + v * v;
        } while (s >= 1.0 || s == 0.0);
        const double f = std::sqrt(-2.0 * std::log(s) / s);
        g.cachedGaussian_ = v * f;
        g.hasCachedGaussian_ = true;
        return u * f;
    }

    /** Random unit vector, uniform on the sphere (Marsaglia 1972: no trigonometry). */
    void unitVector(double& x, double& y, double& z) {
        double u, v, s;
        do {
            u = 2.0 * uniform() - 1.0;
            v = 2.0 * uniform() - 1.0;
            s = u * u + v * v;
        } while (s >= 1.0);
        const double f = 2.0 * std::sqrt(1.0 - s);
        x = u * f;
        y = v * f;
        z = 1.0 - 2.0 * s;
    }

    /** Gamma(shape k > 0, scale 1) deviate (Marsaglia-Tsang). */
    double gamma(double k) {
        if (k < 1.0) {
            // Gamma(k) = Gamma(k+1) * U^(1/k)
            const double u = uniformPositive();
            return gamma(k + 1.0) * std::pow(u, 1.0 / k);
        }
        const double d = k - 1.0 / 3.0;
        const double c = 1.0 / std::sqrt(9.0 * d);
        for (;;) {
            double x, v;
            do {
                x = gaussian();
                v = 1.0 + c * x;
            } while (v <= 0.0);
            v = v * v * v;
            const double u = uniformPositive();
            const double x2 = x * x;
            if (u < 1.0 - 0.0331 * x2 * x2) return d * v;
            if (std::log(u) < 0.5 * x2 + d * (1.0 - v + std::log(v))) return d * v;
        }
    }

private:
    G& self() { return static_cast<G&>(*this); }
};

/** xoshiro256** sequential generator with a savable state. */
class Xoshiro256ss : public RandomDistributions<Xoshiro256ss> {
public:
    /** Full state: the four words plus the cached Box-Muller deviate. */
    struct State {
        uint64_t s[4];
        double cachedGaussian;
        bool hasCachedGaussian;
    };

    explicit Xoshiro256ss(uint64_t seed = 0) { seedWith(seed); }

    void seedWith(uint64_t seed) {
        uint64_t sm = seed;
        for (int i = 0; i < 4; i++) s_[i] = splitmix64(sm);
        hasCachedGaussian_ = false;
        cachedGaussian_ = 0.0;
    }

    uint64_t next64() {
        const uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    State getState() const {
        State st;
        for (int i = 0; i < 4; i++) st.s[i] = s_[i];
        st.cachedGaussian = cachedGaussian_;
        st.hasCachedGaussian = hasCachedGaussian_;
        return st;
    }
    void setState(const State& st) {
        for (int i = 0; i < 4; i++) s_[i] = st.s[i];
        cachedGaussian_ = st.cachedGaussian;
        hasCachedGaussian_ = st.hasCachedGaussian;
    }

private:
    friend class RandomDistributions<Xoshiro256ss>;
    static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    uint64_t s_[4];
    double cachedGaussian_;
    bool hasCachedGaussian_;
};

/** The Philox4x32-10 bijection: 4 x 32-bit counter, 2 x 32-bit key. */
struct Philox4x32 {
    using Counter = std::array<uint32_t, 4>;
    using Key = std::array<uint32_t, 2>;

    static Counter block(Counter c, Key k) {
        for (int round = 0; round < 10; round++) {
            const uint64_t p0 = uint64_t(0xD2511F53u) * c[0];
            const uint64_t p1 = uint64_t(0xCD9E8D57u) * c[2];
            c = Counter{uint32_t(p1 >> 32) ^ c[1] ^ k[0], uint32_t(p1),
                        uint32_t(p0 >> 32) ^ c[3] ^ k[1], uint32_t(p0)};
            k[0] += 0x9E3779B9u;
            k[1] += 0xBB67AE85u;
        }
        return c;
    }
};

/**
 * A short random stream that is a pure function of (seed, step, id, purpose).
 * Construct it where it is needed (it is a few words on the stack) and draw.
 * Different (step, id, purpose) give statistically independent streams.
 */
class CounterRNG : public RandomDistributions<CounterRNG> {
public:
    CounterRNG(uint64_t seed, uint64_t step, uint32_t id, uint32_t purpose)
        : key_{uint32_t(seed), uint32_t(seed >> 32)},
          ctr_{0u, id, uint32_t(step), uint32_t((step >> 32) & 0xFFFFFFu) ^ (purpose << 24)},
          have_(0), cachedGaussian_(0.0), hasCachedGaussian_(false) {}

    uint64_t next64() {
        if (have_ == 0) {
            out_ = Philox4x32::block(ctr_, key_);
            ctr_[0]++;
            have_ = 2;
        }
        const int j = 2 - have_;
        have_--;
        return (uint64_t(out_[2 * j]) << 32) | out_[2 * j + 1];
    }

private:
    friend class RandomDistributions<CounterRNG>;
    Philox4x32::Key key_;
    Philox4x32::Counter ctr_;
    Philox4x32::Counter out_;
    int have_;
    double cachedGaussian_;
    bool hasCachedGaussian_;
};

/** Purposes for CounterRNG streams used by this module (keep them distinct). */
enum RandomPurpose : uint32_t {
    PurposeGridShift = 1,
    PurposeCollision = 2,
    PurposeSoluteCollision = 3,
    PurposeInit = 4
};

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif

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
#include <cstring>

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

/**
 * The per-cell stream of the SRD collision: Philox4x32-10 blocks keyed and counted like CounterRNG, but each
 * block gives four 32-bit uniforms instead of two 53-bit ones, which halves the Philox work of a cell (the
 * axis, and the Maxwell-Boltzmann thermostat's Gamma deviate, take ~1.5 blocks instead of ~3).
 *  uniform():    (u32 + 1/2) 2^-32, in (0, 1): never 0 (safe for log) nor 1.
 *  unitVector(): Marsaglia 1972, as RandomDistributions, on these uniforms.
 *  normal():     standard normal deviate by the ziggurat of G. Marsaglia, W. W. Tsang, J. Stat. Softw. 5(8)
 *                (2000), 128 layers, from one 32-bit word (98.8 % of the time; no log, no square root): the
 *                low 7 bits choose the layer and the other 25 bits, independent of them (J. A. Doornik,
 *                "An improved ziggurat method", 2005), the abscissa, (j + 1/2) w_i with j in [-2^24, 2^24).
 *                The tail (|x| > r = 3.4426) and the wedges are sampled exactly as in the paper.
 *  gamma(k):     Marsaglia-Tsang on normal() and uniform(): the Gamma(k) distribution.
 */
class CellRNG {
public:
    CellRNG(uint64_t seed, uint64_t step, uint32_t id, uint32_t purpose)
        : key_{uint32_t(seed), uint32_t(seed >> 32)},
          ctr_{0u, id, uint32_t(step), uint32_t((step >> 32) & 0xFFFFFFu) ^ (purpose << 24)} {}

    uint32_t next32() {
        if (have_ == 0) {
            out_ = Philox4x32::block(ctr_, key_);
            ctr_[0]++;
            have_ = 4;
        }
        return out_[4 - have_--];
    }

    double uniform() { return toUniform(next32()); }
    static double toUniform(uint32_t w) { return (double(w) + 0.5) * 0x1.0p-32; }
    /** c ? a : b, by bits (no branch). */
    static double select(bool c, double a, double b) {
        uint64_t ia, ib;
        std::memcpy(&ia, &a, sizeof(ia));
        std::memcpy(&ib, &b, sizeof(ib));
        const uint64_t m = uint64_t(0) - uint64_t(c);
        const uint64_t r = (ia & m) | (ib & ~m);
        double d;
        std::memcpy(&d, &r, sizeof(d));
        return d;
    }

    void unitVector(double& x, double& y, double& z) {
        double u, v, s;
        if (have_ == 0) {
            // A fresh block holds two candidate pairs: take the first inside the unit disk without a branch on
            // the first pair's test (it fails 21 % of the time, a costly misprediction); the same numbers as
            // trying them in turn.
            out_ = Philox4x32::block(ctr_, key_);
            ctr_[0]++;
            const double u0 = 2.0 * toUniform(out_[0]) - 1.0, v0 = 2.0 * toUniform(out_[1]) - 1.0;
            const double u1 = 2.0 * toUniform(out_[2]) - 1.0, v1 = 2.0 * toUniform(out_[3]) - 1.0;
            const double s0 = u0 * u0 + v0 * v0, s1 = u1 * u1 + v1 * v1;
            const bool first = s0 < 1.0;
            u = select(first, u0, u1);
            v = select(first, v0, v1);
            s = select(first, s0, s1);
            have_ = first ? 2 : 0;
        } else {
            u = 2.0 * uniform() - 1.0;
            v = 2.0 * uniform() - 1.0;
            s = u * u + v * v;
        }
        while (s >= 1.0) {
            u = 2.0 * uniform() - 1.0;
            v = 2.0 * uniform() - 1.0;
            s = u * u + v * v;
        }
        const double f = 2.0 * std::sqrt(1.0 - s);
        x = u * f;
        y = v * f;
        z = 1.0 - 2.0 * s;
    }

    double normal() {
        const Ziggurat& z = ziggurat();
        for (;;) {
            const uint32_t w = next32();
            const int i = int(w & 127u);
            const double j = double(int32_t(w) >> 7) + 0.5;  // in (-2^24, 2^24), symmetric
            const double x = j * z.w[i];
            if (std::fabs(j) < z.k[i]) return x;  // inside the layer's rectangle under the curve
            if (i == 0) {  // the tail beyond r (Marsaglia 1964)
                double t, y;
                do {
                    t = -std::log(uniform()) * (1.0 / Ziggurat::r);
                    y = -std::log(uniform());
                } while (y + y < t * t);
                return j > 0 ? Ziggurat::r + t : -Ziggurat::r - t;
            }
            if (z.f[i] + uniform() * (z.f[i - 1] - z.f[i]) < std::exp(-0.5 * x * x)) return x;  // the wedge
        }
    }

    /** Gamma(shape k > 0, scale 1). */
    double gamma(double k) {
        if (k < 1.0) return gamma(k + 1.0) * std::pow(uniform(), 1.0 / k);
        const double d = k - 1.0 / 3.0;
        return gammaMT(d, 1.0 / std::sqrt(9.0 * d));
    }

    /** gamma(k) for k >= 1, with d = k - 1/3 and c = 1/sqrt(9 d) computed by the caller (the same numbers). */
    double gammaMT(double d, double c) {
        for (;;) {
            double x, v;
            do {
                x = normal();
                v = 1.0 + c * x;
            } while (v <= 0.0);
            v = v * v * v;
            const double u = uniform();
            const double x2 = x * x;
            if (u < 1.0 - 0.0331 * x2 * x2) return d * v;
            if (std::log(u) < 0.5 * x2 + d * (1.0 - v + std::log(v))) return d * v;
        }
    }

    /** The ziggurat's tables (Marsaglia-Tsang 2000, with 2^24 for the 25-bit abscissae). */
    struct Ziggurat {
        static constexpr double r = 3.442619855899;       // start of the tail
        static constexpr double v = 9.91256303526217e-3;  // area of each layer
        double k[128], w[128], f[128];
        Ziggurat() {
            const double m = 16777216.0;  // 2^24
            double dn = r, tn = r;
            const double q = v / std::exp(-0.5 * dn * dn);
            k[0] = (dn / q) * m;
            k[1] = 0;
            w[0] = q / m;
            w[127] = dn / m;
            f[0] = 1.0;
            f[127] = std::exp(-0.5 * dn * dn);
            for (int i = 126; i >= 1; i--) {
                dn = std::sqrt(-2.0 * std::log(v / dn + std::exp(-0.5 * dn * dn)));
                k[i + 1] = (dn / tn) * m;
                tn = dn;
                f[i] = std::exp(-0.5 * dn * dn);
                w[i] = dn / m;
            }
        }
    };
    static const Ziggurat& ziggurat() {
        static const Ziggurat z;
        return z;
    }

private:
    Philox4x32::Key key_;
    Philox4x32::Counter ctr_;
    Philox4x32::Counter out_{};
    int have_ = 0;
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

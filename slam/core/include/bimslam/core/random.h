// Reproducible random numbers. std::uniform_*_distribution are implementation-defined, so the
// same seed could give other numbers with another standard library; these helpers turn the raw
// output of std::mt19937_64 (which the standard fixes bit for bit) into values portably.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace bimslam {

using Rng = std::mt19937_64;

// Uniform in [0, 1) with 53 random bits.
inline double UniformUnit(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

inline double UniformReal(Rng& rng, double lo, double hi) { return lo + (hi - lo) * UniformUnit(rng); }

// Uniform integer in [0, n) without modulo bias; n > 0.
inline std::uint64_t UniformIndex(Rng& rng, std::uint64_t n) {
  const std::uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  std::uint64_t x;
  do {
    x = rng();
  } while (x >= limit);
  return x % n;
}

// Standard normal by Box-Muller from two portable uniforms (one value per call).
inline double StandardNormal(Rng& rng) {
  const double u1 = 1.0 - UniformUnit(rng);  // (0, 1]: log is finite
  const double u2 = UniformUnit(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// Standard normals two at a time (both Box-Muller outputs), for hot loops.
class NormalPairs {
 public:
  double Next(Rng& rng) {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - UniformUnit(rng), u2 = UniformUnit(rng);
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 6.283185307179586 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// SplitMix64's output function: a 64-bit value whose bits all depend on every bit of z, for
// deriving independent seeds (z = seed + k * 0x9e3779b97f4a7c15 for stream k).
inline std::uint64_t Mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// +1 or -1 with equal probability.
inline double RandomSign(Rng& rng) { return (rng() >> 63) ? 1.0 : -1.0; }

}  // namespace bimslam

// Counter-based random numbers for the renderer's per-pixel noise. A draw is a pure function of
// (key, index): the SplitMix64 output function applied to key + index * golden gamma, so the
// noise of a pixel depends only on the frame's seed, the stream (what the noise is for), the
// image row and the pixel's column, never on which thread renders it or in which order. That
// makes frames bit-identical whatever the thread count or tiling, and lets the hot loops draw
// in batches that the compiler vectorises.
//
// Normals come two at a time by Box-Muller in single precision, with polynomial log, sine and
// cosine (Cephes' single-precision minimax polynomials, relative error ~1e-7): the uniforms
// have 24 bits, so a normal's magnitude is at most sqrt(-2 ln 2^-25) = 5.9 (ample for sensor
// noise; the exact Box-Muller transform of the same bits would have the same limit).
#pragma once

#include <cstdint>
#include <cstring>

namespace bimslam::sim::noise {

// SplitMix64's output function (a bijective 64-bit mixer).
inline std::uint64_t Mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// The key of one image row of one noise stream of one frame.
inline std::uint64_t RowKey(std::uint64_t seed, std::uint32_t stream, std::uint32_t row) {
  return Mix64(seed ^ Mix64((static_cast<std::uint64_t>(stream) << 32 | row) + 0x632be59bd9b4e019ull));
}

// 64 random bits, the index-th of the stream `key`.
inline std::uint64_t Bits(std::uint64_t key, std::uint64_t index) {
  return Mix64(key + (index + 1) * 0x9e3779b97f4a7c15ull);
}

// Uniform in [0, 1) from the top 53 bits.
inline double UniformUnit(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

namespace detail {

inline float AsFloat(std::uint32_t i) {
  float f;
  std::memcpy(&f, &i, sizeof f);
  return f;
}
inline std::uint32_t AsBits(float f) {
  std::uint32_t i;
  std::memcpy(&i, &f, sizeof i);
  return i;
}

// mask ? a : b by bits (mask all ones or all zeros), branch-free so that loops vectorise.
inline float Select(std::uint32_t mask, float a, float b) { return AsFloat((AsBits(a) & mask) | (AsBits(b) & ~mask)); }

// Natural log for x in (0, 1] (normal floats), Cephes logf.
inline float LogUnit(float x) {
  const std::uint32_t bits = AsBits(x);
  const float m0 = AsFloat((bits & 0x007fffffu) | 0x3f000000u);  // x = m0 * 2^e, m0 in [0.5, 1)
  const std::uint32_t small = 0u - static_cast<std::uint32_t>(m0 < 0.707106781186547524f);
  const int e = static_cast<int>(bits >> 23) - 126 - static_cast<int>(small & 1u);
  const float m = Select(small, m0 + m0, m0) - 1.0f;
  const float z = m * m;
  float y = 7.0376836292e-2f;
  y = y * m - 1.1514610310e-1f;
  y = y * m + 1.1676998740e-1f;
  y = y * m - 1.2420140846e-1f;
  y = y * m + 1.4249322787e-1f;
  y = y * m - 1.6668057665e-1f;
  y = y * m + 2.0000714765e-1f;
  y = y * m - 2.4999993993e-1f;
  y = y * m + 3.3333331174e-1f;
  y = y * m * z;
  const float fe = static_cast<float>(e);
  y += -2.12194440e-4f * fe;
  y += -0.5f * z;
  return m + y + 0.693359375f * fe;
}

}  // namespace detail

// Standard normals for the pairs first_pair .. first_pair + pairs - 1 of stream `key`:
// out[2i], out[2i + 1] are the two Box-Muller outputs of pair first_pair + i. (noise_stream.cc:
// built for SSE2 and AVX2, chosen at run time; both give the same numbers.)
void NormalPairs(std::uint64_t key, std::uint64_t first_pair, int pairs, float* out);

}  // namespace bimslam::sim::noise

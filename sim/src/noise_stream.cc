#include "bimslam/sim/noise_stream.h"

namespace bimslam::sim::noise {

// The instruction sets differ only in vector width: every operation is the same IEEE operation
// lane by lane (no FMA contraction, -ffp-contract=off in ISO C++), so the clones agree bit for bit.
__attribute__((target_clones("avx2", "default"))) void NormalPairs(std::uint64_t key, std::uint64_t first_pair,
                                                                   int pairs, float* out) {
  constexpr int kBatch = 64;
  std::uint32_t hi[kBatch], lo[kBatch];
  for (int begin = 0; begin < pairs; begin += kBatch) {
    const int n = pairs - begin < kBatch ? pairs - begin : kBatch;
    for (int i = 0; i < n; ++i) {
      const std::uint64_t b = Bits(key, first_pair + begin + i);
      hi[i] = static_cast<std::uint32_t>(b >> 32);
      lo[i] = static_cast<std::uint32_t>(b);
    }
    float* o = out + 2 * begin;
    for (int i = 0; i < n; ++i) {
      // Radius from 24 bits, uniform in (0, 1): the log is finite.
      const float u1 = static_cast<float>(static_cast<std::int32_t>(hi[i] >> 8)) * 0x1.0p-24f + 0x1.0p-25f;
      const float r = __builtin_sqrtf(-2.0f * detail::LogUnit(u1));
      // Angle: a quadrant from 2 bits, then a uniform angle in [-pi/4, pi/4) from 24 bits.
      const std::uint32_t quadrant = lo[i] >> 30;
      const float a = (static_cast<float>(static_cast<std::int32_t>(lo[i] & 0x00ffffffu)) * 0x1.0p-24f - 0.5f) *
                      1.57079632679489662f;
      const float z = a * a;
      const float s = ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * a + a;
      const float c =
          ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z + 4.166664568298827e-2f) * z * z - 0.5f * z + 1.0f;
      // Rotate (c, s) by quadrant * 90 degrees: swap for odd quadrants, then the signs
      // (+, +), (-, +), (-, -), (+, -) by flipping sign bits.
      const std::uint32_t swap = 0u - (quadrant & 1u);
      const float cq = detail::Select(swap, s, c), sq = detail::Select(swap, c, s);
      const std::uint32_t flip_c = ((quadrant ^ (quadrant >> 1)) & 1u) << 31, flip_s = (quadrant >> 1) << 31;
      o[2 * i] = detail::AsFloat(detail::AsBits(r * cq) ^ flip_c);
      o[2 * i + 1] = detail::AsFloat(detail::AsBits(r * sq) ^ flip_s);
    }
  }
}

}  // namespace bimslam::sim::noise

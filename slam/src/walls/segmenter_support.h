// What the label-driven segmenters (the oracle and the network model) share: which semantic
// classes count as clutter, and each frame's own random generator.
#pragma once

#include <cstdint>
#include <random>

#include "bimslam/core/random.h"
#include "bimslam/core/rgbd_frame.h"

namespace bimslam::slam {

// Wall-like: flat faces a network takes for wall (cabinet fronts, shelves, panels, board stacks).
inline bool IsPlanarClutter(SemanticClass c) {
  return c == SemanticClass::kFurniture || c == SemanticClass::kBoardStack;
}

// Anything standing in front of a wall that is not building structure.
inline bool IsClutter(SemanticClass c) {
  return c == SemanticClass::kClutter || c == SemanticClass::kFurniture || c == SemanticClass::kScaffold ||
         c == SemanticClass::kPipe || c == SemanticClass::kFixture || c == SemanticClass::kBoardStack;
}

// A frame's own generator, so that the errors do not depend on which frames came before.
inline Rng FrameRng(std::uint64_t seed, std::int64_t t_ns) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(t_ns),
                    static_cast<std::uint32_t>(static_cast<std::uint64_t>(t_ns) >> 32)};
  return Rng(seq);
}

}  // namespace bimslam::slam

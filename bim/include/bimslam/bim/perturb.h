// Perturbed BIM priors: the paper's robustness study hands the SLAM core a BIM with walls
// missing or moved. Each function returns the perturbed copy with what was done recorded per
// wall in Model::perturbation (merged with any earlier record, so Omit then Deviate is fine).
#pragma once

#include <cstdint>

#include "bimslam/bim/model.h"

namespace bimslam::bim {

struct DeviationLevel {
  double max_offset_m;
  double max_angle_rad;
};
// The paper's levels (Sec. IV): Moderate 0.2 m and 5 deg, Severe 0.8 m and 15 deg.
inline constexpr DeviationLevel kModerateDeviation{0.2, 5.0 * 3.14159265358979323846 / 180.0};
inline constexpr DeviationLevel kSevereDeviation{0.8, 15.0 * 3.14159265358979323846 / 180.0};

// The wall shifted by `offset` along its normal, then turned by `angle` (CCW) about the
// vertical axis through its shifted centroid: how Deviate moves walls, and how as-built scenes
// place theirs.
Wall Moved(const Wall& wall, double offset, double angle);

// Removes round(fraction * N) walls chosen uniformly at random; fraction in [0, 1].
Model Omit(const Model& model, double fraction, std::uint64_t seed);

// Shifts each wall along its normal by U[0, max_offset_m] with a random sign, then turns it
// about the vertical axis through its centroid by U[0, max_angle_rad] with a random sign.
Model Deviate(const Model& model, double max_offset_m, double max_angle_rad, std::uint64_t seed);

}  // namespace bimslam::bim

// The physics of active stereo depth, per pixel: what the D435i reports for a surface point at
// true depth z. Depth comes from disparity d = f*b/z; the matcher's subpixel error is Gaussian
// in disparity, so the depth error grows as z^2 * sigma / (f*b); depth is quantised to the
// depth unit; disparities beyond the search range (too close) are invalid; past a few metres
// the return weakens and pixels drop out; dark or specular surfaces give no depth. The
// renderer adds the geometric effects (stereo shadow, the left invalid band, flying pixels).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "bimslam/core/random.h"
#include "bimslam/sim/d435i_profile.h"

namespace bimslam::sim {

// Smallest measurable depth: the disparity search range's limit f*b/d_max.
inline double MinDepth(const DepthImagerProfile& p) { return p.fx * p.baseline_m / p.disparity_search_px; }

// RMS depth error at depth z from the subpixel disparity noise.
inline double DepthErrorRms(const DepthImagerProfile& p, double z) {
  return z * z * p.subpixel_sigma_px / (p.fx * p.baseline_m);
}

// Width in pixels of the band at the left edge of the left imager that the right imager cannot
// see, for a scene at depth z: the disparity b*f/z.
inline double LeftInvalidBandPx(const DepthImagerProfile& p, double z) { return p.fx * p.baseline_m / z; }

// Probability that a valid-looking return at depth z is dropped (range falloff).
inline double DropoutProbability(const DepthImagerProfile& p, double z) {
  // Branch-free (selects), so that per-pixel loops over it vectorise.
  const double rising = std::min(1.0, std::max(0.0, (z - p.dropout_start_m) * p.dropout_per_m));
  return z >= p.max_range_m ? 1.0 : rising;
}

// std::round (halves away from zero) for x >= 0, branch-free: adding and subtracting 2^52
// rounds to the nearest integer (ties to even) exactly, and a tie that went down is moved up.
// Values from 2^52 on are integers already and are returned as they are, as is NaN.
inline double RoundNonNegative(double x) {
  constexpr double kTwo52 = 4503599627370496.0;
  const double nearest = (x + kTwo52) - kTwo52;
  const double rounded = x - nearest >= 0.5 ? nearest + 1.0 : nearest;
  return x < kTwo52 ? rounded : x;
}

// The measured depth (metres, quantised) for a point at true depth z on a surface with the
// given IR reflectance and specularity, given the draws: `noise` standard normal (the subpixel
// disparity error in units of sigma) and `drop` uniform in [0, 1) (range dropout); NaN where the
// sensor reports no depth. Branch-free (every condition a select), so that the renderer's
// per-pixel loop over it vectorises.
inline float MeasureDepthWith(const DepthImagerProfile& p, double z, double ir_reflectance, double specularity,
                              double noise, double drop) {
  const double focal_baseline = p.fx * p.baseline_m;
  const double disparity = focal_baseline / z + p.subpixel_sigma_px * noise;
  // Non-short-circuit &: no branches.
  const bool valid = (z > 0.0) & (ir_reflectance >= p.min_ir_reflectance) & (specularity <= p.max_specularity) &
                     (disparity <= p.disparity_search_px) & (disparity > 0.0) & !(drop < DropoutProbability(p, z));
  const double measured = focal_baseline / (valid ? disparity : 1.0);
  const float value = static_cast<float>(RoundNonNegative(measured / p.depth_unit_m) * p.depth_unit_m);
  return valid ? value : std::numeric_limits<float>::quiet_NaN();
}

// The same, drawing from rng: every random number in a fixed order whatever the outcome, so
// that one pixel's validity never shifts the noise of the next (determinism across small scene
// changes).
inline float MeasureDepth(const DepthImagerProfile& p, double z, double ir_reflectance, double specularity, Rng& rng) {
  const double noise = StandardNormal(rng);
  const double drop = UniformUnit(rng);
  return MeasureDepthWith(p, z, ir_reflectance, specularity, noise, drop);
}

}  // namespace bimslam::sim

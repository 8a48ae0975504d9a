#include "bimslam/sim/depth_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bimslam::sim {
namespace {

struct Stats {
  double rms = 0.0;
  double valid_fraction = 0.0;
};

Stats Measure(const DepthImagerProfile& p, double z, int n, std::uint64_t seed) {
  Rng rng(seed);
  double sum2 = 0.0;
  int valid = 0;
  for (int i = 0; i < n; ++i) {
    const float d = MeasureDepth(p, z, 0.6, 0.05, rng);
    if (std::isnan(d)) continue;
    sum2 += (d - z) * (d - z);
    ++valid;
  }
  return {std::sqrt(sum2 / std::max(valid, 1)), static_cast<double>(valid) / n};
}

TEST(DepthModel, ErrorRmsFollowsTheStereoLaw) {
  // A flat wall at 1, 2 and 3 m seen by 20,000 pixels: the RMS error is z^2 sigma / (f b),
  // plus the depth unit's quantisation (uniform, RMS unit / sqrt(12)), in quadrature.
  const DepthImagerProfile p = NamedProfile("d435i-848").depth;
  for (double z : {1.0, 2.0, 3.0}) {
    const double law = DepthErrorRms(p, z);
    const double expected = std::sqrt(law * law + p.depth_unit_m * p.depth_unit_m / 12.0);
    const Stats s = Measure(p, z, 20000, 42);
    EXPECT_NEAR(s.rms, expected, 0.05 * expected) << "z = " << z;  // sampling: ~0.5 % at n = 2e4
    EXPECT_EQ(s.valid_fraction, 1.0);
  }
  EXPECT_NEAR(DepthErrorRms(p, 1.0), 0.08 / (424.0 * 0.05), 1e-15);
}

TEST(DepthModel, TooCloseIsInvalidAndMinZIsFbOver126) {
  const DepthImagerProfile p = NamedProfile("d435i-848").depth;
  EXPECT_NEAR(MinDepth(p), 424.0 * 0.05 / 126.0, 1e-12);  // ~0.168 m
  // 5 sigma of disparity inside and outside the limit.
  const double z_in = p.fx * p.baseline_m / (p.disparity_search_px - 5 * p.subpixel_sigma_px);
  const double z_out = p.fx * p.baseline_m / (p.disparity_search_px + 5 * p.subpixel_sigma_px);
  EXPECT_EQ(Measure(p, z_in, 2000, 1).valid_fraction, 1.0);
  EXPECT_EQ(Measure(p, z_out, 2000, 1).valid_fraction, 0.0);
}

TEST(DepthModel, LeftBandIsTheDisparity) {
  const DepthImagerProfile p = NamedProfile("d435i-640").depth;
  EXPECT_NEAR(LeftInvalidBandPx(p, 2.0), 383.0 * 0.05 / 2.0, 1e-12);
}

TEST(DepthModel, RangeDropoutRisesPastTheStart) {
  const DepthImagerProfile p = NamedProfile("d435i-848").depth;
  EXPECT_EQ(Measure(p, 3.5, 5000, 3).valid_fraction, 1.0);
  const double at6 = Measure(p, 6.0, 20000, 3).valid_fraction;
  EXPECT_NEAR(at6, 1.0 - DropoutProbability(p, 6.0), 0.02);  // binomial sd ~0.003
  EXPECT_LT(Measure(p, 8.0, 20000, 3).valid_fraction, at6);
  EXPECT_EQ(Measure(p, 10.5, 1000, 3).valid_fraction, 0.0);
}

TEST(DepthModel, DarkAndShinySurfacesGiveNoDepth) {
  const DepthImagerProfile p;
  Rng rng(5);
  EXPECT_TRUE(std::isnan(MeasureDepth(p, 2.0, 0.02, 0.05, rng)));
  EXPECT_TRUE(std::isnan(MeasureDepth(p, 2.0, 0.6, 0.95, rng)));
  EXPECT_FALSE(std::isnan(MeasureDepth(p, 2.0, 0.6, 0.05, rng)));
}

TEST(DepthModel, QuantisedToTheDepthUnitAndDeterministic) {
  const DepthImagerProfile p;
  Rng a(9), b(9);
  for (int i = 0; i < 100; ++i) {
    const float x = MeasureDepth(p, 1.2345, 0.6, 0.05, a);
    const float y = MeasureDepth(p, 1.2345, 0.6, 0.05, b);
    EXPECT_EQ(x, y);
    EXPECT_NEAR(x / p.depth_unit_m, std::round(x / p.depth_unit_m), 1e-3);
  }
}

TEST(Random, StandardNormalHasUnitVariance) {
  Rng rng(11);
  double sum = 0.0, sum2 = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = StandardNormal(rng);
    sum += x;
    sum2 += x * x;
  }
  // Standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032; 5 of them.
  EXPECT_NEAR(sum / n, 0.0, 0.011);
  EXPECT_NEAR(sum2 / n, 1.0, 0.016);
}

}  // namespace
}  // namespace bimslam::sim

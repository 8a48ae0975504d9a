#include "bimslam/sim/d435i_profile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <sstream>

#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::sim {
namespace {

// A distinct value in every field: a field read from or written to the wrong key fails.
SensorProfile Distinct() {
  SensorProfile p;
  p.name = "custom";
  double v = 1.0;
  auto next = [&v] { return v += 0.125; };
  DepthImagerProfile& d = p.depth;
  d.width = 101;
  d.height = 102;
  d.fx = next();
  d.fy = next();
  d.cx = next();
  d.cy = next();
  d.baseline_m = next();
  d.subpixel_sigma_px = next();
  d.disparity_search_px = 103;
  d.depth_unit_m = next();
  d.rate_hz = next();
  d.dropout_start_m = next();
  d.dropout_per_m = next();
  d.max_range_m = next();
  d.min_ir_reflectance = next();
  d.max_specularity = next();
  ColourCameraProfile& c = p.colour;
  c.width = 104;
  c.height = 105;
  c.fx = next();
  c.fy = next();
  c.cx = next();
  c.cy = next();
  c.t_depth_colour.x() = next();
  c.t_depth_colour.y() = next();
  c.t_depth_colour.z() = next();
  c.rolling_shutter_s = next();
  c.exposure_s = next();
  c.read_noise_dn = next();
  c.full_well_e = next();
  ImuProfile& i = p.imu;
  i.rate_hz = next();
  i.gyro_noise_density = next();
  i.accel_noise_density = next();
  i.gyro_bias_random_walk = next();
  i.accel_bias_random_walk = next();
  i.accel_bias_sigma = next();
  i.gyro_bias_sigma = next();
  return p;
}

void ExpectEqual(const SensorProfile& a, SensorProfile b) {
  b.name = a.name;  // the name is not a field: a YAML without `base` starts from d435i-848
  EXPECT_EQ(ToYaml(a), ToYaml(b));
  EXPECT_EQ(a.depth.fx, b.depth.fx);
  EXPECT_EQ(a.depth.disparity_search_px, b.depth.disparity_search_px);
  EXPECT_EQ(a.colour.t_depth_colour, b.colour.t_depth_colour);
  EXPECT_EQ(a.imu.accel_bias_random_walk, b.imu.accel_bias_random_walk);
  EXPECT_EQ(a.imu.accel_bias_sigma, b.imu.accel_bias_sigma);
  EXPECT_EQ(a.imu.gyro_bias_sigma, b.imu.gyro_bias_sigma);
}

TEST(SensorProfile, YamlRoundTripKeepsEveryField) {
  const SensorProfile p = Distinct();
  const SensorProfile back = ParseProfileYaml(ToYaml(p), "mem.yaml");
  ExpectEqual(p, back);
  // Every field appears once in the YAML, each with its own value.
  std::istringstream lines(ToYaml(p));
  std::set<std::string> keys, values;
  size_t fields = 0;
  std::string section;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("  ", 0) != 0) {
      section = line;
      continue;
    }
    const size_t colon = line.find(':');
    keys.insert(section + line.substr(0, colon));
    values.insert(line.substr(colon + 1));
    ++fields;
  }
  EXPECT_EQ(keys.size(), fields);
  EXPECT_EQ(values.size(), fields);
  EXPECT_EQ(fields, 34u);
}

TEST(SensorProfile, NamedProfilesMatchTheDatasheet) {
  const SensorProfile d848 = NamedProfile("d435i-848"), d640 = NamedProfile("d435i-640"),
                      kinect = NamedProfile("kinect-v1");
  EXPECT_EQ(d848.depth.width, 848);
  EXPECT_NEAR(d848.depth.fx, 424.0, 1.0);
  EXPECT_NEAR(d640.depth.fx, 383.0, 1.0);
  EXPECT_EQ(d848.depth.baseline_m, 0.050);
  EXPECT_EQ(d848.depth.disparity_search_px, 126);
  EXPECT_NEAR(d848.colour.fx, 615.0, 1.0);
  EXPECT_NEAR(d848.colour.t_depth_colour.norm(), 0.015, 1e-12);
  EXPECT_EQ(kinect.depth.baseline_m, 0.075);
  // The BMI055's typical turn-on offsets: 70 mg and 1 deg/s.
  EXPECT_NEAR(d848.imu.accel_bias_sigma, 0.070 * 9.80665, 1e-12);
  EXPECT_NEAR(d848.imu.gyro_bias_sigma, M_PI / 180.0, 1e-12);
  // The binned 424x240 mode: half the focal length in pixels, same optics and baseline.
  const SensorProfile d424 = NamedProfile("d435i-424");
  EXPECT_EQ(d424.depth.width, 424);
  EXPECT_EQ(d424.depth.height, 240);
  EXPECT_DOUBLE_EQ(d424.depth.fx, 0.5 * d848.depth.fx);
  EXPECT_DOUBLE_EQ(d424.colour.fx, 0.5 * d848.colour.fx);
  EXPECT_EQ(d424.depth.baseline_m, d848.depth.baseline_m);
  EXPECT_EQ(d424.depth.rate_hz, 15.0);
  for (const std::string& name : ProfileNames()) EXPECT_TRUE(NamedProfile(name).Validate().empty()) << name;
  EXPECT_THROW(NamedProfile("zed2"), InputError);
}

TEST(SensorProfile, OverridesApplyOnTheirBase) {
  const SensorProfile p = ParseProfileYaml("base: d435i-640\ndepth:\n  subpixel_sigma_px: 0.12\n", "p.yaml");
  EXPECT_EQ(p.depth.width, 640);
  EXPECT_EQ(p.depth.subpixel_sigma_px, 0.12);
  EXPECT_EQ(p.name, "d435i-640");
}

void ExpectYamlError(const std::string& text, int line, const std::string& key, const std::string& words) {
  bimslam::testing::ExpectInputError([&] { ParseProfileYaml(text, "p.yaml"); }, "p.yaml", line, key, words, text);
}

TEST(SensorProfile, BadYamlNamesFileLineAndKey) {
  ExpectYamlError("depth:\n  fx: 400\n  baselin_m: 0.05\n", 3, "depth.baselin_m", "unknown key");
  ExpectYamlError("depth:\n  fx: wide\n", 2, "depth.fx", "must be a number");
  ExpectYamlError("depth:\n  width: 1.5\n", 2, "depth.width", "must be an integer");
  ExpectYamlError("lidar:\n  beams: 64\n", 1, "lidar", "unknown key");
  ExpectYamlError("base: zed2\n", 1, "base", "unknown sensor profile");
  ExpectYamlError("colour:\n  t_depth_colour: [1, 2]\n", 2, "colour.t_depth_colour", "[x, y, z]");
  ExpectYamlError("depth: [1, 2\n", 2, "", "invalid YAML");  // found at the end of input
  ExpectYamlError("depth:\n  fx: -3\n", 0, "", "depth.fx must be positive");
  ExpectYamlError("imu:\n  accel_bias_sigma: -0.1\n", 0, "", "imu bias sigmas must be >= 0");
}

}  // namespace
}  // namespace bimslam::sim

// The sensor the harness simulates: an Intel RealSense D435i (active IR stereo depth, a
// separate rolling-shutter colour camera, a BMI055 IMU), with every number overridable from
// YAML; and a Kinect-v1-like structured-light profile to compare with TUM RGB-D and ICL-NUIM.
//
// Figures from Intel's D400-series datasheet (rev. 2019) and the BMI055 datasheet: depth
// 848x480 or 640x480 with the horizontal FOV of ~87 deg (fx ~ 424 / ~383 px), 50 mm baseline,
// ~0.08 px subpixel RMS, 126 px default disparity search range (min-Z = f*b/126), 1 mm depth
// unit; colour 640x480 (fx ~ 615 px) about 15 mm from the depth origin; IMU at 200 Hz.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace bimslam::sim {

struct DepthImagerProfile {
  int width = 848;
  int height = 480;
  double fx = 424.0;
  double fy = 424.0;
  double cx = 423.5;
  double cy = 239.5;
  double baseline_m = 0.050;        // left to right imager (structured light: to projector)
  double subpixel_sigma_px = 0.08;  // RMS disparity noise
  int disparity_search_px = 126;    // larger disparities (too close) are invalid
  double depth_unit_m = 0.001;
  double rate_hz = 30.0;
  double dropout_start_m = 4.0;      // beyond this the return weakens and pixels drop out
  double dropout_per_m = 0.12;       // added dropout probability per metre past the start
  double max_range_m = 10.0;         // nothing valid beyond
  double min_ir_reflectance = 0.08;  // darker surfaces give no depth
  double max_specularity = 0.8;      // shinier surfaces give no depth
  // k in sigma_z = k z^2: one disparity sigma is subpixel_sigma_px / (fx baseline) of inverse depth.
  double NoiseAt1m() const { return subpixel_sigma_px / (fx * baseline_m); }
};

struct ColourCameraProfile {
  int width = 640;
  int height = 480;
  double fx = 615.0;
  double fy = 615.0;
  double cx = 319.5;
  double cy = 239.5;
  // Colour camera centre in the depth camera frame (x right): ~15 mm to the side.
  Eigen::Vector3d t_depth_colour = Eigen::Vector3d(0.015, 0.0, 0.0);
  double rolling_shutter_s = 0.0165;  // first to last row
  double exposure_s = 0.008;
  double read_noise_dn = 1.5;   // digital numbers RMS
  double full_well_e = 6000.0;  // electrons at saturation (shot noise)
};

struct ImuProfile {
  double rate_hz = 200.0;
  double gyro_noise_density = 2.44e-4;     // rad/s/sqrt(Hz)
  double accel_noise_density = 1.47e-3;    // m/s^2/sqrt(Hz)
  double gyro_bias_random_walk = 1.0e-5;   // rad/s^2/sqrt(Hz)
  double accel_bias_random_walk = 1.0e-4;  // m/s^3/sqrt(Hz)
  // The turn-on bias, drawn once per run (each axis N(0, sigma)); the random walk starts from
  // it. The D435i's IMU leaves the factory without an intrinsic calibration (librealsense,
  // doc/d435i.md), so the default is the bare BMI055 as its data sheet (BST-BMI055-DS000)
  // specifies it: zero-g offset +-70 mg and zero-rate offset +-1 deg/s, typical values, which
  // Bosch gives as one sigma over parts. Units measured by Intel's rs-imu-calibration show
  // less (3-38 mg, up to 0.16 deg/s; see sim/README.md), and the tool removes most of it: a
  // calibrated device is a profile with smaller sigmas.
  double accel_bias_sigma = 0.070 * 9.80665;      // m/s^2 (70 mg)
  double gyro_bias_sigma = 0.017453292519943295;  // rad/s (1 deg/s)
};

struct SensorProfile {
  std::string name = "d435i-848";
  DepthImagerProfile depth;
  ColourCameraProfile colour;
  ImuProfile imu;

  // Every problem in words; empty when valid.
  std::vector<std::string> Validate() const;
};

// Named profiles: "d435i-848" (default), "d435i-640", "d435i-424" (424x240 at 15 Hz), "kinect-v1".
std::vector<std::string> ProfileNames();
// Throws InputError naming the known names for an unknown one.
SensorProfile NamedProfile(const std::string& name);

// YAML overrides on top of a base profile: a mapping with optional `base` (a profile name) and
// sections `depth`, `colour`, `imu` whose keys are the field names above. Unknown keys and
// wrong types are errors naming the file, line and key.
SensorProfile ParseProfileYaml(const std::string& text, const std::string& source_name);
SensorProfile LoadProfileYaml(const std::string& path);
// Every field, so that ParseProfileYaml(ToYaml(p)) == p.
std::string ToYaml(const SensorProfile& profile);

}  // namespace bimslam::sim

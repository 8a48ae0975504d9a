// A folder `bimslam sim export` wrote, replayed as written: the colour camera and the depth
// factor come from its own calibration.yaml, the frames and ground truth from its TUM lists, and
// each frame carries the IMU samples of imu.txt since the frame before (the depth camera's axes,
// as the simulator hands them to the SLAM in a run). Exports at any resolution replay as they
// were made; nothing is taken from a camera preset.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/imu_sample.h"
#include "bimslam/sim/frame_source.h"

namespace bimslam::sim {

struct ExportCalibration {
  CameraModel colour;
  double depth_factor = 0.0;  // depth PNG units per metre
  // k of sigma_z = k z^2, from the depth imager's fx, baseline_m and disparity_sigma_px (exports
  // written before that key have none).
  std::optional<double> depth_noise_at_1m;
};
// Strict: a missing file, a missing or malformed field is an InputError naming the file and key.
ExportCalibration ReadExportCalibration(const std::string& path);

// imu.txt: "timestamp gx gy gz ax ay az" per line, '#' comments; timestamps strictly
// increasing. An InputError names the file and line of anything else.
std::vector<ImuSample> ReadExportImu(const std::string& path);

class ExportSource : public FrameSource {
 public:
  // Without imu.txt the frames carry no IMU samples (exports always write one).
  explicit ExportSource(const std::string& folder);
  CameraModel camera() const override { return calibration_.colour; }
  std::optional<double> depth_noise_at_1m() const override { return calibration_.depth_noise_at_1m; }
  std::optional<SourceFrame> Next() override;
  size_t size() const override { return frames_->size(); }
  const ExportCalibration& calibration() const { return calibration_; }

 private:
  ExportCalibration calibration_;
  std::unique_ptr<TumSource> frames_;
  std::vector<ImuSample> imu_;
  size_t imu_next_ = 0;
};

}  // namespace bimslam::sim

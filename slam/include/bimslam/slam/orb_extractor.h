// ORB features for the tracker: FAST corners on an 8-level pyramid, spread over the image by a
// cell grid with a lower FAST threshold where a cell has none (as ORB-SLAM does), oriented by
// the intensity centroid, described by OpenCV's ORB descriptor, and given depth and a virtual
// right coordinate from the registered depth image.
#pragma once

#include <memory>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/slam/features.h"
#include "bimslam/slam/options.h"

namespace bimslam::slam {

class OrbExtractor {
 public:
  // Throws std::invalid_argument for invalid options or camera.
  OrbExtractor(const ExtractorOptions& options, const CameraModel& camera);
  ~OrbExtractor();
  OrbExtractor(const OrbExtractor&) = delete;
  OrbExtractor& operator=(const OrbExtractor&) = delete;

  const ScalePyramid& pyramid() const;

  // Features of a frame; depth (aligned to colour, NaN invalid) beyond max_depth_m is ignored.
  // `baseline_fx` = b * fx converts depth to the virtual right coordinate.
  Features Extract(const RgbdFrame& frame, double baseline_fx, double max_depth_m) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bimslam::slam

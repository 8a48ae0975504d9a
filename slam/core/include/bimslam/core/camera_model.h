// Pinhole camera with Brown-Conrady distortion (OpenCV's k1, k2, p1, p2, k3 order).
// Pixel coordinates: (0, 0) is the centre of the top-left pixel, u right, v down.
#pragma once

#include <Eigen/Core>
#include <array>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace bimslam {

struct CameraModel {
  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  // Brown-Conrady coefficients k1, k2, p1, p2, k3 (all zero: an ideal pinhole).
  std::array<double, 5> distortion{0.0, 0.0, 0.0, 0.0, 0.0};

  // An ideal pinhole of the given size and intrinsics.
  static CameraModel Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                             const std::array<double, 5>& distortion = {0.0, 0.0, 0.0, 0.0, 0.0});

  bool HasDistortion() const;

  // Pixel of a camera-frame point (z forward); nullopt behind the camera.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_c) const;
  // Camera-frame point at depth z (along the optical axis) seen at pixel uv.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv, double z) const;

  // Normalised image coordinates through the distortion model, and its inverse.
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xy_distorted) const;

  bool InImage(const Eigen::Vector2d& uv) const;

  // The same lens imaged at another resolution (binning or resizing the whole sensor).
  CameraModel Scaled(int new_width, int new_height) const;

  // Every problem with the parameters, in words; empty when valid.
  std::vector<std::string> Validate() const;
};

std::ostream& operator<<(std::ostream& os, const CameraModel& camera);

}  // namespace bimslam

// The world's up in the camera frame from the accelerometer, for the frames before the first
// map: what a real RGB-D-inertial device knows of its attitude when no one gives it one.
//
// A still accelerometer reads the specific force R_c_w (a_w + g e_z) + bias + noise, i.e. up
// plus its bias; averaged over a window the noise vanishes (BMI055: 150 ug/sqrt(Hz), so 1 s
// leaves ~0.01 deg) and the bias stays (70 mg typical: ~4 deg of tilt per horizontal axis).
// A hand-held camera turns meanwhile, so each sample is first turned into the camera axes at
// the time asked by the gyro's rotation since it (its own bias, ~1 deg/s, costs half a degree
// over a 1 s window); a camera that accelerates adds its mean acceleration over the window,
// which is why the window is short and the start of a recording is usually still.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "bimslam/core/imu_sample.h"

namespace bimslam::slam {

class AccelerometerUp {
 public:
  // window_s: how much of the latest accelerometer signal the estimate averages.
  explicit AccelerometerUp(double window_s);

  // The samples that came with a frame (RgbdFrame::imu: in the camera's axes, after the
  // previous frame's time). Samples not after the last one kept are ignored.
  void Add(const std::vector<ImuSample>& samples);

  bool empty() const { return kept_.empty(); }
  // The time of the newest sample; nullopt before any.
  std::optional<std::int64_t> last_sample_ns() const;
  // The span of the kept samples reaches the window.
  bool Covered() const;

  // The mean specific force direction over the kept samples, in the camera axes at t_ns (not
  // before the newest sample's time); nullopt without samples or when they cancel out (a
  // falling camera).
  std::optional<Eigen::Vector3d> UpAt(std::int64_t t_ns) const;

 private:
  // A sample's specific force in a fixed reference frame (the first sample's camera axes).
  struct Kept {
    std::int64_t t_ns;
    Eigen::Vector3d accel_ref;
  };

  std::int64_t window_ns_;
  std::deque<Kept> kept_;
  // The newest sample and the rotation of its camera axes into the reference frame.
  ImuSample last_;
  Eigen::Quaterniond q_ref_last_ = Eigen::Quaterniond::Identity();
};

}  // namespace bimslam::slam

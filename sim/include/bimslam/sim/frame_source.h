// Where the SLAM core's frames come from, behind one interface: the simulator (streaming,
// nothing written), TUM RGB-D folders (also what `sim export` writes) and ICL-NUIM folders.
// Every source gives colour with depth registered to it, and the colour camera's ground-truth
// pose where the recording has one.
#pragma once

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/core/trajectory_io.h"
#include "bimslam/sim/renderer.h"
#include "bimslam/sim/trajectory.h"

namespace bimslam::sim {

struct SourceFrame {
  RgbdFrame frame;
  std::optional<Pose> T_w_c;  // ground truth of the colour camera
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual CameraModel camera() const = 0;
  // Frames in time order; nullopt at the end.
  virtual std::optional<SourceFrame> Next() = 0;
  // How many frames the source has in all.
  virtual size_t size() const = 0;
  // k of the depth sensor's noise sigma_z = k z^2, where the source knows what recorded it (a
  // calibration, a camera make): the SLAM is told it as a user would read it off the datasheet.
  virtual std::optional<double> depth_noise_at_1m() const { return std::nullopt; }
};

// Camera presets of the real recordings and of the simulated D435i colour camera:
// tum-fr1, tum-fr2, tum-fr3, icl-nuim, d435i. Throws InputError for an unknown name.
CameraModel CameraPreset(const std::string& name);
std::vector<std::string> CameraPresetNames();
// The depth PNG units per metre that a preset's recordings should be read with: 5000 as TUM
// stores them, except freiburg2, whose Kinect reads about 4 % long; ORB-SLAM2's published fr2
// settings (Mur-Artal and Tardos, 2017) correct it with 5208 per metre, and so does this.
// Throws InputError for an unknown name.
double CameraPresetDepthFactor(const std::string& name);
// The depth noise k (sigma_z = k z^2) of the sensor a preset's recordings come from: the Kinect
// v1 for TUM and ICL-NUIM (whose synthetic noise follows it), the D435i's 640x480 depth mode for
// d435i. Throws InputError for an unknown name.
double CameraPresetDepthNoise(const std::string& name);

// A TUM RGB-D folder: rgb.txt and depth.txt (timestamp filename), depth PNGs in units of
// 1/depth_factor m (5000 for TUM), groundtruth.txt in TUM format. Colour and depth are paired by
// nearest timestamp within max_difference_s, ground truth likewise (TUM and evo use 0.02 s).
class TumSource : public FrameSource {
 public:
  TumSource(const std::string& folder, const CameraModel& camera, double depth_factor = 5000.0,
            double max_difference_s = 0.02, std::optional<double> depth_noise_at_1m = std::nullopt);
  CameraModel camera() const override { return camera_; }
  std::optional<double> depth_noise_at_1m() const override { return depth_noise_at_1m_; }
  std::optional<SourceFrame> Next() override;
  size_t size() const override { return pairs_.size(); }

 private:
  struct Pair {
    std::int64_t t_ns;
    std::string rgb, depth;
    std::optional<Pose> T_w_c;
  };
  std::string folder_;
  CameraModel camera_;
  double depth_factor_;
  std::optional<double> depth_noise_at_1m_;
  std::vector<Pair> pairs_;
  size_t next_ = 0;
};

// An ICL-NUIM folder: associations.txt (index depth/N.png index rgb/N.png), groundtruth.txt
// whose "timestamp" is the frame index, 30 Hz. The published poses belong to a camera with y
// up (fy < 0); with reflect_y they are mirrored (T' = S T S, S = diag(1, -1, 1)) into the
// y-down convention of the images as stored, which the data themselves favour (see tests).
class IclSource : public FrameSource {
 public:
  explicit IclSource(const std::string& folder, bool reflect_y = true);
  CameraModel camera() const override { return camera_; }
  std::optional<double> depth_noise_at_1m() const override { return CameraPresetDepthNoise("icl-nuim"); }
  std::optional<SourceFrame> Next() override;
  size_t size() const override { return entries_.size(); }

 private:
  struct Entry {
    int index;
    std::string rgb, depth;
    std::optional<Pose> T_w_c;
  };
  std::string folder_;
  CameraModel camera_;
  std::vector<Entry> entries_;
  size_t next_ = 0;
};

// How the simulated stream's timestamps behave: each frame is captured on the nominal clock, and
// reported with Gaussian jitter (as host timestamps are); frames may be dropped (fault
// injection). Ground truth is the pose at the capture time.
struct StreamTiming {
  double jitter_sigma_s = 0.0;
  double drop_probability = 0.0;
  std::vector<std::string> Validate() const;
};

// The noise seed of frame k of a simulated stream whose run seed is `seed`: SimulatorSource
// renders frame k with it, and anything that renders a frame of the same run alone must too.
inline std::uint64_t FrameNoiseSeed(std::uint64_t seed, size_t k) {
  return seed ^ (0x9e3779b97f4a7c15ull * (static_cast<std::uint64_t>(k) + 1));
}

// The simulator as a source: renders frames along a trajectory at the depth imager's rate, each
// with the IMU samples (the profile's, in the camera's axes) measured since the frame before.
class SimulatorSource : public FrameSource {
 public:
  SimulatorSource(const Renderer& renderer, const Trajectory& trajectory, std::uint64_t seed,
                  size_t max_frames = 0 /* 0: the whole trajectory */, const StreamTiming& timing = {});
  CameraModel camera() const override { return renderer_.colour_camera(); }
  std::optional<double> depth_noise_at_1m() const override { return renderer_.options().profile.depth.NoiseAt1m(); }
  // The turn-on bias this run's IMU drew (ground truth, for scoring and tests; never the SLAM's).
  const ImuBias& imu_turn_on_bias() const { return imu_bias_; }
  // Every IMU sample of the walk, as the frames hand them out (the dataset export writes them).
  const std::vector<ImuSample>& imu() const { return imu_; }
  std::optional<SourceFrame> Next() override;
  size_t size() const override { return count_; }
  // The full rendering of the last frame (raw depth, exact depth, both label images).
  const RenderedFrame& last() const { return last_; }

 private:
  const Renderer& renderer_;
  const Trajectory& trajectory_;
  std::uint64_t seed_;
  size_t count_;
  StreamTiming timing_;
  Rng timing_rng_;
  std::int64_t last_reported_ns_ = std::numeric_limits<std::int64_t>::min();
  size_t next_ = 0;
  RenderedFrame last_;
  std::vector<ImuSample> imu_;  // the whole walk's, measured once
  ImuBias imu_bias_;
  size_t imu_next_ = 0;
};

// Reads a depth PNG (16-bit) into metres (0 = invalid -> NaN) and an 8-bit colour image;
// throw InputError naming the file when it is missing, unreadable or not the camera's size.
Image<float> ReadDepthPng(const std::string& path, double depth_factor, const CameraModel& camera);
Image<Rgb8> ReadColourPng(const std::string& path, const CameraModel& camera);

}  // namespace bimslam::sim

// Writes a simulated sequence as an ordinary RGB-D dataset that any SLAM system can read:
//
//   rgb/T.png, depth/T.png   colour and depth registered to it (16-bit, 5000 per metre, as TUM)
//   rgb.txt, depth.txt, associations.txt, groundtruth.txt (colour camera in the BIM frame)
//   depth_gt/T.tiff          exact depth along the colour camera's rays (32-bit float, metres)
//   depth_raw/T.png          the depth imager's own view (16-bit, millimetres)
//   labels/T.png             instance ids of the colour pixels (16-bit), legend in labels.json
//   imu.txt                  timestamp gx gy gz ax ay az (depth camera frame)
//   calibration.yaml         intrinsics, depth factor, baseline, frame rate, extrinsics
//   orbslam3_rgbd.yaml       the same as an ORB-SLAM3 V1.0 RGB-D settings file, complete as
//                            its Settings class requires it (File.version "1.0")
//   bim.json, as_built.json, scene.glb   the as-planned prior, how it was built, the scene
//
// T is the timestamp in seconds with 6 decimals. The folder is written beside its final name and
// renamed when complete; an existing non-empty folder is never touched.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "bimslam/sim/renderer.h"
#include "bimslam/sim/frame_source.h"

namespace bimslam::sim {

struct ExportSummary {
  size_t frames = 0;
  size_t imu_samples = 0;
  double seconds = 0.0;  // wall time
};

// progress(frames written, frames in all) after every frame.
using ExportProgress = std::function<void(size_t, size_t)>;

// The frames of one run of a simulated scenario: the sensor, the run's noise seed, the stream's
// timing and the rendering's motion blur. The export holds exactly the frames and IMU samples a
// SimulatorSource with these settings gives the SLAM in a run.
struct ExportSettings {
  SensorProfile sensor = NamedProfile("d435i-640");
  std::uint64_t seed = 1;
  StreamTiming timing;
  int motion_blur_samples = 1;
};

// Throws InputError naming the folder when it exists and is not empty or cannot be written.
ExportSummary ExportDataset(const scenes::Scene& scene, const Trajectory& trajectory, const ExportSettings& settings,
                            const EmbreeDevice& device, const WorkerPool& pool, const std::string& folder,
                            size_t max_frames, const ExportProgress& progress = {});

// The sequence's frame rate as the settings files give it (whole frames per second).
int SequenceFps(const SensorProfile& profile);

// ORB extractor settings written into orbslam3_rgbd.yaml (ORB-SLAM3's own RealSense example's).
struct OrbExtractorSettings {
  int features = 1250;
  double scale_factor = 1.2;
  int levels = 8;
  int ini_fast = 20;
  int min_fast = 7;
};

// The text of orbslam3_rgbd.yaml (OpenCV FileStorage YAML, starting with %YAML:1.0).
std::string OrbSlam3RgbdYaml(const SensorProfile& profile, const OrbExtractorSettings& orb = {});

// Depth factor of the exported depth PNGs (TUM's convention).
inline constexpr double kExportDepthFactor = 5000.0;

}  // namespace bimslam::sim

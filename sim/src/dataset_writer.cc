#include "bimslam/sim/dataset_writer.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/gltf_io.h"
#include "bimslam/sim/frame_source.h"

namespace bimslam::sim {
namespace {

namespace fs = std::filesystem;

std::string Stamp(std::int64_t t_ns) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6f", t_ns * 1e-9);
  return buffer;
}

void Write(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw InputError(path.string(), "cannot be written");
}

cv::Mat DepthPng(const Image<float>& depth, double units_per_metre) {
  cv::Mat m(depth.height(), depth.width(), CV_16UC1);
  for (int v = 0; v < depth.height(); ++v) {
    for (int u = 0; u < depth.width(); ++u) {
      const float z = depth(u, v);
      const double value = std::isnan(z) ? 0.0 : std::round(z * units_per_metre);
      m.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::clamp(value, 0.0, 65535.0));
    }
  }
  return m;
}

std::string CalibrationYaml(const SensorProfile& p) {
  char b[2048];
  const DepthImagerProfile& d = p.depth;
  const ColourCameraProfile& c = p.colour;
  std::snprintf(b, sizeof(b),
                "# bimslam simulated %s\n"
                "colour: {width: %d, height: %d, fx: %.17g, fy: %.17g, cx: %.17g, cy: %.17g}\n"
                "depth_imager: {width: %d, height: %d, fx: %.17g, fy: %.17g, cx: %.17g, cy: %.17g}\n"
                "baseline_m: %.17g\n"
                "disparity_sigma_px: %.17g   # RMS disparity noise: sigma_z = sigma / (fx_depth baseline) z^2\n"
                "depth_factor: %.17g   # exported depth PNG units per metre (registered to colour)\n"
                "depth_raw_factor: 1000  # depth_raw PNG units per metre\n"
                "fps: %d   # frames per second of the sequence (the depth imager's rate)\n"
                "T_depth_colour: {translation: [%.17g, %.17g, %.17g], rotation_xyzw: [0, 0, 0, 1]}\n"
                "imu_frame: depth\n",
                p.name.c_str(), c.width, c.height, c.fx, c.fy, c.cx, c.cy, d.width, d.height, d.fx, d.fy, d.cx, d.cy,
                d.baseline_m, d.subpixel_sigma_px, kExportDepthFactor, SequenceFps(p), c.t_depth_colour.x(),
                c.t_depth_colour.y(), c.t_depth_colour.z());
  return b;
}

}  // namespace

int SequenceFps(const SensorProfile& profile) { return static_cast<int>(std::lround(profile.depth.rate_hz)); }

// ORB-SLAM3 V1.0 reads a settings file with File.version "1.0" through its Settings class, which
// aborts on the first required key it misses: the viewer's keys are required even when it runs
// without its viewer. Integers must be written as integers and reals may be either.
std::string OrbSlam3RgbdYaml(const SensorProfile& p, const OrbExtractorSettings& orb) {
  char b[4096];
  const ColourCameraProfile& c = p.colour;
  std::snprintf(b, sizeof(b),
                "%%YAML:1.0\n"
                "# ORB-SLAM3 RGB-D settings for a bimslam simulated sequence (File.version 1.0)\n"
                "File.version: \"1.0\"\n"
                "Camera.type: \"PinHole\"\n"
                "Camera1.fx: %.6f\nCamera1.fy: %.6f\nCamera1.cx: %.6f\nCamera1.cy: %.6f\n"
                "Camera1.k1: 0.0\nCamera1.k2: 0.0\nCamera1.p1: 0.0\nCamera1.p2: 0.0\n"
                "Camera.width: %d\nCamera.height: %d\nCamera.fps: %d\nCamera.RGB: 1\n"
                "Stereo.ThDepth: 40.0\nStereo.b: %.6f\nRGBD.DepthMapFactor: %.1f\n"
                "ORBextractor.nFeatures: %d\nORBextractor.scaleFactor: %.6f\nORBextractor.nLevels: %d\n"
                "ORBextractor.iniThFAST: %d\nORBextractor.minThFAST: %d\n"
                "Viewer.KeyFrameSize: 0.05\nViewer.KeyFrameLineWidth: 1.0\nViewer.GraphLineWidth: 0.9\n"
                "Viewer.PointSize: 2.0\nViewer.CameraSize: 0.08\nViewer.CameraLineWidth: 3.0\n"
                "Viewer.ViewpointX: 0.0\nViewer.ViewpointY: -0.7\nViewer.ViewpointZ: -1.8\n"
                "Viewer.ViewpointF: 500.0\n",
                c.fx, c.fy, c.cx, c.cy, c.width, c.height, SequenceFps(p), p.depth.baseline_m, kExportDepthFactor,
                orb.features, orb.scale_factor, orb.levels, orb.ini_fast, orb.min_fast);
  return b;
}

ExportSummary ExportDataset(const scenes::Scene& scene, const Trajectory& trajectory, const ExportSettings& settings,
                            const EmbreeDevice& device, const WorkerPool& pool, const std::string& folder,
                            size_t max_frames, const ExportProgress& progress) {
  const auto started = std::chrono::steady_clock::now();
  const fs::path target(folder);
  std::error_code ec;
  if (fs::exists(target) && !(fs::is_directory(target) && fs::is_empty(target))) {
    throw InputError(folder, "exists and is not empty; choose a new folder");
  }
  const fs::path work = target.string() + ".partial";
  fs::remove_all(work, ec);
  for (const char* sub : {"rgb", "depth", "depth_gt", "depth_raw", "labels"}) {
    if (!fs::create_directories(work / sub, ec) && ec) throw InputError(folder, "cannot be created: " + ec.message());
  }
  try {
    RenderOptions options;
    options.profile = settings.sensor;
    options.motion_blur_samples = settings.motion_blur_samples;
    const Renderer renderer(scene, options, device, pool);
    SimulatorSource source(renderer, trajectory, settings.seed, max_frames, settings.timing);
    std::ofstream rgb(work / "rgb.txt"), depth(work / "depth.txt"), assoc(work / "associations.txt"),
        truth(work / "groundtruth.txt");
    rgb << "# color images\n# timestamp filename\n";
    depth << "# depth maps (registered to colour, " << kExportDepthFactor << " per metre)\n# timestamp filename\n";
    truth << "# colour camera in the BIM frame\n# timestamp tx ty tz qx qy qz qw\n";
    std::map<std::uint32_t, nlohmann::json> legend;
    ExportSummary summary;
    StampedTrajectory poses;
    while (auto frame = source.Next()) {
      const RenderedFrame& f = source.last();
      const std::string t = Stamp(frame->frame.t_ns);  // the reported (jittered) time
      cv::Mat colour(f.colour.height(), f.colour.width(), CV_8UC3);
      for (int v = 0; v < f.colour.height(); ++v) {
        for (int u = 0; u < f.colour.width(); ++u) {
          const Rgb8& p = f.colour(u, v);
          colour.at<cv::Vec3b>(v, u) = cv::Vec3b(p.b, p.g, p.r);
        }
      }
      Write(work / "rgb" / (t + ".png"), colour);
      Write(work / "depth" / (t + ".png"), DepthPng(f.depth_aligned, kExportDepthFactor));
      Write(work / "depth_raw" / (t + ".png"), DepthPng(f.depth, 1000.0));
      cv::Mat gt(f.depth_aligned_gt.height(), f.depth_aligned_gt.width(), CV_32FC1,
                 const_cast<float*>(f.depth_aligned_gt.data()));
      Write(work / "depth_gt" / (t + ".tiff"), gt);
      cv::Mat labels(f.colour.height(), f.colour.width(), CV_16UC1);
      for (int v = 0; v < f.colour.height(); ++v) {
        for (int u = 0; u < f.colour.width(); ++u) {
          const std::uint32_t id = f.labels_colour.instance(u, v);
          labels.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::min<std::uint32_t>(id, 65535));
          if (id && !legend.count(id)) {
            const int wall = f.labels_colour.wall_index(u, v);
            legend[id] = {{"class", ToString(f.labels_colour.semantic(u, v))},
                          {"bim_wall", wall >= 0 ? scene.plan.walls[wall].id : ""}};
          }
        }
      }
      Write(work / "labels" / (t + ".png"), labels);
      rgb << t << " rgb/" << t << ".png\n";
      depth << t << " depth/" << t << ".png\n";
      assoc << t << " rgb/" << t << ".png " << t << " depth/" << t << ".png\n";
      poses.push_back({frame->frame.t_ns, *frame->T_w_c});
      ++summary.frames;
      if (progress) progress(summary.frames, source.size());
    }
    FormatTumTrajectory(truth, poses);
    // The samples the run's SLAM gets (SimulatorSource's, one draw of the IMU per run), up to the
    // last frame.
    const std::vector<ImuSample>& imu = source.imu();
    std::ofstream imu_out(work / "imu.txt");
    imu_out << "# timestamp gx gy gz ax ay az (rad/s, m/s^2, depth camera frame)\n";
    char line[256];
    const std::int64_t last_ns = poses.empty() ? 0 : poses.back().t_ns;
    for (const ImuSample& s : imu) {
      if (s.t_ns > last_ns) break;
      std::snprintf(line, sizeof(line), "%s %.9f %.9f %.9f %.9f %.9f %.9f\n", FormatNsAsSeconds(s.t_ns).c_str(),
                    s.gyro.x(), s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
      imu_out << line;
      ++summary.imu_samples;
    }
    nlohmann::json legend_json = nlohmann::json::object();
    for (const auto& [id, entry] : legend) legend_json[std::to_string(id)] = entry;
    std::ofstream(work / "labels.json") << legend_json.dump(2) << "\n";
    std::ofstream(work / "calibration.yaml") << CalibrationYaml(settings.sensor);
    std::ofstream(work / "orbslam3_rgbd.yaml") << OrbSlam3RgbdYaml(settings.sensor);
    bim::SaveJson((work / "bim.json").string(), scene.plan);
    nlohmann::json built = nlohmann::json::array();
    for (const scenes::WallBuild& b : scene.walls) {
      built.push_back({{"bim_id", b.bim_id},
                       {"state", ToString(b.state)},
                       {"offset_m", b.offset_m},
                       {"angle_rad", b.angle_rad},
                       {"built_length_fraction", b.built_length_fraction},
                       {"built_height_fraction", b.built_height_fraction},
                       {"studs_only", b.studs_only}});
    }
    std::ofstream(work / "as_built.json")
        << nlohmann::json{{"stage", ToString(scene.stage)}, {"walls", built}}.dump(2) << "\n";
    scenes::SaveGlb((work / "scene.glb").string(), scene);
    for (std::ofstream* s : {&rgb, &depth, &assoc, &truth, &imu_out}) {
      s->close();
      if (!*s) throw InputError(folder, "writing failed (disk full?)");
    }
    fs::remove(target, ec);  // an empty folder of that name may stand in the way
    fs::rename(work, target, ec);
    if (ec) throw InputError(folder, "cannot be created: " + ec.message());
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return summary;
  } catch (...) {
    fs::remove_all(work, ec);
    throw;
  }
}

}  // namespace bimslam::sim

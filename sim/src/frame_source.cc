#include "bimslam/sim/frame_source.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::sim {
namespace {

// The recordings' cameras are all 640 x 480.
CameraModel Pinhole(double fx, double fy, double cx, double cy, const std::array<double, 5>& k = {0, 0, 0, 0, 0}) {
  return CameraModel::Pinhole(640, 480, fx, fy, cx, cy, k);
}

struct Stamped {
  std::int64_t t_ns;
  std::string file;
};

// "timestamp filename" lines; '#' comments allowed; timestamps must increase.
std::vector<Stamped> ReadList(const std::string& path) {
  std::istringstream in(ReadFileBytes(path));
  std::vector<Stamped> list;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream fields(line);
    std::string stamp, file;
    fields >> stamp >> file;
    Stamped s;
    if (file.empty() || !ParseSecondsToNs(stamp, &s.t_ns)) {
      throw InputError(path, "expected 'timestamp filename'", number);
    }
    if (!list.empty() && s.t_ns <= list.back().t_ns) {
      throw InputError(
          path, "timestamps must increase (" + stamp + " after " + FormatNsAsSeconds(list.back().t_ns) + ")", number);
    }
    s.file = file;
    list.push_back(s);
  }
  if (list.empty()) throw InputError(path, "lists no images");
  return list;
}

// Index of the entry nearest to t within max_ns, or -1.
template <typename T, typename Time>
long Nearest(const std::vector<T>& sorted, std::int64_t t, std::int64_t max_ns, Time time_of) {
  const auto it =
      std::lower_bound(sorted.begin(), sorted.end(), t, [&](const T& e, std::int64_t x) { return time_of(e) < x; });
  long best = -1;
  std::int64_t best_gap = max_ns + 1;
  for (auto c : {it, it == sorted.begin() ? it : std::prev(it)}) {
    if (c == sorted.end()) continue;
    const std::int64_t gap = std::llabs(time_of(*c) - t);
    if (gap < best_gap) {
      best_gap = gap;
      best = static_cast<long>(c - sorted.begin());
    }
  }
  return best;
}

std::string Join(const std::string& folder, const std::string& file) {
  return (std::filesystem::path(folder) / file).string();
}

}  // namespace

std::vector<std::string> CameraPresetNames() { return {"tum-fr1", "tum-fr2", "tum-fr3", "icl-nuim", "d435i"}; }

CameraModel CameraPreset(const std::string& name) {
  // TUM RGB-D calibrations as published with the benchmark (Sturm et al., IROS 2012).
  if (name == "tum-fr1") return Pinhole(517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  if (name == "tum-fr2") return Pinhole(520.9, 521.0, 325.1, 249.7, {0.2312, -0.7849, -0.0033, -0.0001, 0.9172});
  if (name == "tum-fr3") return Pinhole(535.4, 539.2, 320.1, 247.6);
  // ICL-NUIM (Handa et al., ICRA 2014): |fy| as stored in the y-down images.
  if (name == "icl-nuim") return Pinhole(481.20, 480.0, 319.5, 239.5);
  if (name == "d435i") return Pinhole(615.0, 615.0, 319.5, 239.5);
  std::string known;
  for (const std::string& n : CameraPresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("--camera", "unknown camera preset '" + name + "' (known: " + known + ")");
}

double CameraPresetDepthNoise(const std::string& name) {
  CameraPreset(name);  // rejects unknown names with the list of known ones
  return NamedProfile(name == "d435i" ? "d435i-640" : "kinect-v1").depth.NoiseAt1m();
}

double CameraPresetDepthFactor(const std::string& name) {
  CameraPreset(name);  // rejects unknown names with the list of known ones
  return name == "tum-fr2" ? 5208.0 : 5000.0;
}

Image<float> ReadDepthPng(const std::string& path, double depth_factor, const CameraModel& camera) {
  if (!std::filesystem::exists(path)) throw InputError(path, "missing depth image");
  const cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty()) throw InputError(path, "cannot be read as an image (corrupt?)");
  if (m.type() != CV_16UC1) throw InputError(path, "depth must be a 16-bit single-channel PNG");
  if (m.cols != camera.width || m.rows != camera.height) {
    throw InputError(path, "is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + ", the camera is " +
                               std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  Image<float> depth(m.cols, m.rows);
  for (int v = 0; v < m.rows; ++v) {
    const auto* row = m.ptr<std::uint16_t>(v);
    for (int u = 0; u < m.cols; ++u) {
      depth(u, v) = row[u] == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(row[u] / depth_factor);
    }
  }
  return depth;
}

Image<Rgb8> ReadColourPng(const std::string& path, const CameraModel& camera) {
  if (!std::filesystem::exists(path)) throw InputError(path, "missing colour image");
  const cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
  if (m.empty()) throw InputError(path, "cannot be read as an image (corrupt?)");
  if (m.cols != camera.width || m.rows != camera.height) {
    throw InputError(path, "is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + ", the camera is " +
                               std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  Image<Rgb8> colour(m.cols, m.rows);
  for (int v = 0; v < m.rows; ++v) {
    const auto* row = m.ptr<cv::Vec3b>(v);
    for (int u = 0; u < m.cols; ++u) colour(u, v) = {row[u][2], row[u][1], row[u][0]};  // BGR
  }
  return colour;
}

TumSource::TumSource(const std::string& folder, const CameraModel& camera, double depth_factor, double max_difference_s,
                     std::optional<double> depth_noise_at_1m)
    : folder_(folder), camera_(camera), depth_factor_(depth_factor), depth_noise_at_1m_(depth_noise_at_1m) {
  const auto rgb = ReadList(Join(folder, "rgb.txt"));
  const auto depth = ReadList(Join(folder, "depth.txt"));
  StampedTrajectory truth;
  const std::string gt_path = Join(folder, "groundtruth.txt");
  if (std::filesystem::exists(gt_path)) truth = ReadTumTrajectory(gt_path);
  const auto max_ns = static_cast<std::int64_t>(std::llround(max_difference_s * 1e9));
  for (const Stamped& c : rgb) {
    const long d = Nearest(depth, c.t_ns, max_ns, [](const Stamped& s) { return s.t_ns; });
    if (d < 0) continue;
    Pair pair{c.t_ns, c.file, depth[d].file, std::nullopt};
    const long g = Nearest(truth, c.t_ns, max_ns, [](const StampedPose& s) { return s.t_ns; });
    if (g >= 0) pair.T_w_c = truth[g].T_w_c;
    pairs_.push_back(pair);
  }
  if (pairs_.empty()) throw InputError(folder, "no colour image has a depth image within the time limit");
}

std::optional<SourceFrame> TumSource::Next() {
  if (next_ >= pairs_.size()) return std::nullopt;
  const Pair& p = pairs_[next_++];
  SourceFrame f;
  f.frame.t_ns = p.t_ns;
  f.frame.colour = ReadColourPng(Join(folder_, p.rgb), camera_);
  f.frame.depth = ReadDepthPng(Join(folder_, p.depth), depth_factor_, camera_);
  f.T_w_c = p.T_w_c;
  return f;
}

IclSource::IclSource(const std::string& folder, bool reflect_y) : folder_(folder), camera_(CameraPreset("icl-nuim")) {
  const std::string assoc_path = Join(folder, "associations.txt");
  std::istringstream in(ReadFileBytes(assoc_path));
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    std::istringstream fields(line);
    Entry e;
    int rgb_index = -1;
    if (!(fields >> e.index >> e.depth >> rgb_index >> e.rgb) || rgb_index != e.index) {
      throw InputError(assoc_path, "expected 'index depth/N.png index rgb/N.png'", number);
    }
    if (!entries_.empty() && e.index <= entries_.back().index) {
      throw InputError(assoc_path, "frame indices must increase", number);
    }
    entries_.push_back(e);
  }
  if (entries_.empty()) throw InputError(assoc_path, "lists no frames");
  // Ground truth: "timestamp" = frame index.
  const std::string gt_path = Join(folder, "groundtruth.txt");
  if (std::filesystem::exists(gt_path)) {
    const Eigen::Matrix3d S = Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
    for (const StampedPose& p : ReadTumTrajectory(gt_path)) {
      const std::int64_t index = p.t_ns / 1000000000;
      for (Entry& e : entries_) {
        if (e.index != index) continue;
        e.T_w_c = reflect_y ? Pose(S * p.T_w_c.rotation() * S, S * p.T_w_c.translation()) : p.T_w_c;
      }
    }
  }
}

std::optional<SourceFrame> IclSource::Next() {
  if (next_ >= entries_.size()) return std::nullopt;
  const Entry& e = entries_[next_++];
  SourceFrame f;
  f.frame.t_ns = static_cast<std::int64_t>(e.index) * 1000000000 / 30;  // 30 Hz
  f.frame.colour = ReadColourPng(Join(folder_, e.rgb), camera_);
  f.frame.depth = ReadDepthPng(Join(folder_, e.depth), 5000.0, camera_);
  f.T_w_c = e.T_w_c;
  return f;
}

std::vector<std::string> StreamTiming::Validate() const {
  std::vector<std::string> problems;
  if (!(jitter_sigma_s >= 0.0 && jitter_sigma_s < 0.005)) problems.push_back("jitter_sigma_s must be in [0, 5 ms)");
  if (!(drop_probability >= 0.0 && drop_probability < 1.0)) problems.push_back("drop_probability must be in [0, 1)");
  return problems;
}

SimulatorSource::SimulatorSource(const Renderer& renderer, const Trajectory& trajectory, std::uint64_t seed,
                                 size_t max_frames, const StreamTiming& timing)
    : renderer_(renderer),
      trajectory_(trajectory),
      seed_(seed),
      timing_(timing),
      timing_rng_(seed ^ 0x7f4a7c159e3779b9ull) {
  const auto problems = timing.Validate();
  if (!problems.empty()) throw InputError("stream timing", problems.front());
  const double rate = renderer.options().profile.depth.rate_hz;
  const auto frames = static_cast<size_t>(std::floor((trajectory.end_ns() - trajectory.start_ns()) * 1e-9 * rate)) + 1;
  count_ = max_frames > 0 ? std::min(max_frames, frames) : frames;
  Rng imu_rng(seed ^ 0x2545f4914f6cdd1dull);
  Rng bias_rng = imu_rng;  // SimulateImu draws the turn-on bias first: the same draws
  imu_bias_ = DrawTurnOnBias(renderer.options().profile.imu, bias_rng);
  imu_ = SimulateImu(trajectory, renderer.options().profile.imu, imu_rng, timing.jitter_sigma_s);
}

std::optional<SourceFrame> SimulatorSource::Next() {
  const double rate = renderer_.options().profile.depth.rate_hz;
  while (next_ < count_) {
    const size_t k = next_++;
    // Drawn for every frame whatever happens to it, so a drop does not shift later jitter.
    const double drop = UniformUnit(timing_rng_);
    const double jitter = timing_.jitter_sigma_s * StandardNormal(timing_rng_);
    if (k > 0 && drop < timing_.drop_probability) continue;  // the first frame always arrives
    const std::int64_t capture = trajectory_.start_ns() + static_cast<std::int64_t>(std::llround(k * 1e9 / rate));
    // Into last_, whose images are reused from frame to frame.
    renderer_.Render([this](std::int64_t at) { return trajectory_.PoseAt(at); }, capture, FrameNoiseSeed(seed_, k),
                     last_);
    SourceFrame f;
    f.frame = last_.ToRgbdFrame();
    // Reported time: capture plus jitter, kept increasing (jitter is far below the period) and
    // not before the walk starts.
    f.frame.t_ns = std::max({capture + static_cast<std::int64_t>(std::llround(jitter * 1e9)), last_reported_ns_ + 1,
                             trajectory_.start_ns()});
    last_reported_ns_ = f.frame.t_ns;
    // The samples since the last delivered frame (a dropped frame's go to the next one).
    for (; imu_next_ < imu_.size() && imu_[imu_next_].t_ns <= f.frame.t_ns; ++imu_next_)
      f.frame.imu.push_back(imu_[imu_next_]);
    f.T_w_c = last_.T_w_colour;
    return f;
  }
  return std::nullopt;
}

}  // namespace bimslam::sim

#include "bimslam/bench/peers.h"
#include "bimslam/bench/slam_mode.h"

#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/odometry/Odometry.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include <cmath>

#include "bimslam/core/input_error.h"

namespace bimslam::bench {
namespace {

// Depth beyond this is not used by either peer (both libraries' usual working range).
constexpr double kMaxDepth = 4.0;

class Open3dOdometry : public Peer {
 public:
  explicit Open3dOdometry(const CameraModel& c) : intrinsic_(c.width, c.height, c.fx, c.fy, c.cx, c.cy) {}
  std::string name() const override { return "open3d-odometry"; }

  std::optional<Pose> Track(const RgbdFrame& frame) override {
    auto current = ToRgbd(frame);
    if (!previous_) {
      previous_ = current;
      return pose_;
    }
    open3d::pipelines::odometry::OdometryOption option;
    option.depth_max_ = kMaxDepth;
    // Source = this frame, target = the previous one: the result maps this frame's points into
    // the previous frame, i.e. T_previous_current.
    const auto [ok, T, information] = open3d::pipelines::odometry::ComputeRGBDOdometry(
        *current, *previous_, intrinsic_, velocity_.Matrix(),
        open3d::pipelines::odometry::RGBDOdometryJacobianFromHybridTerm(), option);
    (void)information;
    if (!ok) return std::nullopt;
    const Pose step(Eigen::Matrix3d(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>());
    pose_ = pose_ * step;
    velocity_ = step;
    previous_ = current;
    return pose_;
  }

 private:
  std::shared_ptr<open3d::geometry::RGBDImage> ToRgbd(const RgbdFrame& f) const {
    open3d::geometry::Image colour, depth;
    colour.Prepare(f.colour.width(), f.colour.height(), 3, 1);
    std::memcpy(colour.data_.data(), f.colour.data(), colour.data_.size());
    depth.Prepare(f.depth.width(), f.depth.height(), 1, 2);
    auto* mm = reinterpret_cast<std::uint16_t*>(depth.data_.data());
    for (int i = 0; i < f.depth.width() * f.depth.height(); ++i) {
      const float z = f.depth.data()[i];
      mm[i] = std::isnan(z) ? 0 : static_cast<std::uint16_t>(std::clamp(std::lround(z * 1000.0), 0L, 65535L));
    }
    return open3d::geometry::RGBDImage::CreateFromColorAndDepth(colour, depth, 1000.0, kMaxDepth, true);
  }

  open3d::camera::PinholeCameraIntrinsic intrinsic_;
  std::shared_ptr<open3d::geometry::RGBDImage> previous_;
  Pose pose_, velocity_;
};

class OpenCvOdometry : public Peer {
 public:
  explicit OpenCvOdometry(const CameraModel& c) {
    const cv::Mat K = (cv::Mat_<float>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    odometry_ = cv::rgbd::RgbdICPOdometry::create(K, 0.2f, static_cast<float>(kMaxDepth));
  }
  std::string name() const override { return "opencv-odometry"; }

  std::optional<Pose> Track(const RgbdFrame& frame) override {
    cv::Mat rgb(frame.colour.height(), frame.colour.width(), CV_8UC3, const_cast<Rgb8*>(frame.colour.data()));
    cv::Mat grey;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    cv::Mat depth =
        cv::Mat(frame.depth.height(), frame.depth.width(), CV_32FC1, const_cast<float*>(frame.depth.data())).clone();
    if (previous_grey_.empty()) {
      previous_grey_ = grey;
      previous_depth_ = depth;
      return pose_;
    }
    // Source = this frame, destination = the previous one: Rt maps this frame's points into the
    // previous frame (dst_p = Rt * src_p), i.e. T_previous_current.
    cv::Mat Rt;
    cv::Mat init(4, 4, CV_64FC1);
    const Eigen::Matrix4d guess = velocity_.Matrix();
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) init.at<double>(r, k) = guess(r, k);
    }
    const bool ok = odometry_->compute(grey, depth, cv::Mat(), previous_grey_, previous_depth_, cv::Mat(), Rt, init);
    if (!ok || Rt.empty()) return std::nullopt;
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) R(r, k) = Rt.at<double>(r, k);
      t(r) = Rt.at<double>(r, 3);
    }
    const Pose step(R, t);
    pose_ = pose_ * step;
    velocity_ = step;
    previous_grey_ = grey;
    previous_depth_ = depth;
    return pose_;
  }

 private:
  cv::Ptr<cv::rgbd::RgbdICPOdometry> odometry_;
  cv::Mat previous_grey_, previous_depth_;
  Pose pose_, velocity_;
};

}  // namespace

std::vector<std::string> PeerNames() { return {"open3d-odometry", "opencv-odometry"}; }
std::vector<std::string> ModeNames() { return {"orb", "walls", "bim"}; }

std::unique_ptr<SlamMode> MakeSlamMode(const std::string& name, const CameraModel& camera,
                                       const slam::SystemOptions& slam_options, const bim::Model* prior) {
  if (name == "orb") {
    slam::SystemOptions o = slam_options;
    o.walls.enabled = false;
    return std::make_unique<SlamMode>(name, o, camera);
  }
  if (name == "walls" || name == "bim") {
    slam::SystemOptions o = slam_options;
    o.walls.enabled = true;
    o.bim.enabled = name == "bim";
    if (o.bim.enabled && !prior) throw InputError("--mode", "the bim mode needs a BIM prior (a simulated scenario)");
    if (o.bim.enabled && o.bim.init_walls.size() != 2) {
      throw InputError("init_walls", "the bim mode needs two perpendicular BIM walls named for the initial alignment");
    }
    auto mode = std::make_unique<SlamMode>(name, o, camera);
    if (o.bim.enabled) mode->SetBimPrior(*prior);
    return mode;
  }
  return nullptr;
}

std::unique_ptr<Peer> MakePeer(const std::string& name, const CameraModel& camera,
                               const slam::SystemOptions& slam_options, const bim::Model* prior,
                               const SlamMode** slam_mode) {
  std::unique_ptr<SlamMode> mode = MakeSlamMode(name, camera, slam_options, prior);
  if (slam_mode) *slam_mode = mode.get();
  if (mode) return mode;
  if (name == "open3d-odometry") return std::make_unique<Open3dOdometry>(camera);
  if (name == "opencv-odometry") return std::make_unique<OpenCvOdometry>(camera);
  if (name.rfind("external:", 0) == 0) {
    // A batch peer: it needs the whole sequence exported first (external_peer.h), not frames.
    throw InputError("--mode", "'" + name +
                                   "' is an external program: it runs on scenarios (bimslam run), "
                                   "not frame by frame");
  }
  std::string known;
  for (const std::string& n : ModeNames()) known += (known.empty() ? "" : ", ") + n;
  for (const std::string& n : PeerNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("--mode", "unknown mode '" + name + "' (available: " + known +
                                 ", and external:NAME for a peer file NAME.yaml in scenarios/peers)");
}

}  // namespace bimslam::bench

#include "frontend/depth_odometry.h"

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>

#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

namespace bimslam::slam {
namespace {

// Planes fitted to 16x16-pixel cells of a depth image (metres): a cell is a plane when the
// spread across the fit is within twice the depth noise at that range and its normal is known
// to 0.15 rad (sigma_n ~ sqrt(spread across / (N spread along))). Its weight is the area seen,
// ~ count z^2 (pixels grow with range).
struct CellPlane {
  Eigen::Vector3d normal, centroid;
  double weight;
};

std::vector<CellPlane> CellPlanes(const cv::Mat& depth, double fx, double fy, double cx, double cy,
                                  double noise_at_1m) {
  constexpr int kCell = 16;
  std::vector<CellPlane> cells;
  for (int v0 = 0; v0 + kCell <= depth.rows; v0 += kCell) {
    for (int u0 = 0; u0 + kCell <= depth.cols; u0 += kCell) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      int count = 0;
      for (int v = v0; v < v0 + kCell; ++v) {
        const float* row = depth.ptr<float>(v);
        for (int u = u0; u < u0 + kCell; ++u) {
          const double z = row[u];
          if (!(z > 0.0) || !std::isfinite(z)) continue;
          const Eigen::Vector3d p((u - cx) * z / fx, (v - cy) * z / fy, z);
          mean += p;
          scatter += p * p.transpose();
          ++count;
        }
      }
      if (count < kCell * kCell / 2) continue;
      mean /= count;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter / count - mean * mean.transpose());
      const double z = mean.z(), band = 2.0 * noise_at_1m * z * z;
      const double across = std::max(eig.eigenvalues()(0), 0.0), along = eig.eigenvalues()(1);
      if (across > band * band || !(along > 0.0) || across / (count * along) > 0.15 * 0.15) continue;
      cells.push_back({eig.eigenvectors().col(0), mean, count * z * z});
    }
  }
  return cells;
}

// Whether the depth's surfaces fix a point-to-plane alignment in every direction (the geometric
// stability of ICP, Gelfand et al., 2003): translation is held only along the normals the view
// contains, so they must span all three directions (two non-parallel normals then also fix the
// rotation). The answer is the smallest eigenvalue of the cells' area-weighted normal scatter,
// sum(w n n^T) / sum(w): 0 for one wall or a bare corridor (no normal along it), ~0.1-0.3 for a
// corner with the floor in view; noisy normals (a few degrees' scatter) lift a degenerate view
// by only their variance, ~0.003.
double GeometricStability(const cv::Mat& depth, const cv::Mat& K, double noise_at_1m) {
  Eigen::Matrix3d scatter_n = Eigen::Matrix3d::Zero();
  double weight_sum = 0.0;
  for (const CellPlane& c :
       CellPlanes(depth, K.at<float>(0, 0), K.at<float>(1, 1), K.at<float>(0, 2), K.at<float>(1, 2), noise_at_1m)) {
    scatter_n += c.weight * c.normal * c.normal.transpose();
    weight_sum += c.weight;
  }
  if (!(weight_sum > 0.0)) return 0.0;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter_n / weight_sum);
  return std::max(0.0, eig.eigenvalues()(0));
}

}  // namespace

DepthOdometry::DepthOdometry(const CameraModel& camera, const DeadReckoningOptions& options) : options_(options) {
  // Work at a quarter of 848x480 (or half of 424x240): ICP's cost grows with the pixels while the
  // pose it gives from two walls and a floor hardly improves (the planes are what constrain it).
  while (camera.width / (2 * scale_) >= options.working_width_px) scale_ *= 2;
  const double s = 1.0 / scale_;
  // Pixel centres: u' = (u + 0.5) s - 0.5.
  K_ = (cv::Mat_<float>(3, 3) << camera.fx * s, 0, (camera.cx + 0.5) * s - 0.5, 0, camera.fy * s,
        (camera.cy + 0.5) * s - 0.5, 0, 0, 1);
  odometry_ = cv::rgbd::RgbdICPOdometry::create(K_, static_cast<float>(options_.min_depth_m),
                                                static_cast<float>(options_.max_depth_m));
  // All the working image's points, not OpenCV's default 7 %: at 212x120 they are few enough to
  // afford, and on bare walls the depth noise (centimetres at 3 m) averages out only over many.
  odometry_->setMaxPointsPart(1.0);
}

void DepthOdometry::Convert(const RgbdFrame& frame, cv::Mat* grey, cv::Mat* depth) const {
  const cv::Mat rgb(frame.colour.height(), frame.colour.width(), CV_8UC3, const_cast<Rgb8*>(frame.colour.data()));
  const cv::Mat z(frame.depth.height(), frame.depth.width(), CV_32FC1, const_cast<float*>(frame.depth.data()));
  cv::Mat g;
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
  if (scale_ == 1) {
    *grey = g;
    *depth = z.clone();
    return;
  }
  // Grey by area averaging; depth by picking one pixel per block (averaging would blend the
  // depths of the two sides of an edge into points on neither).
  cv::resize(g, *grey, cv::Size(g.cols / scale_, g.rows / scale_), 0, 0, cv::INTER_AREA);
  *depth = cv::Mat(grey->rows, grey->cols, CV_32FC1);
  for (int v = 0; v < depth->rows; ++v) {
    const float* in = z.ptr<float>(v * scale_ + scale_ / 2);
    float* out = depth->ptr<float>(v);
    for (int u = 0; u < depth->cols; ++u) out[u] = in[u * scale_ + scale_ / 2];
  }
}

void DepthOdometry::Push(const RgbdFrame& frame) {
  std::swap(previous_grey_, grey_);
  std::swap(previous_depth_, depth_);
  Convert(frame, &grey_, &depth_);
}

std::optional<Pose> DepthOdometry::Motion(const Pose& guess_T_current_previous) const {
  if (previous_grey_.empty() || grey_.empty()) return std::nullopt;
  if (GeometricStability(depth_, K_, options_.noise_at_1m) < options_.min_stability) return std::nullopt;
  // Source = this frame, destination = the previous one: Rt maps this frame's points into the
  // previous frame (dst_p = Rt * src_p), i.e. T_previous_current. From the guess first, then, if
  // that fails (a guess spoilt by a turn the camera stopped), from rest.
  cv::Mat Rt;
  bool solved = false;
  for (const Pose& start : {guess_T_current_previous, Pose()}) {
    const Eigen::Matrix4d guess = start.Inverse().Matrix();
    cv::Mat init(4, 4, CV_64FC1);
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) init.at<double>(r, k) = guess(r, k);
    }
    solved = odometry_->compute(grey_, depth_, cv::Mat(), previous_grey_, previous_depth_, cv::Mat(), Rt, init) &&
             !Rt.empty();
    if (solved) break;
  }
  if (!solved) return std::nullopt;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) R(r, k) = Rt.at<double>(r, k);
    t(r) = Rt.at<double>(r, 3);
  }
  if (!R.allFinite() || !t.allFinite()) return std::nullopt;
  const Pose T_previous_current(Eigen::Quaterniond(R).normalized(), t);
  if (T_previous_current.translation().norm() > options_.max_step_m ||
      Eigen::AngleAxisd(T_previous_current.quaternion()).angle() > options_.max_step_rad) {
    return std::nullopt;
  }
  return T_previous_current.Inverse();
}

std::optional<Eigen::Vector3d> UpFromLevelSurfaces(const RgbdFrame& frame, const CameraModel& camera,
                                                   const GravityOptions& options, const Eigen::Vector3d& prior_up_c,
                                                   double max_angle_deg, double* sigma_rad) {
  constexpr double kDegree = M_PI / 180.0;
  constexpr int kCell = 16;
  if (frame.depth.empty() || !(prior_up_c.norm() > 0.0)) return std::nullopt;
  const Eigen::Vector3d prior = prior_up_c.normalized();
  // Each cell's plane n.p = h from its inverse depth: a point p = z (x, y, 1) on it has
  // 1/z = (n / h).(x, y, 1), linear in the normalised image coordinates, and the sensor's depth
  // noise sigma_z = k z^2 is a noise of k on 1/z, the same everywhere: ordinary least squares is
  // then unbiased, where a total least squares on the 3D points would tilt the normal away from
  // the rays (the noise runs along them).
  std::vector<CellPlane> below;
  for (int v0 = 0; v0 + kCell <= frame.depth.height(); v0 += kCell) {
    for (int u0 = 0; u0 + kCell <= frame.depth.width(); u0 += kCell) {
      Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
      Eigen::Vector3d Atw = Eigen::Vector3d::Zero(), centroid = Eigen::Vector3d::Zero();
      double wtw = 0.0;
      int count = 0;
      for (int v = v0; v < v0 + kCell; ++v) {
        for (int u = u0; u < u0 + kCell; ++u) {
          const double z = frame.depth(u, v);
          if (!(z > 0.0) || !std::isfinite(z)) continue;
          const Eigen::Vector3d r((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
          AtA += r * r.transpose();
          Atw += r / z;
          wtw += 1.0 / (z * z);
          centroid += z * r;
          ++count;
        }
      }
      if (count < kCell * kCell / 2) continue;
      const Eigen::Vector3d g = AtA.ldlt().solve(Atw);
      const double rss = std::max(0.0, wtw - 2.0 * g.dot(Atw) + g.dot(AtA * g));
      if (!g.allFinite() || !(g.norm() > 0.0) || rss / count > 4.0 * options.noise_at_1m * options.noise_at_1m)
        continue;
      const Eigen::Vector3d n = -g.normalized();  // towards the camera
      const double drop = 1.0 / g.norm();         // the camera's distance from the plane
      const double z = centroid.z() / count;
      if (n.dot(prior) >= std::cos(max_angle_deg * kDegree) && drop >= options.min_drop_m) {
        below.push_back({n, centroid / count, count * z * z});
      }
    }
  }
  // The weighted mean normal, then again over the cells within max_spread_deg of it (three
  // rounds): a ramp or a sloped stack leaves the mean of the level surfaces.
  Eigen::Vector3d up = prior;
  double kept = 0.0;
  for (int round = 0; round < 4; ++round) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    kept = 0.0;
    for (const CellPlane& c : below) {
      if (round > 0 && c.normal.dot(up) < std::cos(options.max_spread_deg * kDegree)) continue;
      sum += c.weight * c.normal;
      kept += c.weight;
    }
    if (!(kept > 0.0)) return std::nullopt;
    up = sum.normalized();
  }
  double cells = 0.0, w = 0.0, w2_angle2 = 0.0;
  for (const CellPlane& c : below) {
    if (c.normal.dot(up) < std::cos(options.max_spread_deg * kDegree)) continue;
    ++cells;
    w += c.weight;
    w2_angle2 += c.weight * c.weight * c.normal.cross(up).squaredNorm();
  }
  if (cells < options.min_cells) return std::nullopt;
  if (sigma_rad) {
    // The weighted mean's variance from the cells' own deviations (the sandwich estimate,
    // sum w^2 d^2 / (sum w)^2: the far cells weigh more and scatter more), over two axes.
    const double per_axis = std::sqrt(0.5 * w2_angle2) / w;
    *sigma_rad = std::max(per_axis, options.level_sigma_floor_deg * kDegree);
  }
  return up;
}

}  // namespace bimslam::slam

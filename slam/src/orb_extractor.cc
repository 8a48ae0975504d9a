#include "bimslam/slam/orb_extractor.h"

#include "problems.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace bimslam::slam {
namespace {

constexpr int kPatchSize = 31;
constexpr int kHalfPatch = 15;
// Keypoints stay this far from a level's border, so that the rotated descriptor pattern
// (within 13 * sqrt(2) pixels) and the orientation patch fit.
constexpr int kEdge = 19;
constexpr int kFastCell = 30;  // pixels of a FAST detection cell at every level

// Orientation by the intensity centroid of the circular patch (Rosin's moments).
class CentroidAngle {
 public:
  // Half-width of the circular patch in each row.
  CentroidAngle() : u_max_(kHalfPatch + 1) {
    for (int v = 0; v <= kHalfPatch; ++v) {
      u_max_[v] = static_cast<int>(std::floor(std::sqrt(kHalfPatch * kHalfPatch + 0.5 - v * v)));
    }
  }

  double Degrees(const cv::Mat& image, const cv::Point2f& pt) const {
    const int cx = cvRound(pt.x), cy = cvRound(pt.y);
    const int step = static_cast<int>(image.step1());
    const std::uint8_t* centre = image.ptr<std::uint8_t>(cy) + cx;
    int m01 = 0, m10 = 0;
    for (int u = -kHalfPatch; u <= kHalfPatch; ++u) m10 += u * centre[u];
    for (int v = 1; v <= kHalfPatch; ++v) {
      int v_sum = 0;
      const int d = u_max_[v];
      for (int u = -d; u <= d; ++u) {
        const int below = centre[u + v * step], above = centre[u - v * step];
        v_sum += below - above;
        m10 += u * (below + above);
      }
      m01 += v * v_sum;
    }
    return cv::fastAtan2(static_cast<float>(m01), static_cast<float>(m10));
  }

 private:
  std::vector<int> u_max_;
};

// Round-robin over grid cells, strongest first in each cell: the n keypoints kept are spread
// over the whole image rather than piled on its most textured part.
std::vector<cv::KeyPoint> Spread(std::vector<cv::KeyPoint> kps, int n, cv::Rect area) {
  if (static_cast<int>(kps.size()) <= n) return kps;
  const double cell = std::max(4.0, std::sqrt(static_cast<double>(area.area()) / std::max(n, 1)));
  const int cols = std::max(1, static_cast<int>(std::ceil(area.width / cell)));
  const int rows = std::max(1, static_cast<int>(std::ceil(area.height / cell)));
  std::vector<std::vector<int>> cells(static_cast<size_t>(cols) * rows);
  for (int i = 0; i < static_cast<int>(kps.size()); ++i) {
    const int c = std::clamp(static_cast<int>((kps[i].pt.x - area.x) / cell), 0, cols - 1);
    const int r = std::clamp(static_cast<int>((kps[i].pt.y - area.y) / cell), 0, rows - 1);
    cells[static_cast<size_t>(r) * cols + c].push_back(i);
  }
  for (auto& c : cells) {
    std::stable_sort(c.begin(), c.end(), [&](int a, int b) { return kps[a].response > kps[b].response; });
  }
  std::vector<cv::KeyPoint> kept;
  kept.reserve(n);
  for (size_t rank = 0; static_cast<int>(kept.size()) < n; ++rank) {
    // Within one rank the stronger keypoints go first, so a cut mid-rank keeps the best.
    std::vector<int> round;
    for (const auto& c : cells) {
      if (rank < c.size()) round.push_back(c[rank]);
    }
    if (round.empty()) break;
    std::stable_sort(round.begin(), round.end(), [&](int a, int b) { return kps[a].response > kps[b].response; });
    for (int i : round) {
      if (static_cast<int>(kept.size()) >= n) break;
      kept.push_back(kps[i]);
    }
  }
  return kept;
}

// Depth at a corner on a silhouette is often the other surface's (flying pixels, the
// depth-to-colour registration's misalignment at edges), and such depth biases the motion. A
// keypoint whose neighbourhood jumps in depth by far more than the noise is used without depth.
bool OnDepthEdge(const Image<float>& depth, int u, int v, float z) {
  constexpr int kRadius = 2;
  const float jump = 0.03f + 0.02f * z * z;  // metres: several times the sensors' noise at z
  for (int dv = -kRadius; dv <= kRadius; ++dv) {
    const int y = v + dv;
    if (y < 0 || y >= depth.height()) continue;
    for (int du = -kRadius; du <= kRadius; ++du) {
      const int x = u + du;
      if (x < 0 || x >= depth.width()) continue;
      const float n = depth(x, y);
      if (std::isfinite(n) && std::abs(n - z) > jump) return true;
    }
  }
  return false;
}

}  // namespace

struct OrbExtractor::Impl {
  ExtractorOptions options;
  CameraModel camera;
  ScalePyramid pyramid;
  std::vector<int> per_level;
  cv::Ptr<cv::ORB> orb;
  CentroidAngle angle;
  cv::Mat K, distortion;
  double min_u = 0, max_u = 0, min_v = 0, max_v = 0;

  std::vector<cv::KeyPoint> DetectLevel(const cv::Mat& image, int level) const {
    const int x0 = kEdge - 3, y0 = kEdge - 3;
    const int x1 = image.cols - kEdge + 3, y1 = image.rows - kEdge + 3;
    std::vector<cv::KeyPoint> all;
    if (x1 - x0 < 16 || y1 - y0 < 16) return all;
    const int cols = std::max(1, (x1 - x0) / kFastCell), rows = std::max(1, (y1 - y0) / kFastCell);
    const double cw = static_cast<double>(x1 - x0) / cols, ch = static_cast<double>(y1 - y0) / rows;
    std::vector<cv::KeyPoint> cell_kps;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        // Cells overlap by the FAST circle's radius so that corners on cell borders are found.
        const int cx0 = x0 + static_cast<int>(c * cw), cy0 = y0 + static_cast<int>(r * ch);
        const int cx1 = std::min(x1, x0 + static_cast<int>((c + 1) * cw) + 6);
        const int cy1 = std::min(y1, y0 + static_cast<int>((r + 1) * ch) + 6);
        const cv::Mat cell = image(cv::Rect(cx0, cy0, cx1 - cx0, cy1 - cy0));
        cell_kps.clear();
        cv::FAST(cell, cell_kps, options.fast_threshold, true);
        if (cell_kps.empty()) cv::FAST(cell, cell_kps, options.fast_min_threshold, true);
        for (cv::KeyPoint kp : cell_kps) {
          kp.pt.x += static_cast<float>(cx0);
          kp.pt.y += static_cast<float>(cy0);
          // Keep a corner once: only in the cell that owns it (not in the overlap).
          if (kp.pt.x < kEdge || kp.pt.y < kEdge || kp.pt.x >= image.cols - kEdge || kp.pt.y >= image.rows - kEdge)
            continue;
          if (c + 1 < cols && kp.pt.x >= x0 + (c + 1) * cw) continue;
          if (r + 1 < rows && kp.pt.y >= y0 + (r + 1) * ch) continue;
          kp.octave = level;
          all.push_back(kp);
        }
      }
    }
    return Spread(std::move(all), per_level[level],
                  cv::Rect(kEdge, kEdge, image.cols - 2 * kEdge, image.rows - 2 * kEdge));
  }
};

OrbExtractor::OrbExtractor(const ExtractorOptions& options, const CameraModel& camera) : impl_(new Impl) {
  if (const auto problems = options.Validate(); !problems.empty()) {
    throw std::invalid_argument("ORB extractor options: " + JoinProblems(problems));
  }
  if (const auto problems = camera.Validate(); !problems.empty()) {
    throw std::invalid_argument("ORB extractor camera: " + JoinProblems(problems));
  }
  Impl& m = *impl_;
  m.options = options;
  m.camera = camera;
  m.pyramid = ScalePyramid(options.levels, options.scale_factor);
  // Features per level in geometric proportion to the level's area (ORB-SLAM's split).
  const double f = 1.0 / options.scale_factor;
  double share = options.features * (1.0 - f) / (1.0 - std::pow(f, options.levels));
  int assigned = 0;
  for (int l = 0; l + 1 < options.levels; ++l) {
    m.per_level.push_back(static_cast<int>(std::lround(share)));
    assigned += m.per_level.back();
    share *= f;
  }
  m.per_level.push_back(std::max(0, options.features - assigned));
  m.orb = cv::ORB::create(options.features, static_cast<float>(options.scale_factor), options.levels, kEdge, 0, 2,
                          cv::ORB::FAST_SCORE, kPatchSize, options.fast_threshold);
  m.K = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  m.distortion = cv::Mat(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) m.distortion.at<double>(i) = camera.distortion[i];
  m.min_u = 0.0;
  m.max_u = camera.width;
  m.min_v = 0.0;
  m.max_v = camera.height;
  if (camera.HasDistortion()) {
    std::vector<cv::Point2f> corners{{0.f, 0.f},
                                     {static_cast<float>(camera.width), 0.f},
                                     {0.f, static_cast<float>(camera.height)},
                                     {static_cast<float>(camera.width), static_cast<float>(camera.height)}};
    std::vector<cv::Point2f> undistorted;
    cv::undistortPoints(corners, undistorted, m.K, m.distortion, cv::noArray(), m.K);
    m.min_u = std::min(undistorted[0].x, undistorted[2].x);
    m.max_u = std::max(undistorted[1].x, undistorted[3].x);
    m.min_v = std::min(undistorted[0].y, undistorted[1].y);
    m.max_v = std::max(undistorted[2].y, undistorted[3].y);
  }
}

OrbExtractor::~OrbExtractor() = default;

const ScalePyramid& OrbExtractor::pyramid() const { return impl_->pyramid; }

Features OrbExtractor::Extract(const RgbdFrame& frame, double baseline_fx, double max_depth_m) const {
  const Impl& m = *impl_;
  const Image<Rgb8>& colour = frame.colour;
  assert(colour.width() == m.camera.width && colour.height() == m.camera.height);
  static_assert(sizeof(Rgb8) == 3, "Rgb8 is packed");
  const cv::Mat rgb(colour.height(), colour.width(), CV_8UC3, const_cast<Rgb8*>(colour.data()));
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);

  // The same pyramid OpenCV's ORB builds for the descriptors: each level resized from the last.
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat level_image = gray;
  for (int l = 0; l < m.pyramid.levels(); ++l) {
    if (l > 0) {
      const cv::Size size(cvRound(gray.cols * m.pyramid.inv_scale[l]), cvRound(gray.rows * m.pyramid.inv_scale[l]));
      cv::Mat next;
      cv::resize(level_image, next, size, 0, 0, cv::INTER_LINEAR_EXACT);
      level_image = next;
    }
    std::vector<cv::KeyPoint> level_kps = m.DetectLevel(level_image, l);
    const float scale = static_cast<float>(m.pyramid.scale[l]);
    for (cv::KeyPoint& kp : level_kps) {
      kp.angle = static_cast<float>(m.angle.Degrees(level_image, kp.pt));
      kp.pt *= scale;
      kp.size = kPatchSize * scale;
      keypoints.push_back(kp);
    }
  }

  cv::Mat descriptors;
  m.orb->compute(gray, keypoints, descriptors);

  Features out;
  const int n = static_cast<int>(keypoints.size());
  out.keypoints.resize(n);
  out.descriptors.resize(n);
  std::vector<cv::Point2f> distorted(n);
  for (int i = 0; i < n; ++i) distorted[i] = keypoints[i].pt;
  std::vector<cv::Point2f> undistorted = distorted;
  if (m.camera.HasDistortion() && n > 0) {
    cv::undistortPoints(distorted, undistorted, m.K, m.distortion, cv::noArray(), m.K);
  }
  for (int i = 0; i < n; ++i) {
    Keypoint& k = out.keypoints[i];
    k.uv = Eigen::Vector2d(distorted[i].x, distorted[i].y);
    k.uv_undistorted = Eigen::Vector2d(undistorted[i].x, undistorted[i].y);
    k.angle_deg = keypoints[i].angle;
    k.response = keypoints[i].response;
    k.octave = keypoints[i].octave;
    std::memcpy(out.descriptors[i].data(), descriptors.ptr<std::uint8_t>(i), 32);
    if (!frame.depth.empty()) {
      const int u = std::clamp(static_cast<int>(std::lround(k.uv.x())), 0, frame.depth.width() - 1);
      const int v = std::clamp(static_cast<int>(std::lround(k.uv.y())), 0, frame.depth.height() - 1);
      const float z = frame.depth(u, v);
      if (std::isfinite(z) && z > 0.0f && z <= max_depth_m && !OnDepthEdge(frame.depth, u, v, z)) {
        k.depth = z;
        k.u_right = k.uv_undistorted.x() - baseline_fx / z;
        if (k.u_right < 0.0) k.u_right = 0.0;  // still "has depth": the residual uses it as is
      }
    }
  }
  out.grid = FeatureGrid(out.keypoints, m.min_u, m.max_u, m.min_v, m.max_v);
  return out;
}

FeatureGrid::FeatureGrid(const std::vector<Keypoint>& keypoints, double min_u, double max_u, double min_v, double max_v)
    : min_u_(min_u),
      min_v_(min_v),
      cell_w_inv_(kCols / std::max(max_u - min_u, 1e-9)),
      cell_h_inv_(kRows / std::max(max_v - min_v, 1e-9)),
      cells_(kCols * kRows) {
  for (int i = 0; i < static_cast<int>(keypoints.size()); ++i) {
    const int c = static_cast<int>(std::floor((keypoints[i].uv_undistorted.x() - min_u_) * cell_w_inv_));
    const int r = static_cast<int>(std::floor((keypoints[i].uv_undistorted.y() - min_v_) * cell_h_inv_));
    if (c < 0 || c >= kCols || r < 0 || r >= kRows) continue;
    cells_[r * kCols + c].push_back(i);
  }
}

std::vector<int> FeatureGrid::InArea(const std::vector<Keypoint>& keypoints, double u, double v, double radius,
                                     int min_level, int max_level) const {
  std::vector<int> out;
  if (cells_.empty()) return out;
  const int c0 = std::max(0, static_cast<int>(std::floor((u - radius - min_u_) * cell_w_inv_)));
  const int c1 = std::min(kCols - 1, static_cast<int>(std::floor((u + radius - min_u_) * cell_w_inv_)));
  const int r0 = std::max(0, static_cast<int>(std::floor((v - radius - min_v_) * cell_h_inv_)));
  const int r1 = std::min(kRows - 1, static_cast<int>(std::floor((v + radius - min_v_) * cell_h_inv_)));
  if (c0 > c1 || r0 > r1) return out;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      for (int i : cells_[r * kCols + c]) {
        const Keypoint& k = keypoints[i];
        if (k.octave < min_level || (max_level >= 0 && k.octave > max_level)) continue;
        if (std::abs(k.uv_undistorted.x() - u) > radius || std::abs(k.uv_undistorted.y() - v) > radius) continue;
        out.push_back(i);
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace bimslam::slam

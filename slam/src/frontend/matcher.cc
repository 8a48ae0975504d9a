#include "frontend/matcher.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace bimslam::slam {
namespace {

constexpr int kRotationBins = 30;

int RotationBin(double angle_difference_deg) {
  double d = std::fmod(angle_difference_deg, 360.0);
  if (d < 0.0) d += 360.0;
  return std::min(kRotationBins - 1, static_cast<int>(d * kRotationBins / 360.0));
}

// Keeps only matches in the three most populated rotation bins: a true motion rotates all
// keypoints alike, so matches with another rotation are wrong.
void KeepConsistentRotations(const std::vector<std::vector<int>>& bins, std::vector<int>* rejected) {
  std::array<size_t, kRotationBins> counts{};
  for (int b = 0; b < kRotationBins; ++b) counts[b] = bins[b].size();
  std::array<int, 3> best{-1, -1, -1};
  for (int b = 0; b < kRotationBins; ++b) {
    if (best[0] < 0 || counts[b] > counts[best[0]]) {
      best[2] = best[1];
      best[1] = best[0];
      best[0] = b;
    } else if (best[1] < 0 || counts[b] > counts[best[1]]) {
      best[2] = best[1];
      best[1] = b;
    } else if (best[2] < 0 || counts[b] > counts[best[2]]) {
      best[2] = b;
    }
  }
  // A bin far smaller than the largest is noise, not a second mode.
  for (int i = 1; i < 3; ++i) {
    if (best[i] >= 0 && counts[best[i]] < 0.1 * counts[best[0]]) best[i] = -1;
  }
  for (int b = 0; b < kRotationBins; ++b) {
    if (b == best[0] || b == best[1] || b == best[2]) continue;
    rejected->insert(rejected->end(), bins[b].begin(), bins[b].end());
  }
}

}  // namespace

bool ProjectToPixel(const Eigen::Vector3d& p_c, const PinholeIntrinsics& k, Eigen::Vector2d* uv) {
  if (p_c.z() <= 1e-6) return false;
  const double inv_z = 1.0 / p_c.z();
  *uv = Eigen::Vector2d(k.fx * p_c.x() * inv_z + k.cx, k.fy * p_c.y() * inv_z + k.cy);
  return true;
}

ProjectedPoint AtPredictedScale(const MapPoint& p, double distance_m, const ScalePyramid& pyramid, double radius_px) {
  const int level = p.PredictLevel(distance_m, pyramid);
  ProjectedPoint pp;
  pp.id = p.id;
  pp.p_w = p.p_w;
  pp.descriptor = p.descriptor;
  pp.min_level = std::max(0, level - 1);
  pp.max_level = std::min(pyramid.levels() - 1, level + 1);
  pp.radius = radius_px * pyramid.scale[level];
  return pp;
}

int SearchByProjection(const Features& features, const Pose& T_c_w, const PinholeIntrinsics& k,
                       const std::vector<ProjectedPoint>& points, const ProjectionSearch& search,
                       std::vector<PointId>* matches) {
  const Pose T = T_c_w;
  std::vector<int> best_distance(features.size(), 256);
  std::vector<int> matched_by(features.size(), -1);  // index into points
  std::vector<std::vector<int>> bins(kRotationBins);
  for (int pi = 0; pi < static_cast<int>(points.size()); ++pi) {
    const ProjectedPoint& pt = points[pi];
    const Eigen::Vector3d p_c = T * pt.p_w;
    Eigen::Vector2d uv;
    if (!ProjectToPixel(p_c, k, &uv)) continue;
    const std::vector<int> candidates =
        features.grid.InArea(features.keypoints, uv.x(), uv.y(), pt.radius, pt.min_level, pt.max_level);
    const double u_right = uv.x() - k.baseline_fx / p_c.z();
    int best = 256, second = 256, best_index = -1, best_level = -1, second_level = -1;
    for (int i : candidates) {
      if ((*matches)[i] != kNoId) continue;
      const Keypoint& kp = features.keypoints[i];
      if (search.check_depth && kp.has_depth() && std::abs(u_right - kp.u_right) > pt.radius) continue;
      const int d = HammingDistance(pt.descriptor, features.descriptors[i]);
      if (d < best) {
        second = best;
        second_level = best_level;
        best = d;
        best_index = i;
        best_level = kp.octave;
      } else if (d < second) {
        second = d;
        second_level = kp.octave;
      }
    }
    if (best_index < 0 || best > search.max_distance) continue;
    if (search.ratio < 1.0 && best_level == second_level && best > search.ratio * second) continue;
    // One point per keypoint: the closer descriptor keeps it.
    if (best >= best_distance[best_index]) continue;
    best_distance[best_index] = best;
    matched_by[best_index] = pi;
  }
  std::vector<int> rejected;
  if (search.check_orientation) {
    for (int i = 0; i < static_cast<int>(features.size()); ++i) {
      const int pi = matched_by[i];
      if (pi < 0 || points[pi].angle_deg < 0.0) continue;
      bins[RotationBin(points[pi].angle_deg - features.keypoints[i].angle_deg)].push_back(i);
    }
    KeepConsistentRotations(bins, &rejected);
    for (int i : rejected) matched_by[i] = -1;
  }
  int n = 0;
  for (int i = 0; i < static_cast<int>(features.size()); ++i) {
    if (matched_by[i] < 0) continue;
    (*matches)[i] = points[matched_by[i]].id;
    ++n;
  }
  return n;
}

std::vector<PointId> MatchByDescriptor(const Features& from, const std::vector<PointId>& from_points,
                                       const Features& to, double ratio, int* matched) {
  std::vector<PointId> out(to.size(), kNoId);
  std::vector<int> best_distance(to.size(), 256);
  std::vector<int> source(to.size(), -1);
  for (int i = 0; i < static_cast<int>(from.size()); ++i) {
    if (from_points[i] == kNoId) continue;
    int best = 256, second = 256, best_j = -1;
    for (int j = 0; j < static_cast<int>(to.size()); ++j) {
      const int d = HammingDistance(from.descriptors[i], to.descriptors[j]);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_j < 0 || best > kDescriptorLow || best > ratio * second) continue;
    if (best >= best_distance[best_j]) continue;
    best_distance[best_j] = best;
    source[best_j] = i;
  }
  std::vector<std::vector<int>> bins(kRotationBins);
  for (int j = 0; j < static_cast<int>(to.size()); ++j) {
    if (source[j] >= 0) bins[RotationBin(from.keypoints[source[j]].angle_deg - to.keypoints[j].angle_deg)].push_back(j);
  }
  std::vector<int> rejected;
  KeepConsistentRotations(bins, &rejected);
  for (int j : rejected) source[j] = -1;
  int n = 0;
  for (int j = 0; j < static_cast<int>(to.size()); ++j) {
    if (source[j] < 0) continue;
    out[j] = from_points[source[j]];
    ++n;
  }
  if (matched) *matched = n;
  return out;
}

std::vector<EpipolarPair> SearchForTriangulation(const KeyFrame& kf1, const KeyFrame& kf2, const PinholeIntrinsics& k,
                                                 const ScalePyramid& pyramid) {
  // Fundamental matrix from the relative pose: x2^T F x1 = 0 on pixels.
  const Pose T_21 = kf2.T_c_w * kf1.T_c_w.Inverse();
  const Eigen::Matrix3d R = T_21.rotation();
  const Eigen::Vector3d t = T_21.translation();
  Eigen::Matrix3d K;
  K << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
  const Eigen::Matrix3d K_inv = K.inverse();
  const Eigen::Matrix3d F = K_inv.transpose() * Hat(t) * R * K_inv;
  // The epipole: keypoints near it give no depth.
  const Eigen::Vector3d c1_in_2 = kf2.T_c_w * kf1.Centre();
  Eigen::Vector2d epipole(-1e9, -1e9);
  const bool has_epipole = ProjectToPixel(c1_in_2, k, &epipole);

  const Features& f1 = kf1.features;
  const Features& f2 = kf2.features;
  std::vector<int> best_for2(f2.size(), 256), source(f2.size(), -1);
  for (int i = 0; i < static_cast<int>(f1.size()); ++i) {
    if (kf1.points[i] != kNoId) continue;
    const Keypoint& a = f1.keypoints[i];
    const Eigen::Vector3d line = F * Eigen::Vector3d(a.uv_undistorted.x(), a.uv_undistorted.y(), 1.0);
    const double line_norm2 = line.head<2>().squaredNorm();
    if (line_norm2 <= 0.0) continue;
    int best = kDescriptorLow + 1, second = 256, best_j = -1;
    for (int j = 0; j < static_cast<int>(f2.size()); ++j) {
      if (kf2.points[j] != kNoId) continue;
      const Keypoint& b = f2.keypoints[j];
      const int d = HammingDistance(f1.descriptors[i], f2.descriptors[j]);
      if (d > kDescriptorLow || d >= second) continue;
      if (has_epipole && (b.uv_undistorted - epipole).squaredNorm() < 100.0 * pyramid.scale[b.octave]) continue;
      const double dist = line.dot(Eigen::Vector3d(b.uv_undistorted.x(), b.uv_undistorted.y(), 1.0));
      if (dist * dist / line_norm2 >= 3.84 * pyramid.sigma2[b.octave]) continue;
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else {
        second = d;
      }
    }
    if (best_j < 0 || best > 0.6 * second) continue;
    if (best >= best_for2[best_j]) continue;
    best_for2[best_j] = best;
    source[best_j] = i;
  }
  std::vector<EpipolarPair> pairs;
  for (int j = 0; j < static_cast<int>(f2.size()); ++j) {
    if (source[j] >= 0) pairs.push_back({source[j], j});
  }
  return pairs;
}

}  // namespace bimslam::slam

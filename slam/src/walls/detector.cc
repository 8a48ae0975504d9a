#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numeric>

#include "bimslam/slam/walls.h"

namespace bimslam::slam {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;
constexpr int kMaxExtentPoints = 300;
constexpr double kMinSlant = 0.1;  // |n . ray| at most ~84 deg from the normal, for the weights

// A depth error dz moves point p by dz r along its ray r = p / z (z component 1), so n . r dz off
// a plane of normal n: the residual's sigma is sigma_z |n . r|, at least a tenth of sigma_z (at
// grazing incidence the pixel's footprint, not its depth, limits it).
double Slant(const Eigen::Vector3d& normal, const Eigen::Vector3d& p) {
  return std::max(kMinSlant, std::abs(normal.dot(p)) / p.z());
}

// Of the identity and quarter turns about x and y, the rotation that puts the normal closest
// to the equator of the minimal form (away from its poles at +-z).
Eigen::Matrix3d FitFrame(const Eigen::Vector3d& n) {
  const Eigen::Matrix3d candidates[3] = {Eigen::Matrix3d::Identity(),
                                         Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                                         Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix()};
  int best = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs((candidates[i] * n).z()) < std::abs((candidates[best] * n).z()) - 1e-9) best = i;
  }
  return candidates[best];
}

}  // namespace

Eigen::Vector3d AlongWall(const Plane& plane, const Eigen::Vector3d& up_w) {
  const Eigen::Vector3d a = up_w.cross(plane.normal());
  return a.norm() > 1e-9 ? a.normalized() : Eigen::Vector3d::UnitX();
}

MapWall MovedWall(const MapWall& wall, const Pose& T_a_b) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const auto [e0_b, e1_b] = wall.SegmentEnds(up);
  MapWall moved = wall;
  moved.plane_w = wall.plane_w.Transformed(T_a_b);
  moved.anchor_w = T_a_b * wall.anchor_w;
  const Eigen::Vector3d along = AlongWall(moved.plane_w, up);
  const double a0 = along.dot(T_a_b * e0_b - moved.anchor_w), a1 = along.dot(T_a_b * e1_b - moved.anchor_w);
  moved.along_min = std::min(a0, a1);
  moved.along_max = std::max(a0, a1);
  const double dz = up.dot(moved.anchor_w - wall.anchor_w);
  moved.z_min += dz;
  moved.z_max += dz;
  return moved;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> MapWall::SegmentEnds(const Eigen::Vector3d& up_w) const {
  const Eigen::Vector3d along = AlongWall(plane_w, up_w);
  return {anchor_w + along * along_min, anchor_w + along * along_max};
}

Eigen::Vector3d MapWall::Centre(const Eigen::Vector3d& up_w) const {
  Eigen::Vector3d c = anchor_w + AlongWall(plane_w, up_w) * (0.5 * (along_min + along_max));
  c += up_w * (0.5 * (z_min + z_max) - up_w.dot(c));
  return c;
}

PlaneDetector::PlaneDetector(const CameraModel& camera, const WallDetectorOptions& options)
    : camera_(camera), options_(options), rays_(static_cast<size_t>(camera.width) * camera.height) {
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      rays_[static_cast<size_t>(v) * camera.width + u] = camera.Unproject(Eigen::Vector2d(u, v), 1.0).cast<float>();
    }
  }
}

namespace {

// A region's sampled points in the camera frame, with their pixels and RANSAC inlier bands.
struct RegionPoints {
  std::vector<int> pixels;
  std::vector<Eigen::Vector3d> p;
  std::vector<double> band;
};

// The plane through three of `candidates` (indices into the points) that most of them lie on,
// and those inliers in the candidates' order.
struct RansacFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  std::vector<int> inliers;
};

RansacFit Ransac(const RegionPoints& r, const std::vector<int>& candidates, int iterations, Rng& rng) {
  const int n = static_cast<int>(candidates.size());
  const auto distance = [&](const Eigen::Vector3d& normal, double d, int i) {
    return std::abs(normal.dot(r.p[i]) + d);
  };
  int best_count = 0;
  RansacFit fit;
  for (int it = 0; it < iterations; ++it) {
    const int a = candidates[UniformIndex(rng, n)], b = candidates[UniformIndex(rng, n)],
              c = candidates[UniformIndex(rng, n)];
    Eigen::Vector3d normal = (r.p[b] - r.p[a]).cross(r.p[c] - r.p[a]);
    if (normal.norm() < 1e-9) continue;
    normal.normalize();
    const double d = -normal.dot(r.p[a]);
    int count = 0;
    for (int i : candidates) count += distance(normal, d, i) <= r.band[i] ? 1 : 0;
    if (count > best_count) {
      best_count = count;
      fit.normal = normal;
      fit.d = d;
    }
  }
  if (best_count == 0) return fit;
  for (int i : candidates) {
    if (distance(fit.normal, fit.d, i) <= r.band[i]) fit.inliers.push_back(i);
  }
  return fit;
}

// The plane by least squares in inverse depth over `inliers`, as n . p + d = 0 oriented towards
// the camera (d = 1 / |theta| > 0). A point z r (r the pixel's ray, z = 1) on the plane
// theta . p = 1 has 1/z = theta . r, linear in theta, and the stereo noise is one sigma on 1/z
// everywhere, so ordinary least squares is unbiased. A total least squares on the 3D points would
// tilt a far plane towards the rays, along which the noise runs.
bool InverseDepthPlane(const RegionPoints& r, const std::vector<int>& inliers, Eigen::Vector3d* normal, double* d) {
  Eigen::Matrix3d rr = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rw = Eigen::Vector3d::Zero();
  for (int i : inliers) {
    const Eigen::Vector3d ray = r.p[i] / r.p[i].z();
    rr.noalias() += ray * ray.transpose();
    rw += ray / r.p[i].z();
  }
  const Eigen::Vector3d theta = rr.ldlt().solve(rw);
  if (!theta.allFinite() || !(theta.dot(rw) > 0.0)) return false;
  *normal = -theta.normalized();
  *d = 1.0 / theta.norm();
  return true;
}

// RANSAC's inliers taken again, twice, within 3 sigma of the least-squares plane of the last ones
// (sigma along the normal: Slant). RANSAC's narrow band finds the plane;
// a least squares on the points within it would be a trimmed estimate, both biased towards the
// noisy plane of three points that won and, trimmed at ~1 sigma, several times noisier than the
// points allow.
void Refine(const RegionPoints& r, const std::vector<int>& candidates, const WallDetectorOptions& options,
            RansacFit* fit) {
  for (int round = 0; round < 2 && fit->inliers.size() >= 3; ++round) {
    Eigen::Vector3d normal;
    double d;
    if (!InverseDepthPlane(r, fit->inliers, &normal, &d)) return;
    std::vector<int> inliers;
    for (int i : candidates) {
      const Eigen::Vector3d& p = r.p[i];
      const double band =
          std::max(options.min_inlier_band_m, 3.0 * options.noise_at_1m * p.z() * p.z() * Slant(normal, p));
      if (std::abs(normal.dot(p) + d) <= band) inliers.push_back(i);
    }
    if (inliers.size() < 3) return;
    fit->normal = normal;
    fit->d = d;
    fit->inliers = std::move(inliers);
  }
}

// Weighted least squares on one RANSAC fit's inliers, its checks (tilt, extent), covariance,
// extent points and label votes; nothing when a check fails.
std::optional<PlaneObservation> Observe(const WallDetectorOptions& options, const RgbdFrame& frame,
                                        const RegionPoints& r, const std::vector<int>& inliers, bool floor,
                                        const std::optional<Eigen::Vector3d>& up_c) {
  const std::vector<Eigen::Vector3d>& p = r.p;
  double weight_sum = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<double> weight(p.size(), 0.0);
  for (int i : inliers) {
    const double sigma = options.noise_at_1m * p[i].z() * p[i].z();
    weight[i] = 1.0 / std::max(sigma * sigma, 1e-8);
    weight_sum += weight[i];
    mean += weight[i] * p[i];
  }
  mean /= weight_sum;
  Eigen::Vector3d normal;
  double d;
  if (!InverseDepthPlane(r, inliers, &normal, &d)) return std::nullopt;
  if (up_c) {
    const double along_up = normal.dot(up_c->normalized());
    if (floor && along_up < std::cos(options.max_tilt_deg * kDegree)) return std::nullopt;
    if (!floor && std::abs(along_up) > std::sin(options.max_tilt_deg * kDegree)) return std::nullopt;
  }
  PlaneObservation o;
  o.plane_c = Plane(normal, d);
  o.floor = floor;
  o.centroid_c = mean;
  o.inliers = static_cast<int>(inliers.size());

  // Extent checks (walls): horizontal length and height of the inliers where their rays meet
  // the fitted plane. Their measured points would not do: the depth noise scatters them along
  // the rays, and on a slanted plane that reads as extent (at 3 m a door's reveal, 0.2 m deep,
  // would measure 0.5 m long).
  if (!floor) {
    const Eigen::Vector3d up = up_c ? up_c->normalized() : Eigen::Vector3d(0, -1, 0);
    const Eigen::Vector3d along = up.cross(normal).normalized();
    double s0 = 1e9, s1 = -1e9, z0 = 1e9, z1 = -1e9;
    for (int i : inliers) {
      const double towards = normal.dot(p[i]);  // < 0: the ray meets the plane's front
      const Eigen::Vector3d q = towards < 0.0 ? Eigen::Vector3d(p[i] * (-d / towards)) : p[i];
      const double s = along.dot(q), z = up.dot(q);
      s0 = std::min(s0, s);
      s1 = std::max(s1, s);
      z0 = std::min(z0, z);
      z1 = std::max(z1, z);
    }
    if (s1 - s0 < options.min_length_m || z1 - z0 < options.min_height_m) return std::nullopt;
  }

  // Covariance of the residual (true (-) fit) in the fit frame, from the linearised point
  // residuals r_i = n . p_i + d under the perturbation Oplus(delta).
  o.R_fit_c = FitFrame(normal);
  const Plane in_fit = o.plane_c.Transformed(Pose(o.R_fit_c, Eigen::Vector3d::Zero()));
  const Eigen::Matrix3d basis = in_fit.Basis();
  // Each residual's sigma is sigma_z along the normal (Slant).
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  double chi2 = 0.0;
  for (int i : inliers) {
    const Eigen::Vector3d q = o.R_fit_c * p[i];
    const Eigen::Vector3d J(basis.col(1).dot(q), basis.col(2).dot(q), -1.0);
    const double slant = Slant(normal, p[i]);
    const double w = weight[i] / (slant * slant);
    information += w * J * J.transpose();
    const double residual = in_fit.SignedDistance(q);
    chi2 += w * residual * residual;
  }
  // Subsampled neighbouring pixels are not independent, and the model ignores bias: scale by
  // the reduced chi-square when it exceeds one, and keep a floor for unmodelled error.
  const double dof = std::max<double>(1.0, static_cast<double>(inliers.size()) - 3.0);
  Eigen::Matrix3d covariance =
      information.inverse() * std::max(1.0, chi2 / dof) * options.sample_stride * options.sample_stride;
  const Eigen::Vector3d floor_sigma(0.3 * kDegree, 0.3 * kDegree, 0.005);
  covariance += floor_sigma.cwiseAbs2().asDiagonal();
  // (-) flips the distance component: true (-) true.Oplus(delta) = (d_az, d_el, -d_dist).
  const Eigen::Matrix3d S = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  o.covariance = S * covariance * S;
  // A wall whose normal the fit leaves uncertain (far, small, noisy) cannot be associated with a
  // map wall by angle: not a detection.
  if (!floor && std::sqrt(std::max(covariance(0, 0), covariance(1, 1))) > options.max_normal_sigma_deg * kDegree) {
    return std::nullopt;
  }

  const int stride = std::max<int>(1, static_cast<int>(inliers.size()) / kMaxExtentPoints);
  for (size_t k = 0; k < inliers.size(); k += stride) o.points_c.push_back(p[inliers[k]]);
  if (frame.labels) {
    // Every labelled inlier votes, so that a plane mostly on clutter has no wall majority: a
    // pixel of a wall face for its wall and face, any other pixel (not a wall, or a wall's end,
    // top, reveal or bare studs: no face) for -2 - its semantic class, so that the scoring can
    // say what a plane that is no wall was on.
    const PixelLabels& l = *frame.labels;
    for (int i : inliers) {
      const int px = r.pixels[i];
      const int face = l.wall_face.data()[px];
      const std::int64_t wall = face != 0 ? l.wall_index.data()[px] : -1;
      ++o.votes[wall >= 0 ? wall * 2 + (face > 0 ? 1 : 0) : -2 - static_cast<std::int64_t>(l.semantic.data()[px])];
    }
  }
  return o;
}

}  // namespace

std::vector<PlaneObservation> PlaneDetector::Detect(const RgbdFrame& frame, const Segmentation& seg,
                                                    const std::optional<Eigen::Vector3d>& up_c, Rng& rng) const {
  const int w = frame.depth.width(), h = frame.depth.height();
  const int regions = static_cast<int>(seg.kinds.size());
  std::vector<RegionPoints> points(regions);
  for (int v = 0; v < h; v += options_.sample_stride) {
    for (int u = 0; u < w; u += options_.sample_stride) {
      const int r = seg.region(u, v);
      if (r < 0) continue;
      const float z = frame.depth(u, v);
      if (std::isfinite(z) && z > 0.f && z <= options_.max_depth_m) points[r].pixels.push_back(v * w + u);
    }
  }
  std::vector<PlaneObservation> out;
  for (int r = 0; r < regions; ++r) {
    RegionPoints& region = points[r];
    const int n = static_cast<int>(region.pixels.size());
    if (n < options_.min_points) continue;
    region.p.resize(n);
    region.band.resize(n);
    for (int i = 0; i < n; ++i) {
      const double z = frame.depth.data()[region.pixels[i]];
      region.p[i] = rays_[region.pixels[i]].cast<double>() * z;
      region.band[i] = std::max(options_.min_inlier_band_m, options_.inlier_band_sigmas * options_.noise_at_1m * z * z);
    }
    // Plane after plane on the points the earlier ones left (a segment over a corner is one
    // region), each with at least min_points inliers and, after the first, further_plane_min_share
    // of the region's (the noise tails a fitted wall leaves behind would make more); the region is
    // planar when the planes found explain min_inlier_fraction of its points.
    std::vector<int> remaining(n);
    std::iota(remaining.begin(), remaining.end(), 0);
    std::vector<std::vector<int>> fits;
    int explained = 0;
    while (static_cast<int>(fits.size()) < options_.max_planes_per_region &&
           static_cast<int>(remaining.size()) >= options_.min_points) {
      RansacFit fit = Ransac(region, remaining, options_.ransac_iterations, rng);
      Refine(region, remaining, options_, &fit);
      const int count = static_cast<int>(fit.inliers.size());
      if (count < options_.min_points || (!fits.empty() && count < options_.further_plane_min_share * n)) break;
      explained += count;
      std::vector<int> left;
      std::set_difference(remaining.begin(), remaining.end(), fit.inliers.begin(), fit.inliers.end(),
                          std::back_inserter(left));
      remaining = std::move(left);
      fits.push_back(std::move(fit.inliers));
    }
    if (fits.empty() || explained < options_.min_inlier_fraction * n) continue;
    for (const std::vector<int>& inliers : fits) {
      if (auto o = Observe(options_, frame, region, inliers, seg.kinds[r] == RegionKind::kFloor, up_c))
        out.push_back(std::move(*o));
    }
  }
  return out;
}

}  // namespace bimslam::slam

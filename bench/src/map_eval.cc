#include "bimslam/bench/map_eval.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace bimslam::bench {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

double Cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// A point exactly on an edge shared by two triangles belongs to one of them only: the two
// triangles run the edge in opposite directions, and only one direction passes this test.
bool OwnsEdge(const Vec2& direction) { return direction.y() < 0.0 || (direction.y() == 0.0 && direction.x() > 0.0); }

bool Inside(const Vec2 (&t)[3], const Vec2& q) {
  for (int k = 0; k < 3; ++k) {
    const Vec2 e = t[(k + 1) % 3] - t[k];
    const double side = Cross(e, q - t[k]);
    if (side < 0.0 || (side == 0.0 && !OwnsEdge(e))) return false;
  }
  return true;
}

// An orthonormal frame of the plane through a with normal n, anchored at the plane's point
// nearest the world origin: every triangle of one planar face shares the same grid, so the
// samples continue across the triangles' seams without gaps or doubles. On vertical surfaces
// the second axis is z.
struct PlaneGrid {
  Vec3 origin, u, v;
  PlaneGrid(const Vec3& a, const Vec3& n) {
    const Vec3 reference = std::abs(n.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitY();
    u = reference.cross(n).normalized();
    v = n.cross(u);
    origin = n.dot(a) * n;
  }
  Vec2 Local(const Vec3& p) const { return {u.dot(p - origin), v.dot(p - origin)}; }
  Vec3 World(const Vec2& q) const { return origin + q.x() * u + q.y() * v; }
};

void SampleTriangle(const Vec3& a, const Vec3& b, const Vec3& c, double spacing, std::vector<Vec3>* out) {
  const Vec3 normal = (b - a).cross(c - a);
  if (normal.norm() < 1e-12) return;  // degenerate
  const PlaneGrid grid(a, normal.normalized());
  Vec2 t[3] = {grid.Local(a), grid.Local(b), grid.Local(c)};
  if (Cross(t[1] - t[0], t[2] - t[0]) < 0.0) std::swap(t[1], t[2]);  // counter-clockwise
  const Vec2 lo = t[0].cwiseMin(t[1]).cwiseMin(t[2]), hi = t[0].cwiseMax(t[1]).cwiseMax(t[2]);
  // Samples at cell centres (i + 0.5) * spacing.
  const auto first = [&](double x) { return static_cast<long>(std::floor(x / spacing - 0.5)); };
  const auto last = [&](double x) { return static_cast<long>(std::ceil(x / spacing - 0.5)); };
  for (long j = first(lo.y()); j <= last(hi.y()); ++j) {
    for (long i = first(lo.x()); i <= last(hi.x()); ++i) {
      const Vec2 q((i + 0.5) * spacing, (j + 0.5) * spacing);
      if (Inside(t, q)) out->push_back(grid.World(q));
    }
  }
}

bool IsSampledWall(const scenes::SurfaceLabel& label, bool include_edges) {
  return label.semantic == SemanticClass::kWall && (label.face != 0 || include_edges);
}

}  // namespace

std::vector<std::string> SurfaceSampling::Validate() const {
  std::vector<std::string> problems;
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m)) problems.push_back("spacing_m must be positive");
  return problems;
}

std::vector<std::string> MapErrorOptions::Validate() const {
  std::vector<std::string> problems;
  if (max_distance_m && !(*max_distance_m > 0.0)) problems.push_back("max_distance_m must be positive when given");
  return problems;
}

std::vector<Eigen::Vector3d> SampleAsBuiltWalls(const scenes::Scene& scene, const SurfaceSampling& sampling) {
  assert(sampling.Validate().empty());
  std::vector<Vec3> points;
  for (const scenes::Mesh& mesh : scene.meshes) {
    if (!IsSampledWall(mesh.label, sampling.include_wall_edges)) continue;
    for (const auto& tri : mesh.triangles) {
      SampleTriangle(mesh.positions[tri[0]].cast<double>(), mesh.positions[tri[1]].cast<double>(),
                     mesh.positions[tri[2]].cast<double>(), sampling.spacing_m, &points);
    }
  }
  return points;
}

std::vector<Eigen::Vector3d> SampleBimWalls(const bim::Model& model, const SurfaceSampling& sampling) {
  assert(sampling.Validate().empty());
  const double s = sampling.spacing_m;
  std::vector<Vec3> points;
  for (const bim::Wall& w : model.walls) {
    const Vec3 d = w.direction();
    const double length = w.length();
    const auto in_opening = [&](double along, double up) {
      return std::any_of(w.openings.begin(), w.openings.end(), [&](const bim::Opening& o) {
        return along > o.offset && along < o.offset + o.width && up > o.sill && up < o.sill + o.height;
      });
    };
    for (int side : {+1, -1}) {
      const Vec3 corner = w.start + side * 0.5 * w.thickness * w.normal;
      for (long i = 0; (i + 0.5) * s < length; ++i) {
        for (long j = 0; (j + 0.5) * s < w.height; ++j) {
          const double along = (i + 0.5) * s, up = (j + 0.5) * s;
          if (!in_opening(along, up)) points.push_back(corner + along * d + up * Vec3::UnitZ());
        }
      }
    }
  }
  return points;
}

struct ReferenceCloud::Tree {
  open3d::geometry::PointCloud cloud;
  open3d::geometry::KDTreeFlann index;
};

ReferenceCloud::ReferenceCloud(std::vector<Eigen::Vector3d> points) : tree_(std::make_unique<Tree>()) {
  tree_->cloud.points_ = std::move(points);
  if (!tree_->cloud.points_.empty()) tree_->index.SetGeometry(tree_->cloud);
}
ReferenceCloud::~ReferenceCloud() = default;
ReferenceCloud::ReferenceCloud(ReferenceCloud&&) noexcept = default;
ReferenceCloud& ReferenceCloud::operator=(ReferenceCloud&&) noexcept = default;

size_t ReferenceCloud::size() const { return tree_->cloud.points_.size(); }
const std::vector<Eigen::Vector3d>& ReferenceCloud::points() const { return tree_->cloud.points_; }

double ReferenceCloud::NearestDistance(const Eigen::Vector3d& p) const {
  if (size() == 0) return std::numeric_limits<double>::infinity();
  std::vector<int> index(1);
  std::vector<double> squared(1);
  if (tree_->index.SearchKNN(p, 1, index, squared) < 1) return std::numeric_limits<double>::infinity();
  return std::sqrt(squared[0]);
}

MapError ComputeMapError(const std::vector<Eigen::Vector3d>& map_points, const ReferenceCloud& reference,
                         const Pose& T_reference_map, const MapErrorOptions& options) {
  assert(options.Validate().empty());
  MapError result;
  result.points = map_points.size();
  std::vector<double> distances;
  distances.reserve(map_points.size());
  for (const Vec3& p : map_points) {
    const double e = reference.NearestDistance(T_reference_map * p);
    if (!std::isfinite(e)) continue;
    if (options.max_distance_m && e > *options.max_distance_m) continue;
    distances.push_back(e);
  }
  result.inliers = distances.size();
  result.inlier_fraction = result.points ? static_cast<double>(result.inliers) / result.points : 0.0;
  result.stats = Statistics(std::move(distances));
  return result;
}

MapScores ScoreMap(const std::vector<Eigen::Vector3d>& map_points, const scenes::Scene& scene, const Pose& T_world_map,
                   const SurfaceSampling& sampling, const MapErrorOptions& options) {
  MapScores scores;
  scores.bim = ComputeMapError(map_points, ReferenceCloud(SampleBimWalls(scene.plan, sampling)), T_world_map, options);
  scores.as_built =
      ComputeMapError(map_points, ReferenceCloud(SampleAsBuiltWalls(scene, sampling)), T_world_map, options);
  return scores;
}

}  // namespace bimslam::bench

#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <stdexcept>

#include "bimslam/slam/walls.h"
#include "walls/segmenter_support.h"

namespace bimslam::slam {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

class OracleSegmenter : public Segmenter {
 public:
  OracleSegmenter(const OracleSegmenterOptions& o, std::uint64_t seed) : options_(o), seed_(seed) {}

  Segmentation Segment(const RgbdFrame& frame, const CameraModel&, const std::optional<Eigen::Vector3d>&) override {
    if (!frame.labels) throw std::invalid_argument("the oracle segmenter needs frames with labels");
    const PixelLabels& labels = *frame.labels;
    const int w = labels.semantic.width(), h = labels.semantic.height();
    Rng rng = FrameRng(seed_, frame.t_ns);

    // Ground-truth groups: each wall face instance, each piece of planar clutter, the floor.
    struct Group {
      std::vector<int> pixels;
      RegionKind kind;
      bool clutter;
    };
    std::map<std::uint64_t, Group> groups;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const SemanticClass c = labels.semantic(u, v);
        std::uint64_t key;
        if (c == SemanticClass::kWall) {
          key = (static_cast<std::uint64_t>(labels.instance(u, v)) << 2) | (labels.wall_face(u, v) > 0 ? 1u : 2u);
        } else if (c == SemanticClass::kFloor) {
          key = 0;
        } else if (IsPlanarClutter(c)) {
          key = (static_cast<std::uint64_t>(labels.instance(u, v)) << 2) | 3u;
        } else {
          continue;
        }
        Group& g = groups[key];
        g.kind = c == SemanticClass::kFloor ? RegionKind::kFloor : RegionKind::kWall;
        g.clutter = IsPlanarClutter(c);
        g.pixels.push_back(v * w + u);
      }
    }

    Segmentation out;
    out.region = Image<std::int32_t>(w, h, -1);
    cv::Mat mask(h, w, CV_8U);
    for (const auto& [key, g] : groups) {
      // Every draw happens for every group, so one rate does not shift the others' errors.
      const double miss = UniformUnit(rng), hole = UniformUnit(rng), bleed = UniformUnit(rng), fp = UniformUnit(rng);
      const int border = static_cast<int>(UniformIndex(rng, 2 * options_.border_pixels + 1)) - options_.border_pixels;
      const int hole_at = static_cast<int>(UniformIndex(rng, g.pixels.size()));
      const double hole_radius = (0.1 + 0.15 * UniformUnit(rng)) * h;
      const int bleed_pixels = 6 + static_cast<int>(UniformIndex(rng, 10));
      if (g.clutter ? fp >= options_.false_positive_probability : miss < options_.miss_probability) continue;

      mask.setTo(0);
      for (int p : g.pixels) mask.data[p] = 255;
      if (border != 0) {
        const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * std::abs(border) + 1, 2 * std::abs(border) + 1));
        if (border < 0) cv::erode(mask, mask, kernel);
        if (border > 0) cv::dilate(mask, mask, kernel);
      }
      if (g.kind == RegionKind::kWall && hole < options_.hole_probability) {
        const int p = g.pixels[hole_at];
        cv::circle(mask, cv::Point(p % w, p / w), static_cast<int>(hole_radius), cv::Scalar(0), cv::FILLED);
      }
      if (g.kind == RegionKind::kWall && bleed < options_.bleed_probability) {
        cv::Mat grown;
        cv::dilate(mask, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * bleed_pixels + 1, 2 * bleed_pixels + 1)));
        for (int i = 0; i < w * h; ++i) {
          if (grown.data[i] && IsClutter(labels.semantic.data()[i])) mask.data[i] = 255;
        }
      }
      const int index = static_cast<int>(out.kinds.size());
      int count = 0;
      for (int i = 0; i < w * h; ++i) {
        // A dilated border never takes pixels another region already holds.
        if (mask.data[i] && out.region.data()[i] < 0) {
          out.region.data()[i] = index;
          ++count;
        }
      }
      if (count > 0) out.kinds.push_back(g.kind);
      else for (int i = 0; i < w * h; ++i) if (out.region.data()[i] == index) out.region.data()[i] = -1;
    }
    return out;
  }

 private:
  OracleSegmenterOptions options_;
  std::uint64_t seed_;
};

class GeometricSegmenter : public Segmenter {
 public:
  explicit GeometricSegmenter(const GeometricSegmenterOptions& o) : options_(o) {}

  Segmentation Segment(const RgbdFrame& frame, const CameraModel& camera,
                       const std::optional<Eigen::Vector3d>& up_given) override {
    const int w = frame.depth.width(), h = frame.depth.height();
    const int cs = options_.cell_pixels;
    const int cols = w / cs, rows = h / cs;
    struct Cell {
      bool planar = false;
      Eigen::Vector3d centroid, normal;
      double z = 0;
    };
    std::vector<Cell> cells(static_cast<size_t>(cols) * rows);
    std::vector<Eigen::Vector3d> pts;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        pts.clear();
        for (int v = r * cs; v < (r + 1) * cs; v += 2) {
          for (int u = c * cs; u < (c + 1) * cs; u += 2) {
            const float z = frame.depth(u, v);
            if (std::isfinite(z) && z > 0.f) pts.push_back(camera.Unproject(Eigen::Vector2d(u, v), z));
          }
        }
        const int expected = ((cs + 1) / 2) * ((cs + 1) / 2);
        if (static_cast<int>(pts.size()) < 0.6 * expected) continue;
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const auto& p : pts) mean += p;
        mean /= pts.size();
        Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
        for (const auto& p : pts) scatter += (p - mean) * (p - mean).transpose();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter / pts.size());
        const double rms = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
        const double z = mean.z();
        if (rms > options_.cell_max_rms_m * std::max(1.0, z * z)) continue;
        Cell& cell = cells[r * cols + c];
        cell.planar = true;
        cell.centroid = mean;
        cell.normal = eig.eigenvectors().col(0);
        if (cell.normal.dot(mean) > 0) cell.normal = -cell.normal;  // towards the camera
        cell.z = z;
      }
    }
    // Region growing over the cell grid, from the first planar cell in row-major order.
    const Eigen::Vector3d up = up_given ? up_given->normalized() : Eigen::Vector3d(0, -1, 0);
    const double cos_merge = std::cos(options_.merge_angle_deg * kDegree);
    std::vector<int> region_of(cells.size(), -1);
    Segmentation out;
    out.region = Image<std::int32_t>(w, h, -1);
    int next = 0;
    for (int seed = 0; seed < static_cast<int>(cells.size()); ++seed) {
      if (!cells[seed].planar || region_of[seed] >= 0) continue;
      std::vector<int> members{seed};
      std::deque<int> queue{seed};
      region_of[seed] = -2 - seed;  // visiting
      Eigen::Vector3d n = cells[seed].normal, centroid_sum = cells[seed].centroid;
      while (!queue.empty()) {
        const int i = queue.front();
        queue.pop_front();
        const int r = i / cols, c = i % cols;
        const int neighbours[4] = {r > 0 ? i - cols : -1, r + 1 < rows ? i + cols : -1, c > 0 ? i - 1 : -1,
                                   c + 1 < cols ? i + 1 : -1};
        for (int j : neighbours) {
          if (j < 0 || !cells[j].planar || region_of[j] != -1) continue;
          const Eigen::Vector3d centroid = centroid_sum / members.size();
          const double offset = std::abs(n.dot(cells[j].centroid - centroid));
          if (cells[j].normal.dot(n) < cos_merge ||
              offset > options_.merge_distance_m * std::max(1.0, cells[j].z * cells[j].z)) {
            continue;
          }
          region_of[j] = -2 - seed;
          members.push_back(j);
          queue.push_back(j);
          centroid_sum += cells[j].centroid;
          n = (n * (members.size() - 1) + cells[j].normal).normalized();
        }
      }
      const bool large = static_cast<int>(members.size()) >= options_.min_region_cells;
      const double along_up = n.dot(up);
      const bool wall = std::abs(along_up) < std::sin(options_.vertical_tolerance_deg * kDegree);
      const bool floor = along_up > std::cos(options_.floor_tolerance_deg * kDegree);
      const int label = large && (wall || floor) ? next++ : -1;
      if (label >= 0) out.kinds.push_back(wall ? RegionKind::kWall : RegionKind::kFloor);
      for (int i : members) {
        region_of[i] = label >= 0 ? label : -3;
        if (label < 0) continue;
        const int r = i / cols, c = i % cols;
        for (int v = r * cs; v < (r + 1) * cs; ++v) {
          for (int u = c * cs; u < (c + 1) * cs; ++u) out.region(u, v) = label;
        }
      }
    }
    return out;
  }

 private:
  GeometricSegmenterOptions options_;
};

}  // namespace

std::unique_ptr<Segmenter> MakeOracleSegmenter(const OracleSegmenterOptions& options, std::uint64_t seed) {
  return std::make_unique<OracleSegmenter>(options, seed);
}

std::unique_ptr<Segmenter> MakeGeometricSegmenter(const GeometricSegmenterOptions& options) {
  return std::make_unique<GeometricSegmenter>(options);
}

}  // namespace bimslam::slam

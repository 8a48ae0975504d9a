#include <opencv2/imgproc.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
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
        const cv::Mat kernel =
            cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * std::abs(border) + 1, 2 * std::abs(border) + 1));
        if (border < 0) cv::erode(mask, mask, kernel);
        if (border > 0) cv::dilate(mask, mask, kernel);
      }
      if (g.kind == RegionKind::kWall && hole < options_.hole_probability) {
        const int p = g.pixels[hole_at];
        cv::circle(mask, cv::Point(p % w, p / w), static_cast<int>(hole_radius), cv::Scalar(0), cv::FILLED);
      }
      if (g.kind == RegionKind::kWall && bleed < options_.bleed_probability) {
        cv::Mat grown;
        cv::dilate(mask, grown,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * bleed_pixels + 1, 2 * bleed_pixels + 1)));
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
      if (count > 0)
        out.kinds.push_back(g.kind);
      else
        for (int i = 0; i < w * h; ++i)
          if (out.region.data()[i] == index) out.region.data()[i] = -1;
    }
    return out;
  }

 private:
  OracleSegmenterOptions options_;
  std::uint64_t seed_;
};

// Planes from depth alone. A stereo camera's depth noise is a disparity noise: sigma_z = k z^2
// is a noise of k on the inverse depth w = 1/z, the same at every depth. And a plane n.p = h
// seen through pixel ray r = (x, y, 1) has w = (n / h).r, linear in the ray. So a plane is
// fitted by ordinary least squares of w on r, whose residuals are k-sized wherever the pixels lie
// on the plane, however far and however slanted it is: one test, in units of k, says whether
// pixels lie on a plane. Cells of the image are fitted first; regions grow over the cells whose
// pixels fit the region's plane (its fit refined as it grows), then over the single pixels at
// their borders; large regions are kept, vertical ones as walls, those facing up as floor.
class GeometricSegmenter : public Segmenter {
 public:
  explicit GeometricSegmenter(const GeometricSegmenterOptions& o) : options_(o) {}

  Segmentation Segment(const RgbdFrame& frame, const CameraModel& camera,
                       const std::optional<Eigen::Vector3d>& up_given) override {
    const int w = frame.depth.width(), h = frame.depth.height();
    const int cs = options_.cell_pixels;
    const int cols = w / cs, rows = h / cs;
    const double k = options_.noise_at_1m;
    const double max_z = options_.max_depth_m;
    const auto ray = [&](int u, int v) {
      return Eigen::Vector3d((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
    };
    const auto inverse_depth = [&](int u, int v) {
      const float z = frame.depth(u, v);
      return std::isfinite(z) && z > 0.f && z <= max_z ? 1.0 / z : 0.0;
    };

    std::vector<Moments> cells(static_cast<size_t>(cols) * rows);
    std::vector<double> cell_rms(cells.size(), std::numeric_limits<double>::infinity());
    const int min_valid = static_cast<int>(std::ceil(options_.min_valid_fraction * cs * cs));
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        Moments& m = cells[r * cols + c];
        for (int v = r * cs; v < (r + 1) * cs; ++v) {
          for (int u = c * cs; u < (c + 1) * cs; ++u) {
            const double iz = inverse_depth(u, v);
            if (iz > 0.0) m.Add(ray(u, v), iz);
          }
        }
        if (m.n < min_valid) continue;
        if (const auto theta = m.Solve())
          cell_rms[r * cols + c] = std::sqrt(m.MeanSquare(*theta) * m.n / (m.n - 3)) / k;
      }
    }
    const auto planar = [&](int i) { return cell_rms[i] <= options_.planar_sigmas; };  // rms in sigmas

    // Seeds in order of their fit, the flattest first (ties: row-major), so that a region starts
    // inside a surface, not on its edge.
    std::vector<int> seeds;
    for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
      if (planar(i)) seeds.push_back(i);
    }
    std::stable_sort(seeds.begin(), seeds.end(), [&](int a, int b) { return cell_rms[a] < cell_rms[b]; });

    const Eigen::Vector3d up = up_given ? up_given->normalized() : Eigen::Vector3d(0, -1, 0);
    const double merge_ms = options_.merge_sigmas * options_.merge_sigmas * k * k;
    std::vector<int> region_of(cells.size(), -1);  // -1 free, >= 0 a grown region (kept or not)
    std::vector<Region> regions;
    for (int seed : seeds) {
      if (region_of[seed] != -1) continue;
      const int id = static_cast<int>(regions.size());
      Region region;
      region.moments = cells[seed];
      region.theta = *region.moments.Solve();
      region.cells = {seed};
      region_of[seed] = id;
      std::deque<int> queue{seed};
      while (!queue.empty()) {
        const int i = queue.front();
        queue.pop_front();
        const int r = i / cols, c = i % cols;
        const int neighbours[4] = {r > 0 ? i - cols : -1, r + 1 < rows ? i + cols : -1, c > 0 ? i - 1 : -1,
                                   c + 1 < cols ? i + 1 : -1};
        for (int j : neighbours) {
          if (j < 0 || region_of[j] != -1 || !planar(j)) continue;
          if (cells[j].MeanSquare(region.theta) > merge_ms) continue;
          region_of[j] = id;
          region.cells.push_back(j);
          region.moments += cells[j];
          if (const auto theta = region.moments.Solve()) region.theta = *theta;
          queue.push_back(j);
        }
      }
      regions.push_back(std::move(region));
    }

    Segmentation out;
    out.region = Image<std::int32_t>(w, h, -1);
    // Regions large enough to be kept by their cells alone or with their border pixels; the
    // border pixels are claimed first (a pixel goes to the region of a neighbouring cell whose
    // plane it fits best, within pixel_sigmas).
    std::vector<std::int32_t> pixel_region(static_cast<size_t>(w) * h, -1);
    const double band = options_.pixel_sigmas * k;
    std::vector<int> pixels_of(regions.size(), 0);
    for (size_t id = 0; id < regions.size(); ++id) {
      for (int i : regions[id].cells) {
        const int r = i / cols, c = i % cols;
        for (int v = r * cs; v < (r + 1) * cs; ++v) {
          for (int u = c * cs; u < (c + 1) * cs; ++u) {
            const double iz = inverse_depth(u, v);
            if (iz > 0.0 && std::abs(iz - regions[id].theta.dot(ray(u, v))) <= band) {
              pixel_region[v * w + u] = static_cast<std::int32_t>(id);
              ++pixels_of[id];
            }
          }
        }
      }
    }
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const int i = r * cols + c;
        if (region_of[i] != -1) continue;
        std::vector<int> near;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
            const int id = region_of[rr * cols + cc];
            if (id >= 0 && std::find(near.begin(), near.end(), id) == near.end()) near.push_back(id);
          }
        }
        if (near.empty()) continue;
        for (int v = r * cs; v < (r + 1) * cs; ++v) {
          for (int u = c * cs; u < (c + 1) * cs; ++u) {
            const double iz = inverse_depth(u, v);
            if (iz <= 0.0) continue;
            const Eigen::Vector3d ray_uv = ray(u, v);
            double best = std::numeric_limits<double>::infinity();
            int best_id = -1;
            for (int id : near) {
              const double e = std::abs(iz - regions[id].theta.dot(ray_uv));
              if (e <= band && e < best) {
                best = e;
                best_id = id;
              }
            }
            if (best_id >= 0) {
              pixel_region[v * w + u] = best_id;
              ++pixels_of[best_id];
            }
          }
        }
      }
    }
    // How high each region reaches (up . p, relative to the camera) and whether the image's top
    // edge cuts it: a wall rises to the ceiling, above the furniture and the stacks before it.
    std::vector<double> top(regions.size(), -std::numeric_limits<double>::infinity());
    std::vector<char> cut_at_top(regions.size(), 0);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::int32_t id = pixel_region[v * w + u];
        if (id < 0) continue;
        const double height = up.dot(ray(u, v)) * frame.depth(u, v);
        top[id] = std::max(top[id], height);
        if (v < cs) cut_at_top[id] = 1;
      }
    }
    // What the image shows just above each region's top edges: a wall meets the ceiling, or rises
    // out of the view; above an object standing before a wall (a cabinet, a desk, a stack of
    // boards) the wall behind it shows, farther away.
    // A region's top edge in a column is its topmost pixel there: the edges of the holes that
    // depth dropout leaves inside a region are not its top, and would outvote it.
    std::vector<int> farther_above(regions.size(), 0), joined_above(regions.size(), 0);
    std::vector<int> column_seen(regions.size(), -1);
    const int gap = std::max(1, options_.edge_gap_pixels);
    for (int u = 0; u < w; ++u) {
      for (int v = 0; v < h; ++v) {
        const std::int32_t id = pixel_region[v * w + u];
        if (id < 0 || column_seen[id] == u) continue;
        column_seen[id] = u;
        if (v < gap) continue;  // cut by the image's top edge
        const float z = frame.depth(u, v), z_above = frame.depth(u, v - gap);
        if (!(std::isfinite(z_above) && z_above > 0.f)) continue;  // glass, sky, out of range: no say
        const double step = BehindStep(z);
        (z_above > z + step ? farther_above : joined_above)[id] += 1;
      }
    }
    const double sin_vertical = std::sin(options_.vertical_tolerance_deg * kDegree);
    const std::vector<char> before_wall = BeforeAWall(frame, regions, pixel_region, pixels_of, ray, up, sin_vertical);
    std::vector<std::int32_t> label(regions.size(), -1);
    const double cos_floor = std::cos(options_.floor_tolerance_deg * kDegree);
    for (size_t id = 0; id < regions.size(); ++id) {
      if (pixels_of[id] < options_.min_region_pixels) continue;
      // theta = n_away / h: the normal pointing away from the camera; the floor's points down.
      const Eigen::Vector3d n = -regions[id].theta.normalized();
      const double along_up = n.dot(up);
      const bool wall = std::abs(along_up) < sin_vertical;
      // The plane's distance from the camera: theta = n_away / h.
      const bool floor = along_up > cos_floor && 1.0 / regions[id].theta.norm() >= options_.min_floor_below_camera_m;
      if (!wall && !floor) continue;
      if (wall && !cut_at_top[id] && top[id] < options_.min_top_above_camera_m) continue;
      if (wall && options_.max_behind_share < 1.0 && farther_above[id] + joined_above[id] >= cs &&
          farther_above[id] > options_.max_behind_share * (farther_above[id] + joined_above[id])) {
        continue;
      }
      if (wall && before_wall[id]) continue;
      label[id] = static_cast<std::int32_t>(out.kinds.size());
      out.kinds.push_back(wall ? RegionKind::kWall : RegionKind::kFloor);
    }
    for (size_t i = 0; i < pixel_region.size(); ++i) {
      if (pixel_region[i] >= 0) out.region.data()[i] = label[pixel_region[i]];
    }
    return out;
  }

 private:
  struct Moments;
  struct Region;

  // How much farther than depth z a surface must be to stand behind it: 3 sigma_z, at least
  // behind_min_m.
  double BehindStep(double z) const { return std::max(options_.behind_min_m, 3.0 * options_.noise_at_1m * z * z); }

  // Per region, whether a wall shows behind it above or below it, or both left and right of it:
  // along most of the columns (rows) of that side that reach another region within two cells
  // beyond its edge, the first such region is a vertical plane parallel to it, between
  // max(before_wall_min_m, before_wall_sigmas sigma_z) and max_before_wall_m farther away at that
  // pixel (both fitted planes evaluated there, not the pixel's noisy depth). Regions too small
  // to be kept, and strips one cell thick, are looked through.
  template <typename Ray>
  std::vector<char> BeforeAWall(const RgbdFrame& frame, const std::vector<Region>& regions,
                                const std::vector<std::int32_t>& pixel_region, const std::vector<int>& pixels_of,
                                const Ray& ray, const Eigen::Vector3d& up, double sin_vertical) const {
    std::vector<char> before(regions.size(), 0);
    if (options_.max_before_wall_m <= 0.0) return before;
    const int w = frame.depth.width(), h = frame.depth.height();
    const double cos_parallel = std::cos(options_.vertical_tolerance_deg * kDegree);
    const int gap = std::max(1, options_.edge_gap_pixels), reach = 2 * options_.cell_pixels;
    std::vector<Eigen::Vector3d> normal(regions.size());
    for (size_t id = 0; id < regions.size(); ++id) normal[id] = -regions[id].theta.normalized();
    // Regions looked through: those too small to be kept, and strips one cell thick (fewer cells
    // than twice their longer side, in cells), the ramps that the cells along an edge between two
    // surfaces fit, on neither of them.
    std::vector<char> through(regions.size(), 0);
    const int cols = w / options_.cell_pixels;
    for (size_t id = 0; id < regions.size(); ++id) {
      int r0 = std::numeric_limits<int>::max(), r1 = -1, c0 = std::numeric_limits<int>::max(), c1 = -1;
      for (int i : regions[id].cells) {
        r0 = std::min(r0, i / cols);
        r1 = std::max(r1, i / cols);
        c0 = std::min(c0, i % cols);
        c1 = std::max(c1, i % cols);
      }
      const int longer = std::max(r1 - r0, c1 - c0) + 1;
      through[id] =
          pixels_of[id] < options_.min_region_pixels || static_cast<int>(regions[id].cells.size()) < 2 * longer;
    }
    const auto wall_behind = [&](std::int32_t id, std::int32_t other, int u, int v) {
      if (std::abs(normal[other].dot(up)) >= sin_vertical || normal[id].dot(normal[other]) < cos_parallel) return false;
      const Eigen::Vector3d r = ray(u, v);
      const double w_id = regions[id].theta.dot(r), w_other = regions[other].theta.dot(r);
      if (!(w_id > 0.0 && w_other > 0.0)) return false;
      const double z = 1.0 / w_id, behind = 1.0 / w_other - z;
      const double step =
          std::max(options_.before_wall_min_m, options_.before_wall_sigmas * options_.noise_at_1m * z * z);
      return behind >= step && behind <= options_.max_before_wall_m;
    };
    enum { kLeft, kRight, kTop, kBottom };
    std::vector<std::array<int, 4>> reached(regions.size(), {0, 0, 0, 0}), shows(regions.size(), {0, 0, 0, 0});
    // From an edge pixel (u, v) of region id outward along (du, dv): the first other region.
    const auto look = [&](std::int32_t id, int u, int v, int du, int dv, int side) {
      for (int step = gap; step <= reach; ++step) {
        const int uu = u + step * du, vv = v + step * dv;
        if (uu < 0 || uu >= w || vv < 0 || vv >= h) return;  // the image's edge cuts the region here
        const std::int32_t other = pixel_region[vv * w + uu];
        if (other < 0 || other == id || through[other]) continue;
        ++reached[id][side];
        shows[id][side] += wall_behind(id, other, uu, vv);
        return;
      }
    };
    // Each region's outermost pixel towards each side on every line across it (each row for left
    // and right, each column for top and bottom), found scanning in from that side's image edge.
    constexpr int kOutward[4][2] = {{-1, 0}, {+1, 0}, {0, -1}, {0, +1}};  // (du, dv) per side
    std::vector<int> seen(regions.size(), -1);
    for (int side = kLeft; side <= kBottom; ++side) {
      const int du = kOutward[side][0], dv = kOutward[side][1];
      const bool rows = dv == 0;
      const int lines = rows ? h : w, length = rows ? w : h;
      std::fill(seen.begin(), seen.end(), -1);
      for (int line = 0; line < lines; ++line) {
        for (int k = 0; k < length; ++k) {
          const int along = du + dv < 0 ? k : length - 1 - k;
          const int u = rows ? along : line, v = rows ? line : along;
          const std::int32_t id = pixel_region[v * w + u];
          if (id < 0 || seen[id] == line) continue;
          seen[id] = line;
          look(id, u, v, du, dv, side);
        }
      }
    }
    for (size_t id = 0; id < regions.size(); ++id) {
      // "Most" of a side that at least one cell's height (width) of its lines reach.
      const auto shows_wall = [&](int side) {
        return reached[id][side] >= options_.cell_pixels && 2 * shows[id][side] > reached[id][side];
      };
      before[id] = shows_wall(kTop) || shows_wall(kBottom) || (shows_wall(kLeft) && shows_wall(kRight));
    }
    return before;
  }

  // The normal equations of w = theta.r over a set of pixels.
  struct Moments {
    Eigen::Matrix3d rr = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rw = Eigen::Vector3d::Zero();
    double ww = 0.0;
    int n = 0;
    void Add(const Eigen::Vector3d& r, double w) {
      rr.noalias() += r * r.transpose();
      rw += r * w;
      ww += w * w;
      ++n;
    }
    Moments& operator+=(const Moments& o) {
      rr += o.rr;
      rw += o.rw;
      ww += o.ww;
      n += o.n;
      return *this;
    }
    std::optional<Eigen::Vector3d> Solve() const {
      if (n < 3) return std::nullopt;
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(rr);
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return std::nullopt;
      const Eigen::Vector3d theta = ldlt.solve(rw);
      // In front of the camera where its pixels are: theta . r = 1/z > 0 on them (a floor below a
      // level camera, or a wall along the optical axis, has theta.z = 0).
      if (!theta.allFinite() || !(theta.dot(rw) > 0.0)) return std::nullopt;
      return theta;
    }
    // The mean squared residual of these pixels against the plane theta.
    double MeanSquare(const Eigen::Vector3d& theta) const {
      return std::max(0.0, ww - 2.0 * theta.dot(rw) + theta.dot(rr * theta)) / std::max(n, 1);
    }
  };

  struct Region {
    Moments moments;
    Eigen::Vector3d theta;
    std::vector<int> cells;
  };

  GeometricSegmenterOptions options_;
};

}  // namespace

std::unique_ptr<Segmenter> MakeOracleSegmenter(const OracleSegmenterOptions& options, std::uint64_t seed) {
  return std::make_unique<OracleSegmenter>(options, seed);
}

std::unique_ptr<Segmenter> MakeGeometricSegmenter(const GeometricSegmenterOptions& options) {
  return std::make_unique<GeometricSegmenter>(options);
}

std::unique_ptr<Segmenter> MakeSegmenter(const WallsOptions& options) {
  if (options.segmenter == SegmenterKind::kNetwork) return MakeNetworkSegmenter(options.network, options.seed);
  if (options.segmenter == SegmenterKind::kOracle) return MakeOracleSegmenter(options.oracle, options.seed);
  return MakeGeometricSegmenter(options.geometric);
}

}  // namespace bimslam::slam

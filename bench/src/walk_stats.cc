#include "bimslam/bench/walk_stats.h"

#include <opencv2/core.hpp>
#include <opencv2/rgbd.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bimslam/slam/orb_extractor.h"

namespace bimslam::bench {

std::vector<std::string> WalkStatsOptions::Validate() const {
  std::vector<std::string> problems;
  if (!(window_s > 0.0)) problems.push_back("window_s must be positive");
  if (!(patch_fraction > 0.0 && patch_fraction <= 1.0)) problems.push_back("patch_fraction must be in (0, 1]");
  if (!(min_patch_valid >= 0.0 && min_patch_valid <= 1.0)) problems.push_back("min_patch_valid must be in [0, 1]");
  if (!(fill_threshold > 0.0 && fill_threshold < 1.0)) problems.push_back("fill_threshold must be in (0, 1)");
  if (!(plane_threshold_m > 0.0)) problems.push_back("plane_threshold_m must be positive");
  if (!(sensor_error_a >= 0.0)) problems.push_back("sensor_error_a must not be negative");
  if (plane_blocks_across < 2) problems.push_back("plane_blocks_across must be at least 2");
  if (!(vertical_tolerance_deg > 0.0 && vertical_tolerance_deg < 90.0)) {
    problems.push_back("vertical_tolerance_deg must be in (0, 90)");
  }
  return problems;
}

Distribution Distribution::Of(std::vector<double> values) {
  Distribution d;
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  d.n = values.size();
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  double sum = 0.0;
  for (double v : values) sum += v;
  d.mean = sum / static_cast<double>(values.size());
  const auto quantile = [&values](double q) {
    const double x = q * static_cast<double>(values.size() - 1);
    const size_t i = static_cast<size_t>(std::floor(x));
    const size_t j = std::min(i + 1, values.size() - 1);
    return values[i] + (x - static_cast<double>(i)) * (values[j] - values[i]);
  };
  d.p10 = quantile(0.1);
  d.median = quantile(0.5);
  d.p90 = quantile(0.9);
  return d;
}

void MotionRates(const StampedTrajectory& poses, double window_s, std::vector<double>* angular_rate_deg_s,
                 std::vector<double>* speed_m_s) {
  const auto window_ns = static_cast<std::int64_t>(std::llround(window_s * 1e9));
  size_t i = 0;
  while (i < poses.size()) {
    size_t j = i + 1;
    while (j < poses.size() && poses[j].t_ns - poses[i].t_ns < window_ns) ++j;
    if (j >= poses.size()) break;
    const double dt = (poses[j].t_ns - poses[i].t_ns) * 1e-9;
    // A gap in the recording (lost motion capture) is not a window.
    if (dt <= 2.0 * window_s) {
      const Eigen::AngleAxisd step(poses[i].T_w_c.quaternion().conjugate() * poses[j].T_w_c.quaternion());
      if (angular_rate_deg_s) angular_rate_deg_s->push_back(std::abs(step.angle()) * 180.0 / M_PI / dt);
      if (speed_m_s) speed_m_s->push_back((poses[j].T_w_c.translation() - poses[i].T_w_c.translation()).norm() / dt);
    }
    i = j;
  }
}

struct ViewMeter::Impl {
  CameraModel camera;
  WalkStatsOptions options;
  slam::OrbExtractor orb;
  Impl(const CameraModel& c, const WalkStatsOptions& o, const slam::ExtractorOptions& e)
      : camera(c), options(o), orb(e, c) {}
};

ViewMeter::ViewMeter(const CameraModel& camera, const WalkStatsOptions& options, const slam::ExtractorOptions& orb)
    : impl_(std::make_unique<Impl>(camera, options, orb)) {}
ViewMeter::~ViewMeter() = default;

ViewStats ViewMeter::Measure(const RgbdFrame& frame, const std::optional<Eigen::Vector3d>& up_c) const {
  const CameraModel& c = impl_->camera;
  const WalkStatsOptions& o = impl_->options;
  const int w = frame.depth.width(), h = frame.depth.height();
  ViewStats out;
  // The facing distance: the median valid depth of the central patch.
  {
    const int pw = std::max(1, static_cast<int>(std::lround(o.patch_fraction * w)));
    const int ph = std::max(1, static_cast<int>(std::lround(o.patch_fraction * h)));
    std::vector<float> z;
    for (int v = (h - ph) / 2; v < (h - ph) / 2 + ph; ++v) {
      for (int u = (w - pw) / 2; u < (w - pw) / 2 + pw; ++u) {
        const float d = frame.depth(u, v);
        if (std::isfinite(d) && d > 0.f) z.push_back(d);
      }
    }
    if (!z.empty() && static_cast<double>(z.size()) >= o.min_patch_valid * pw * ph) {
      std::nth_element(z.begin(), z.begin() + static_cast<long>(z.size() / 2), z.end());
      out.facing_distance_m = z[z.size() / 2];
    }
  }
  // Planes: RgbdPlane over the back-projected depth (NaN where invalid).
  cv::Mat points(h, w, CV_32FC3);
  for (int v = 0; v < h; ++v) {
    auto* row = points.ptr<cv::Vec3f>(v);
    for (int u = 0; u < w; ++u) {
      const float d = frame.depth(u, v);
      if (std::isfinite(d) && d > 0.f) {
        const Eigen::Vector3d p = c.Unproject(Eigen::Vector2d(u, v), d);
        row[u] = cv::Vec3f(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
      } else {
        const float nan = std::numeric_limits<float>::quiet_NaN();
        row[u] = cv::Vec3f(nan, nan, nan);
      }
    }
  }
  const int block = std::max(4, w / o.plane_blocks_across);
  cv::rgbd::RgbdPlane finder(cv::rgbd::RgbdPlane::RGBD_PLANE_METHOD_DEFAULT, block, block * block, o.plane_threshold_m,
                             o.sensor_error_a);
  cv::Mat mask, coefficients;
  finder(points, mask, coefficients);
  std::vector<size_t> pixels(static_cast<size_t>(coefficients.rows), 0);
  for (int v = 0; v < h; ++v) {
    const auto* row = mask.ptr<std::uint8_t>(v);
    for (int u = 0; u < w; ++u) {
      if (row[u] < pixels.size()) ++pixels[row[u]];
    }
  }
  const size_t largest = pixels.empty() ? 0 : *std::max_element(pixels.begin(), pixels.end());
  out.largest_plane_share = static_cast<double>(largest) / (static_cast<double>(w) * h);
  // Which planes are vertical: normal within the tolerance of level.
  std::vector<bool> vertical(pixels.size(), false);
  if (up_c) {
    const double max_sin = std::sin(o.vertical_tolerance_deg * M_PI / 180.0);
    for (int i = 0; i < coefficients.rows; ++i) {
      const Eigen::Vector3d n(coefficients.at<float>(i, 0), coefficients.at<float>(i, 1), coefficients.at<float>(i, 2));
      vertical[static_cast<size_t>(i)] = n.norm() > 0.0 && std::abs(n.normalized().dot(up_c->normalized())) <= max_sin;
    }
  }
  const slam::Features features = impl_->orb.Extract(frame, 0.05 * c.fx, 1e9);
  out.keypoints = features.size();
  if (up_c && !features.keypoints.empty()) {
    size_t on_vertical = 0;
    for (const slam::Keypoint& k : features.keypoints) {
      const int u = std::clamp(static_cast<int>(std::lround(k.uv.x())), 0, w - 1);
      const int v = std::clamp(static_cast<int>(std::lround(k.uv.y())), 0, h - 1);
      const std::uint8_t label = mask.at<std::uint8_t>(v, u);
      on_vertical += label < vertical.size() && vertical[label];
    }
    out.vertical_keypoint_share = static_cast<double>(on_vertical) / static_cast<double>(features.size());
  }
  return out;
}

WalkStats WalkStatsCollector::Finish() const {
  WalkStats s;
  s.name = name_;
  std::vector<double> rates, speeds;
  MotionRates(poses_, options_.window_s, &rates, &speeds);
  s.angular_rate_deg_s = Distribution::Of(rates);
  s.speed_m_s = Distribution::Of(speeds);
  std::vector<double> facing, share, keypoints, vertical;
  size_t filled = 0;
  for (const ViewStats& v : views_) {
    if (v.facing_distance_m) facing.push_back(*v.facing_distance_m);
    share.push_back(v.largest_plane_share);
    keypoints.push_back(static_cast<double>(v.keypoints));
    if (v.vertical_keypoint_share) vertical.push_back(*v.vertical_keypoint_share);
    filled += v.largest_plane_share > options_.fill_threshold;
  }
  s.frames = views_.size();
  s.facing_distance_m = Distribution::Of(facing);
  s.largest_plane_share = Distribution::Of(share);
  s.keypoints = Distribution::Of(keypoints);
  s.vertical_keypoint_share = Distribution::Of(vertical);
  if (!views_.empty()) s.filled_frame_share = static_cast<double>(filled) / static_cast<double>(views_.size());
  s.views = views_;
  return s;
}

WalkStats MeasureSource(const std::string& name, sim::FrameSource& source, size_t every, const StampedTrajectory& poses,
                        const WalkStatsOptions& options, const slam::ExtractorOptions& orb) {
  const ViewMeter meter(source.camera(), options, orb);
  WalkStatsCollector collector(name, options);
  StampedTrajectory own;
  const size_t step = std::max<size_t>(every, 1);
  for (size_t k = 0;; ++k) {
    std::optional<sim::SourceFrame> f = source.Next();
    if (!f) break;
    if (f->T_w_c) own.push_back({f->frame.t_ns, *f->T_w_c});
    if (k % step) continue;
    std::optional<Eigen::Vector3d> up_c;
    if (f->T_w_c) up_c = f->T_w_c->quaternion().conjugate() * Eigen::Vector3d::UnitZ();
    ViewStats view = meter.Measure(f->frame, up_c);
    view.t_ns = f->frame.t_ns;
    collector.AddView(view);
  }
  collector.SetPoses(poses.empty() ? own : poses);
  return collector.Finish();
}

namespace {

struct Row {
  const char* label;
  const Distribution WalkStats::*member;
  double scale;
  const char* format;
};

const Row kRows[] = {
    {"angular rate (deg/s)", &WalkStats::angular_rate_deg_s, 1.0, "%.1f"},
    {"speed (m/s)", &WalkStats::speed_m_s, 1.0, "%.2f"},
    {"facing distance (m)", &WalkStats::facing_distance_m, 1.0, "%.2f"},
    {"largest plane (% of view)", &WalkStats::largest_plane_share, 100.0, "%.0f"},
    {"ORB keypoints per frame", &WalkStats::keypoints, 1.0, "%.0f"},
    {"keypoints on vertical planes (%)", &WalkStats::vertical_keypoint_share, 100.0, "%.0f"},
};

std::string Cell(const Distribution& d, double scale, const char* format) {
  if (d.n == 0) return "n/a";
  char a[32], b[32], c[32];
  std::snprintf(a, sizeof a, format, d.median * scale);
  std::snprintf(b, sizeof b, format, d.p10 * scale);
  std::snprintf(c, sizeof c, format, d.p90 * scale);
  return std::string(a) + " (" + b + "–" + c + ")";
}

nlohmann::json ToJson(const Distribution& d) {
  return {{"n", d.n}, {"mean", d.mean}, {"p10", d.p10}, {"median", d.median}, {"p90", d.p90}};
}

}  // namespace

std::string WalkStatsMarkdown(const std::vector<WalkStats>& stats) {
  std::ostringstream md;
  md << "| median (p10–p90) |";
  for (const WalkStats& s : stats) md << ' ' << s.name << " |";
  md << "\n|---|";
  for (size_t i = 0; i < stats.size(); ++i) md << "---|";
  md << '\n';
  for (const Row& r : kRows) {
    md << "| " << r.label << " |";
    for (const WalkStats& s : stats) md << ' ' << Cell(s.*(r.member), r.scale, r.format) << " |";
    md << '\n';
  }
  md << "| frames with one plane > 80 % of the view |";
  for (const WalkStats& s : stats) {
    char cell[32];
    std::snprintf(cell, sizeof cell, " %.1f %% |", 100.0 * s.filled_frame_share);
    md << cell;
  }
  md << "\n| frames measured |";
  for (const WalkStats& s : stats) md << ' ' << s.frames << " |";
  md << '\n';
  return md.str();
}

std::string WalkStatsJson(const std::vector<WalkStats>& stats) {
  nlohmann::json out = nlohmann::json::array();
  for (const WalkStats& s : stats) {
    out.push_back({{"name", s.name},
                   {"frames", s.frames},
                   {"angular_rate_deg_s", ToJson(s.angular_rate_deg_s)},
                   {"speed_m_s", ToJson(s.speed_m_s)},
                   {"facing_distance_m", ToJson(s.facing_distance_m)},
                   {"largest_plane_share", ToJson(s.largest_plane_share)},
                   {"keypoints", ToJson(s.keypoints)},
                   {"vertical_keypoint_share", ToJson(s.vertical_keypoint_share)},
                   {"filled_frame_share", s.filled_frame_share}});
  }
  return out.dump(2) + "\n";
}

std::string WalkFramesCsv(const WalkStats& stats) {
  std::ostringstream csv;
  csv << "t_s,facing_distance_m,largest_plane_share,keypoints,vertical_keypoint_share\n";
  for (const ViewStats& v : stats.views) {
    char line[160];
    std::snprintf(line, sizeof line, "%.3f,%s,%.4f,%zu,%s\n", v.t_ns * 1e-9,
                  v.facing_distance_m ? std::to_string(*v.facing_distance_m).c_str() : "", v.largest_plane_share,
                  v.keypoints, v.vertical_keypoint_share ? std::to_string(*v.vertical_keypoint_share).c_str() : "");
    csv << line;
  }
  return csv.str();
}

}  // namespace bimslam::bench

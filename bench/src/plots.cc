#include "bimslam/bench/plots.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bimslam/bim/plan.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::bench {

void WritePlanOverlay(const bim::Model& plan, const StampedTrajectory& truth, const StampedTrajectory& estimate,
                      const Pose& T_truth_estimate, const std::string& path, const std::vector<bim::PlanMark>& marks) {
  bim::PlanOptions options;
  options.title = "plan, ground truth and estimate";
  bim::PlanPath gt{{}, {0, 160, 0}, "ground truth"}, est{{}, {220, 30, 30}, "estimate (aligned)"};
  for (const StampedPose& p : truth) gt.points.push_back(p.T_w_c.translation().head<2>());
  for (const StampedPose& p : estimate) est.points.push_back((T_truth_estimate * p.T_w_c).translation().head<2>());
  options.paths = {gt, est};
  options.marks = marks;
  bim::WritePlan(plan, path, options);
}

void WriteAteOverTime(const AteResult& ate, const std::string& title, const std::string& path) {
  const int W = 900, H = 420, left = 70, right = 20, top = 40, bottom = 50;
  cv::Mat image(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  if (ate.t_ns.empty()) throw InputError(path, "no matched poses to plot");
  const double t0 = ate.t_ns.front() * 1e-9, t1 = std::max(t0 + 1e-3, ate.t_ns.back() * 1e-9);
  const double emax = std::max(1e-3, *std::max_element(ate.errors_m.begin(), ate.errors_m.end())) * 1.1;
  const auto X = [&](double t) { return left + static_cast<int>((t - t0) / (t1 - t0) * (W - left - right)); };
  const auto Y = [&](double e) { return H - bottom - static_cast<int>(e / emax * (H - top - bottom)); };
  cv::line(image, {left, H - bottom}, {W - right, H - bottom}, cv::Scalar(0, 0, 0), 1);
  cv::line(image, {left, top}, {left, H - bottom}, cv::Scalar(0, 0, 0), 1);
  char text[64];
  for (int k = 0; k <= 4; ++k) {
    const double e = emax * k / 4, t = t0 + (t1 - t0) * k / 4;
    std::snprintf(text, sizeof(text), "%.3f", e);
    cv::putText(image, text, {5, Y(e) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::snprintf(text, sizeof(text), "%.0f", t - t0);
    cv::putText(image, text, {X(t) - 8, H - bottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  cv::putText(image, "time (s)", {W / 2 - 30, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(image, "ATE (m)", {5, top - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::snprintf(text, sizeof(text), "  RMSE %.3f m", ate.stats.rmse);
  cv::putText(image, title + text, {left + 90, top - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  std::vector<cv::Point> points;
  for (size_t i = 0; i < ate.t_ns.size(); ++i) points.emplace_back(X(ate.t_ns[i] * 1e-9), Y(ate.errors_m[i]));
  cv::polylines(image, points, false, cv::Scalar(30, 30, 220), 2, cv::LINE_AA);
  std::vector<uchar> png;
  cv::imencode(".png", image, png);
  WriteFileAtomically(path, std::string(png.begin(), png.end()));
}

}  // namespace bimslam::bench

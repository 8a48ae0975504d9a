// The pose graph on a square walk whose odometry drifts: the loop edge closes it, and the error
// is spread over the odometry edges as least squares on a cycle predicts.
#include "backend/pose_graph.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bimslam::slam {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// The camera axes in the world of a camera held level looking along x (OpenCV camera frame:
// z forward, y down).
Eigen::Matrix3d LevelAlongX() {
  Eigen::Matrix3d R_w_level;
  R_w_level.col(0) = -Eigen::Vector3d::UnitY();
  R_w_level.col(1) = -Eigen::Vector3d::UnitZ();
  R_w_level.col(2) = Eigen::Vector3d::UnitX();
  return R_w_level;
}

// A camera walking a 4 m square, one pose per metre (16 poses, 0 and 15 one metre apart),
// looking along its way, held level.
std::vector<Pose> SquareWalk() {
  const Eigen::Matrix3d R_w_level = LevelAlongX();
  std::vector<Pose> T_w_c;
  Eigen::Vector3d c(0.0, 0.0, 1.5);
  for (int side = 0; side < 4; ++side) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(side * M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (int step = 0; step < 4; ++step) {
      T_w_c.emplace_back(Eigen::Matrix3d(R * R_w_level), c);
      c += R * Eigen::Vector3d::UnitX();
    }
  }
  return T_w_c;
}

constexpr double kOdometrySigma = 0.01;       // m, and rad unless the rotations are stiff
constexpr double kStiffRotationSigma = 1e-4;  // rad: rotations as a gyro measures them
constexpr double kLoopWeight = 100.0;         // the loop edge's information over an odometry edge's

struct Graph {
  std::vector<Pose> truth;  // T_c_w
  PoseGraphProblem problem;
  int odometry_edges = 0;
};

// Odometry edges k -> k+1 that each add `bias_w` (world frame) to the camera's step, composed
// into the initial estimate from the true first pose; one exact loop edge 15 -> 0.
Graph DriftingSquare(const Eigen::Vector3d& bias_w, double rotation_sigma = kOdometrySigma) {
  Graph g;
  const std::vector<Pose> T_w_c = SquareWalk();
  for (const Pose& T : T_w_c) g.truth.push_back(T.Inverse());
  const int n = static_cast<int>(T_w_c.size());
  Eigen::Vector3d c = T_w_c[0].translation();
  g.problem.T_c_w[0] = g.truth[0];
  Matrix6d odometry_information = Matrix6d::Identity() / (kOdometrySigma * kOdometrySigma);
  odometry_information.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() / (rotation_sigma * rotation_sigma);
  for (int k = 0; k + 1 < n; ++k) {
    const Eigen::Vector3d step = T_w_c[k + 1].translation() - T_w_c[k].translation() + bias_w;
    c += step;
    g.problem.T_c_w[k + 1] = Pose(T_w_c[k + 1].rotation(), c).Inverse();
    PoseGraphEdge e;
    e.i = k;
    e.j = k + 1;
    // T_i_j = T_i_w T_w_j: rotation exact, translation R_i_w * step.
    e.T_i_j = Pose(g.truth[k].rotation() * T_w_c[k + 1].rotation(), g.truth[k].rotation() * step);
    e.information = odometry_information;
    e.kind = PoseGraphEdge::Kind::kOdometry;
    g.problem.edges.push_back(e);
    ++g.odometry_edges;
  }
  PoseGraphEdge loop;
  loop.i = n - 1;
  loop.j = 0;
  loop.T_i_j = g.truth[n - 1] * g.truth[0].Inverse();
  loop.information = kLoopWeight * odometry_information;
  loop.kind = PoseGraphEdge::Kind::kLoop;
  g.problem.edges.push_back(loop);
  return g;
}

double CentreError(const Pose& T_c_w, const Pose& truth) {
  return (T_c_w.Inverse().translation() - truth.Inverse().translation()).norm();
}

TEST(PoseGraph, SpreadsALoopErrorAlongTheLoop) {
  const Eigen::Vector3d bias_w(0.02, 0.01, 0.0);  // 2.2 cm per metre walked
  const Graph g = DriftingSquare(bias_w, kStiffRotationSigma);
  const int n = g.odometry_edges;  // 15
  const KeyFrameId last = n;
  // Before: the drift adds up to n |b| = 0.34 m at the end, all of it in the loop edge.
  EXPECT_NEAR(CentreError(g.problem.T_c_w.at(last), g.truth[last]), n * bias_w.norm(), 1e-9);

  const PoseGraphResult r = OptimisePoseGraph(g.problem, PoseGraphSettings{});
  ASSERT_TRUE(r.usable);
  EXPECT_LT(r.final_cost, 1e-3 * r.initial_cost);
  EXPECT_TRUE(r.T_c_w.at(0).IsApprox(g.truth[0], 0.0, 0.0));  // the gauge did not move

  // Least squares on a cycle: every edge carries the same whitened correction. With odometry
  // information a and loop information w a, a r_k = w a r_loop = lambda, and the cycle closes,
  // sum_k (step_k + b + r_k) + r_loop = 0, so r_k = -n b / (n + 1/w) and the camera centre of
  // pose k is off by k b / (n w + 1): at most n |b| / (n w + 1) ~ |b| / w, 0.2 mm here. That
  // holds while the rotations stay put: they are exact in every measurement, and only the
  // translation errors, measured in frame i, pull on them. With rotations (sigma_r) far stiffer
  // than translations (sigma_t per metre walked) that pull turns them by ~(sigma_r / sigma_t)^2
  // of the residual, 1e-4 here; the factor 2 covers it.
  const double end_bound = 2.0 * n * bias_w.norm() / (n * kLoopWeight + 1.0);
  double worst = 0.0;
  for (int k = 0; k <= n; ++k) worst = std::max(worst, CentreError(r.T_c_w.at(k), g.truth[k]));
  EXPECT_LT(CentreError(r.T_c_w.at(last), g.truth[last]), end_bound);
  EXPECT_LT(worst, end_bound);

  // Spread: each odometry edge's translation residual is |b| n / (n + 1/w) within 10 %, the
  // loop edge's 1/w of it.
  const double expected = bias_w.norm() * n / (n + 1.0 / kLoopWeight);
  for (const PoseGraphEdge& e : g.problem.edges) {
    const Eigen::Matrix<double, 6, 1> err = PoseGraphEdgeError(e, r.T_c_w.at(e.i), r.T_c_w.at(e.j));
    const double translation_m = err.head<3>().norm() / std::sqrt(e.information(0, 0));
    if (e.kind == PoseGraphEdge::Kind::kOdometry) {
      EXPECT_NEAR(translation_m, expected, 0.1 * expected) << e.i << " -> " << e.j;
    } else {
      EXPECT_NEAR(translation_m, expected / kLoopWeight, 0.1 * expected / kLoopWeight);
    }
  }
}

TEST(PoseGraph, ClosesTheLoopWhenRotationsGiveWayToo) {
  // Rotations as uncertain as translations: the translation residuals, measured in frame i,
  // now also turn the poses, so the poses do not return to the truth; but the loop still
  // closes and its error is still shared out equally over the odometry edges (the cycle is
  // symmetric: every edge is a 1 m step with the same bias).
  const Eigen::Vector3d bias_w(0.02, 0.01, 0.0);
  const Graph g = DriftingSquare(bias_w);
  const PoseGraphResult r = OptimisePoseGraph(g.problem, PoseGraphSettings{});
  ASSERT_TRUE(r.usable);
  EXPECT_LT(r.final_cost, 0.1 * r.initial_cost);
  std::vector<double> odometry;
  double loop_m = 0.0;
  for (const PoseGraphEdge& e : g.problem.edges) {
    const double t =
        PoseGraphEdgeError(e, r.T_c_w.at(e.i), r.T_c_w.at(e.j)).head<3>().norm() / std::sqrt(e.information(0, 0));
    if (e.kind == PoseGraphEdge::Kind::kOdometry) {
      odometry.push_back(t);
    } else {
      loop_m = t;
    }
  }
  const auto [lo, hi] = std::minmax_element(odometry.begin(), odometry.end());
  EXPECT_LT(*hi, 1.1 * *lo);
  EXPECT_GT(*lo, 0.0);
  // The stiff loop edge takes ~1/w of an odometry edge's share: the loop, 0.34 m open before,
  // closes to within that.
  EXPECT_LT(loop_m, 2.0 * *hi / kLoopWeight);
}

// The angle between two poses' views of the world's up.
double TiltBetween(const Pose& T_c_w, const Pose& truth) {
  const Eigen::Vector3d a = T_c_w.rotation() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d b = truth.rotation() * Eigen::Vector3d::UnitZ();
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// An odometry that tilts the camera by delta about its x axis at every step, a rotation drift
// that no loop corrects, and every pose's up measured (the level surfaces in its depth): the
// up factors hold the tilt. Each step's drift is shared between the odometry edge and the up
// factors over the ~sigma_up / sigma_odometry steps in which the up factors outweigh the
// odometry, so the tilt stays within delta (sigma_up / sigma_odometry + 1) (a factor 2 of
// margin below), where the odometry alone reaches n delta.
TEST(PoseGraph, MeasuredUpHoldsTheTiltAnOdometryDrifts) {
  // A straight walk, one pose per metre, looking along it: the tilt about the camera's x axis
  // adds up.
  std::vector<Pose> T_w_c;
  for (int k = 0; k < 16; ++k) T_w_c.emplace_back(LevelAlongX(), Eigen::Vector3d(k, 0.0, 1.5));
  const int n = static_cast<int>(T_w_c.size());
  const double delta = 0.5 * M_PI / 180.0, sigma_up = 1.0 * M_PI / 180.0;
  const Pose tilt(Eigen::Quaterniond(Eigen::AngleAxisd(delta, Eigen::Vector3d::UnitX())), Eigen::Vector3d::Zero());
  std::vector<Pose> truth;
  for (const Pose& T : T_w_c) truth.push_back(T.Inverse());
  PoseGraphProblem problem;
  problem.T_c_w[0] = truth[0];
  Pose estimate_w_c = T_w_c[0];
  for (int k = 0; k + 1 < n; ++k) {
    PoseGraphEdge e;
    e.i = k;
    e.j = k + 1;
    e.T_i_j = truth[k] * T_w_c[k + 1] * tilt;
    e.information = Matrix6d::Identity() / (kOdometrySigma * kOdometrySigma);
    problem.edges.push_back(e);
    estimate_w_c = estimate_w_c * e.T_i_j;
    problem.T_c_w[k + 1] = estimate_w_c.Inverse();
  }
  double before = 0.0;
  for (int k = 0; k < n; ++k) before = std::max(before, TiltBetween(problem.T_c_w.at(k), truth[k]));
  EXPECT_NEAR(before, (n - 1) * delta, 1e-9);

  for (int k = 0; k < n; ++k) problem.level_ups[k] = LevelUp{truth[k].rotation() * Eigen::Vector3d::UnitZ(), sigma_up};
  const PoseGraphResult r = OptimisePoseGraph(problem, PoseGraphSettings{});
  ASSERT_TRUE(r.usable);
  double after = 0.0;
  for (int k = 0; k < n; ++k) after = std::max(after, TiltBetween(r.T_c_w.at(k), truth[k]));
  EXPECT_LT(after, 2.0 * delta * (sigma_up / kOdometrySigma + 1.0));
  EXPECT_LT(after, 0.5 * before);
}

TEST(PoseGraph, WithoutALoopEdgeNothingMoves) {
  Graph g = DriftingSquare(Eigen::Vector3d(0.02, 0.01, 0.0));
  g.problem.edges.pop_back();
  const PoseGraphResult r = OptimisePoseGraph(g.problem, PoseGraphSettings{});
  ASSERT_TRUE(r.usable);
  for (const auto& [id, T] : g.problem.T_c_w) EXPECT_TRUE(r.T_c_w.at(id).IsApprox(T, 1e-9, 1e-9)) << id;
}

TEST(PoseGraph, RefusesEdgesOnUnknownPoses) {
  Graph g = DriftingSquare(Eigen::Vector3d::Zero());
  g.problem.edges[0].j = 99;
  EXPECT_THROW(OptimisePoseGraph(g.problem, {}), std::invalid_argument);
  g = DriftingSquare(Eigen::Vector3d::Zero());
  g.problem.edges[0].information = -Matrix6d::Identity();
  EXPECT_THROW(OptimisePoseGraph(g.problem, {}), std::invalid_argument);
}

}  // namespace
}  // namespace bimslam::slam

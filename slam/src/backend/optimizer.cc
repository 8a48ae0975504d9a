#include "backend/optimizer.h"

#include <array>
#include <memory>

namespace bimslam::slam {
namespace {

using PoseBlock = std::array<double, 7>;  // quaternion x, y, z, w, then translation

PoseBlock PoseToBlock(const Pose& T) {
  const Eigen::Quaterniond& q = T.quaternion();
  return {q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(), T.translation().z()};
}

Pose PoseFromBlock(const PoseBlock& b) {
  return Pose(Eigen::Quaterniond(b[3], b[0], b[1], b[2]), Eigen::Vector3d(b[4], b[5], b[6]));
}

bool IsStereo(const Measurement& m) { return m.u_right >= 0.0; }

// Squared whitened error of one observation (infinite behind the camera).
double Chi2(const PoseBlock& pose, const Eigen::Vector3d& p_w, const Measurement& m, const PinholeIntrinsics& k,
            const ScalePyramid& pyramid) {
  const double inv_sigma = std::sqrt(pyramid.inv_sigma2[m.octave]);
  const Pose T = PoseFromBlock(pose);
  if ((T * p_w).z() <= 0.0) return std::numeric_limits<double>::infinity();
  if (IsStereo(m)) {
    double r[3];
    StereoReprojection(Eigen::Vector3d(m.uv.x(), m.uv.y(), m.u_right), k, inv_sigma)(pose.data(), pose.data() + 4,
                                                                                      p_w.data(), r);
    return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  }
  double r[2];
  MonoReprojection(m.uv, k, inv_sigma)(pose.data(), pose.data() + 4, p_w.data(), r);
  return r[0] * r[0] + r[1] * r[1];
}

double Gate(const Measurement& m) { return IsStereo(m) ? kChi2Stereo : kChi2Mono; }

ceres::Solver::Options SolverOptions(int iterations, int threads) {
  ceres::Solver::Options options;
  options.max_num_iterations = iterations;
  options.num_threads = threads;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  return options;
}

}  // namespace

PoseOptimization OptimizePose(const Pose& initial_T_c_w, const std::vector<PoseObservation>& observations,
                              const PinholeIntrinsics& k, const ScalePyramid& pyramid,
                              const std::vector<PlaneConstraint>& planes, double plane_sigma_scale) {
  PoseBlock pose = PoseToBlock(initial_T_c_w);
  const int n = static_cast<int>(observations.size());
  PoseOptimization out;
  out.inlier.assign(n, true);

  std::vector<std::unique_ptr<ceres::CostFunction>> costs(n);
  for (int i = 0; i < n; ++i) {
    const Measurement& m = observations[i].measurement;
    const double inv_sigma = std::sqrt(pyramid.inv_sigma2[m.octave]);
    if (IsStereo(m)) {
      costs[i].reset(FixedPoint<StereoReprojection, 3>::Create(
          StereoReprojection(Eigen::Vector3d(m.uv.x(), m.uv.y(), m.u_right), k, inv_sigma), observations[i].p_w));
    } else {
      costs[i].reset(FixedPoint<MonoReprojection, 2>::Create(MonoReprojection(m.uv, k, inv_sigma), observations[i].p_w));
    }
  }
  ceres::HuberLoss huber_mono(std::sqrt(kChi2Mono)), huber_stereo(std::sqrt(kChi2Stereo));
  const int np = static_cast<int>(planes.size());
  out.plane_inlier.assign(np, true);
  std::vector<std::unique_ptr<ceres::CostFunction>> plane_costs(np);
  std::vector<PoseWallResidual> plane_residuals;
  for (int i = 0; i < np; ++i) {
    plane_residuals.emplace_back(planes[i].observation, plane_sigma_scale);
    plane_costs[i].reset(PoseFixedWallResidual::Create(plane_residuals.back(), planes[i].wall_w));
  }
  const auto plane_chi2 = [&](int i) {
    double r[3];
    const PlaneBlock wall = ToBlock(planes[i].wall_w);
    plane_residuals[i](pose.data(), pose.data() + 4, wall.data(), r);
    return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  };

  constexpr int kRounds = 4;
  for (int round = 0; round < kRounds; ++round) {
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    problem.AddParameterBlock(pose.data(), 4, new ceres::EigenQuaternionManifold);
    problem.AddParameterBlock(pose.data() + 4, 3);
    const bool robust = round < 2;
    int used = 0;
    for (int i = 0; i < n; ++i) {
      if (!out.inlier[i]) continue;
      ceres::LossFunction* loss = nullptr;
      if (robust) loss = IsStereo(observations[i].measurement) ? &huber_stereo : &huber_mono;
      problem.AddResidualBlock(costs[i].get(), loss, pose.data(), pose.data() + 4);
      ++used;
    }
    for (int i = 0; i < np; ++i) {
      if (!out.plane_inlier[i]) continue;
      problem.AddResidualBlock(plane_costs[i].get(), robust ? &huber_stereo : nullptr, pose.data(), pose.data() + 4);
      used += 3;  // a plane constrains three degrees of freedom
    }
    if (used < 3) break;
    ceres::Solver::Options options = SolverOptions(10, 1);
    options.linear_solver_type = ceres::DENSE_QR;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    for (int i = 0; i < n; ++i) {
      out.inlier[i] = Chi2(pose, observations[i].p_w, observations[i].measurement, k, pyramid) <=
                      Gate(observations[i].measurement);
    }
    for (int i = 0; i < np; ++i) out.plane_inlier[i] = plane_chi2(i) <= kChi2Stereo;
  }
  out.T_c_w = PoseFromBlock(pose);
  out.inliers = 0;
  for (bool b : out.inlier) out.inliers += b ? 1 : 0;
  return out;
}

BundleResult SolveBundle(const BundleProblem& bp, const PinholeIntrinsics& k, const ScalePyramid& pyramid,
                         const BundleSettings& settings) {
  std::map<KeyFrameId, PoseBlock> poses;
  for (const auto& [id, T] : bp.T_c_w) poses[id] = PoseToBlock(T);
  std::map<PointId, Eigen::Vector3d> points = bp.p_w;
  const int n = static_cast<int>(bp.observations.size());
  std::vector<bool> inlier(n, true);
  BundleResult out;

  // The gauge: without a fixed keyframe the oldest one is held.
  std::set<KeyFrameId> fixed = bp.fixed;
  if (fixed.empty() && !poses.empty()) fixed.insert(poses.begin()->first);

  ceres::HuberLoss huber_mono(std::sqrt(kChi2Mono)), huber_stereo(std::sqrt(kChi2Stereo));
  ceres::HuberLoss huber_wall(settings.wall_huber);
  std::map<WallId, PlaneBlock> walls;
  for (const auto& [id, plane] : bp.walls) walls[id] = ToBlock(plane);
  auto solve = [&](bool robust, int iterations) {
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    std::set<KeyFrameId> used_poses;
    for (int i = 0; i < n; ++i) {
      if (!inlier[i]) continue;
      const auto& o = bp.observations[i];
      PoseBlock& pose = poses.at(o.keyframe);
      Eigen::Vector3d& p = points.at(o.point);
      const Measurement& m = o.measurement;
      const double inv_sigma = std::sqrt(pyramid.inv_sigma2[m.octave]);
      ceres::CostFunction* cost =
          IsStereo(m) ? StereoReprojection::Create(Eigen::Vector3d(m.uv.x(), m.uv.y(), m.u_right), k, inv_sigma)
                      : MonoReprojection::Create(m.uv, k, inv_sigma);
      ceres::LossFunction* loss = robust ? (IsStereo(m) ? &huber_stereo : &huber_mono) : nullptr;
      if (!used_poses.count(o.keyframe)) {
        problem.AddParameterBlock(pose.data(), 4, new ceres::EigenQuaternionManifold);
        problem.AddParameterBlock(pose.data() + 4, 3);
        if (fixed.count(o.keyframe)) {
          problem.SetParameterBlockConstant(pose.data());
          problem.SetParameterBlockConstant(pose.data() + 4);
        }
        ordering->AddElementToGroup(pose.data(), 1);
        ordering->AddElementToGroup(pose.data() + 4, 1);
        used_poses.insert(o.keyframe);
      }
      problem.AddResidualBlock(cost, loss, pose.data(), pose.data() + 4, p.data());
      if (!ordering->IsMember(p.data())) ordering->AddElementToGroup(p.data(), 0);
    }
    for (const auto& wo : bp.wall_observations) {
      if (!used_poses.count(wo.keyframe) || !walls.count(wo.wall)) continue;
      PoseBlock& pose = poses.at(wo.keyframe);
      PlaneBlock& wall = walls.at(wo.wall);
      if (!problem.HasParameterBlock(wall.data())) {
        problem.AddParameterBlock(wall.data(), 4, NewPlaneManifold());
        ordering->AddElementToGroup(wall.data(), 1);
      }
      problem.AddResidualBlock(PoseWallResidual::Create(wo.observation, settings.wall_sigma_scale), &huber_wall,
                               pose.data(), pose.data() + 4, wall.data());
    }
    if (problem.NumResidualBlocks() == 0) return false;
    ceres::Solver::Options options = SolverOptions(iterations, settings.threads);
    options.linear_solver_type = used_poses.size() <= 40 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
    options.linear_solver_ordering = ordering;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    return summary.IsSolutionUsable();
  };
  auto classify = [&]() {
    for (int i = 0; i < n; ++i) {
      const auto& o = bp.observations[i];
      inlier[i] = Chi2(poses.at(o.keyframe), points.at(o.point), o.measurement, k, pyramid) <= Gate(o.measurement);
    }
  };

  out.usable = true;
  if (settings.robust_iterations > 0) out.usable = solve(true, settings.robust_iterations);
  classify();
  if (out.usable && settings.refine_iterations > 0) out.usable = solve(false, settings.refine_iterations);
  classify();

  out.outlier.resize(n);
  for (int i = 0; i < n; ++i) out.outlier[i] = !inlier[i];
  for (const auto& [id, block] : poses) {
    if (!fixed.count(id)) out.T_c_w[id] = PoseFromBlock(block);
  }
  out.p_w = std::move(points);
  for (const auto& [id, block] : walls) out.walls.emplace(id, FromBlock(block));
  return out;
}

StructureResult SolveStructure(const StructureProblem& sp, const BundleSettings& settings, int iterations) {
  std::map<KeyFrameId, PoseBlock> poses;
  for (const auto& [id, T] : sp.T_c_w) poses[id] = PoseToBlock(T);
  std::map<WallId, PlaneBlock> walls;
  for (const auto& [id, plane] : sp.walls) walls[id] = ToBlock(plane);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber_wall(settings.wall_huber);
  auto add_pose = [&](KeyFrameId id) {
    PoseBlock& b = poses.at(id);
    if (problem.HasParameterBlock(b.data())) return;
    problem.AddParameterBlock(b.data(), 4, new ceres::EigenQuaternionManifold);
    problem.AddParameterBlock(b.data() + 4, 3);
    if (id == sp.fixed) {
      problem.SetParameterBlockConstant(b.data());
      problem.SetParameterBlockConstant(b.data() + 4);
    }
  };
  for (const auto& e : sp.edges) {
    if (!poses.count(e.i) || !poses.count(e.j)) continue;
    add_pose(e.i);
    add_pose(e.j);
    problem.AddResidualBlock(RelativePoseResidual::Create(e.T_i_j, e.sigma_t, e.sigma_r), nullptr, poses[e.i].data(),
                             poses[e.i].data() + 4, poses[e.j].data(), poses[e.j].data() + 4);
  }
  for (const auto& wo : sp.wall_observations) {
    if (!poses.count(wo.keyframe) || !walls.count(wo.wall)) continue;
    add_pose(wo.keyframe);
    PlaneBlock& wall = walls.at(wo.wall);
    if (!problem.HasParameterBlock(wall.data())) problem.AddParameterBlock(wall.data(), 4, NewPlaneManifold());
    problem.AddResidualBlock(PoseWallResidual::Create(wo.observation, settings.wall_sigma_scale), &huber_wall,
                             poses[wo.keyframe].data(), poses[wo.keyframe].data() + 4, wall.data());
  }
  StructureResult out;
  if (problem.NumResidualBlocks() == 0) return out;
  ceres::Solver::Options options = SolverOptions(iterations, settings.threads);
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.usable = summary.IsSolutionUsable();
  for (const auto& [id, b] : poses) {
    if (id != sp.fixed) out.T_c_w[id] = PoseFromBlock(b);
  }
  for (const auto& [id, b] : walls) out.walls.emplace(id, FromBlock(b));
  return out;
}

}  // namespace bimslam::slam

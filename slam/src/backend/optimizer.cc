#include "backend/optimizer.h"

#include <Eigen/Cholesky>

#include <array>
#include <memory>

#include "backend/up_factor.h"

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
      costs[i].reset(
          FixedPoint<MonoReprojection, 2>::Create(MonoReprojection(m.uv, k, inv_sigma), observations[i].p_w));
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
      out.inlier[i] =
          Chi2(pose, observations[i].p_w, observations[i].measurement, k, pyramid) <= Gate(observations[i].measurement);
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
  // The parameters live in vectors in id order, not in map nodes: Ceres orders the blocks of an
  // elimination group by address, so blocks allocated wherever the heap puts them would change
  // the Schur elimination's summation order, and the result's last bits, from run to run. For
  // the same reason poses and walls, which live in two vectors, are two groups: in one group
  // their order would be whichever vector the heap happened to put lower.
  std::vector<PoseBlock> pose_blocks;
  std::map<KeyFrameId, size_t> pose_index;
  for (const auto& [id, T] : bp.T_c_w) {
    pose_index[id] = pose_blocks.size();
    pose_blocks.push_back(PoseToBlock(T));
  }
  std::vector<Eigen::Vector3d> point_values;
  std::map<PointId, size_t> point_index;
  for (const auto& [id, p] : bp.p_w) {
    point_index[id] = point_values.size();
    point_values.push_back(p);
  }
  const auto pose_of = [&](KeyFrameId id) -> PoseBlock& { return pose_blocks[pose_index.at(id)]; };
  const auto point_of = [&](PointId id) -> Eigen::Vector3d& { return point_values[point_index.at(id)]; };
  const int n = static_cast<int>(bp.observations.size());
  std::vector<bool> inlier(n, true);
  BundleResult out;

  // The gauge: without a fixed keyframe the oldest one is held.
  std::set<KeyFrameId> fixed = bp.fixed;
  if (fixed.empty() && !bp.T_c_w.empty()) fixed.insert(bp.T_c_w.begin()->first);

  ceres::HuberLoss huber_mono(std::sqrt(kChi2Mono)), huber_stereo(std::sqrt(kChi2Stereo));
  ceres::HuberLoss huber_up(kUpHuber);
  ceres::HuberLoss huber_wall(settings.wall_huber), huber_bim(settings.bim_huber);
  std::vector<PlaneBlock> wall_blocks;  // in id order too
  std::map<WallId, size_t> wall_index;
  for (const auto& [id, plane] : bp.walls) {
    wall_index[id] = wall_blocks.size();
    wall_blocks.push_back(ToBlock(plane));
  }
  auto solve = [&](bool robust, int iterations) {
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    std::set<KeyFrameId> used_poses;
    for (int i = 0; i < n; ++i) {
      if (!inlier[i]) continue;
      const auto& o = bp.observations[i];
      PoseBlock& pose = pose_of(o.keyframe);
      Eigen::Vector3d& p = point_of(o.point);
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
      if (!used_poses.count(wo.keyframe) || !wall_index.count(wo.wall)) continue;
      PoseBlock& pose = pose_of(wo.keyframe);
      PlaneBlock& wall = wall_blocks[wall_index.at(wo.wall)];
      if (!problem.HasParameterBlock(wall.data())) {
        problem.AddParameterBlock(wall.data(), 4, NewPlaneManifold());
        ordering->AddElementToGroup(wall.data(), 2);
      }
      problem.AddResidualBlock(PoseWallResidual::Create(wo.observation, settings.wall_sigma_scale), &huber_wall,
                               pose.data(), pose.data() + 4, wall.data());
    }
    for (const auto& [id, target] : bp.bim_targets) {
      const auto it = wall_index.find(id);
      if (it == wall_index.end() || !problem.HasParameterBlock(wall_blocks[it->second].data())) continue;
      problem.AddResidualBlock(WallToBimResidual::Create(target.first, target.second), &huber_bim,
                               wall_blocks[it->second].data());
    }
    for (const auto& [id, level] : bp.level_ups) {
      if (!used_poses.count(id) || fixed.count(id)) continue;
      problem.AddResidualBlock(UpResidual::Create(level.up_c, level.sigma_rad), &huber_up, pose_of(id).data());
    }
    for (const auto& pw : bp.points_on_walls) {
      const auto w = wall_index.find(pw.wall);
      const auto pt = point_index.find(pw.point);
      if (w == wall_index.end() || pt == point_index.end()) continue;
      double* wall = wall_blocks[w->second].data();
      double* p = point_values[pt->second].data();
      // Only points and walls the observations above brought in (a point seen only by outliers
      // has nothing else holding it).
      if (!problem.HasParameterBlock(wall) || !problem.HasParameterBlock(p)) continue;
      problem.AddResidualBlock(PointOnWallResidual::Create(pw.sigma), &huber_wall, wall, p);
    }
    if (problem.NumResidualBlocks() == 0) return false;
    ceres::Solver::Options options = SolverOptions(iterations, settings.threads);
    options.linear_solver_type = used_poses.size() <= 40 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
    options.linear_solver_ordering = ordering;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    return summary.IsSolutionUsable();
  };
  auto classify = [&](std::vector<bool>* within) {
    for (int i = 0; i < n; ++i) {
      const auto& o = bp.observations[i];
      (*within)[i] = Chi2(pose_of(o.keyframe), point_of(o.point), o.measurement, k, pyramid) <= Gate(o.measurement);
    }
  };
  // What the starting estimate explains (every observation still takes part in the robust pass).
  std::vector<bool> explained(n, false);
  classify(&explained);

  out.usable = true;
  if (settings.robust_iterations > 0) out.usable = solve(true, settings.robust_iterations);
  classify(&inlier);
  if (out.usable && settings.refine_iterations > 0) out.usable = solve(false, settings.refine_iterations);
  classify(&inlier);
  int explained_before = 0, explained_after = 0;
  for (int i = 0; i < n; ++i) {
    explained_before += explained[i] ? 1 : 0;
    explained_after += explained[i] && inlier[i] ? 1 : 0;
  }
  if (out.usable && 2 * explained_after < explained_before) {
    out.usable = false;
    out.refused = true;
  }

  out.outlier.resize(n);
  for (int i = 0; i < n; ++i) out.outlier[i] = !inlier[i];
  for (const auto& [id, index] : pose_index) {
    if (!fixed.count(id)) out.T_c_w[id] = PoseFromBlock(pose_blocks[index]);
  }
  for (const auto& [id, index] : point_index) out.p_w[id] = point_values[index];
  for (const auto& [id, index] : wall_index) out.walls.emplace(id, FromBlock(wall_blocks[index]));
  return out;
}

namespace {

// d(u, v[, u_r]) / d p_c for a point at p_c in the camera, whitened by the keypoint's level.
Eigen::Matrix3d WhitenedProjectionJacobian(const Eigen::Vector3d& p_c, const Measurement& m, const PinholeIntrinsics& k,
                                           const ScalePyramid& pyramid, int* rows) {
  const double inv_z = 1.0 / p_c.z(), inv_z2 = inv_z * inv_z;
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  J.row(0) << k.fx * inv_z, 0.0, -k.fx * p_c.x() * inv_z2;
  J.row(1) << 0.0, k.fy * inv_z, -k.fy * p_c.y() * inv_z2;
  *rows = 2;
  if (IsStereo(m)) {
    J.row(2) = J.row(0);
    J(2, 2) += k.baseline_fx * inv_z2;
    *rows = 3;
  }
  return J * std::sqrt(pyramid.inv_sigma2[m.octave]);
}

// J^T J of one measurement, in the camera's coordinates, scaled by its weight.
Eigen::Matrix3d MeasurementInformation(const Eigen::Vector3d& p_c, const Measurement& m, const PinholeIntrinsics& k,
                                       const ScalePyramid& pyramid, double weight) {
  int rows = 0;
  const Eigen::Matrix3d J = WhitenedProjectionJacobian(p_c, m, k, pyramid, &rows);
  return weight * J.topRows(rows).transpose() * J.topRows(rows);
}

}  // namespace

Eigen::Matrix<double, 6, 6> RelativePoseInformation(const Pose& T_i_w, const Pose& T_j_w,
                                                    const std::vector<SharedPoint>& points, const PinholeIntrinsics& k,
                                                    const ScalePyramid& pyramid) {
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  // Pose j perturbed as T_j_w <- Exp(delta) T_j_w, delta = (translation, rotation) in frame j,
  // so that a point there moves by delta_t + delta_r x p_j. Everything in frame j's axes.
  const Eigen::Matrix3d R_j_i = T_j_w.rotation() * T_i_w.rotation().transpose();
  Matrix6d H = Matrix6d::Zero();
  for (const SharedPoint& s : points) {
    const Eigen::Vector3d p_i = T_i_w * s.p_w, p_j = T_j_w * s.p_w;
    if (p_i.z() <= 0.0 || p_j.z() <= 0.0) continue;
    const Eigen::Matrix3d A_j = MeasurementInformation(p_j, s.in_j, k, pyramid, s.weight_j);
    const Eigen::Matrix3d A_i = R_j_i * MeasurementInformation(p_i, s.in_i, k, pyramid, s.weight_i) * R_j_i.transpose();
    // On (delta, point in frame j): [[G^T A_j G, G^T A_j], [A_j G, A_j + A_i]], G = [I, -[p_j]x];
    // the point marginalised: G^T (A_j - A_j (A_j + A_i)^-1 A_j) G.
    const Eigen::LDLT<Eigen::Matrix3d> point(A_j + A_i);
    const bool fixed = point.info() == Eigen::Success && point.isPositive() &&
                       point.vectorD().minCoeff() > 1e-9 * point.vectorD().maxCoeff();
    if (!fixed) continue;
    const Eigen::Matrix3d A = A_j - A_j * point.solve(A_j);
    Eigen::Matrix<double, 3, 6> G;
    G << Eigen::Matrix3d::Identity(), -Hat(p_j);
    H += G.transpose() * A * G;
  }
  // The residual's error is e = -M delta with M = diag(R_i_j, I) (to first order), so its
  // information is M H M^T.
  Matrix6d M = Matrix6d::Identity();
  M.topLeftCorner<3, 3>() = R_j_i.transpose();
  return M * H * M.transpose();
}

StructureResult SolveStructure(const StructureProblem& sp, const BundleSettings& settings, int iterations) {
  // Blocks in id-ordered vectors, as in SolveBundle, so the solver's order does not depend on
  // heap addresses.
  std::vector<PoseBlock> pose_blocks;
  std::map<KeyFrameId, size_t> pose_index;
  for (const auto& [id, T] : sp.T_c_w) {
    pose_index[id] = pose_blocks.size();
    pose_blocks.push_back(PoseToBlock(T));
  }
  std::vector<PlaneBlock> wall_blocks;
  std::map<WallId, size_t> wall_index;
  for (const auto& [id, plane] : sp.walls) {
    wall_index[id] = wall_blocks.size();
    wall_blocks.push_back(ToBlock(plane));
  }
  const auto pose_of = [&](KeyFrameId id) -> PoseBlock& { return pose_blocks[pose_index.at(id)]; };
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber_wall(settings.wall_huber), huber_bim(settings.bim_huber);
  auto add_pose = [&](KeyFrameId id) {
    PoseBlock& b = pose_of(id);
    if (problem.HasParameterBlock(b.data())) return;
    problem.AddParameterBlock(b.data(), 4, new ceres::EigenQuaternionManifold);
    problem.AddParameterBlock(b.data() + 4, 3);
    if (id == sp.fixed) {
      problem.SetParameterBlockConstant(b.data());
      problem.SetParameterBlockConstant(b.data() + 4);
    }
  };
  for (const auto& e : sp.edges) {
    if (!pose_index.count(e.i) || !pose_index.count(e.j)) continue;
    add_pose(e.i);
    add_pose(e.j);
    const Eigen::Matrix<double, 6, 6> sqrt_information =
        Eigen::LLT<Eigen::Matrix<double, 6, 6>>(e.information).matrixU();
    problem.AddResidualBlock(RelativePoseResidual::Create(e.T_i_j, sqrt_information), nullptr, pose_of(e.i).data(),
                             pose_of(e.i).data() + 4, pose_of(e.j).data(), pose_of(e.j).data() + 4);
  }
  for (const auto& wo : sp.wall_observations) {
    if (!pose_index.count(wo.keyframe) || !wall_index.count(wo.wall)) continue;
    add_pose(wo.keyframe);
    PlaneBlock& wall = wall_blocks[wall_index.at(wo.wall)];
    if (!problem.HasParameterBlock(wall.data())) problem.AddParameterBlock(wall.data(), 4, NewPlaneManifold());
    problem.AddResidualBlock(PoseWallResidual::Create(wo.observation, settings.wall_sigma_scale), &huber_wall,
                             pose_of(wo.keyframe).data(), pose_of(wo.keyframe).data() + 4, wall.data());
  }
  for (const auto& [id, target] : sp.bim_targets) {
    const auto it = wall_index.find(id);
    if (it == wall_index.end() || !problem.HasParameterBlock(wall_blocks[it->second].data())) continue;
    problem.AddResidualBlock(WallToBimResidual::Create(target.first, target.second), &huber_bim,
                             wall_blocks[it->second].data());
  }
  ceres::HuberLoss huber_up(kUpHuber);
  for (const auto& [id, level] : sp.level_ups) {
    if (id == sp.fixed || !pose_index.count(id) || !problem.HasParameterBlock(pose_of(id).data())) continue;
    problem.AddResidualBlock(UpResidual::Create(level.up_c, level.sigma_rad), &huber_up, pose_of(id).data());
  }
  StructureResult out;
  if (problem.NumResidualBlocks() == 0) return out;
  ceres::Solver::Options options = SolverOptions(iterations, settings.threads);
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.usable = summary.IsSolutionUsable();
  for (const auto& [id, index] : pose_index) {
    if (id != sp.fixed) out.T_c_w[id] = PoseFromBlock(pose_blocks[index]);
  }
  for (const auto& [id, index] : wall_index) out.walls.emplace(id, FromBlock(wall_blocks[index]));
  return out;
}

}  // namespace bimslam::slam

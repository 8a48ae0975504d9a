#include "backend/pose_graph.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <array>
#include <memory>
#include <stdexcept>

#include "backend/plane_factor.h"
#include "backend/up_factor.h"

namespace bimslam::slam {
namespace {

using PoseBlock = std::array<double, 7>;  // quaternion x, y, z, w (Eigen's order), translation
using Matrix6d = Eigen::Matrix<double, 6, 6>;

PoseBlock ToBlock(const Pose& T) {
  const Eigen::Quaterniond& q = T.quaternion();
  return {q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(), T.translation().z()};
}

Pose FromBlock(const PoseBlock& b) {
  return Pose(Eigen::Quaterniond(b[3], b[0], b[1], b[2]), Eigen::Vector3d(b[4], b[5], b[6]));
}

Matrix6d SqrtInformation(const PoseGraphEdge& edge) {
  const Eigen::LLT<Matrix6d> llt(edge.information);
  if (llt.info() != Eigen::Success || !edge.information.isApprox(edge.information.transpose())) {
    throw std::invalid_argument("pose graph: the information of edge " + std::to_string(edge.i) + " -> " +
                                std::to_string(edge.j) + " is not symmetric positive definite");
  }
  return llt.matrixU();
}

}  // namespace

Eigen::Matrix<double, 6, 1> PoseGraphEdgeError(const PoseGraphEdge& edge, const Pose& T_i_w, const Pose& T_j_w) {
  const PoseBlock i = ToBlock(T_i_w), j = ToBlock(T_j_w);
  Eigen::Matrix<double, 6, 1> e;
  RelativePoseResidual(edge.T_i_j, SqrtInformation(edge))(i.data(), i.data() + 4, j.data(), j.data() + 4, e.data());
  return e;
}

PoseGraphResult OptimisePoseGraph(const PoseGraphProblem& problem, const PoseGraphSettings& settings) {
  PoseGraphResult out;
  if (problem.T_c_w.empty()) return out;
  const KeyFrameId fixed = problem.fixed == kNoId ? problem.T_c_w.begin()->first : problem.fixed;
  if (!problem.T_c_w.count(fixed)) {
    throw std::invalid_argument("pose graph: the fixed pose " + std::to_string(fixed) + " is not in the graph");
  }
  // Blocks in id order, so that the solver's ordering never depends on heap addresses.
  std::vector<PoseBlock> blocks;
  std::map<KeyFrameId, size_t> index;
  for (const auto& [id, T] : problem.T_c_w) {
    index[id] = blocks.size();
    blocks.push_back(ToBlock(T));
  }
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  for (PoseBlock& b : blocks) {
    ceres_problem.AddParameterBlock(b.data(), 4, new ceres::EigenQuaternionManifold);
    ceres_problem.AddParameterBlock(b.data() + 4, 3);
  }
  ceres_problem.SetParameterBlockConstant(blocks[index.at(fixed)].data());
  ceres_problem.SetParameterBlockConstant(blocks[index.at(fixed)].data() + 4);

  std::unique_ptr<ceres::LossFunction> loop_loss;
  if (settings.loop_huber > 0.0) loop_loss = std::make_unique<ceres::HuberLoss>(settings.loop_huber);
  for (const PoseGraphEdge& e : problem.edges) {
    const auto i = index.find(e.i), j = index.find(e.j);
    if (i == index.end() || j == index.end()) {
      throw std::invalid_argument("pose graph: edge " + std::to_string(e.i) + " -> " + std::to_string(e.j) +
                                  " names a pose not in the graph");
    }
    if (e.i == e.j) throw std::invalid_argument("pose graph: edge " + std::to_string(e.i) + " links a pose to itself");
    PoseBlock& bi = blocks[i->second];
    PoseBlock& bj = blocks[j->second];
    ceres::LossFunction* loss = e.kind == PoseGraphEdge::Kind::kLoop ? loop_loss.get() : nullptr;
    ceres_problem.AddResidualBlock(RelativePoseResidual::Create(e.T_i_j, SqrtInformation(e)), loss, bi.data(),
                                   bi.data() + 4, bj.data(), bj.data() + 4);
  }
  ceres::HuberLoss up_loss(kUpHuber);
  for (const auto& [id, level] : problem.level_ups) {
    const auto it = index.find(id);
    if (it == index.end() || id == fixed) continue;
    ceres_problem.AddResidualBlock(UpResidual::Create(level.up_c, level.sigma_rad), &up_loss,
                                   blocks[it->second].data());
  }
  if (ceres_problem.NumResidualBlocks() == 0) {
    out.T_c_w = problem.T_c_w;
    out.usable = true;
    return out;
  }
  ceres::Solver::Options options;
  options.max_num_iterations = settings.iterations;
  options.num_threads = settings.threads;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &ceres_problem, &summary);
  out.usable = summary.IsSolutionUsable();
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size());
  for (const auto& [id, k] : index) out.T_c_w[id] = FromBlock(blocks[k]);
  return out;
}

}  // namespace bimslam::slam

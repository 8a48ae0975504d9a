// The run's figures: the plan with ground-truth and estimated trajectories (the paper's
// top-down figure) and the ATE over time (its drift figure).
#pragma once

#include <string>

#include "bimslam/bench/eval.h"
#include "bimslam/bim/model.h"
#include "bimslam/bim/plan.h"

namespace bimslam::bench {

void WritePlanOverlay(const bim::Model& plan, const StampedTrajectory& truth, const StampedTrajectory& estimate,
                      const Pose& T_truth_estimate, const std::string& path,
                      const std::vector<bim::PlanMark>& marks = {});
void WriteAteOverTime(const AteResult& ate, const std::string& title, const std::string& path);

}  // namespace bimslam::bench

// What a simulated sequence covers, in the columns of the paper's table of evaluation sequences:
// the walls the camera has in view, the spaces it walks through and their floor area, the path
// length and the duration. Computed from the walk and the plan alone (no rendering), so a
// scenario file can be checked against the sequence it stands for before anything runs.
#pragma once

#include <string>
#include <vector>

#include "bimslam/bench/deviations.h"
#include "bimslam/bim/model.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/d435i_profile.h"
#include "bimslam/sim/trajectory.h"

namespace bimslam::bench {

// What the simulated camera has in view: the colour camera's horizontal field (the frames are
// registered to it), out to where the depth starts to drop out.
ViewModel ViewOf(const sim::SensorProfile& sensor);

struct SequenceStats {
  std::vector<std::string> walls_in_view;  // BIM wall ids, in the plan's order
  std::vector<std::string> spaces;         // names of the spaces walked through, in the scene's order
  double area_m2 = 0.0;                    // their floor area
  double path_length_m = 0.0, duration_s = 0.0;
};

// The walk sampled every 0.25 s: a wall counts as visible when one of its faces is in view (the
// ViewModel) for at least `min_view_s` in all, a space as walked through when the camera stands
// inside it for at least `min_space_s`.
SequenceStats DescribeSequence(const bim::Model& plan, const std::vector<scenes::Space>& spaces,
                               const sim::Trajectory& walk, const ViewModel& view, double min_view_s = 2.0,
                               double min_space_s = 1.0);

}  // namespace bimslam::bench

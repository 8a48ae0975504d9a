// metrics.json, the per-run record every table and figure is made from. One schema for every
// mode and peer (documented in scenarios/README.md): what a mode does not produce is null, never
// missing, so that tools reading many runs need no per-mode cases.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "bimslam/bim/model.h"

namespace bimslam::bench {

struct RunResult;

// The paper's runtime table. fps is RunResult::fps (every mode has it); these come from the
// SLAM's own timers and stay nullopt for the odometry peers.
struct RuntimeStats {
  std::optional<double> align_ms;         // the initial BIM alignment, once
  std::optional<double> match_ms_mean;    // continuous wall matching, per call
  std::optional<double> relabel_ms_mean;  // matches moved along their planes, per BIM update
  std::optional<double> opt_ms_mean;      // BIM-constrained optimisation, per call
  std::optional<size_t> opt_calls;
  // The SLAM modes' stages, per frame (extraction, the whole frame, wall segmentation and
  // plane detection) and per keyframe (local BA).
  std::optional<double> extract_ms_mean, track_ms_mean, segment_ms_mean, detect_ms_mean, local_ba_ms_mean;
  std::optional<size_t> local_ba_refused;  // local BAs whose solution was refused (the map kept)
};

// The JSON text (with a final newline). plan, when given, is the as-planned model the wall
// indices of result.wall_matching refer to, so that the per-wall list also names the BIM ids.
std::string MetricsJson(const RunResult& result, const bim::Model* plan = nullptr);

}  // namespace bimslam::bench

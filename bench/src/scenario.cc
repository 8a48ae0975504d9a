#include "bimslam/bench/scenario.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <filesystem>
#include <set>
#include <sstream>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "yaml_reader.h"

namespace bimslam::bench {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

class Reader : public YamlReader {
 public:
  using YamlReader::YamlReader;

  std::vector<std::string> Ids(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence()) Fail(node, key, "must be a list of wall ids");
    std::vector<std::string> ids;
    for (const auto& n : node) ids.push_back(Get<std::string>(n, key, "a wall id"));
    return ids;
  }
};

// Applies "a.b.c=value" to the document: the value is read as YAML (so numbers, lists and
// mappings work), and every path component must exist but the last.
void ApplyOverride(YAML::Node root, const std::string& assignment, const std::string& source) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError(source, "--set needs key.path=value, got '" + assignment + "'", 0, "--set");
  }
  const std::string path = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw InputError(source, "--set value for '" + path + "' is not valid YAML: " + e.msg, 0, path);
  }
  std::vector<std::string> parts;
  std::stringstream stream(path);
  for (std::string part; std::getline(stream, part, '.');) parts.push_back(part);
  std::vector<YAML::Node> chain = {root};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (!next.IsDefined() || next.IsNull()) next = YAML::Node(YAML::NodeType::Map);
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
  for (size_t i = chain.size() - 1; i > 0; --i) chain[i - 1][parts[i - 1]] = chain[i];
}

// One table of the SLAM options' YAML keys for reading and writing, so the two cannot disagree.
struct SlamKey {
  const char* section;  // "" for top level
  const char* key;
  std::function<void*(slam::SystemOptions&)> field;
  char type;  // 'i'nt, 'd'ouble, 'b'ool
};

#define BIMSLAM_SLAM_KEY(section, member, key, type_char, type)                                          \
  SlamKey {                                                                                             \
    section, key, [](slam::SystemOptions& o) -> void* { return static_cast<type*>(&o.member); }, type_char \
  }

const std::vector<SlamKey>& SlamKeys() {
  static const std::vector<SlamKey> keys = {
      BIMSLAM_SLAM_KEY("", threaded, "threaded", 'b', bool),
      BIMSLAM_SLAM_KEY("extractor", extractor.features, "features", 'i', int),
      BIMSLAM_SLAM_KEY("extractor", extractor.scale_factor, "scale_factor", 'd', double),
      BIMSLAM_SLAM_KEY("extractor", extractor.levels, "levels", 'i', int),
      BIMSLAM_SLAM_KEY("extractor", extractor.fast_threshold, "fast_threshold", 'i', int),
      BIMSLAM_SLAM_KEY("extractor", extractor.fast_min_threshold, "fast_min_threshold", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.virtual_baseline_m, "virtual_baseline_m", 'd', double),
      BIMSLAM_SLAM_KEY("tracker", tracker.close_depth_baselines, "close_depth_baselines", 'd', double),
      BIMSLAM_SLAM_KEY("tracker", tracker.max_depth_m, "max_depth_m", 'd', double),
      BIMSLAM_SLAM_KEY("tracker", tracker.min_initial_keypoints, "min_initial_keypoints", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.min_inliers, "min_inliers", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.min_inliers_after_relocalisation, "min_inliers_after_relocalisation", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.keyframe_max_interval_frames, "keyframe_max_interval_frames", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.keyframe_tracked_ratio, "keyframe_tracked_ratio", 'd', double),
      BIMSLAM_SLAM_KEY("tracker", tracker.local_keyframes_max, "local_keyframes_max", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.relocalisation_candidates, "relocalisation_candidates", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.lost_frames_before_new_map, "lost_frames_before_new_map", 'i', int),
      BIMSLAM_SLAM_KEY("tracker", tracker.relocalisation_max_speed_m_s, "relocalisation_max_speed_m_s", 'd', double),
      BIMSLAM_SLAM_KEY("tracker", tracker.relocalisation_max_turn_rad_s, "relocalisation_max_turn_rad_s", 'd', double),
      BIMSLAM_SLAM_KEY("tracker", tracker.relocalisation_local_s, "relocalisation_local_s", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.enabled, "enabled", 'b', bool),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.working_width_px, "working_width_px", 'i', int),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.min_depth_m, "min_depth_m", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.max_depth_m, "max_depth_m", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.max_step_m, "max_step_m", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.max_step_rad, "max_step_rad", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.min_stability, "min_stability", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.noise_at_1m, "noise_at_1m", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.max_frames, "max_frames", 'i', int),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.frames_before_keyframe, "frames_before_keyframe", 'i', int),
      BIMSLAM_SLAM_KEY("tracker.dead_reckoning", tracker.dead_reckoning.min_keyframe_keypoints, "min_keyframe_keypoints", 'i', int),
      BIMSLAM_SLAM_KEY("tracker.imu", tracker.imu.enabled, "enabled", 'b', bool),
      BIMSLAM_SLAM_KEY("tracker.imu", tracker.imu.max_lost_s, "max_lost_s", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.imu", tracker.imu.max_extrapolated_s, "max_extrapolated_s", 'd', double),
      BIMSLAM_SLAM_KEY("tracker.imu", tracker.imu.bias_time_constant_s, "bias_time_constant_s", 'd', double),
      BIMSLAM_SLAM_KEY("mapping", mapping.local_ba_window, "local_ba_window", 'i', int),
      BIMSLAM_SLAM_KEY("mapping", mapping.local_ba_max_fixed, "local_ba_max_fixed", 'i', int),
      BIMSLAM_SLAM_KEY("mapping", mapping.local_ba_iterations, "local_ba_iterations", 'i', int),
      BIMSLAM_SLAM_KEY("mapping", mapping.local_ba_refine_iterations, "local_ba_refine_iterations", 'i', int),
      BIMSLAM_SLAM_KEY("mapping", mapping.triangulation_neighbours, "triangulation_neighbours", 'i', int),
      BIMSLAM_SLAM_KEY("mapping", mapping.keyframe_redundancy, "keyframe_redundancy", 'd', double),
      BIMSLAM_SLAM_KEY("mapping", mapping.cull_keyframes, "cull_keyframes", 'b', bool),
      BIMSLAM_SLAM_KEY("walls", walls.segmenter, "segmenter", 's', std::string),
      BIMSLAM_SLAM_KEY("walls", walls.associate_angle_deg, "associate_angle_deg", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.point_on_wall, "point_on_wall", 'b', bool),
      BIMSLAM_SLAM_KEY("walls", walls.point_on_wall_band_m, "point_on_wall_band_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.point_on_wall_sigma_m, "point_on_wall_sigma_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.associate_distance_m, "associate_distance_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.associate_gap_m, "associate_gap_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.wall_sigma_scale, "wall_sigma_scale", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.huber_width, "huber_width", 'd', double),
      BIMSLAM_SLAM_KEY("walls", walls.structural_every_keyframes, "structural_every_keyframes", 'i', int),
      BIMSLAM_SLAM_KEY("walls", walls.track_with_planes, "track_with_planes", 'b', bool),
      BIMSLAM_SLAM_KEY("walls", walls.seed, "seed", 'u', std::uint64_t),
      BIMSLAM_SLAM_KEY("walls.network", walls.network.border_pixels, "border_pixels", 'i', int),
      BIMSLAM_SLAM_KEY("walls.network", walls.network.miss_probability, "miss_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.network", walls.network.small_wall_share, "small_wall_share", 'd', double),
      BIMSLAM_SLAM_KEY("walls.network", walls.network.clutter_miss_probability, "clutter_miss_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.network", walls.network.false_positive_probability, "false_positive_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.oracle", walls.oracle.miss_probability, "miss_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.oracle", walls.oracle.hole_probability, "hole_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.oracle", walls.oracle.border_pixels, "border_pixels", 'i', int),
      BIMSLAM_SLAM_KEY("walls.oracle", walls.oracle.bleed_probability, "bleed_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.oracle", walls.oracle.false_positive_probability, "false_positive_probability", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.cell_pixels, "cell_pixels", 'i', int),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.noise_at_1m, "noise_at_1m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.max_depth_m, "max_depth_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.min_valid_fraction, "min_valid_fraction", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.planar_sigmas, "planar_sigmas", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.merge_sigmas, "merge_sigmas", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.pixel_sigmas, "pixel_sigmas", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.min_region_pixels, "min_region_pixels", 'i', int),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.min_top_above_camera_m, "min_top_above_camera_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.max_behind_share, "max_behind_share", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.edge_gap_pixels, "edge_gap_pixels", 'i', int),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.behind_min_m, "behind_min_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.max_before_wall_m, "max_before_wall_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.vertical_tolerance_deg, "vertical_tolerance_deg", 'd', double),
      BIMSLAM_SLAM_KEY("walls.geometric", walls.geometric.floor_tolerance_deg, "floor_tolerance_deg", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.sample_stride, "sample_stride", 'i', int),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.ransac_iterations, "ransac_iterations", 'i', int),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.noise_at_1m, "noise_at_1m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.min_inlier_band_m, "min_inlier_band_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.min_inlier_fraction, "min_inlier_fraction", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.min_points, "min_points", 'i', int),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.min_length_m, "min_length_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.min_height_m, "min_height_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.max_tilt_deg, "max_tilt_deg", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.max_depth_m, "max_depth_m", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.max_normal_sigma_deg, "max_normal_sigma_deg", 'd', double),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.max_planes_per_region, "max_planes_per_region", 'i', int),
      BIMSLAM_SLAM_KEY("walls.detector", walls.detector.further_plane_min_share, "further_plane_min_share", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.tau_perpendicular, "tau_perpendicular", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.tau_init, "tau_init", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.tau_p, "tau_p", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.tau_c, "tau_c", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.alpha, "alpha", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.beta, "beta", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.score_floor, "score_floor", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.huber_width, "huber_width", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.lateral, "lateral", 's', std::string),
      BIMSLAM_SLAM_KEY("bim", bim.taken_best, "taken_best", 's', std::string),
      BIMSLAM_SLAM_KEY("bim", bim.min_observations, "min_observations", 'i', int),
      BIMSLAM_SLAM_KEY("bim", bim.min_length_m, "min_length_m", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.validation_walls, "validation_walls", 'i', int),
      BIMSLAM_SLAM_KEY("bim", bim.validation_angle_deg, "validation_angle_deg", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.validation_offset_m, "validation_offset_m", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.unambiguous_later_maps, "unambiguous_later_maps", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.carry_over, "carry_over", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.align_near_prior, "align_near_prior", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.prior_drift, "prior_drift", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.refine, "refine", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.relabel_coplanar, "relabel_coplanar", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.relabel_basis, "relabel_basis", 's', std::string),
      BIMSLAM_SLAM_KEY("bim", bim.relabel_margin_share, "relabel_margin_share", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.relabel_margin_m, "relabel_margin_m", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.share_unseen_holder, "share_unseen_holder", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.revoke_angle_deg, "revoke_angle_deg", 'd', double),
      BIMSLAM_SLAM_KEY("bim", bim.revoke_after, "revoke_after", 'i', int),
      BIMSLAM_SLAM_KEY("bim", bim.floor, "floor", 'b', bool),
      BIMSLAM_SLAM_KEY("bim", bim.merge_maps, "merge_maps", 'b', bool),
      BIMSLAM_SLAM_KEY("gravity", gravity.from_accelerometer, "from_accelerometer", 'b', bool),
      BIMSLAM_SLAM_KEY("gravity", gravity.accelerometer_window_s, "accelerometer_window_s", 'd', double),
      BIMSLAM_SLAM_KEY("gravity", gravity.max_accelerometer_error_deg, "max_accelerometer_error_deg", 'd', double),
      BIMSLAM_SLAM_KEY("gravity", gravity.from_level_surfaces, "from_level_surfaces", 'b', bool),
      BIMSLAM_SLAM_KEY("gravity", gravity.max_tilt_deg, "max_tilt_deg", 'd', double),
      BIMSLAM_SLAM_KEY("gravity", gravity.min_drop_m, "min_drop_m", 'd', double),
      BIMSLAM_SLAM_KEY("gravity", gravity.max_spread_deg, "max_spread_deg", 'd', double),
      BIMSLAM_SLAM_KEY("gravity", gravity.min_cells, "min_cells", 'i', int),
      BIMSLAM_SLAM_KEY("gravity", gravity.noise_at_1m, "noise_at_1m", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.enabled, "enabled", 'b', bool),
      BIMSLAM_SLAM_KEY("loop", loop.max_candidates, "max_candidates", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.min_votes, "min_votes", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.min_age_s, "min_age_s", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.consistency, "consistency", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.min_matches, "min_matches", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.min_hypothesis_inliers, "min_hypothesis_inliers", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.merge_min_matches, "merge_min_matches", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.merge_min_hypothesis_inliers, "merge_min_hypothesis_inliers", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.guided_radius_px, "guided_radius_px", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.min_inliers, "min_inliers", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.chi2_threshold, "chi2_threshold", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.depth_noise_at_1m, "depth_noise_at_1m", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.max_drift_ratio, "max_drift_ratio", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.drift_slack_m, "drift_slack_m", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.max_drift_deg_per_m, "max_drift_deg_per_m", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.drift_slack_deg, "drift_slack_deg", 'd', double),
      BIMSLAM_SLAM_KEY("loop", loop.min_covisibility_edge, "min_covisibility_edge", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.pose_graph_iterations, "pose_graph_iterations", 'i', int),
      BIMSLAM_SLAM_KEY("loop", loop.merge_maps, "merge_maps", 'b', bool),
      BIMSLAM_SLAM_KEY("loop", loop.seed, "seed", 'u', std::uint64_t),
  };
  return keys;
}
#undef BIMSLAM_SLAM_KEY

std::string KeyPath(const SlamKey& k) { return *k.section ? std::string(k.section) + "." + k.key : std::string(k.key); }

// The node at a dotted path below `root`, or an undefined node when a part is missing.
YAML::Node NodeAt(const YAML::Node& root, const std::string& path) {
  YAML::Node node;
  node.reset(root);  // rebinds; assignment would overwrite the document's nodes
  std::stringstream stream(path);
  for (std::string part; std::getline(stream, part, '.');) {
    const YAML::Node& current = node;
    if (!current.IsMap() || !current[part]) return YAML::Node(YAML::NodeType::Undefined);
    node.reset(current[part]);
  }
  return node;
}

// Every key below `node` (at `path`) must be a section or a field of the table.
void CheckSlamKeys(const YAML::Node& node, const std::string& path, const Reader& r) {
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    const std::string full = path.empty() ? key : path + "." + key;
    if (path.empty() && key == "mode") continue;
    bool field = false, section = false;
    for (const SlamKey& k : SlamKeys()) {
      field = field || KeyPath(k) == full;
      section = section || (std::string(k.section) + ".").rfind(full + ".", 0) == 0;
    }
    if (!field && !section) r.Fail(item.first, "slam." + full, "unknown key");
    if (section) {
      if (!item.second.IsMap()) r.Fail(item.second, "slam." + full, "must be a mapping");
      CheckSlamKeys(item.second, full, r);
    }
  }
}

void ReadSlamOptions(const YAML::Node& slam, const Reader& r, slam::SystemOptions* options) {
  CheckSlamKeys(slam, "", r);
  for (const SlamKey& k : SlamKeys()) {
    const YAML::Node node = NodeAt(slam, KeyPath(k));
    if (!node.IsDefined()) continue;
    const std::string path = "slam." + KeyPath(k);
    void* field = k.field(*options);
    if (k.type == 'i') *static_cast<int*>(field) = r.Get<int>(node, path, "an integer");
    if (k.type == 'u') *static_cast<std::uint64_t*>(field) = r.Get<std::uint64_t>(node, path, "a non-negative integer");
    if (k.type == 'd') *static_cast<double*>(field) = r.Get<double>(node, path, "a number");
    if (k.type == 'b') *static_cast<bool*>(field) = r.Get<bool>(node, path, "true or false");
    if (k.type == 's') *static_cast<std::string*>(field) = r.Get<std::string>(node, path, "a string");
  }
  if (const auto problems = options->Validate(); !problems.empty()) {
    r.Fail(slam, "slam." + problems.front().substr(0, problems.front().find(' ')), problems.front());
  }
}

}  // namespace

std::string SlamOptionsYaml(const slam::SystemOptions& options) {
  slam::SystemOptions copy = options;
  YAML::Node root(YAML::NodeType::Map);
  for (const SlamKey& k : SlamKeys()) {
    std::vector<std::string> parts;
    std::stringstream stream(KeyPath(k));
    for (std::string part; std::getline(stream, part, '.');) parts.push_back(part);
    std::vector<YAML::Node> chain{root};
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      YAML::Node next = chain.back()[parts[i]];
      if (!next.IsDefined() || next.IsNull()) next = YAML::Node(YAML::NodeType::Map);
      chain.push_back(next);
    }
    void* field = k.field(copy);
    YAML::Node value;
    if (k.type == 'i') value = *static_cast<int*>(field);
    if (k.type == 'u') value = *static_cast<std::uint64_t*>(field);
    if (k.type == 'b') value = *static_cast<bool*>(field);
    if (k.type == 's') value = *static_cast<std::string*>(field);
    if (k.type == 'd') {
      char text[40];
      std::snprintf(text, sizeof text, "%.17g", *static_cast<double*>(field));
      value = YAML::Load(text);
    }
    chain.back()[parts.back()] = value;
    for (size_t i = chain.size() - 1; i > 0; --i) chain[i - 1][parts[i - 1]] = chain[i];
  }
  YAML::Emitter out;
  out << root;
  return out.c_str();
}

Scenario ParseScenario(const std::string& text, const std::string& source, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "invalid YAML: " + e.msg, e.mark.line + 1);
  }
  if (!root.IsMap()) throw InputError(source, "a scenario must be a YAML mapping");
  for (const std::string& o : overrides) ApplyOverride(root, o, source);
  const Reader r(source);
  r.Keys(root, "", {"name", "building", "stage", "as_built", "trajectory", "sensor", "render", "prior", "init_walls",
                    "slam", "runs", "seed"});
  Scenario s;
  s.source = source;
  s.name = root["name"] ? r.Get<std::string>(root["name"], "name", "a string")
                        : std::filesystem::path(source).stem().string();
  if (!root["building"]) throw InputError(source, "missing", 0, "building");
  const YAML::Node building = root["building"];
  r.Keys(building, "building", {"preset", "bim", "storey"});
  if (building["preset"]) s.preset = r.Get<std::string>(building["preset"], "building.preset", "a preset name");
  if (building["bim"]) {
    s.bim = r.Get<std::string>(building["bim"], "building.bim", "a file path");
    if (std::filesystem::path(s.bim).is_relative()) {
      s.bim = (std::filesystem::path(source).parent_path() / s.bim).string();  // relative to the scenario
    }
  }
  if (building["storey"]) s.storey = r.Get<std::string>(building["storey"], "building.storey", "a storey");
  if (s.preset.empty() == s.bim.empty()) r.Fail(building, "building", "give exactly one of preset and bim");
  if (root["stage"]) {
    scenes::Stage stage;
    if (!scenes::ParseStage(r.Get<std::string>(root["stage"], "stage", "a stage"), &stage)) {
      r.Fail(root["stage"], "stage", "unknown stage (finished, cs-early, cs-mid, cs-furn)");
    }
    s.stage = stage;
  }
  if (root["seed"]) s.seed = r.Get<std::uint64_t>(root["seed"], "seed", "a non-negative integer");
  if (root["runs"]) {
    s.runs = r.Get<int>(root["runs"], "runs", "an integer");
    if (s.runs < 1 || s.runs > 100) r.Fail(root["runs"], "runs", "must be in [1, 100]");
  }
  if (const YAML::Node a = root["as_built"]) {
    r.Keys(a, "as_built", {"tolerance_offset_m", "tolerance_angle_deg", "deviations", "not_built",
                           "not_built_fraction", "partial", "partial_fraction", "clutter_density"});
    scenes::SceneOptions& o = s.as_built;
    if (a["tolerance_offset_m"]) o.tolerance_offset_m = r.Get<double>(a["tolerance_offset_m"], "as_built.tolerance_offset_m", "a number");
    if (a["tolerance_angle_deg"]) o.tolerance_angle_rad = kDegree * r.Get<double>(a["tolerance_angle_deg"], "as_built.tolerance_angle_deg", "a number");
    if (a["not_built"]) o.not_built = r.Ids(a["not_built"], "as_built.not_built");
    if (a["partial"]) o.partial = r.Ids(a["partial"], "as_built.partial");
    if (a["not_built_fraction"]) o.not_built_fraction = r.Get<double>(a["not_built_fraction"], "as_built.not_built_fraction", "a number");
    if (a["partial_fraction"]) o.partial_fraction = r.Get<double>(a["partial_fraction"], "as_built.partial_fraction", "a number");
    if (a["clutter_density"]) o.clutter_density = r.Get<double>(a["clutter_density"], "as_built.clutter_density", "a number");
    if (const YAML::Node d = a["deviations"]) {
      if (!d.IsSequence()) r.Fail(d, "as_built.deviations", "must be a list");
      for (const auto& item : d) {
        r.Keys(item, "as_built.deviations[]", {"id", "offset_m", "angle_deg"});
        scenes::WallDeviation dev;
        dev.id = r.Get<std::string>(item["id"], "as_built.deviations[].id", "a wall id");
        if (item["offset_m"]) dev.offset_m = r.Get<double>(item["offset_m"], "as_built.deviations[].offset_m", "a number");
        if (item["angle_deg"]) dev.angle_rad = kDegree * r.Get<double>(item["angle_deg"], "as_built.deviations[].angle_deg", "a number");
        o.deviations.push_back(dev);
      }
    }
    const auto problems = o.Validate();
    if (!problems.empty()) r.Fail(a, "as_built", problems.front());
  }
  if (const YAML::Node t = root["trajectory"]) {
    r.Keys(t, "trajectory", {"waypoints", "spaces", "path_length_m", "duration_s", "walk", "timing"});
    if (t["path_length_m"]) s.path_length_m = r.Get<double>(t["path_length_m"], "trajectory.path_length_m", "a number");
    if (t["duration_s"]) s.duration_s = r.Get<double>(t["duration_s"], "trajectory.duration_s", "a number");
    if (s.path_length_m < 0.0 || s.duration_s < 0.0) r.Fail(t, "trajectory", "lengths and durations must be >= 0");
    if (s.path_length_m > 0.0 && !(s.duration_s > 0.0)) r.Fail(t, "trajectory.duration_s", "path_length_m needs duration_s");
    if (const YAML::Node w = t["waypoints"]) {
      if (!w.IsSequence()) r.Fail(w, "trajectory.waypoints", "must be a list of [x, y]");
      for (const auto& p : w) {
        if (!p.IsSequence() || p.size() != 2) r.Fail(p, "trajectory.waypoints", "each waypoint must be [x, y]");
        s.waypoints.emplace_back(r.Get<double>(p[0], "trajectory.waypoints", "a number"),
                                 r.Get<double>(p[1], "trajectory.waypoints", "a number"));
      }
    }
    if (const YAML::Node sp = t["spaces"]) {
      if (!sp.IsSequence() || sp.size() == 0) r.Fail(sp, "trajectory.spaces", "must be a list of space names");
      for (const auto& name : sp) s.spaces.push_back(r.Get<std::string>(name, "trajectory.spaces", "a space name"));
      if (!s.waypoints.empty()) r.Fail(sp, "trajectory.spaces", "give waypoints or spaces, not both");
    }
    if (const YAML::Node w = t["walk"]) {
      r.Keys(w, "trajectory.walk", {"peak_speed", "peak_turn_rate", "eye_height", "gaze_pitch", "bob_amplitude",
                                    "step_frequency", "sway_amplitude", "look_amplitude", "look_period_s", "gaze_seek",
                                    "gaze_wander_rate", "inspect_walls_m", "pause_s", "corner_cut_m", "seed"});
      sim::WalkOptions& o = s.walk;
      for (const auto& [key, field] : std::initializer_list<std::pair<const char*, double*>>{
               {"peak_speed", &o.peak_speed}, {"peak_turn_rate", &o.peak_turn_rate}, {"eye_height", &o.eye_height},
               {"gaze_pitch", &o.gaze_pitch}, {"bob_amplitude", &o.bob_amplitude}, {"step_frequency", &o.step_frequency},
               {"sway_amplitude", &o.sway_amplitude}, {"look_amplitude", &o.look_amplitude},
               {"look_period_s", &o.look_period_s}, {"gaze_seek", &o.gaze_seek},
               {"gaze_wander_rate", &o.gaze_wander_rate}, {"inspect_walls_m", &o.inspect_walls_m},
               {"pause_s", &o.pause_s}, {"corner_cut_m", &o.corner_cut_m}}) {
        if (w[key]) *field = r.Get<double>(w[key], std::string("trajectory.walk.") + key, "a number");
      }
      if (w["seed"]) o.seed = r.Get<std::uint64_t>(w["seed"], "trajectory.walk.seed", "a non-negative integer");
      const auto problems = o.Validate();
      if (!problems.empty()) r.Fail(w, "trajectory.walk", problems.front());
    }
    if (const YAML::Node tm = t["timing"]) {
      r.Keys(tm, "trajectory.timing", {"jitter_sigma_s", "drop_probability"});
      if (tm["jitter_sigma_s"]) s.timing.jitter_sigma_s = r.Get<double>(tm["jitter_sigma_s"], "trajectory.timing.jitter_sigma_s", "a number");
      if (tm["drop_probability"]) s.timing.drop_probability = r.Get<double>(tm["drop_probability"], "trajectory.timing.drop_probability", "a number");
      const auto problems = s.timing.Validate();
      if (!problems.empty()) r.Fail(tm, "trajectory.timing", problems.front());
    }
  }
  if (const YAML::Node sensor = root["sensor"]) {
    try {
      if (sensor.IsScalar()) {
        s.sensor = sim::NamedProfile(sensor.as<std::string>());
      } else {
        YAML::Emitter out;
        out << sensor;
        s.sensor = sim::ParseProfileYaml(out.c_str(), source);
      }
    } catch (const InputError& e) {
      r.Fail(sensor, "sensor" + (e.key().empty() ? std::string() : "." + e.key()), e.problem());
    }
  }
  if (const YAML::Node render = root["render"]) {
    r.Keys(render, "render", {"motion_blur_samples"});
    if (const YAML::Node m = render["motion_blur_samples"]) {
      s.motion_blur_samples = r.Get<int>(m, "render.motion_blur_samples", "an integer");
      if (s.motion_blur_samples < 1 || s.motion_blur_samples > 16) {
        r.Fail(m, "render.motion_blur_samples", "must be in [1, 16]");
      }
    }
  }
  if (const YAML::Node p = root["prior"]) {
    r.Keys(p, "prior", {"omit", "deviate", "seed"});
    if (p["omit"]) {
      s.prior_omit = r.Get<double>(p["omit"], "prior.omit", "a fraction");
      if (!(s.prior_omit >= 0.0 && s.prior_omit <= 1.0)) r.Fail(p["omit"], "prior.omit", "must be in [0, 1]");
    }
    if (const YAML::Node d = p["deviate"]) {
      if (d.IsScalar() && d.as<std::string>() == "moderate") {
        s.prior_deviation = bim::kModerateDeviation;
      } else if (d.IsScalar() && d.as<std::string>() == "severe") {
        s.prior_deviation = bim::kSevereDeviation;
      } else if (d.IsSequence() && d.size() == 2) {
        s.prior_deviation = {r.Get<double>(d[0], "prior.deviate", "a number"), kDegree * r.Get<double>(d[1], "prior.deviate", "a number")};
      } else {
        r.Fail(d, "prior.deviate", "must be moderate, severe or [offset_m, angle_deg]");
      }
    }
    if (p["seed"]) s.prior_seed = r.Get<std::uint64_t>(p["seed"], "prior.seed", "a non-negative integer");
  }
  if (root["init_walls"]) {
    s.init_walls = r.Ids(root["init_walls"], "init_walls");
    if (s.init_walls.size() != 2) r.Fail(root["init_walls"], "init_walls", "must name exactly two walls");
  }
  if (const YAML::Node slam = root["slam"]) {
    if (!slam.IsMap()) r.Fail(slam, "slam", "must be a mapping");
    if (slam["mode"]) s.mode = r.Get<std::string>(slam["mode"], "slam.mode", "a mode name");
    ReadSlamOptions(slam, r, &s.slam);
  }
  return s;
}

Scenario LoadScenario(const std::string& path, const std::vector<std::string>& overrides) {
  return ParseScenario(ReadFileBytes(path), path, overrides);
}

}  // namespace bimslam::bench

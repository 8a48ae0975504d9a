// The scenario's `slam:` options: every field through SlamOptionsYaml and back, and unknown or
// invalid keys as InputErrors naming the key.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>

#include <set>
#include <sstream>
#include <type_traits>

#include "bimslam/bench/scenario.h"
#include "bimslam/core/input_error.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

// The options of a scenario that sets none: the defaults, with the depth noise of its sensor,
// d435i-640 when it names none.
slam::SystemOptions DefaultsFor() {
  slam::SystemOptions o;
  o.SetDepthNoise(sim::NamedProfile("d435i-640").depth.NoiseAt1m());
  return o;
}

// The values the hand-written scenario of EveryKeyReadsItsOwnField gives (each differs from its
// default and from the other fields of its type).
slam::SystemOptions Written() {
  slam::SystemOptions o = DefaultsFor();
  o.threaded = true;
  o.extractor.features = 1234;
  o.extractor.scale_factor = 1.25;
  o.extractor.levels = 7;
  o.extractor.fast_threshold = 23;
  o.extractor.fast_min_threshold = 9;
  o.tracker.virtual_baseline_m = 0.081;
  o.tracker.close_depth_baselines = 35.5;
  o.tracker.max_depth_m = 8.25;
  o.tracker.min_initial_keypoints = 151;
  o.tracker.min_inliers = 32;
  o.tracker.min_inliers_after_relocalisation = 53;
  o.tracker.keyframe_max_interval_frames = 29;
  o.tracker.keyframe_tracked_ratio = 0.71;
  o.tracker.local_keyframes_max = 61;
  o.tracker.relocalisation_candidates = 4;
  o.tracker.lost_frames_before_new_map = 6;
  o.mapping.local_ba_window = 11;
  o.mapping.local_ba_max_fixed = 19;
  o.mapping.local_ba_iterations = 3;
  o.mapping.local_ba_refine_iterations = 8;
  o.mapping.triangulation_neighbours = 12;
  o.mapping.keyframe_redundancy = 0.85;
  o.mapping.cull_keyframes = false;
  o.bim.tau_perpendicular = 0.16;
  o.bim.tau_init = 0.31;
  o.bim.tau_p = 0.76;
  o.bim.tau_c = 5.9;
  o.bim.alpha = 0.69;
  o.bim.beta = 0.011;
  o.bim.score_floor = 0.051;
  o.bim.huber_width = 1.1;
  o.bim.lateral = slam::LateralTerm::kOverlap;
  o.bim.taken_best = slam::TakenBest::kNext;
  o.bim.min_observations = 13;
  o.bim.min_length_m = 0.79;
  o.bim.validation_walls = 14;
  o.bim.validation_angle_deg = 6.1;
  o.bim.validation_offset_m = 0.36;
  o.bim.carry_over = false;
  o.bim.align_near_prior = false;
  o.bim.prior_drift = 0.049;
  o.bim.refine = true;
  o.bim.relabel_coplanar = false;
  o.bim.relabel_basis = slam::RelabelBasis::kLength;
  o.bim.relabel_margin_share = 0.12;
  o.bim.relabel_margin_m = 0.11;
  o.bim.share_unseen_holder = false;
  o.bim.revoke_angle_deg = 10.1;
  o.bim.revoke_after = 15;
  o.bim.floor = false;
  o.bim.merge_maps = false;
  o.bim.unambiguous_later_maps = false;
  o.gravity.from_accelerometer = false;
  o.gravity.accelerometer_window_s = 1.5;
  o.gravity.max_accelerometer_error_deg = 12.5;
  o.gravity.from_level_surfaces = false;
  o.gravity.max_tilt_deg = 30.5;
  o.gravity.min_drop_m = 0.35;
  o.gravity.max_spread_deg = 4.5;
  o.gravity.min_cells = 17;
  o.gravity.noise_at_1m = 0.0081;
  o.gravity.level_keyframes = true;
  o.gravity.level_max_deg = 17.5;
  o.gravity.level_sigma_floor_deg = 0.75;
  o.loop.enabled = false;
  o.loop.max_candidates = 6;
  o.loop.min_votes = 17;
  o.loop.min_age_s = 21.5;
  o.loop.consistency = 4;
  o.loop.min_matches = 45;
  o.loop.min_hypothesis_inliers = 13;
  o.loop.merge_min_matches = 22;
  o.loop.merge_min_hypothesis_inliers = 11;
  o.loop.guided_radius_px = 8.5;
  o.loop.min_inliers = 41;
  o.loop.chi2_threshold = 10.5;
  o.loop.depth_noise_at_1m = 0.0071;
  o.loop.max_drift_ratio = 0.11;
  o.loop.drift_slack_m = 0.31;
  o.loop.max_drift_deg_per_m = 0.45;
  o.loop.drift_slack_deg = 3.5;
  o.loop.drift_bound_counts_gaps = false;
  o.loop.min_covisibility_edge = 90;
  o.loop.pose_graph_iterations = 21;
  o.loop.merge_maps = false;
  o.loop.seed = 7;
  o.walls.segmenter = slam::SegmenterKind::kOracle;
  o.walls.oracle.miss_probability = 0.061;
  o.walls.oracle.hole_probability = 0.27;
  o.walls.oracle.border_pixels = 5;
  o.walls.oracle.bleed_probability = 0.17;
  o.walls.oracle.false_positive_probability = 0.33;
  o.walls.network.border_pixels = 1;
  o.walls.network.miss_probability = 0.062;
  o.walls.network.small_wall_share = 0.014;
  o.walls.network.clutter_miss_probability = 0.44;
  o.walls.network.false_positive_probability = 0.21;
  o.walls.detector.max_planes_per_region = 2;
  o.walls.detector.further_plane_min_share = 0.13;
  return o;
}

// Every option set to a value of its own: different from its default and, where its range
// allows, from every other field of its type (numbers), the options still valid. A field written or read under another
// field's key, or left out of either, then changes the result. Made by walking the fields, so a
// field added to the options is covered without a line here.
class Perturb {
 public:
  explicit Perturb(slam::SystemOptions* root) : root_(root) {}

  template <typename T>
  void operator()(const char* key, T& field) {
    const T original = field;
    // A value no other field of the type has, where the valid range leaves one (small counts
    // share [1, 8] with many others); else any valid value but the default.
    for (const bool distinct : {true, false}) {
      for (int attempt = 1; attempt <= 400; ++attempt) {
        field = Candidate(original, attempt);
        if (!(field == original) && (!distinct || Unused(field)) && root_->Validate().empty()) {
          Use(field);
          return;
        }
      }
    }
    field = original;
    ADD_FAILURE() << "no valid value other than the default for " << prefix_ << key;
  }

  template <typename O>
  void Section(const char* key, O& options) {
    const std::string outer = prefix_;
    prefix_ += std::string(key) + ".";
    options.VisitFields(*this);
    prefix_ = outer;
  }

 private:
  // Steps away from the default, alternately up and down, growing with the attempt.
  template <typename T>
  static T Candidate(const T& v, int attempt) {
    const int step = (attempt + 1) / 2, sign = attempt % 2 ? 1 : -1;
    if constexpr (std::is_same_v<T, bool>) {
      return !v;
    } else if constexpr (std::is_same_v<T, int>) {
      return v + sign * step;
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      return v + static_cast<std::uint64_t>(attempt);
    } else if constexpr (std::is_same_v<T, double>) {
      return v == 0.0 ? 1e-3 * step : v * (1.0 + sign * 1e-3 * step);
    } else {
      const auto& values = slam::EnumNames<T>::kValues;
      return values[static_cast<size_t>(attempt) % values.size()].first;
    }
  }
  template <typename T>
  bool Unused(const T& v) const {
    if constexpr (std::is_same_v<T, int>) return !ints_.count(v);
    if constexpr (std::is_same_v<T, std::uint64_t>) return !uints_.count(v);
    if constexpr (std::is_same_v<T, double>) return !doubles_.count(v);
    return true;  // two-valued: bools and enums
  }
  template <typename T>
  void Use(const T& v) {
    if constexpr (std::is_same_v<T, int>) ints_.insert(v);
    if constexpr (std::is_same_v<T, std::uint64_t>) uints_.insert(v);
    if constexpr (std::is_same_v<T, double>) doubles_.insert(v);
  }

  slam::SystemOptions* root_;
  std::string prefix_;
  std::set<int> ints_;
  std::set<std::uint64_t> uints_;
  std::set<double> doubles_;
};

slam::SystemOptions Distinct() {
  slam::SystemOptions o;
  Perturb perturb(&o);
  o.VisitFields(perturb);
  return o;
}

// Equal in every option (SlamOptionFields lists them all), naming each that differs.
void ExpectSameOptions(const slam::SystemOptions& a, const slam::SystemOptions& b) {
  const std::vector<SlamOptionField> fa = SlamOptionFields(a), fb = SlamOptionFields(b);
  ASSERT_EQ(fa.size(), fb.size());
  for (size_t i = 0; i < fa.size(); ++i) {
    EXPECT_EQ(fa[i].key, fb[i].key);
    EXPECT_EQ(fa[i].value, fb[i].value) << "slam." << fa[i].key;
  }
}

// A scenario whose slam: mapping holds the mode and the given YAML (block style) indented.
std::string ScenarioWithSlam(const std::string& slam_yaml) {
  std::ostringstream text;
  text << "building: {preset: cs1}\nslam:\n  mode: orb\n";
  std::istringstream lines(slam_yaml);
  for (std::string line; std::getline(lines, line);) text << "  " << line << "\n";
  return text.str();
}

TEST(ScenarioSlam, EveryOptionRoundTripsThroughYaml) {
  const slam::SystemOptions distinct = Distinct();
  ASSERT_TRUE(distinct.Validate().empty());
  // Every option takes part: each differs from its default.
  const std::vector<SlamOptionField> defaults = SlamOptionFields({}), set = SlamOptionFields(distinct);
  ASSERT_EQ(defaults.size(), set.size());
  EXPECT_GT(set.size(), 140u);
  for (size_t i = 0; i < set.size(); ++i) EXPECT_NE(set[i].value, defaults[i].value) << "slam." << set[i].key;
  const Scenario s = ParseScenario(ScenarioWithSlam(SlamOptionsYaml(distinct)), "s.yaml");
  EXPECT_EQ(s.mode, "orb");
  ExpectSameOptions(s.slam, distinct);
  // The defaults as well, and a scenario without slam options keeps them.
  ExpectSameOptions(ParseScenario(ScenarioWithSlam(SlamOptionsYaml({})), "s.yaml").slam, slam::SystemOptions{});
  ExpectSameOptions(ParseScenario("building: {preset: cs1}\n", "s.yaml").slam, DefaultsFor());
}

// The keys as a user writes them (scenarios/README.md), independent of the table that both
// reads and writes them: a field swapped with another in that table round-trips unnoticed
// above, but reads the wrong value here.
TEST(ScenarioSlam, EveryKeyReadsItsOwnField) {
  const Scenario s = ParseScenario(R"(building: {preset: cs1}
slam:
  mode: orb
  threaded: true
  extractor: {features: 1234, scale_factor: 1.25, levels: 7, fast_threshold: 23, fast_min_threshold: 9}
  tracker:
    virtual_baseline_m: 0.081
    close_depth_baselines: 35.5
    max_depth_m: 8.25
    min_initial_keypoints: 151
    min_inliers: 32
    min_inliers_after_relocalisation: 53
    keyframe_max_interval_frames: 29
    keyframe_tracked_ratio: 0.71
    local_keyframes_max: 61
    relocalisation_candidates: 4
    lost_frames_before_new_map: 6
  mapping:
    local_ba_window: 11
    local_ba_max_fixed: 19
    local_ba_iterations: 3
    local_ba_refine_iterations: 8
    triangulation_neighbours: 12
    keyframe_redundancy: 0.85
    cull_keyframes: false
  bim:
    tau_perpendicular: 0.16
    tau_init: 0.31
    tau_p: 0.76
    tau_c: 5.9
    alpha: 0.69
    beta: 0.011
    score_floor: 0.051
    huber_width: 1.1
    lateral: overlap
    taken_best: next
    min_observations: 13
    min_length_m: 0.79
    validation_walls: 14
    validation_angle_deg: 6.1
    validation_offset_m: 0.36
    carry_over: false
    align_near_prior: false
    prior_drift: 0.049
    refine: true
    relabel_coplanar: false
    relabel_basis: length
    relabel_margin_share: 0.12
    relabel_margin_m: 0.11
    share_unseen_holder: false
    revoke_angle_deg: 10.1
    revoke_after: 15
    floor: false
    merge_maps: false
    unambiguous_later_maps: false
  gravity:
    from_accelerometer: false
    accelerometer_window_s: 1.5
    max_accelerometer_error_deg: 12.5
    from_level_surfaces: false
    max_tilt_deg: 30.5
    min_drop_m: 0.35
    max_spread_deg: 4.5
    min_cells: 17
    noise_at_1m: 0.0081
    level_keyframes: true
    level_max_deg: 17.5
    level_sigma_floor_deg: 0.75
  loop:
    enabled: false
    max_candidates: 6
    min_votes: 17
    min_age_s: 21.5
    consistency: 4
    min_matches: 45
    min_hypothesis_inliers: 13
    merge_min_matches: 22
    merge_min_hypothesis_inliers: 11
    guided_radius_px: 8.5
    min_inliers: 41
    chi2_threshold: 10.5
    depth_noise_at_1m: 0.0071
    max_drift_ratio: 0.11
    drift_slack_m: 0.31
    max_drift_deg_per_m: 0.45
    drift_slack_deg: 3.5
    drift_bound_counts_gaps: false
    min_covisibility_edge: 90
    pose_graph_iterations: 21
    merge_maps: false
    seed: 7
  walls:
    segmenter: oracle
    oracle: {miss_probability: 0.061, hole_probability: 0.27, border_pixels: 5, bleed_probability: 0.17,
             false_positive_probability: 0.33}
    network: {border_pixels: 1, miss_probability: 0.062, small_wall_share: 0.014, clutter_miss_probability: 0.44,
              false_positive_probability: 0.21}
    detector: {max_planes_per_region: 2, further_plane_min_share: 0.13}
)",
                                   "s.yaml");
  ExpectSameOptions(s.slam, Written());
}

TEST(ScenarioSlam, OptionsAreSetOneByOne) {
  const Scenario s = ParseScenario("building: {preset: cs1}\nslam: {mode: orb, tracker: {min_inliers: 40}}\n", "s.yaml",
                                   {"slam.mapping.local_ba_window=7", "slam.threaded=true"});
  slam::SystemOptions expected = DefaultsFor();
  expected.tracker.min_inliers = 40;
  expected.tracker.min_inliers_after_relocalisation = 50;
  expected.mapping.local_ba_window = 7;
  expected.threaded = true;
  ExpectSameOptions(s.slam, expected);
}

TEST(ScenarioSlam, UnknownOrInvalidKeysAreInputErrorsNamingTheKey) {
  const auto expect_error = [](const std::string& slam, int line, const std::string& key, const std::string& words) {
    const std::string text = "building: {preset: cs1}\nslam: " + slam + "\n";
    bimslam::testing::ExpectInputError([&] { ParseScenario(text, "s.yaml"); }, "s.yaml", line, key, words, text);
  };
  expect_error("{mode: orb, featurs: 10}", 2, "slam.featurs", "unknown key");
  expect_error("{mode: orb, tracker: {min_inlier: 10}}", 2, "slam.tracker.min_inlier", "unknown key");
  expect_error("{mode: orb, mapping: {threaded: true}}", 2, "slam.mapping.threaded", "unknown key");
  expect_error("{mode: orb, extractor: 5}", 2, "slam.extractor", "must be a mapping");
  expect_error("{mode: orb, extractor: {levels: many}}", 2, "slam.extractor.levels", "an integer");
  expect_error("{mode: orb, threaded: maybe}", 2, "slam.threaded", "true or false");
  expect_error("{mode: orb, extractor: {levels: 0}}", 2, "slam.extractor.levels", "levels must be in [1, 12]");
  expect_error("{mode: orb, bim: {taken_best: later}}", 2, "slam.bim.taken_best", "taken_best must be wait or next");
  expect_error("{mode: orb, bim: {revoke_after: -1}}", 2, "slam.bim.revoke_after", "must be non-negative");
  expect_error("{mode: orb, bim: {relabel_margin_m: -0.1}}", 2, "slam.bim.relabel_margin_m",
               "relabel_margin_m must be >= 0");
  expect_error("{mode: orb, bim: {relabel_basis: pixels}}", 2, "slam.bim.relabel_basis",
               "relabel_basis must be support or length");
  expect_error("{mode: orb, bim: {relabel_margin_share: 1.0}}", 2, "slam.bim.relabel_margin_share",
               "relabel_margin_share must be in [0, 1)");
  expect_error("{mode: orb, bim: {share_unseen_holder: often}}", 2, "slam.bim.share_unseen_holder", "true or false");
  expect_error("{mode: orb, bim: {merge_maps: 1.5}}", 2, "slam.bim.merge_maps", "true or false");
  expect_error("{mode: orb, bim: {unambiguous_later_maps: 2}}", 2, "slam.bim.unambiguous_later_maps", "true or false");
  // The segmenter's old names and the oracle's old section are gone, not silently mapped.
  expect_error("{mode: orb, walls: {segmenter: auto}}", 2, "slam.walls.segmenter",
               "walls.segmenter must be geometric, network or oracle (is auto)");
  expect_error("{mode: orb, walls: {segmenter: simulated}}", 2, "slam.walls.segmenter",
               "walls.segmenter must be geometric, network or oracle (is simulated)");
  expect_error("{mode: orb, walls: {simulated: {miss_probability: 0.1}}}", 2, "slam.walls.simulated", "unknown key");
}

// The paper's method alone: its parameters, and exactly the rules beyond it switched off.
TEST(ScenarioSlam, ThePaperPresetTurnsOffOnlyTheRulesBeyondThePaper) {
  slam::SystemOptions paper;
  paper.bim = slam::BimOptions::Paper();
  EXPECT_TRUE(paper.Validate().empty());
  const std::vector<SlamOptionField> a = SlamOptionFields({}), b = SlamOptionFields(paper);
  std::set<std::string> changed;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].value != b[i].value) changed.insert(a[i].key);
  }
  EXPECT_EQ(changed, (std::set<std::string>{"bim.validation_walls", "bim.unambiguous_later_maps", "bim.carry_over",
                                            "bim.align_near_prior", "bim.relabel_coplanar", "bim.share_unseen_holder",
                                            "bim.revoke_after", "bim.floor", "bim.merge_maps"}));
  // The paper's Table "Key Parameters".
  EXPECT_DOUBLE_EQ(paper.bim.tau_p, 0.77);
  EXPECT_DOUBLE_EQ(paper.bim.tau_c, 6.0);
  EXPECT_DOUBLE_EQ(paper.bim.alpha, 0.70);
  EXPECT_EQ(paper.bim.lateral, slam::LateralTerm::kCentroid);
  EXPECT_FALSE(paper.bim.refine);
}

// The SLAM models the noise of the depth it is given: k = subpixel sigma / (f b) of the scenario's
// depth imager, in every part that models it, unless the scenario sets a part's own.
TEST(ScenarioSlam, TheDepthNoiseIsTheSensors) {
  const auto noise_of = [](const slam::SystemOptions& o) {
    return std::vector<double>{o.tracker.dead_reckoning.noise_at_1m, o.walls.geometric.noise_at_1m,
                               o.walls.detector.noise_at_1m, o.gravity.noise_at_1m, o.loop.depth_noise_at_1m};
  };
  const Scenario low = ParseScenario("building: {preset: cs1}\nsensor: {base: d435i-424}\n", "low.yaml");
  const Scenario high = ParseScenario("building: {preset: cs1}\nsensor: {base: d435i-848}\n", "high.yaml");
  // The D435's 0.08 px disparity noise over its 50 mm baseline at fx 212 and 424 px.
  for (const double k : noise_of(low.slam)) EXPECT_NEAR(k, 0.08 / (212.0 * 0.05), 1e-12);
  for (const double k : noise_of(high.slam)) EXPECT_NEAR(k, 0.08 / (424.0 * 0.05), 1e-12);
  const Scenario own = ParseScenario(
      "building: {preset: cs1}\nsensor: {base: d435i-848}\nslam: {walls: {geometric: {noise_at_1m: 0.002}}}\n",
      "own.yaml");
  EXPECT_EQ(own.slam.walls.geometric.noise_at_1m, 0.002);
  EXPECT_NEAR(own.slam.walls.detector.noise_at_1m, 0.08 / (424.0 * 0.05), 1e-12);
  // A noise-free sensor's depth is still quantised: 1 mm steps, sigma 1 mm / sqrt(12).
  const Scenario exact = ParseScenario(
      "building: {preset: cs1}\nsensor: {base: d435i-848, depth: {subpixel_sigma_px: 0}}\nslam: {mode: walls}\n",
      "exact.yaml");
  for (const double k : noise_of(exact.slam)) EXPECT_NEAR(k, 0.001 / std::sqrt(12.0), 1e-12);
  EXPECT_TRUE(exact.slam.Validate().empty());
}

// scenarios/README.md documents the options twice: a commented YAML block, which must name every
// key with its default, and the table `bimslam options` prints, which must be the code's.
TEST(ScenarioSlam, TheReadmeDocumentsEveryOption) {
  const std::string readme = bimslam::testing::ReadText(bimslam::testing::SourcePath("scenarios/README.md"));
  EXPECT_NE(readme.find(SlamOptionsMarkdown()), std::string::npos)
      << "scenarios/README.md's table of SLAM options is stale: paste `bimslam options` in its place";
  const size_t section = readme.find("### SLAM options (`slam:`)");
  ASSERT_NE(section, std::string::npos);
  const size_t begin = readme.find("```yaml\n", section) + 8, end = readme.find("```", begin);
  const std::string block = readme.substr(begin, end - begin);
  const Scenario s = ParseScenario("building: {preset: cs1}\n" + block, "README.md");
  ExpectSameOptions(s.slam, slam::SystemOptions{});
  std::set<std::string> documented;
  const std::function<void(const YAML::Node&, const std::string&)> leaves = [&](const YAML::Node& n,
                                                                                const std::string& path) {
    for (const auto& item : n) {
      const std::string key = path + item.first.as<std::string>();
      if (item.second.IsMap()) {
        leaves(item.second, key + ".");
      } else if (key != "mode") {
        documented.insert(key);
      }
    }
  };
  leaves(YAML::Load(block)["slam"], "");
  for (const SlamOptionField& f : SlamOptionFields({})) EXPECT_TRUE(documented.count(f.key)) << "slam." << f.key;
  EXPECT_EQ(documented.size(), SlamOptionFields({}).size());
}

}  // namespace
}  // namespace bimslam::bench

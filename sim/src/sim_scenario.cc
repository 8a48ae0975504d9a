#include "bimslam/sim/sim_scenario.h"

#include <yaml-cpp/yaml.h>

#include <cmath>

#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"

namespace bimslam::sim {
namespace {

int LineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

template <typename T>
T As(const YAML::Node& node, const std::string& source, const std::string& key, const char* what) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(source, std::string("must be ") + what, LineOf(node), key);
  }
}

}  // namespace

SimScenario ParseSimScenario(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "invalid YAML: " + e.msg, e.mark.line + 1);
  }
  if (!root.IsMap()) throw InputError(source, "a scenario must be a YAML mapping");
  SimScenario s;
  s.source = source;
  for (const auto& entry : root) {
    const std::string key = entry.first.as<std::string>();
    const YAML::Node& value = entry.second;
    if (key == "preset") {
      s.preset = As<std::string>(value, source, key, "a preset name");
    } else if (key == "bim") {
      s.bim = As<std::string>(value, source, key, "a file path");
    } else if (key == "storey") {
      s.storey = As<std::string>(value, source, key, "a storey id or name");
    } else if (key == "stage") {
      scenes::Stage stage;
      if (!scenes::ParseStage(As<std::string>(value, source, key, "a stage"), &stage)) {
        throw InputError(source, "unknown stage (finished, cs-early, cs-mid, cs-furn)", LineOf(value), key);
      }
      s.stage = stage;
    } else if (key == "seed") {
      s.seed = As<std::uint64_t>(value, source, key, "a non-negative integer");
    } else if (key == "duration_s") {
      s.duration_s = As<double>(value, source, key, "a number");
      if (!(s.duration_s >= 0.0)) throw InputError(source, "must be >= 0", LineOf(value), key);
    } else if (key == "sensor") {
      if (value.IsScalar()) {
        try {
          s.sensor = NamedProfile(value.as<std::string>());
        } catch (const InputError& e) {
          throw InputError(source, e.problem(), LineOf(value), key);
        }
      } else {
        YAML::Emitter out;
        out << value;
        try {
          s.sensor = ParseProfileYaml(out.c_str(), source);
        } catch (const InputError& e) {
          // Lines inside the re-emitted mapping do not match the file; name the section.
          throw InputError(source, e.problem(), LineOf(value), "sensor." + e.key());
        }
      }
    } else if (key == "walk") {
      if (!value.IsMap()) throw InputError(source, "must be a mapping", LineOf(value), key);
      for (const auto& item : value) {
        const std::string name = item.first.as<std::string>();
        const std::string path = "walk." + name;
        if (name == "seed") {
          s.walk.seed = As<std::uint64_t>(item.second, source, path, "a non-negative integer");
          continue;
        }
        double* field = name == "peak_speed" ? &s.walk.peak_speed
                        : name == "peak_turn_rate" ? &s.walk.peak_turn_rate
                        : name == "eye_height" ? &s.walk.eye_height
                        : name == "gaze_pitch" ? &s.walk.gaze_pitch
                        : name == "bob_amplitude" ? &s.walk.bob_amplitude
                        : name == "step_frequency" ? &s.walk.step_frequency
                        : name == "sway_amplitude" ? &s.walk.sway_amplitude
                        : name == "look_amplitude" ? &s.walk.look_amplitude
                        : name == "look_period_s" ? &s.walk.look_period_s
                        : name == "pause_s" ? &s.walk.pause_s
                        : name == "corner_cut_m" ? &s.walk.corner_cut_m
                        : name == "gaze_seek" ? &s.walk.gaze_seek
                        : name == "gaze_wander_rate" ? &s.walk.gaze_wander_rate
                        : name == "inspect_walls_m" ? &s.walk.inspect_walls_m
                                                  : nullptr;
        if (!field) throw InputError(source, "unknown key", LineOf(item.first), path);
        *field = As<double>(item.second, source, path, "a number");
      }
      const auto problems = s.walk.Validate();
      if (!problems.empty()) throw InputError(source, problems.front(), LineOf(value), key);
    } else if (key == "path_length_m") {
      s.path_length_m = As<double>(value, source, key, "a number");
      if (!(s.path_length_m > 0.0)) throw InputError(source, "must be positive", LineOf(value), key);
    } else if (key == "waypoints") {
      if (!value.IsSequence()) throw InputError(source, "must be a list of [x, y]", LineOf(value), key);
      for (const auto& point : value) {
        if (!point.IsSequence() || point.size() != 2) {
          throw InputError(source, "each waypoint must be [x, y]", LineOf(point), key);
        }
        s.waypoints.emplace_back(As<double>(point[0], source, key, "a number"),
                                 As<double>(point[1], source, key, "a number"));
      }
      if (s.waypoints.size() < 2) throw InputError(source, "needs at least two waypoints", LineOf(value), key);
    } else if (key == "spaces") {
      if (!value.IsSequence() || value.size() == 0) throw InputError(source, "must be a list of space names", LineOf(value), key);
      for (const auto& name : value) s.spaces.push_back(As<std::string>(name, source, key, "a space name"));
    } else if (key == "motion_blur_samples") {
      s.motion_blur_samples = As<int>(value, source, key, "an integer");
      if (s.motion_blur_samples < 1 || s.motion_blur_samples > 16) {
        throw InputError(source, "must be in [1, 16]", LineOf(value), key);
      }
    } else if (key == "timing") {
      if (!value.IsMap()) throw InputError(source, "must be a mapping", LineOf(value), key);
      for (const auto& item : value) {
        const std::string name = item.first.as<std::string>();
        double* field = name == "jitter_sigma_s" ? &s.timing.jitter_sigma_s
                        : name == "drop_probability" ? &s.timing.drop_probability
                                                     : nullptr;
        if (!field) throw InputError(source, "unknown key", LineOf(item.first), "timing." + name);
        *field = As<double>(item.second, source, "timing." + name, "a number");
      }
      const auto problems = s.timing.Validate();
      if (!problems.empty()) throw InputError(source, problems.front(), LineOf(value), key);
    } else {
      throw InputError(source, "unknown key (preset, bim, storey, stage, seed, sensor, walk, duration_s, "
                               "path_length_m, waypoints, spaces, timing, motion_blur_samples)",
                       LineOf(entry.first), key);
    }
  }
  if (s.preset.empty() == s.bim.empty()) {
    throw InputError(source, "give exactly one of 'preset' and 'bim'", 0, "preset/bim");
  }
  if (s.path_length_m > 0.0 && !(s.duration_s > 0.0)) {
    throw InputError(source, "path_length_m needs duration_s", 0, "duration_s");
  }
  return s;
}

SimScenario LoadSimScenario(const std::string& path) { return ParseSimScenario(ReadFileBytes(path), path); }

Building LoadBuilding(const std::string& preset_name, const std::string& bim_path, const std::string& storey,
                      std::uint64_t seed, const std::string& source) {
  Building b;
  if (!preset_name.empty()) {
    const scenes::Preset& preset = scenes::FindPreset(preset_name);
    scenes::FloorPlanOptions plan_options = preset.plan;
    plan_options.seed = preset.plan.seed * 1000003ull + seed;  // the scenario's seed varies the layout
    scenes::FloorPlan floor_plan = scenes::GenerateFloorPlan(plan_options);
    b.plan = std::move(floor_plan.model);
    b.plan.source = "preset:" + preset.name;
    b.spaces = std::move(floor_plan.spaces);
    b.stage = preset.stage;
    return b;
  }
  const bim::Model model = bim::LoadModel(bim_path);
  if (!storey.empty()) {
    const auto id = model.ResolveStorey(storey);
    if (!id) throw InputError(source, "no storey '" + storey + "' in " + bim_path, 0, "storey");
    b.plan = model.OnlyStorey(*id);
    b.storey = storey;
    return b;
  }
  // One storey at a time: the lowest that has walls (storeys are sorted by elevation).
  for (const bim::Storey& s : model.storeys) {
    bim::Model one = model.OnlyStorey(s.id);
    if (one.walls.empty()) continue;
    if (model.storeys.size() > 1) b.storey = s.name.empty() ? s.id : s.name;
    b.plan = std::move(one);
    return b;
  }
  b.plan = model;  // no storeys: the whole model
  return b;
}

Trajectory WalkScene(const scenes::Scene& scene, const std::vector<Eigen::Vector2d>& waypoints,
                     const WalkOptions& walk, double path_length_m, double duration_s,
                     const std::vector<std::string>& spaces) {
  std::vector<Eigen::Vector3d> points;
  const double floor_z = scene.plan.walls.front().base_elevation();
  if (!waypoints.empty()) {
    for (const Eigen::Vector2d& w : waypoints) points.emplace_back(w.x(), w.y(), floor_z);
  } else if (!scene.spaces.empty()) {
    points = WalkThroughSpaces(scene, spaces);
  } else {
    const Eigen::AlignedBox3d box = scene.plan.BoundingBox();
    points = {Eigen::Vector3d(box.min().x() + 1, box.min().y() + 1, floor_z),
              Eigen::Vector3d(box.max().x() - 1, box.max().y() - 1, floor_z)};
  }
  return path_length_m > 0.0 ? Trajectory::WalkFor(points, walk, path_length_m, duration_s, 0, &scene)
                             : Trajectory::Walk(points, walk, 0, duration_s, &scene);
}

SimSetup BuildSimSetup(const SimScenario& scenario) {
  Building building = LoadBuilding(scenario.preset, scenario.bim, scenario.storey, scenario.seed, scenario.source);
  scenes::SceneOptions options;
  options.seed = scenario.seed;
  options.stage = scenario.stage.value_or(building.stage);
  scenes::Scene scene = scenes::BuildScene(building.plan, building.spaces, options);
  Trajectory walk = WalkScene(scene, scenario.waypoints, scenario.walk, scenario.path_length_m, scenario.duration_s,
                              scenario.spaces);
  return SimSetup{std::move(scene), std::move(walk)};
}

}  // namespace bimslam::sim

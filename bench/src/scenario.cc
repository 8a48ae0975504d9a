#include "bimslam/bench/scenario.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <type_traits>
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

// The SLAM options' YAML keys come from the options structs' own VisitFields: one reader, one
// writer and one listing walk the same fields, so none can miss or misname one.

template <typename T>
constexpr bool kAlwaysFalse = false;

// The type of an option in words, as the errors and the documentation give it.
template <typename T>
std::string TypeOf() {
  if constexpr (std::is_same_v<T, bool>) {
    return "true or false";
  } else if constexpr (std::is_same_v<T, int>) {
    return "an integer";
  } else if constexpr (std::is_same_v<T, std::uint64_t>) {
    return "a non-negative integer";
  } else if constexpr (std::is_same_v<T, double>) {
    return "a number";
  } else if constexpr (slam::IsOptionEnum<T>::value) {
    return slam::NamesOf<T>();
  } else {
    static_assert(kAlwaysFalse<T>, "an option of a type the scenario schema cannot spell");
  }
}

// A value as the YAML writes it: numbers to full precision, enums by name.
template <typename T>
std::string TextOf(const T& value) {
  if constexpr (std::is_same_v<T, bool>) {
    return value ? "true" : "false";
  } else if constexpr (std::is_same_v<T, double>) {
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", value);
    return text;
  } else if constexpr (slam::IsOptionEnum<T>::value) {
    return slam::ToString(value);
  } else {
    return std::to_string(value);
  }
}

// Walks the options with the dotted path of each field below `slam:`.
class PathVisitor {
 protected:
  std::string Path(const char* key) const { return prefix_ + key; }
  template <typename O, typename Self>
  void Descend(const char* key, O& options, Self& self) {
    const std::string outer = prefix_;
    prefix_ += std::string(key) + ".";
    options.VisitFields(self);
    prefix_ = outer;
  }

 private:
  std::string prefix_;
};

// Reads the `slam:` mapping into the options: every field whose key is there, and an unknown key
// anywhere is an error naming it.
class SlamReader : public PathVisitor {
 public:
  SlamReader(const YAML::Node& slam, const Reader& r) : r_(r) { nodes_.push_back(slam); }

  template <typename T>
  void operator()(const char* key, T& field) {
    known_.back().insert(key);
    const YAML::Node& parent = nodes_.back();
    if (!parent.IsMap() || !parent[key]) return;
    const YAML::Node node = parent[key];
    const std::string path = "slam." + Path(key);
    if constexpr (slam::IsOptionEnum<T>::value) {
      const std::string text = r_.Get<std::string>(node, path, "a name");
      if (!slam::FromString(text, &field)) {
        r_.Fail(node, path, Path(key) + " must be " + TypeOf<T>() + " (is " + text + ")");
      }
    } else {
      const std::string what = TypeOf<T>();
      field = r_.Get<T>(node, path, what.c_str());
    }
  }

  template <typename O>
  void Section(const char* key, O& options) {
    known_.back().insert(key);
    const YAML::Node& parent = nodes_.back();
    YAML::Node node(YAML::NodeType::Undefined);
    if (parent.IsMap() && parent[key]) {
      node.reset(parent[key]);
      if (!node.IsMap()) r_.Fail(node, "slam." + Path(key), "must be a mapping");
    }
    nodes_.push_back(node);
    known_.emplace_back();
    Descend(key, options, *this);
    CheckKnown(Path(key) + ".");
    known_.pop_back();
    nodes_.pop_back();
  }

  // After the top level's fields: its unknown keys (`mode` is the scenario's, not an option).
  void Finish() {
    known_.back().insert("mode");
    CheckKnown("");
  }

 private:
  void CheckKnown(const std::string& prefix) const {
    const YAML::Node& node = nodes_.back();
    if (!node.IsMap()) return;
    for (const auto& item : node) {
      const std::string key = item.first.as<std::string>();
      if (!known_.back().count(key)) r_.Fail(item.first, "slam." + prefix + key, "unknown key");
    }
  }

  const Reader& r_;
  std::vector<YAML::Node> nodes_;
  std::vector<std::set<std::string>> known_{{}};
};

// Writes every field, nested as the sections are.
class SlamWriter : public PathVisitor {
 public:
  explicit SlamWriter(YAML::Node root) { nodes_.push_back(root); }

  template <typename T>
  void operator()(const char* key, T& field) {
    YAML::Node parent = nodes_.back();
    if constexpr (std::is_same_v<T, double>) {
      parent[key] = YAML::Load(TextOf(field));
    } else if constexpr (slam::IsOptionEnum<T>::value) {
      parent[key] = std::string(slam::ToString(field));
    } else {
      parent[key] = field;
    }
  }

  template <typename O>
  void Section(const char* key, O& options) {
    YAML::Node child(YAML::NodeType::Map);
    nodes_.push_back(child);
    Descend(key, options, *this);
    nodes_.pop_back();
    YAML::Node parent = nodes_.back();
    parent[key] = child;
  }

 private:
  std::vector<YAML::Node> nodes_;
};

// Lists every field: its dotted key, its type and its value.
class SlamLister : public PathVisitor {
 public:
  template <typename T>
  void operator()(const char* key, T& field) {
    fields.push_back({Path(key), TypeOf<T>(), TextOf(field)});
  }
  template <typename O>
  void Section(const char* key, O& options) {
    Descend(key, options, *this);
  }
  std::vector<SlamOptionField> fields;
};

void ReadSlamOptions(const YAML::Node& slam, const Reader& r, slam::SystemOptions* options) {
  SlamReader reader(slam, r);
  options->VisitFields(reader);
  reader.Finish();
  if (const auto problems = options->Validate(); !problems.empty()) {
    r.Fail(slam, "slam." + problems.front().substr(0, problems.front().find(' ')), problems.front());
  }
}

}  // namespace

std::string SlamOptionsYaml(const slam::SystemOptions& options) {
  slam::SystemOptions copy = options;
  YAML::Node root(YAML::NodeType::Map);
  SlamWriter writer(root);
  copy.VisitFields(writer);
  YAML::Emitter out;
  out << root;
  return out.c_str();
}

std::vector<SlamOptionField> SlamOptionFields(const slam::SystemOptions& options) {
  slam::SystemOptions copy = options;
  SlamLister lister;
  copy.VisitFields(lister);
  return lister.fields;
}

std::string SlamOptionsMarkdown() {
  std::ostringstream md;
  md << "| key | type | default |\n|---|---|---|\n";
  for (const SlamOptionField& f : SlamOptionFields({})) {
    md << "| `slam." << f.key << "` | " << f.type << " | " << f.value << " |\n";
  }
  return md.str();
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
  r.Keys(root, "",
         {"name", "building", "stage", "as_built", "trajectory", "sensor", "render", "prior", "init_walls", "slam",
          "runs", "seed"});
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
    r.Keys(a, "as_built",
           {"tolerance_offset_m", "tolerance_angle_deg", "deviations", "not_built", "not_built_fraction", "partial",
            "partial_fraction", "clutter_density"});
    scenes::SceneOptions& o = s.as_built;
    if (a["tolerance_offset_m"])
      o.tolerance_offset_m = r.Get<double>(a["tolerance_offset_m"], "as_built.tolerance_offset_m", "a number");
    if (a["tolerance_angle_deg"])
      o.tolerance_angle_rad =
          kDegree * r.Get<double>(a["tolerance_angle_deg"], "as_built.tolerance_angle_deg", "a number");
    if (a["not_built"]) o.not_built = r.Ids(a["not_built"], "as_built.not_built");
    if (a["partial"]) o.partial = r.Ids(a["partial"], "as_built.partial");
    if (a["not_built_fraction"])
      o.not_built_fraction = r.Get<double>(a["not_built_fraction"], "as_built.not_built_fraction", "a number");
    if (a["partial_fraction"])
      o.partial_fraction = r.Get<double>(a["partial_fraction"], "as_built.partial_fraction", "a number");
    if (a["clutter_density"])
      o.clutter_density = r.Get<double>(a["clutter_density"], "as_built.clutter_density", "a number");
    if (const YAML::Node d = a["deviations"]) {
      if (!d.IsSequence()) r.Fail(d, "as_built.deviations", "must be a list");
      for (const auto& item : d) {
        r.Keys(item, "as_built.deviations[]", {"id", "offset_m", "angle_deg"});
        scenes::WallDeviation dev;
        dev.id = r.Get<std::string>(item["id"], "as_built.deviations[].id", "a wall id");
        if (item["offset_m"])
          dev.offset_m = r.Get<double>(item["offset_m"], "as_built.deviations[].offset_m", "a number");
        if (item["angle_deg"])
          dev.angle_rad = kDegree * r.Get<double>(item["angle_deg"], "as_built.deviations[].angle_deg", "a number");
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
    if (s.path_length_m > 0.0 && !(s.duration_s > 0.0))
      r.Fail(t, "trajectory.duration_s", "path_length_m needs duration_s");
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
      r.Keys(w, "trajectory.walk",
             {"peak_speed", "peak_turn_rate", "eye_height", "gaze_pitch", "bob_amplitude", "step_frequency",
              "sway_amplitude", "look_amplitude", "look_period_s", "gaze_seek", "gaze_wander_rate", "inspect_walls_m",
              "pause_s", "corner_cut_m", "seed"});
      sim::WalkOptions& o = s.walk;
      for (const auto& [key, field] :
           std::initializer_list<std::pair<const char*, double*>>{{"peak_speed", &o.peak_speed},
                                                                  {"peak_turn_rate", &o.peak_turn_rate},
                                                                  {"eye_height", &o.eye_height},
                                                                  {"gaze_pitch", &o.gaze_pitch},
                                                                  {"bob_amplitude", &o.bob_amplitude},
                                                                  {"step_frequency", &o.step_frequency},
                                                                  {"sway_amplitude", &o.sway_amplitude},
                                                                  {"look_amplitude", &o.look_amplitude},
                                                                  {"look_period_s", &o.look_period_s},
                                                                  {"gaze_seek", &o.gaze_seek},
                                                                  {"gaze_wander_rate", &o.gaze_wander_rate},
                                                                  {"inspect_walls_m", &o.inspect_walls_m},
                                                                  {"pause_s", &o.pause_s},
                                                                  {"corner_cut_m", &o.corner_cut_m}}) {
        if (w[key]) *field = r.Get<double>(w[key], std::string("trajectory.walk.") + key, "a number");
      }
      if (w["seed"]) o.seed = r.Get<std::uint64_t>(w["seed"], "trajectory.walk.seed", "a non-negative integer");
      const auto problems = o.Validate();
      if (!problems.empty()) r.Fail(w, "trajectory.walk", problems.front());
    }
    if (const YAML::Node tm = t["timing"]) {
      r.Keys(tm, "trajectory.timing", {"jitter_sigma_s", "drop_probability"});
      if (tm["jitter_sigma_s"])
        s.timing.jitter_sigma_s = r.Get<double>(tm["jitter_sigma_s"], "trajectory.timing.jitter_sigma_s", "a number");
      if (tm["drop_probability"])
        s.timing.drop_probability =
            r.Get<double>(tm["drop_probability"], "trajectory.timing.drop_probability", "a number");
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
  // The SLAM models the depth noise of the sensor it is given, unless the slam section says
  // otherwise; a noise-free sensor's depth is still quantised (sigma unit / sqrt(12), as at 1 m).
  s.slam.SetDepthNoise(std::max(s.sensor.depth.NoiseAt1m(), s.sensor.depth.depth_unit_m / std::sqrt(12.0)));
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
        s.prior_deviation = {r.Get<double>(d[0], "prior.deviate", "a number"),
                             kDegree * r.Get<double>(d[1], "prior.deviate", "a number")};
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

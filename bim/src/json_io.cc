// bimslam's own BIM file: JSON, "format": "bimslam-bim", "version": 1 (bim/README.md).
// Reading is strict: unknown keys and wrong types are errors naming the key path.
#include <nlohmann/json.hpp>

#include <set>

#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"

namespace bimslam::bim {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "bimslam-bim";
constexpr int kVersion = 1;
// Derived values written for readers' convenience are checked against the geometry on read.
constexpr double kDerivedTolerance = 1e-6;

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

class JsonReader {
 public:
  explicit JsonReader(std::string source) : source_(std::move(source)) {}

  Model Read(const std::string& text) {
    json root;
    try {
      root = json::parse(text);
    } catch (const json::parse_error& e) {
      throw LoadError(source_, std::string("invalid JSON: ") + e.what(), LineOf(text, e.byte));
    }
    RequireObject(root, "",
                  {"format", "version", "source", "schema", "units", "storeys", "walls", "skipped", "perturbation"});
    if (String(root, "format", "") != kFormat) {
      throw LoadError(source_, std::string("not a bimslam BIM file (\"format\" must be \"") + kFormat + "\")", 0,
                      "format");
    }
    if (!root.contains("version") || !root["version"].is_number_integer() || root["version"].get<int>() != kVersion) {
      throw LoadError(source_, "unsupported version (this build reads version 1)", 0, "version");
    }
    Model model;
    model.source = OptionalString(root, "source", "");
    model.schema = OptionalString(root, "schema", "");
    model.units = OptionalString(root, "units", "");
    const json& storeys = Array(root, "storeys", "", false);
    for (size_t i = 0; i < storeys.size(); ++i) {
      const json& s = storeys[i];
      const std::string path = "storeys[" + std::to_string(i) + "]";
      RequireObject(s, path, {"id", "name", "elevation"});
      model.storeys.push_back({String(s, "id", path), OptionalString(s, "name", path), Number(s, "elevation", path)});
    }
    const json& walls = Array(root, "walls", "", true);
    for (size_t i = 0; i < walls.size(); ++i) {
      model.walls.push_back(ReadWall(walls[i], "walls[" + std::to_string(i) + "]"));
    }
    const json& skipped = Array(root, "skipped", "", false);
    for (size_t i = 0; i < skipped.size(); ++i) {
      const json& s = skipped[i];
      const std::string path = "skipped[" + std::to_string(i) + "]";
      RequireObject(s, path, {"id", "type", "reason"});
      model.skipped.push_back({String(s, "id", path), String(s, "type", path), String(s, "reason", path)});
    }
    const json& perturbation = Array(root, "perturbation", "", false);
    for (size_t i = 0; i < perturbation.size(); ++i) {
      const json& p = perturbation[i];
      const std::string path = "perturbation[" + std::to_string(i) + "]";
      RequireObject(p, path, {"id", "omitted", "offset", "angle"});
      const json& omitted = Field(p, "omitted", path);
      if (!omitted.is_boolean()) Fail(path + ".omitted", "must be true or false");
      model.perturbation.push_back(
          {String(p, "id", path), omitted.get<bool>(), Number(p, "offset", path), Number(p, "angle", path)});
    }
    return model;
  }

 private:
  static int LineOf(const std::string& text, size_t byte) {
    int line = 1;
    for (size_t i = 0; i < std::min(byte, text.size()); ++i) line += text[i] == '\n';
    return line;
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  [[noreturn]] void Fail(const std::string& key_path, const std::string& problem) const {
    throw LoadError(source_, problem, 0, key_path);
  }

  void RequireObject(const json& j, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!j.is_object()) Fail(path.empty() ? "<root>" : path, "must be an object");
    const std::set<std::string> keys(allowed.begin(), allowed.end());
    for (const auto& item : j.items()) {
      if (!keys.count(item.key())) Fail(Join(path, item.key()), "unknown key");
    }
  }

  const json& Field(const json& j, const char* key, const std::string& path) const {
    if (!j.contains(key)) Fail(Join(path, key), "missing");
    return j.at(key);
  }

  std::string String(const json& j, const char* key, const std::string& path) const {
    const json& v = Field(j, key, path);
    if (!v.is_string()) Fail(Join(path, key), "must be a string");
    return v.get<std::string>();
  }

  std::string OptionalString(const json& j, const char* key, const std::string& path) const {
    return j.contains(key) ? String(j, key, path) : std::string();
  }

  double Number(const json& j, const char* key, const std::string& path) const {
    const json& v = Field(j, key, path);
    if (!v.is_number()) Fail(Join(path, key), "must be a number");
    return v.get<double>();
  }

  Eigen::Vector3d Vector(const json& j, const char* key, const std::string& path) const {
    const json& v = Field(j, key, path);
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number()) {
      Fail(Join(path, key), "must be an array of 3 numbers");
    }
    return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  }

  const json& Array(const json& j, const char* key, const std::string& path, bool required) const {
    static const json kEmpty = json::array();
    if (!j.contains(key)) {
      if (required) Fail(Join(path, key), "missing");
      return kEmpty;
    }
    const json& v = j.at(key);
    if (!v.is_array()) Fail(Join(path, key), "must be an array");
    return v;
  }

  Wall ReadWall(const json& w, const std::string& path) {
    RequireObject(
        w, path,
        {"id", "name", "start", "end", "height", "thickness", "normal", "storey", "openings", "centroid", "length"});
    Wall wall;
    wall.id = String(w, "id", path);
    wall.name = OptionalString(w, "name", path);
    wall.start = Vector(w, "start", path);
    wall.end = Vector(w, "end", path);
    wall.height = Number(w, "height", path);
    wall.thickness = Number(w, "thickness", path);
    wall.storey = OptionalString(w, "storey", path);
    wall.normal = w.contains("normal") ? Vector(w, "normal", path) : Wall::NormalFor(wall.start, wall.end);
    const json& openings = Array(w, "openings", path, false);
    for (size_t i = 0; i < openings.size(); ++i) {
      const json& o = openings[i];
      const std::string opath = path + ".openings[" + std::to_string(i) + "]";
      RequireObject(o, opath, {"id", "kind", "offset", "width", "sill", "height"});
      Opening opening;
      opening.id = OptionalString(o, "id", opath);
      if (!ParseOpeningKind(String(o, "kind", opath), &opening.kind)) {
        Fail(opath + ".kind", "must be \"door\", \"window\" or \"opening\"");
      }
      opening.offset = Number(o, "offset", opath);
      opening.width = Number(o, "width", opath);
      opening.sill = Number(o, "sill", opath);
      opening.height = Number(o, "height", opath);
      wall.openings.push_back(opening);
    }
    const auto problems = wall.Validate();
    if (!problems.empty()) Fail(path, problems.front());
    if (w.contains("length") && std::abs(Number(w, "length", path) - wall.length()) > kDerivedTolerance) {
      Fail(path + ".length", "does not match the distance from start to end");
    }
    if (w.contains("centroid") && (Vector(w, "centroid", path) - wall.centroid()).norm() > kDerivedTolerance) {
      Fail(path + ".centroid", "does not match start, end and height");
    }
    return wall;
  }

  std::string source_;
};

}  // namespace

Model ParseJson(const std::string& text, const std::string& source_name) {
  Model model = JsonReader(source_name).Read(text);
  const auto problems = model.Validate();
  if (!problems.empty()) throw LoadError(source_name, problems.front());
  return model;
}

Model LoadJson(const std::string& path) { return ParseJson(ReadFileBytes(path), path); }

std::string ToJson(const Model& model) {
  json root;
  root["format"] = kFormat;
  root["version"] = kVersion;
  root["source"] = model.source;
  root["schema"] = model.schema;
  root["units"] = model.units;
  root["storeys"] = json::array();
  for (const Storey& s : model.storeys) {
    root["storeys"].push_back({{"id", s.id}, {"name", s.name}, {"elevation", s.elevation}});
  }
  root["walls"] = json::array();
  for (const Wall& w : model.walls) {
    json wall = {
        {"id", w.id},           {"name", w.name},           {"start", Vec(w.start)},   {"end", Vec(w.end)},
        {"height", w.height},   {"thickness", w.thickness}, {"normal", Vec(w.normal)}, {"centroid", Vec(w.centroid())},
        {"length", w.length()}, {"storey", w.storey}};
    wall["openings"] = json::array();
    for (const Opening& o : w.openings) {
      wall["openings"].push_back({{"id", o.id},
                                  {"kind", ToString(o.kind)},
                                  {"offset", o.offset},
                                  {"width", o.width},
                                  {"sill", o.sill},
                                  {"height", o.height}});
    }
    root["walls"].push_back(wall);
  }
  root["skipped"] = json::array();
  for (const SkippedElement& s : model.skipped) {
    root["skipped"].push_back({{"id", s.id}, {"type", s.type}, {"reason", s.reason}});
  }
  if (!model.perturbation.empty()) {
    root["perturbation"] = json::array();
    for (const WallPerturbation& p : model.perturbation) {
      root["perturbation"].push_back({{"id", p.id}, {"omitted", p.omitted}, {"offset", p.offset}, {"angle", p.angle}});
    }
  }
  return root.dump(2) + "\n";
}

void SaveJson(const std::string& path, const Model& model) { WriteFileAtomically(path, ToJson(model)); }

}  // namespace bimslam::bim

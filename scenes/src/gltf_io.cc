#include "bimslam/scenes/gltf_io.h"

#include <tiny_gltf.h>

#include <cstring>
#include <sstream>

#include "bimslam/bim/io.h"
#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::scenes {
namespace {

using tinygltf::Value;

constexpr int kFormatVersion = 1;

Value Num(double v) { return Value(v); }
Value Int(int v) { return Value(v); }
Value Str(const std::string& s) { return Value(s); }
Value Vec(const Eigen::Vector3d& v) { return Value(Value::Array{Num(v.x()), Num(v.y()), Num(v.z())}); }
Value Vec2(const Eigen::Vector2d& v) { return Value(Value::Array{Num(v.x()), Num(v.y())}); }

const char* FaceName(int face) { return face > 0 ? "A" : face < 0 ? "B" : ""; }

// Appends raw bytes to buffer 0 (4-byte aligned) and returns a new buffer view on them.
int AddView(tinygltf::Model& model, const void* data, size_t bytes, int target) {
  auto& buffer = model.buffers[0].data;
  while (buffer.size() % 4) buffer.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), p, p + bytes);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size() - 1);
}

template <typename Vec>
int AddAccessor(tinygltf::Model& model, const std::vector<Vec>& values, int type, bool bounds) {
  tinygltf::Accessor a;
  a.bufferView = AddView(model, values.data(), values.size() * sizeof(Vec), TINYGLTF_TARGET_ARRAY_BUFFER);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = values.size();
  a.type = type;
  if (bounds && !values.empty()) {
    Vec lo = values[0], hi = values[0];
    for (const Vec& v : values) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    for (int k = 0; k < lo.size(); ++k) {
      a.minValues.push_back(lo[k]);
      a.maxValues.push_back(hi[k]);
    }
  }
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size() - 1);
}

static_assert(sizeof(Eigen::Vector3f) == 12 && sizeof(Eigen::Vector2f) == 8, "glTF needs tightly packed float vectors");

tinygltf::Model ToModel(const Scene& scene) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "bimslam";
  model.buffers.resize(1);
  model.extensionsUsed.push_back("KHR_lights_punctual");
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  sampler.wrapS = sampler.wrapT = TINYGLTF_TEXTURE_WRAP_REPEAT;
  model.samplers.push_back(sampler);

  for (const Material& m : scene.materials) {
    // The first texture is the base colour a glTF viewer shows; the others (the variants of
    // the repeat cells) are listed in the material's extras.
    Value::Array variants;
    for (size_t k = 0; k < m.textures.size(); ++k) {
      tinygltf::Image image;
      image.name = m.name + (k == 0 ? "" : "-" + std::to_string(k));
      image.width = m.textures[k].width();
      image.height = m.textures[k].height();
      image.component = 3;
      image.bits = 8;
      image.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
      image.mimeType = "image/png";
      const auto* bytes = reinterpret_cast<const unsigned char*>(m.textures[k].data());
      image.image.assign(bytes, bytes + 3 * static_cast<size_t>(image.width) * image.height);
      model.images.push_back(image);
      tinygltf::Texture texture;
      texture.source = static_cast<int>(model.images.size() - 1);
      texture.sampler = 0;
      model.textures.push_back(texture);
      if (k > 0) variants.push_back(Int(static_cast<int>(model.textures.size() - 1)));
    }
    tinygltf::Material material;
    material.name = m.name;
    material.pbrMetallicRoughness.baseColorTexture.index = static_cast<int>(model.textures.size() - m.textures.size());
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 1.0 - m.specularity;
    Value::Object extras{{"texel_size_m", Num(m.texel_size_m)},
                         {"ir_reflectance", Num(m.ir_reflectance)},
                         {"specularity", Num(m.specularity)}};
    if (!variants.empty()) extras.emplace("texture_variants", Value(std::move(variants)));
    material.extras = Value(std::move(extras));
    model.materials.push_back(material);
  }

  tinygltf::Scene root;
  for (const Mesh& mesh : scene.meshes) {
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    primitive.material = static_cast<int>(mesh.material);
    primitive.attributes["POSITION"] = AddAccessor(model, mesh.positions, TINYGLTF_TYPE_VEC3, true);
    primitive.attributes["NORMAL"] = AddAccessor(model, mesh.normals, TINYGLTF_TYPE_VEC3, false);
    primitive.attributes["TEXCOORD_0"] = AddAccessor(model, mesh.uvs, TINYGLTF_TYPE_VEC2, false);
    tinygltf::Accessor indices;
    indices.bufferView =
        AddView(model, mesh.triangles.data(), mesh.triangles.size() * 12, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    indices.count = mesh.triangles.size() * 3;
    indices.type = TINYGLTF_TYPE_SCALAR;
    model.accessors.push_back(indices);
    primitive.indices = static_cast<int>(model.accessors.size() - 1);
    const SurfaceLabel& l = mesh.label;
    Value::Object label{{"class", Str(ToString(l.semantic))},
                        {"instance", Int(static_cast<int>(l.instance))},
                        {"wall_index", Int(l.wall_index)},
                        {"face", Str(FaceName(l.face))}};
    if (l.wall_index >= 0) label["bim_wall"] = Str(scene.plan.walls[l.wall_index].id);
    primitive.extras = Value(label);
    tinygltf::Mesh gltf_mesh;
    gltf_mesh.name = mesh.name;
    gltf_mesh.primitives.push_back(primitive);
    model.meshes.push_back(gltf_mesh);
    tinygltf::Node node;
    node.name = mesh.name;
    node.mesh = static_cast<int>(model.meshes.size() - 1);
    model.nodes.push_back(node);
    root.nodes.push_back(static_cast<int>(model.nodes.size() - 1));
  }

  for (const Light& l : scene.lights) {
    tinygltf::Light light;
    light.name = l.name;
    light.type = l.kind == Light::Kind::kPoint ? "point" : l.kind == Light::Kind::kSpot ? "spot" : "directional";
    light.color = {l.colour.x(), l.colour.y(), l.colour.z()};
    light.intensity = l.intensity;
    model.lights.push_back(light);
    tinygltf::Node node;
    node.name = l.name;
    node.translation = {l.position.x(), l.position.y(), l.position.z()};
    // glTF lights shine along the node's -z.
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(-Eigen::Vector3d::UnitZ(), l.direction);
    node.rotation = {q.x(), q.y(), q.z(), q.w()};
    node.extensions["KHR_lights_punctual"] =
        Value(Value::Object{{"light", Int(static_cast<int>(model.lights.size() - 1))}});
    // Exact values for bimslam's own reader (the rotation above loses the last bits).
    node.extras =
        Value(Value::Object{{"position", Vec(l.position)}, {"direction", Vec(l.direction)}, {"colour", Vec(l.colour)}});
    model.nodes.push_back(node);
    root.nodes.push_back(static_cast<int>(model.nodes.size() - 1));
  }

  Value::Array walls;
  for (const WallBuild& b : scene.walls) {
    walls.push_back(Value(Value::Object{{"bim_id", Str(b.bim_id)},
                                        {"state", Str(ToString(b.state))},
                                        {"offset_m", Num(b.offset_m)},
                                        {"angle_rad", Num(b.angle_rad)},
                                        {"built_length_fraction", Num(b.built_length_fraction)},
                                        {"built_height_fraction", Num(b.built_height_fraction)},
                                        {"studs_only", Value(b.studs_only)}}));
  }
  Value::Array spaces;
  for (const Space& s : scene.spaces) {
    spaces.push_back(Value(Value::Object{
        {"name", Str(s.name)}, {"corridor", Value(s.corridor)}, {"min", Vec2(s.min)}, {"max", Vec2(s.max)}}));
  }
  root.name = "bimslam scene";
  root.extras = Value(Value::Object{{"bimslam", Value(Value::Object{{"version", Int(kFormatVersion)},
                                                                    {"stage", Str(ToString(scene.stage))},
                                                                    // 64-bit seeds do not fit glTF's numbers exactly.
                                                                    {"seed", Str(std::to_string(scene.seed))},
                                                                    {"walls", Value(walls)},
                                                                    {"spaces", Value(spaces)},
                                                                    {"plan", Str(bim::ToJson(scene.plan))}})}});
  model.scenes.push_back(root);
  model.defaultScene = 0;
  return model;
}

[[noreturn]] void Corrupt(const std::string& path, const std::string& what) {
  throw InputError(path, "not a bimslam scene: " + what);
}

const Value& Get(const Value& object, const char* key, const std::string& path) {
  if (!object.IsObject() || !object.Has(key)) Corrupt(path, std::string("missing '") + key + "'");
  return object.Get(key);
}
double GetNumber(const Value& o, const char* key, const std::string& path) {
  const Value& v = Get(o, key, path);
  if (!v.IsNumber()) Corrupt(path, std::string("'") + key + "' is not a number");
  return v.GetNumberAsDouble();
}
std::string GetString(const Value& o, const char* key, const std::string& path) {
  const Value& v = Get(o, key, path);
  if (!v.IsString()) Corrupt(path, std::string("'") + key + "' is not a string");
  return v.Get<std::string>();
}
bool GetBool(const Value& o, const char* key, const std::string& path) {
  const Value& v = Get(o, key, path);
  if (!v.IsBool()) Corrupt(path, std::string("'") + key + "' is not true or false");
  return v.Get<bool>();
}
Eigen::Vector3d GetVec(const Value& o, const char* key, const std::string& path) {
  const Value& v = Get(o, key, path);
  if (!v.IsArray() || v.ArrayLen() != 3) Corrupt(path, std::string("'") + key + "' is not 3 numbers");
  return {v.Get(0).GetNumberAsDouble(), v.Get(1).GetNumberAsDouble(), v.Get(2).GetNumberAsDouble()};
}
Eigen::Vector2d GetVec2(const Value& o, const char* key, const std::string& path) {
  const Value& v = Get(o, key, path);
  if (!v.IsArray() || v.ArrayLen() != 2) Corrupt(path, std::string("'") + key + "' is not 2 numbers");
  return {v.Get(0).GetNumberAsDouble(), v.Get(1).GetNumberAsDouble()};
}

template <typename T>
std::vector<T> ReadAccessor(const tinygltf::Model& model, int index, int type, int component, size_t element_bytes,
                            const std::string& path) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) Corrupt(path, "bad accessor");
  const tinygltf::Accessor& a = model.accessors[index];
  if (a.type != type || a.componentType != component || a.bufferView < 0 ||
      a.bufferView >= static_cast<int>(model.bufferViews.size())) {
    Corrupt(path, "unexpected accessor layout");
  }
  const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
  const auto& buffer = model.buffers.at(view.buffer).data;
  const size_t stride = view.byteStride ? view.byteStride : element_bytes;
  const size_t begin = view.byteOffset + a.byteOffset;
  if (a.count > 0 && begin + stride * (a.count - 1) + element_bytes > buffer.size()) {
    Corrupt(path, "accessor runs past its buffer");
  }
  std::vector<T> out(a.count * (element_bytes / sizeof(T)) / (sizeof(T) == element_bytes ? 1 : 1));
  out.resize(a.count * element_bytes / sizeof(T));
  for (size_t i = 0; i < a.count; ++i) {
    std::memcpy(reinterpret_cast<unsigned char*>(out.data()) + i * element_bytes, buffer.data() + begin + i * stride,
                element_bytes);
  }
  return out;
}

Scene FromModel(const tinygltf::Model& model, const std::string& path) {
  if (model.scenes.empty()) Corrupt(path, "no scene");
  const tinygltf::Scene& root = model.scenes[0];
  const Value& meta = Get(root.extras, "bimslam", path);
  if (static_cast<int>(GetNumber(meta, "version", path)) != kFormatVersion) Corrupt(path, "unsupported version");
  Scene scene;
  if (!ParseStage(GetString(meta, "stage", path), &scene.stage)) Corrupt(path, "unknown stage");
  scene.seed = std::stoull(GetString(meta, "seed", path));
  scene.plan = bim::ParseJson(GetString(meta, "plan", path), path + " (embedded plan)");
  const Value& walls = Get(meta, "walls", path);
  for (size_t i = 0; i < walls.ArrayLen(); ++i) {
    const Value& w = walls.Get(static_cast<int>(i));
    WallBuild b;
    b.bim_id = GetString(w, "bim_id", path);
    const std::string state = GetString(w, "state", path);
    bool known = false;
    for (auto s : {WallBuild::State::kAsPlanned, WallBuild::State::kDeviated, WallBuild::State::kPartial,
                   WallBuild::State::kMissing}) {
      if (state == ToString(s)) {
        b.state = s;
        known = true;
      }
    }
    if (!known) Corrupt(path, "unknown wall state '" + state + "'");
    b.offset_m = GetNumber(w, "offset_m", path);
    b.angle_rad = GetNumber(w, "angle_rad", path);
    b.built_length_fraction = GetNumber(w, "built_length_fraction", path);
    b.built_height_fraction = GetNumber(w, "built_height_fraction", path);
    b.studs_only = GetBool(w, "studs_only", path);
    scene.walls.push_back(b);
  }
  // tinygltf leaves empty arrays out of extras: no "spaces" is a plan without a space layout.
  const Value no_spaces{Value::Array{}};
  const Value& spaces = meta.Has("spaces") ? meta.Get("spaces") : no_spaces;
  for (size_t i = 0; i < spaces.ArrayLen(); ++i) {
    const Value& s = spaces.Get(static_cast<int>(i));
    scene.spaces.push_back(
        {GetString(s, "name", path), GetBool(s, "corridor", path), GetVec2(s, "min", path), GetVec2(s, "max", path)});
  }

  for (const tinygltf::Material& m : model.materials) {
    Material material;
    material.name = m.name;
    material.texel_size_m = GetNumber(m.extras, "texel_size_m", path);
    material.ir_reflectance = GetNumber(m.extras, "ir_reflectance", path);
    material.specularity = GetNumber(m.extras, "specularity", path);
    std::vector<int> textures{m.pbrMetallicRoughness.baseColorTexture.index};
    // tinygltf leaves empty arrays out of extras: no "texture_variants" is one texture.
    if (m.extras.Has("texture_variants")) {
      const Value& variants = m.extras.Get("texture_variants");
      if (!variants.IsArray()) Corrupt(path, "material '" + m.name + "': 'texture_variants' is not an array");
      for (size_t k = 0; k < variants.ArrayLen(); ++k) {
        const Value& index = variants.Get(static_cast<int>(k));
        if (!index.IsInt()) Corrupt(path, "material '" + m.name + "': 'texture_variants' holds a non-integer");
        textures.push_back(index.GetNumberAsInt());
      }
    }
    for (int texture : textures) {
      if (texture < 0 || texture >= static_cast<int>(model.textures.size())) {
        Corrupt(path, "material '" + m.name + "' without texture");
      }
      const int source = model.textures[texture].source;
      if (source < 0 || source >= static_cast<int>(model.images.size())) Corrupt(path, "bad image index");
      const tinygltf::Image& image = model.images[source];
      const size_t pixels = static_cast<size_t>(image.width) * image.height;
      // stb decodes to RGB or RGBA depending on the loader's request; take the colour channels.
      if ((image.component != 3 && image.component != 4) || image.bits != 8 ||
          image.image.size() != image.component * pixels) {
        Corrupt(path, "texture '" + image.name + "' is not 8-bit RGB");
      }
      Image<Rgb8> rgb(image.width, image.height);
      for (size_t i = 0; i < pixels; ++i) {
        const unsigned char* px = image.image.data() + i * image.component;
        rgb.data()[i] = {px[0], px[1], px[2]};
      }
      material.textures.push_back(std::move(rgb));
    }
    if (const std::string problem = TexturesProblem(material); !problem.empty()) {
      Corrupt(path, "material '" + m.name + "': " + problem);
    }
    scene.materials.push_back(std::move(material));
  }

  for (int node_index : root.nodes) {
    const tinygltf::Node& node = model.nodes.at(node_index);
    if (node.mesh >= 0) {
      const tinygltf::Primitive& p = model.meshes.at(node.mesh).primitives.at(0);
      Mesh mesh;
      mesh.name = model.meshes[node.mesh].name;
      if (p.material < 0 || p.material >= static_cast<int>(scene.materials.size())) Corrupt(path, "bad material index");
      mesh.material = static_cast<std::uint32_t>(p.material);
      const auto attribute = [&](const char* name) {
        const auto it = p.attributes.find(name);
        if (it == p.attributes.end()) Corrupt(path, std::string("mesh without ") + name);
        return it->second;
      };
      mesh.positions = ReadAccessor<Eigen::Vector3f>(model, attribute("POSITION"), TINYGLTF_TYPE_VEC3,
                                                     TINYGLTF_COMPONENT_TYPE_FLOAT, 12, path);
      mesh.normals = ReadAccessor<Eigen::Vector3f>(model, attribute("NORMAL"), TINYGLTF_TYPE_VEC3,
                                                   TINYGLTF_COMPONENT_TYPE_FLOAT, 12, path);
      mesh.uvs = ReadAccessor<Eigen::Vector2f>(model, attribute("TEXCOORD_0"), TINYGLTF_TYPE_VEC2,
                                               TINYGLTF_COMPONENT_TYPE_FLOAT, 8, path);
      const auto indices = ReadAccessor<std::uint32_t>(model, p.indices, TINYGLTF_TYPE_SCALAR,
                                                       TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, 4, path);
      if (indices.size() % 3) Corrupt(path, "index count is not a multiple of 3");
      for (size_t i = 0; i < indices.size(); i += 3) {
        for (size_t k = 0; k < 3; ++k) {
          if (indices[i + k] >= mesh.positions.size()) Corrupt(path, "index out of range");
        }
        mesh.triangles.push_back({indices[i], indices[i + 1], indices[i + 2]});
      }
      if (!ParseSemanticClass(GetString(p.extras, "class", path), &mesh.label.semantic)) Corrupt(path, "unknown class");
      mesh.label.instance = static_cast<std::uint32_t>(GetNumber(p.extras, "instance", path));
      mesh.label.wall_index = static_cast<std::int32_t>(GetNumber(p.extras, "wall_index", path));
      const std::string face = GetString(p.extras, "face", path);
      mesh.label.face = face == "A" ? 1 : face == "B" ? -1 : 0;
      if (mesh.label.wall_index >= static_cast<int>(scene.plan.walls.size())) Corrupt(path, "wall index out of range");
      scene.meshes.push_back(std::move(mesh));
    } else if (node.extensions.count("KHR_lights_punctual")) {
      const int index = static_cast<int>(GetNumber(node.extensions.at("KHR_lights_punctual"), "light", path));
      const tinygltf::Light& l = model.lights.at(index);
      Light light;
      light.name = l.name;
      light.kind = l.type == "point"  ? Light::Kind::kPoint
                   : l.type == "spot" ? Light::Kind::kSpot
                                      : Light::Kind::kDirectional;
      light.intensity = l.intensity;
      light.position = GetVec(node.extras, "position", path);
      light.direction = GetVec(node.extras, "direction", path);
      light.colour = GetVec(node.extras, "colour", path);
      scene.lights.push_back(light);
    }
  }
  return scene;
}

}  // namespace

std::string ToGlb(const Scene& scene) {
  const tinygltf::Model model = ToModel(scene);
  tinygltf::TinyGLTF writer;
  std::ostringstream out;
  if (!writer.WriteGltfSceneToStream(&model, out, false, true)) {
    throw InputError("scene", "glTF serialisation failed");
  }
  return out.str();
}

void SaveGlb(const std::string& path, const Scene& scene) { WriteFileAtomically(path, ToGlb(scene)); }

Scene LoadGlb(const std::string& path) {
  const std::string bytes = ReadFileBytes(path);
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  if (!loader.LoadBinaryFromMemory(&model, &error, &warning, reinterpret_cast<const unsigned char*>(bytes.data()),
                                   static_cast<unsigned int>(bytes.size()))) {
    throw InputError(path, "cannot read glTF binary: " + (error.empty() ? std::string("invalid file") : error));
  }
  try {
    return FromModel(model, path);
  } catch (const std::out_of_range&) {
    Corrupt(path, "an index points past its array");
  }
}

}  // namespace bimslam::scenes

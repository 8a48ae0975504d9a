#include "bimslam/scenes/details.h"

#include <gtest/gtest.h>

#include <map>
#include <optional>
#include <set>

#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/scenes/gltf_io.h"
#include "bimslam/sim/renderer.h"
#include "scene_test_support.h"
#include "support/test_support.h"

namespace bimslam::scenes {
namespace {

Scene BuildPreset(const std::string& name, Stage stage, std::uint64_t seed = 1, double density = 1.0) {
  const FloorPlan plan = GenerateFloorPlan(FindPreset(name).plan);
  SceneOptions options;
  options.stage = stage;
  options.seed = seed;
  options.clutter_density = density;
  return BuildScene(plan.model, plan.spaces, options);
}

std::map<std::string, DetailCount> CountsByKind(const Scene& scene) {
  std::map<std::string, DetailCount> counts;
  for (const DetailCount& d : CountDetails(scene)) counts[d.kind] = d;
  return counts;
}

bool IsDetail(const Mesh& m) { return m.name.rfind(kDetailMeshPrefix, 0) == 0; }

TEST(SurfaceDetails, EachStageHasItsOwn) {
  const auto finished = CountsByKind(BuildPreset("office1", Stage::kFinished));
  for (const char* kind : {"architrave", "switch", "socket", "skirting", "radiator", "scuff", "notice-board", "books",
                           "keyboard", "papers", "mug"}) {
    ASSERT_TRUE(finished.count(kind)) << kind;
    EXPECT_GT(finished.at(kind).count, 0u) << kind;
  }
  for (const char* kind : {"chalk-line", "spray-mark", "tie-holes", "anchor", "cable", "material-stack"}) {
    EXPECT_FALSE(finished.count(kind)) << kind << " in a finished office";
  }
  const auto early = CountsByKind(BuildPreset("cs1", Stage::kCsEarly));
  for (const char* kind :
       {"chalk-line", "spray-mark", "tie-holes", "formwork-joint", "anchor", "cable", "material-stack"}) {
    ASSERT_TRUE(early.count(kind)) << kind;
    EXPECT_GT(early.at(kind).count, 0u) << kind;
  }
  for (const char* kind : {"architrave", "socket", "switch", "radiator", "skirting", "scuff"}) {
    EXPECT_FALSE(early.count(kind)) << kind << " on a shell site";
  }
  const auto mid = CountsByKind(BuildPreset("cs2-mid", Stage::kCsMid));
  for (const char* kind : {"door-frame", "chalk-line", "tape", "cable", "back-box"}) {
    ASSERT_TRUE(mid.count(kind)) << kind;
  }
  EXPECT_FALSE(mid.count("tie-holes"));  // no cast walls at this stage
  const auto furnished = CountsByKind(BuildPreset("cs3-furn", Stage::kCsFurn));
  for (const char* kind : {"architrave", "socket", "skirting", "tape"}) ASSERT_TRUE(furnished.count(kind)) << kind;
  EXPECT_FALSE(furnished.count("chalk-line"));
  // Furniture just delivered stands empty: what an office in use keeps on it is not there yet.
  for (const char* kind : {"books", "keyboard", "papers", "mug"}) EXPECT_FALSE(furnished.count(kind)) << kind;
}

TEST(SurfaceDetails, AreLabelledWithTheirClassNeverAsWall) {
  const std::map<std::string, SemanticClass> expected = {
      {"socket", SemanticClass::kFixture},  {"radiator", SemanticClass::kFixture},
      {"architrave", SemanticClass::kDoor}, {"door-frame", SemanticClass::kDoor},
      {"scuff", SemanticClass::kMark},      {"chalk-line", SemanticClass::kMark},
      {"tie-holes", SemanticClass::kMark},  {"tape", SemanticClass::kMark},
      {"cable", SemanticClass::kPipe},      {"material-stack", SemanticClass::kClutter},
      {"books", SemanticClass::kFurniture}, {"keyboard", SemanticClass::kFurniture},
      {"mug", SemanticClass::kFurniture}};
  for (const auto& [preset, stage] : std::vector<std::pair<std::string, Stage>>{{"office1", Stage::kFinished},
                                                                                {"cs1", Stage::kCsEarly},
                                                                                {"cs2-mid", Stage::kCsMid},
                                                                                {"cs3-furn", Stage::kCsFurn}}) {
    const Scene scene = BuildPreset(preset, stage);
    size_t details = 0;
    for (const Mesh& m : scene.meshes) {
      if (!IsDetail(m)) continue;
      ++details;
      EXPECT_NE(m.label.semantic, SemanticClass::kWall) << m.name;
      EXPECT_EQ(m.label.wall_index, -1) << m.name;
      EXPECT_EQ(m.label.face, 0) << m.name;
      const auto it = expected.find(m.name.substr(std::string(kDetailMeshPrefix).size()));
      if (it != expected.end()) {
        EXPECT_EQ(m.label.semantic, it->second) << m.name;
      }
    }
    EXPECT_GT(details, 20u) << preset;
  }
}

TEST(SurfaceDetails, SameSeedSameDetailsOtherSeedOthers) {
  const auto positions = [](const Scene& scene) {
    std::vector<Eigen::Vector3f> p;
    for (const Mesh& m : scene.meshes) {
      if (IsDetail(m)) p.insert(p.end(), m.positions.begin(), m.positions.end());
    }
    return p;
  };
  for (Stage stage : {Stage::kFinished, Stage::kCsEarly}) {
    const std::string preset = stage == Stage::kFinished ? "office2" : "cs1";
    const Scene a = BuildPreset(preset, stage, 3), b = BuildPreset(preset, stage, 3), c = BuildPreset(preset, stage, 4);
    EXPECT_EQ(positions(a), positions(b)) << ToString(stage);
    EXPECT_NE(positions(a), positions(c)) << ToString(stage);
    EXPECT_FALSE(positions(a).empty());
  }
}

TEST(SurfaceDetails, LeaveTheAsBuiltWallsAsTheyAre) {
  for (Stage stage : {Stage::kFinished, Stage::kCsEarly, Stage::kCsMid, Stage::kCsFurn}) {
    const Scene with = BuildPreset("office1", stage, 2, 1.0), bare = BuildPreset("office1", stage, 2, 0.0);
    EXPECT_TRUE(CountDetails(bare).empty()) << ToString(stage);
    EXPECT_FALSE(CountDetails(with).empty()) << ToString(stage);
    const auto walls = [](const Scene& s) {
      std::vector<const Mesh*> w;
      for (const Mesh& m : s.meshes) {
        if (m.label.semantic == SemanticClass::kWall) w.push_back(&m);
      }
      return w;
    };
    const auto a = walls(with), b = walls(bare);
    ASSERT_EQ(a.size(), b.size()) << ToString(stage);
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i]->name, b[i]->name);
      EXPECT_EQ(a[i]->label, b[i]->label);
      EXPECT_EQ(a[i]->material, b[i]->material);
      EXPECT_EQ(a[i]->positions, b[i]->positions) << a[i]->name;
    }
  }
}

TEST(SurfaceDetails, CountsSurviveGltf) {
  const Scene scene = BuildPreset("cs2-mid", Stage::kCsMid);
  bimslam::testing::TempDir dir;
  SaveGlb(dir.File("s.glb"), scene);
  const auto before = CountDetails(scene), after = CountDetails(LoadGlb(dir.File("s.glb")));
  ASSERT_EQ(before.size(), after.size());
  for (size_t i = 0; i < before.size(); ++i) {
    EXPECT_EQ(before[i].kind, after[i].kind);
    EXPECT_EQ(before[i].semantic, after[i].semantic);
    EXPECT_EQ(before[i].count, after[i].count);
  }
}

// Where to look at one detail from: its centre and the outward normal of the surface it is on,
// for the first instance of `kind` that can be seen from `distance` without anything between.
struct View {
  Eigen::Vector3d centre, normal;
  std::uint32_t instance;
};

// Nothing between a camera `distance` out along n and the item, nor the wall round it (a
// hand's width to either side and above).
bool ConeIsClear(const Scene& scene, const Eigen::Vector3d& centre, const Eigen::Vector3d& n, double proud,
                 double distance) {
  const Eigen::Vector3d eye = centre + distance * n, side = Eigen::Vector3d::UnitZ().cross(n).normalized();
  if (testing::SegmentHitsScene(scene, centre + proud * n, eye)) return false;
  for (const Eigen::Vector3d& offset :
       {Eigen::Vector3d(0.2 * side), Eigen::Vector3d(-0.2 * side), Eigen::Vector3d(0.2 * Eigen::Vector3d::UnitZ())}) {
    if (testing::SegmentHitsScene(scene, centre + offset + proud * n, eye)) return false;
  }
  return true;
}

std::optional<View> ClearViewOf(const Scene& scene, const std::string& kind, double distance) {
  for (const Mesh& m : scene.meshes) {
    if (m.name != kDetailMeshPrefix + kind) continue;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (const auto& p : m.positions) {
      lo = lo.cwiseMin(p.cast<double>());
      hi = hi.cwiseMax(p.cast<double>());
    }
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    // The surface's normal: the horizontal face normal along which the item is thinnest.
    std::optional<Eigen::Vector3d> best;
    double thinnest = 1e9;
    for (const auto& n : m.normals) {
      const Eigen::Vector3d nd = n.cast<double>();
      if (std::abs(nd.z()) > 0.1) continue;
      double a = 1e9, b = -1e9;
      for (const auto& p : m.positions) {
        a = std::min(a, nd.dot(p.cast<double>()));
        b = std::max(b, nd.dot(p.cast<double>()));
      }
      if (b - a < thinnest - 1e-6 && ConeIsClear(scene, centre, nd, 0.5 * (b - a) + 0.005, distance)) {
        thinnest = b - a;
        best = nd;
      }
    }
    if (best) return View{centre, *best, m.label.instance};
  }
  return std::nullopt;
}

// The depth camera `distance` in front of the view's centre, looking at it, upright.
Pose CameraFacing(const View& view, double distance) {
  const Eigen::Vector3d z = -view.normal, y = -Eigen::Vector3d::UnitZ(), x = y.cross(z);
  Eigen::Matrix3d R;
  R << x, y, z;
  return Pose(R, view.centre + distance * view.normal);
}

TEST(SurfaceDetails, RenderedPixelsCarryTheDetailsClassAndTheWallsBesideThem) {
  static const sim::EmbreeDevice device;
  static const sim::WorkerPool pool(2);
  struct Case {
    std::string preset, kind;
    Stage stage;
    SemanticClass semantic;
    double distance;
  };
  for (const Case& k : std::vector<Case>{{"office1", "socket", Stage::kFinished, SemanticClass::kFixture, 0.5},
                                         {"office1", "radiator", Stage::kFinished, SemanticClass::kFixture, 1.2},
                                         {"office1", "switch", Stage::kFinished, SemanticClass::kFixture, 0.5},
                                         {"office1", "scuff", Stage::kFinished, SemanticClass::kMark, 0.4},
                                         {"cs1", "back-box", Stage::kCsEarly, SemanticClass::kFixture, 0.5}}) {
    const Scene scene = BuildPreset(k.preset, k.stage);
    const auto view = ClearViewOf(scene, k.kind, k.distance);
    ASSERT_TRUE(view) << k.kind;
    sim::RenderOptions options;
    options.noise = false;
    const sim::Renderer renderer(scene, options, device, pool);
    const Pose T_w_c = CameraFacing(*view, k.distance);
    const sim::RenderedFrame f = renderer.Render([&](std::int64_t) { return T_w_c; }, 0, 1);
    const CameraModel cam = renderer.depth_camera();
    const int u = static_cast<int>(std::lround(cam.cx)), v = static_cast<int>(std::lround(cam.cy));
    EXPECT_EQ(f.labels_depth.semantic(u, v), k.semantic) << k.kind;
    EXPECT_EQ(f.labels_depth.instance(u, v), view->instance) << k.kind;
    EXPECT_EQ(f.labels_depth.wall_index(u, v), -1) << k.kind;
    // The detail is there in the depth too: at its place, proud of the wall or on it.
    EXPECT_LT(f.depth_gt(u, v), k.distance + 0.01) << k.kind;
    EXPECT_GT(f.depth_gt(u, v), k.distance - 0.1) << k.kind;
    // A wall face shows round the item: the detail is not the wall, and the wall is still there.
    size_t wall = 0, detail = 0;
    for (int dv = -200; dv <= 200; dv += 4) {
      for (int du = -300; du <= 300; du += 4) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= f.labels_depth.semantic.width() || vv >= f.labels_depth.semantic.height())
          continue;
        wall += f.labels_depth.semantic(uu, vv) == SemanticClass::kWall && f.labels_depth.wall_face(uu, vv) != 0;
        detail += f.labels_depth.instance(uu, vv) == view->instance;
      }
    }
    EXPECT_GT(wall, detail / 4) << k.kind;
    EXPECT_GT(detail, 0u) << k.kind;
  }
}

}  // namespace
}  // namespace bimslam::scenes

// Time to build each preset's scene at each construction stage (floor plan, geometry, clutter,
// textures), and to encode it as glTF binary.
#include <benchmark/benchmark.h>

#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/scenes/gltf_io.h"

namespace {

using namespace bimslam::scenes;

const Stage kStages[] = {Stage::kFinished, Stage::kCsEarly, Stage::kCsMid, Stage::kCsFurn};

void BM_BuildScene(benchmark::State& state) {
  const Preset& preset = Presets()[state.range(0)];
  const Stage stage = kStages[state.range(1)];
  state.SetLabel(preset.name + " " + ToString(stage));
  size_t triangles = 0;
  for (auto _ : state) {
    const FloorPlan plan = GenerateFloorPlan(preset.plan);
    SceneOptions options;
    options.stage = stage;
    const Scene scene = BuildScene(plan.model, plan.spaces, options);
    triangles = scene.TriangleCount();
    benchmark::DoNotOptimize(triangles);
  }
  state.counters["triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_BuildScene)->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1, 2, 3}})->Unit(benchmark::kMillisecond);

void BM_EncodeGlb(benchmark::State& state) {
  const FloorPlan plan = GenerateFloorPlan(FindPreset("office1").plan);
  const Scene scene = BuildScene(plan.model, plan.spaces, {});
  for (auto _ : state) benchmark::DoNotOptimize(ToGlb(scene));
}
BENCHMARK(BM_EncodeGlb)->Unit(benchmark::kMillisecond);

}  // namespace

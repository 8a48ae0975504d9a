// Frames per second of the simulated D435i (640x480 depth + colour + labels) on office1 at the
// cs-mid stage, with the pool's threads; and, on the same rays, Embree alone, so that the ratio
// shows how close the renderer is to Embree's own ceiling.
#include <benchmark/benchmark.h>

#include "bimslam/scenes/builder.h"
#include "bimslam/scenes/floor_plan.h"
#include "bimslam/sim/renderer.h"
#include "bimslam/sim/trajectory.h"

namespace {

using namespace bimslam;

struct Setup {
  scenes::Scene scene;
  sim::Trajectory walk;
  Setup()
      : scene([] {
          const auto plan = scenes::GenerateFloorPlan(scenes::FindPreset("office1").plan);
          scenes::SceneOptions options;
          options.stage = scenes::Stage::kCsMid;
          return scenes::BuildScene(plan.model, plan.spaces, options);
        }()),
        walk(sim::Trajectory::Walk(sim::WalkThroughSpaces(scene), sim::WalkOptions{})) {}
};

const Setup& Shared() {
  static const Setup setup;
  return setup;
}

// Runs `frame_work(renderer, time, frame)` once per iteration along the walk, and reports
// frames/s and the rays it cast.
template <typename FrameWork>
void RunAlongTheWalk(benchmark::State& state, const FrameWork& frame_work) {
  const Setup& s = Shared();
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(static_cast<int>(state.range(0)));
  sim::RenderOptions options;
  options.profile = sim::NamedProfile("d435i-640");
  const sim::Renderer renderer(s.scene, options, device, pool);
  const std::int64_t span = s.walk.end_ns() - s.walk.start_ns();
  std::int64_t frame = 0;
  std::uint64_t rays = 0;
  for (auto _ : state) {
    rays += frame_work(renderer, s.walk.start_ns() + (frame * 33333333) % span, frame);
    ++frame;
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frame), benchmark::Counter::kIsRate);
  state.counters["Mrays/s"] = benchmark::Counter(rays * 1e-6, benchmark::Counter::kIsRate);
}

// A stream of frames: each rendered into the same RenderedFrame, whose images are reused (as
// sim::SimulatorSource does).
void BM_RenderFrame(benchmark::State& state) {
  const Setup& s = Shared();
  sim::RenderedFrame frame;
  RunAlongTheWalk(state, [&](const sim::Renderer& renderer, std::int64_t t, std::int64_t seed) {
    renderer.Render([&](std::int64_t at) { return s.walk.PoseAt(at); }, t, seed, frame);
    benchmark::DoNotOptimize(frame.colour.data());
    return renderer.last_ray_count();
  });
}
BENCHMARK(BM_RenderFrame)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with a new RenderedFrame per call (fresh images: allocation and page faults).
void BM_RenderNewFrame(benchmark::State& state) {
  const Setup& s = Shared();
  RunAlongTheWalk(state, [&](const sim::Renderer& renderer, std::int64_t t, std::int64_t seed) {
    benchmark::DoNotOptimize(renderer.Render([&](std::int64_t at) { return s.walk.PoseAt(at); }, t, seed));
    return renderer.last_ray_count();
  });
}
BENCHMARK(BM_RenderNewFrame)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_EmbreeRaysOnly(benchmark::State& state) {
  const Setup& s = Shared();
  RunAlongTheWalk(state, [&](const sim::Renderer& renderer, std::int64_t t, std::int64_t) {
    return renderer.TraceOnly(s.walk.PoseAt(t));
  });
}
BENCHMARK(BM_EmbreeRaysOnly)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// Tracking frames/s of the SLAM core's orb mode at 640x480, inline (deterministic) and threaded,
// on the shared real recordings held in memory (no image decoding timed); and the time per
// local bundle adjustment. Run from the repository root: build/bench/bimslam_micro_benchmarks
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "bimslam/sim/frame_source.h"
#include "bimslam/slam/system.h"

namespace {

using namespace bimslam;

struct Sequence {
  CameraModel camera;
  std::vector<RgbdFrame> frames;
};

std::string SharedRgbd(const std::string& name) {
  const char* root = std::getenv("BIMSLAM_SHARED_DATA");
  return std::string(root ? root : "../shared/data") + "/rgbd/" + name;
}

// 0: TUM fr2/desk (50 frames), 1: ICL-NUIM office kt3 (100 frames); nullptr when absent.
const Sequence* Load(int which) {
  static std::map<int, std::unique_ptr<Sequence>> cache;
  auto& slot = cache[which];
  if (slot) return slot.get();
  const std::string folder = SharedRgbd(which == 0 ? "tum_fr2_desk_50" : "icl_office_kt3_100");
  if (!std::filesystem::exists(folder)) return nullptr;
  std::unique_ptr<sim::FrameSource> source;
  if (which == 0) {
    source = std::make_unique<sim::TumSource>(folder, sim::CameraPreset("tum-fr2"),
                                                  sim::CameraPresetDepthFactor("tum-fr2"));
  } else {
    source = std::make_unique<sim::IclSource>(folder);
  }
  slot = std::make_unique<Sequence>();
  slot->camera = source->camera();
  while (auto f = source->Next()) slot->frames.push_back(std::move(f->frame));
  return slot.get();
}

// One iteration is the whole sequence through a fresh System, Finish included (in threaded
// mode that waits for the mapping thread's queue).
void BM_OrbTrackSequence(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const bool threaded = state.range(1) != 0;
  state.SetLabel(std::string(which == 0 ? "tum_fr2_desk_50" : "icl_office_kt3_100") +
                 (threaded ? " threaded" : " inline"));
  const Sequence* sequence = Load(which);
  if (!sequence) {
    state.SkipWithError("shared data missing");
    return;
  }
  slam::SystemOptions options;
  options.threaded = threaded;
  std::int64_t frames = 0;
  double track_ms = 0.0, ba_ms = 0.0, mapping_ms = 0.0;
  int ba_calls = 0, runs = 0;
  for (auto _ : state) {
    slam::System system(options, sequence->camera);
    for (const RgbdFrame& frame : sequence->frames) benchmark::DoNotOptimize(system.Track(frame));
    const slam::Result result = system.Finish();
    frames += static_cast<std::int64_t>(sequence->frames.size());
    track_ms += result.timings.track_ms_mean;
    ba_ms += result.timings.local_ba_ms_mean * result.timings.local_ba_calls;
    mapping_ms += result.timings.mapping_ms_mean * result.timings.local_ba_calls;
    ba_calls += result.timings.local_ba_calls;
    ++runs;
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["track_ms"] = track_ms / std::max(runs, 1);
  state.counters["local_ba_ms"] = ba_ms / std::max(ba_calls, 1);
  state.counters["mapping_ms"] = mapping_ms / std::max(ba_calls, 1);
  state.counters["keyframes"] = static_cast<double>(ba_calls) / std::max(runs, 1);
}
BENCHMARK(BM_OrbTrackSequence)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

}  // namespace

// Tracking frames/s of the SLAM core's orb mode at 640x480, inline (deterministic) and threaded,
// on the shared real recordings and on a simulated walk with a loop, held in memory (no image
// decoding or rendering timed); and the time per
// local bundle adjustment; and the place-recognition query with 2,000 keyframes stored. Run
// from the repository root: build/bench/bimslam_micro_benchmarks
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <string>

#include "bimslam/bench/peers.h"
#include "bimslam/bench/scenario.h"
#include "bimslam/bench/setup.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/sim/frame_source.h"
#include "bimslam/sim/renderer.h"
#include "bimslam/slam/orb_extractor.h"
#include "bimslam/slam/system.h"
#include "loop/keyframe_database.h"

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
    source =
        std::make_unique<sim::TumSource>(folder, sim::CameraPreset("tum-fr2"), sim::CameraPresetDepthFactor("tum-fr2"));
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

// A simulated D435i walk at 640x480 and 30 Hz, the camera's own RGB-D mode: the first 45 s of
// cs2-mid (seed 1), whose first loop closes after about 35 s. Rendered once, into memory, so that
// only the SLAM is timed.
struct SimulatedWalk {
  CameraModel camera;
  slam::SystemOptions options;  // the orb mode's, with the sensor's depth noise
  std::vector<RgbdFrame> frames;
};

const SimulatedWalk& Cs2Mid640() {
  static const std::unique_ptr<SimulatedWalk> walk = [] {
    const bench::Scenario s = bench::LoadScenario(std::string(BIMSLAM_SOURCE_DIR) + "/scenarios/paper/cs2-mid.yaml",
                                                  {"sensor.base=d435i-640", "sensor.depth.rate_hz=30"});
    const bench::SimulatedSetup setup = bench::BuildSimulated(s);
    const sim::EmbreeDevice device;
    const sim::WorkerPool pool(2);
    const sim::Renderer renderer(setup.scene, bench::RenderOptionsOf(s), device, pool);
    const std::int64_t end_ns = setup.trajectory.start_ns() + 45'000'000'000;
    sim::SimulatorSource source(renderer, setup.trajectory, bench::RunSeed(s, 0), 0, s.timing);
    auto w = std::make_unique<SimulatedWalk>();
    w->camera = source.camera();
    w->options = bench::MakeSlamMode("orb", w->camera, s.slam)->options();  // as `bimslam run --mode orb`
    while (auto f = source.Next()) {
      if (f->frame.t_ns > end_ns) break;
      f->frame.labels.reset();  // ground truth: never the SLAM's
      w->frames.push_back(std::move(f->frame));
    }
    return w;
  }();
  return *walk;
}

// orb mode (loop closure on, as by default) over that walk, threaded (the live setting) or
// inline; one iteration is the walk through a fresh System, Finish included.
void BM_OrbSimulatedWalk640(benchmark::State& state) {
  const bool threaded = state.range(0) != 0;
  const SimulatedWalk& walk = Cs2Mid640();
  state.SetLabel(std::string("cs2-mid 640x480 30 Hz, first 45 s") + (threaded ? " threaded" : " inline"));
  slam::SystemOptions options = walk.options;
  options.threaded = threaded;
  std::int64_t frames = 0;
  double track_ms = 0.0, query_ms = 0.0;
  int loops = 0, keyframes = 0, runs = 0;
  for (auto _ : state) {
    slam::System system(options, walk.camera);
    for (const RgbdFrame& frame : walk.frames) benchmark::DoNotOptimize(system.Track(frame));
    const slam::Result result = system.Finish();
    frames += static_cast<std::int64_t>(walk.frames.size());
    track_ms += result.timings.track_ms_mean;
    query_ms += result.loops.query_ms_mean;
    loops += result.loops.accepted;
    keyframes += static_cast<int>(result.keyframes.size());
    ++runs;
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["track_ms"] = track_ms / std::max(runs, 1);
  state.counters["loop_query_ms"] = query_ms / std::max(runs, 1);
  state.counters["loops"] = static_cast<double>(loops) / std::max(runs, 1);
  state.counters["keyframes"] = static_cast<double>(keyframes) / std::max(runs, 1);
  state.counters["frames"] = static_cast<double>(walk.frames.size());
}
BENCHMARK(BM_OrbSimulatedWalk640)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The ORB descriptors of the shared real recordings' frames (150: TUM fr2/desk, ICL kt3), as
// the tracker extracts them (default options).
const std::vector<std::vector<slam::Descriptor>>* RealDescriptors() {
  static std::unique_ptr<std::vector<std::vector<slam::Descriptor>>> cache;
  if (cache) return cache.get();
  auto frames = std::make_unique<std::vector<std::vector<slam::Descriptor>>>();
  for (int which : {0, 1}) {
    const Sequence* sequence = Load(which);
    if (!sequence) return nullptr;
    const slam::SystemOptions options;
    const slam::OrbExtractor extractor(options.extractor, sequence->camera);
    const double baseline_fx = options.tracker.virtual_baseline_m * sequence->camera.fx;
    for (const RgbdFrame& frame : sequence->frames) {
      frames->push_back(extractor.Extract(frame, baseline_fx, options.tracker.max_depth_m).descriptors);
    }
  }
  cache = std::move(frames);
  return cache.get();
}

// The same features seen again: `bits` random bits of each descriptor flipped.
std::vector<slam::Descriptor> Reobserved(std::vector<slam::Descriptor> d, int bits, std::mt19937_64& rng) {
  for (slam::Descriptor& x : d) {
    for (int k = 0; k < bits; ++k) {
      const std::uint64_t bit = rng() % 256;
      x[bit / 64] ^= std::uint64_t{1} << (bit % 64);
    }
  }
  return d;
}

// One iteration is one query (the default options: 200 query descriptors, 500 stored per
// keyframe) against 2,000 keyframes: the 150 real frames' descriptors, each frame stored ~13
// times with 8 bits flipped per descriptor (a walk that comes back to every place a dozen
// times, and whose consecutive frames overlap: the hard case for the index, whose buckets fill
// with the repeats). The queries cycle through the frames, re-observed with 8 more bits flipped;
// the revisited frame's copies should rank first ("top_is_revisit": the share of queries whose
// best candidate is one of them; "top_votes_share": its votes over the query descriptors).
// The time to add a keyframe is add_ms on average over the 2,000, worst_add_ms at most (the
// rebuild of the tables when the descriptors pass a power of two).
void BM_PlaceQuery(benchmark::State& state) {
  const int keyframes = static_cast<int>(state.range(0));
  const auto* frames = RealDescriptors();
  if (!frames) {
    state.SkipWithError("shared data missing");
    return;
  }
  const int n_frames = static_cast<int>(frames->size());
  std::mt19937_64 rng(1);
  slam::KeyFrameDatabase db;
  double add_ms = 0.0, worst_add_ms = 0.0;
  for (int k = 0; k < keyframes; ++k) {
    const std::vector<slam::Descriptor> descriptors = Reobserved((*frames)[k % n_frames], 8, rng);
    const auto start = std::chrono::steady_clock::now();
    db.Add(k, 0, descriptors);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    add_ms += ms / keyframes;
    worst_add_ms = std::max(worst_add_ms, ms);
  }
  std::vector<std::vector<slam::Descriptor>> queries;
  for (int f = 0; f < n_frames; ++f) queries.push_back(Reobserved((*frames)[f], 8, rng));
  slam::PlaceQuery query;
  double votes_share = 0.0;
  std::int64_t done = 0, revisits = 0, candidates = 0, examined = 0, skipped = 0, within = 0;
  for (auto _ : state) {
    const int f = static_cast<int>(done % n_frames);
    slam::KeyFrameDatabase::QueryStats stats;
    const std::vector<slam::PlaceCandidate> c = db.Query(queries[f], query, &stats);
    examined += stats.rows_examined;
    within += stats.rows_within;
    skipped += stats.buckets_skipped;
    benchmark::DoNotOptimize(c.data());
    revisits += !c.empty() && c.front().keyframe % n_frames == f;
    if (!c.empty()) votes_share += static_cast<double>(c.front().votes) / stats.descriptors;
    candidates += static_cast<std::int64_t>(c.size());
    ++done;
  }
  state.counters["add_ms"] = add_ms;
  state.counters["worst_add_ms"] = worst_add_ms;
  state.counters["key_bits"] = db.key_bits();
  state.counters["top_is_revisit"] = static_cast<double>(revisits) / std::max<std::int64_t>(done, 1);
  state.counters["candidates"] = static_cast<double>(candidates) / std::max<std::int64_t>(done, 1);
  state.counters["rows_examined"] = static_cast<double>(examined) / std::max<std::int64_t>(done, 1);
  state.counters["top_votes_share"] = votes_share / std::max<std::int64_t>(done, 1);
  state.counters["rows_within"] = static_cast<double>(within) / std::max<std::int64_t>(done, 1);
  state.counters["buckets_skipped"] = static_cast<double>(skipped) / std::max<std::int64_t>(done, 1);
}
BENCHMARK(BM_PlaceQuery)->Arg(2000)->Unit(benchmark::kMillisecond);

}  // namespace

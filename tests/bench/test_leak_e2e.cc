// The leak test (label e2e): the SLAM core must get only what a camera on site gives it. The
// walls and bim modes run a simulated sequence twice through the harness's own path (RunPeer),
// once as the simulator delivers it and once with every ground-truth field withheld (no labels,
// true poses NaN). Everything the SLAM estimates must be bit-identical. If any ground truth
// reached the estimation (a segmenter reading the labels, an attitude taken from the true pose),
// the second run would differ: the oracle segmenter, which reads the labels, shows the test fails
// then.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>

#include "bimslam/bench/runner.h"
#include "bimslam/bench/slam_mode.h"
#include "bimslam/scenes/builder.h"
#include "bimslam/sim/building.h"
#include "support/test_support.h"

namespace bimslam::bench {
namespace {

// The simulator's frames with the ground truth taken out: labels dropped, the true pose NaN.
class WithheldTruth : public sim::FrameSource {
 public:
  explicit WithheldTruth(sim::FrameSource& source) : source_(source) {}
  CameraModel camera() const override { return source_.camera(); }
  size_t size() const override { return source_.size(); }
  std::optional<sim::SourceFrame> Next() override {
    std::optional<sim::SourceFrame> f = source_.Next();
    if (!f) return f;
    f->frame.labels.reset();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    f->T_w_c = Pose(Eigen::Quaterniond(nan, nan, nan, nan), Eigen::Vector3d::Constant(nan));
    return f;
  }

 private:
  sim::FrameSource& source_;
};

// The bytes of a double, so that NaN equals NaN and -0 differs from 0.
void Put(std::ostringstream& out, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  out << std::hex << bits << ' ';
}
void Put(std::ostringstream& out, const Pose& p) {
  for (int i = 0; i < 4; ++i) Put(out, p.quaternion().coeffs()(i));
  for (int i = 0; i < 3; ++i) Put(out, p.translation()(i));
}

// Everything a run estimates, as bytes; the label votes (evaluation only, filled from the labels
// when a frame has them) are left out.
std::string Estimates(const SlamMode& mode) {
  std::ostringstream out;
  const slam::Result& r = *mode.result();
  out << "gravity " << slam::ToString(r.gravity) << " maps " << r.maps << '\n';
  for (const slam::FramePose& f : r.frames) {
    out << f.t_ns << ' ' << static_cast<int>(f.status) << ' ' << f.map << ' ';
    Put(out, f.T_w_c);
    out << '\n';
  }
  for (const slam::FramePose& f : r.keyframes) {
    out << "kf " << f.t_ns << ' ';
    Put(out, f.T_w_c);
  }
  for (const Eigen::Vector3d& p : r.map_points_w) {
    for (int i = 0; i < 3; ++i) Put(out, p(i));
  }
  for (const int m : r.point_maps) out << m << ' ';
  for (const int m : r.wall_maps) out << m << ' ';
  for (const double reach : r.map_reach_m) Put(out, reach);
  for (const slam::MapWall& w : r.walls) {
    out << "\nwall " << w.id << ' ' << w.floor << ' ' << w.observations << ' ';
    for (int i = 0; i < 3; ++i) Put(out, w.plane_w.normal()(i));
    Put(out, w.plane_w.d());
    for (int i = 0; i < 3; ++i) Put(out, w.anchor_w(i));
    for (const double v : {w.along_min, w.along_max, w.z_min, w.z_max}) Put(out, v);
  }
  for (const slam::FrameReport& report : mode.reports()) {
    out << "\nreport " << report.t_ns << ' ' << static_cast<int>(report.status) << ' ' << report.keypoints << ' '
        << report.inliers << ' ' << report.planes << ' ' << report.plane_inliers << ' ' << report.keyframe << ' ';
    Put(out, report.T_w_c);
    for (const slam::DetectedPlane& d : report.detected_planes) {
      out << d.floor << ' ';
      for (int i = 0; i < 3; ++i) Put(out, d.plane_c.normal()(i));
      Put(out, d.plane_c.d());
      for (int i = 0; i < 3; ++i) Put(out, d.centroid_c(i));
    }
  }
  if (r.bim) {
    const slam::BimReport& bim = *r.bim;
    out << "\nbim " << bim.aligned << ' ' << bim.alignment.accepted << ' ' << bim.rejected_alignments << ' '
        << bim.carried_over << ' ' << bim.aligned_near_prior << ' ' << bim.refined << ' ' << bim.relabelled << ' '
        << bim.yielded << ' ' << bim.maps_placed << ' ' << bim.align_calls << ' ' << bim.match_calls << ' ';
    Put(out, bim.alignment.residual);
    for (const std::string& why : bim.rejections) out << why << ';';
    for (const auto& T : bim.map_alignments) {
      if (T)
        Put(out, *T);
      else
        out << "none ";
    }
    for (const slam::WallId id : bim.floor_walls) out << id << ' ';
    for (const auto& [m, angle] : bim.revoked) {
      out << "\nrevoked " << m.wall << ' ' << m.bim_wall << ' ';
      Put(out, angle);
    }
    for (const slam::WallMatch& m : bim.matches) {
      out << "\nmatch " << m.wall << ' ' << m.bim_wall << ' ' << m.side << ' ';
      for (const double v : {m.d_plane, m.d_lat, m.score}) Put(out, v);
    }
  }
  return out.str();
}

struct Sequence {
  bim::Model plan;
  scenes::Scene scene;
  sim::Trajectory trajectory;
  Scenario scenario;
};

Sequence Make() {
  Sequence s;
  s.scenario = LoadScenario(bimslam::testing::SourcePath("scenarios/default.yaml"),
                            {"trajectory.duration_s=10", "trajectory.path_length_m=1.5"});
  sim::Building building =
      sim::LoadBuilding(s.scenario.preset, s.scenario.bim, s.scenario.storey, s.scenario.seed, s.scenario.source);
  scenes::SceneOptions options = s.scenario.as_built;
  options.seed = s.scenario.seed;
  options.stage = s.scenario.stage.value_or(building.stage);
  s.plan = building.plan;
  s.scene = scenes::BuildScene(building.plan, building.spaces, options);
  s.trajectory = sim::WalkScene(s.scene, s.scenario.waypoints, s.scenario.walk, s.scenario.path_length_m,
                                s.scenario.duration_s, s.scenario.spaces);
  return s;
}

// One run of a mode through the harness; with `withhold`, the frames lose their ground truth.
std::string RunMode(const Sequence& s, const std::string& mode, std::optional<slam::SegmenterKind> segmenter,
                    bool withhold, const sim::EmbreeDevice& device, const sim::WorkerPool& pool) {
  sim::RenderOptions render;
  render.profile = s.scenario.sensor;
  const sim::Renderer renderer(s.scene, render, device, pool);
  sim::SimulatorSource simulated(renderer, s.trajectory, s.scenario.seed);
  WithheldTruth withheld(simulated);
  sim::FrameSource& source = withhold ? static_cast<sim::FrameSource&>(withheld) : simulated;
  slam::SystemOptions options = s.scenario.slam;
  if (segmenter) options.walls.segmenter = *segmenter;  // none: the scenario's (the default)
  options.bim.init_walls = s.scenario.init_walls;
  const std::unique_ptr<SlamMode> peer = MakeSlamMode(mode, source.camera(), options, &s.plan);
  RunPeer(source, *peer);
  return Estimates(*peer);
}

TEST(Leak, WallsAndBimModesEstimateTheSameWithoutAnyGroundTruth) {
  const Sequence s = Make();
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  for (const std::string mode : {"walls", "bim"}) {
    SCOPED_TRACE(mode);
    // The scenario's own segmenter: the default, as every run uses it.
    const std::string fed = RunMode(s, mode, std::nullopt, /*withhold=*/false, device, pool);
    const std::string withheld = RunMode(s, mode, std::nullopt, /*withhold=*/true, device, pool);
    // The run did something worth comparing: walls mapped, and in the bim mode the alignment tried.
    EXPECT_NE(fed.find("\nwall "), std::string::npos);
    if (mode == "bim") {
      EXPECT_NE(fed.find("\nbim "), std::string::npos);
    }
    EXPECT_EQ(fed, withheld);
  }
}

TEST(Leak, TheTestSeesASegmenterThatReadsTheLabels) {
  const Sequence s = Make();
  const sim::EmbreeDevice device;
  const sim::WorkerPool pool(2);
  const std::string fed = RunMode(s, "walls", slam::SegmenterKind::kOracle, /*withhold=*/false, device, pool);
  // Without labels the label-reading segmenter cannot run at all: the leak is caught either as
  // an error or as different estimates.
  std::string withheld;
  try {
    withheld = RunMode(s, "walls", slam::SegmenterKind::kOracle, /*withhold=*/true, device, pool);
  } catch (const std::exception&) {
    withheld = "error";
  }
  EXPECT_NE(fed, withheld);
}

}  // namespace
}  // namespace bimslam::bench

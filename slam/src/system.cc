#include "bimslam/slam/system.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include "bimslam/slam/map.h"
#include "bimslam/slam/orb_extractor.h"
#include "local_mapper.h"
#include "loop/loop_closer.h"
#include "problems.h"
#include "frontend/accelerometer_up.h"
#include "frontend/depth_odometry.h"
#include "tracker.h"
#include "bimslam/core/random.h"

namespace bimslam::slam {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

}  // namespace

// The report's copy of a detection: plane, centroid and the majority of its label votes (ties go
// to the lower key, the map's order, so that the report is deterministic).
DetectedPlane ReportedPlane(const PlaneObservation& o) {
  DetectedPlane p;
  p.plane_c = o.plane_c;
  p.centroid_c = o.centroid_c;
  p.floor = o.floor;
  int total = 0, best = 0;
  for (const auto& [key, count] : o.votes) {
    total += count;
    if (count > best) {
      best = count;
      p.label = key;
    }
  }
  if (total > 0) p.label_share = static_cast<double>(best) / total;
  return p;
}

const char* ToString(TrackStatus status) {
  switch (status) {
    case TrackStatus::kNotInitialised:
      return "not_initialised";
    case TrackStatus::kInitialised:
      return "initialised";
    case TrackStatus::kTracked:
      return "tracked";
    case TrackStatus::kRelocalised:
      return "relocalised";
    case TrackStatus::kLost:
      return "lost";
    case TrackStatus::kNewMap:
      return "new_map";
    case TrackStatus::kDeadReckoned:
      return "dead_reckoned";
    case TrackStatus::kReanchored:
      return "reanchored";
  }
  return "unknown";
}

struct System::Impl {
  // A frame's pose is kept relative to its reference keyframe, so that later bundle
  // adjustments and loop corrections move it with the map; frames of earlier maps (and lost
  // ones) are absolute.
  struct FrameRecord {
    std::int64_t t_ns;
    TrackStatus status;
    KeyFrameId reference;
    Pose T_c_ref;
    std::optional<Pose> T_w_c;
    int map;
  };

  Impl(const SystemOptions& o, const CameraModel& c)
      : options(o),
        camera(c),
        extractor(o.extractor, c),
        map(extractor.pyramid()),
        tracker(o.tracker, o.walls, c, extractor.pyramid()),
        mapper(o.mapping, o.walls, tracker.intrinsics(), extractor.pyramid(),
               o.tracker.close_depth_baselines * o.tracker.virtual_baseline_m, o.threaded ? 2 : 1) {
    if (o.walls.enabled) detector = std::make_unique<PlaneDetector>(c, o.walls.detector);
    if (o.loop.enabled) {
      loop = std::make_unique<LoopCloser>(o.loop, tracker.intrinsics(), extractor.pyramid(), o.threaded ? 2 : 1);
    }
    if (o.tracker.dead_reckoning.enabled) odometry = std::make_unique<DepthOdometry>(c, o.tracker.dead_reckoning);
    if (o.gravity.from_accelerometer)
      accelerometer = std::make_unique<AccelerometerUp>(o.gravity.accelerometer_window_s);
    // Until told otherwise (or the level surfaces say) the camera starts upright: world x
    // ahead, z up.
    tracker.SetInitialPose(UprightPose(Eigen::Vector3d(0.0, -1.0, 0.0)));
  }

  SystemOptions options;
  CameraModel camera;
  OrbExtractor extractor;
  Map map;
  std::mutex map_mutex;  // guards map, tracker-to-mapper hand-over and the mapper's state
  Tracker tracker;
  LocalMapper mapper;
  // Loop closure after local mapping, in the mapping thread in threaded mode for now (it takes
  // the map's mutex only to read and to write, not while its checks and solve run).
  std::unique_ptr<LoopCloser> loop;
  std::unique_ptr<Segmenter> segmenter;
  std::unique_ptr<PlaneDetector> detector;
  std::unique_ptr<DepthOdometry> odometry;         // dead reckoning where the features fail
  std::unique_ptr<AccelerometerUp> accelerometer;  // up before the first map (GravityOptions)
  std::optional<std::int64_t> first_wait_ns;       // the first frame that waited for the accelerometer
  double segment_ms_sum = 0.0, detect_ms_sum = 0.0, structure_ms_sum = 0.0;
  int structure_calls = 0;

  std::vector<FrameRecord> records;
  // The maps a loss ended, whole (their frames' poses follow their keyframes), until merged
  // into a later one (LoopOptions::merge_maps).
  Atlas atlas;
  std::vector<MergeOutcome> merges;  // in the order made; each into the map current then
  std::vector<int> merged_into;      // per merge, that map's index
  int maps = 0;
  std::vector<double> map_reach_m;        // per map, its first keyframe's start_reach_m
  UpSource gravity = UpSource::kUpright;  // where the map's up came from (Result::gravity)
  std::optional<std::int64_t> last_t_ns;
  std::optional<Clock::time_point> first_track;
  double extract_ms_sum = 0.0, track_ms_sum = 0.0, ba_ms_sum = 0.0, mapping_ms_sum = 0.0;
  int local_ba_refused = 0;
  int mapping_calls = 0;

  // The mapping thread (threaded mode only).
  std::thread worker;
  std::mutex queue_mutex;
  std::condition_variable queue_changed;
  std::deque<KeyFrameId> queue;
  bool busy = false, stopping = false;

  void RunMapping(KeyFrameId kf) {
    const MappingStats stats = mapper.Process(kf, map, map_mutex);
    // A loop moves the map; with walls the structural optimisation follows at once, so that
    // walls matched to the BIM (its anchors) pull the corrected map back onto the BIM.
    bool closed = loop && loop->Process(kf, map, map_mutex, [this](const LoopCorrection& c) {
      tracker.ApplyCorrection(c.Of(tracker.reference_keyframe()));
    });
    // Else an older map's place: that map is merged into this one (which keeps its frame).
    if (loop && !closed) {
      closed = loop->Merge(kf, map, MapIndex(), atlas, map_reach_m, map_mutex,
                           [this](const MergeOutcome& merge) { OnMerged(merge); })
                   .has_value();
    }
    const double structure_ms =
        closed && options.walls.enabled ? mapper.RunStructuralOptimisation(map, map_mutex) : 0.0;
    std::lock_guard<std::mutex> lock(queue_mutex);
    ba_ms_sum += stats.local_ba_ms;
    local_ba_refused += stats.local_ba_refused ? 1 : 0;
    mapping_ms_sum += stats.total_ms;
    ++mapping_calls;
    if (stats.structure_ran) {
      structure_ms_sum += stats.structure_ms;
      ++structure_calls;
    }
    if (closed && options.walls.enabled) {
      structure_ms_sum += structure_ms;
      ++structure_calls;
    }
  }

  void WorkerLoop() {
    while (true) {
      KeyFrameId kf;
      {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_changed.wait(lock, [&] { return stopping || !queue.empty(); });
        if (queue.empty()) return;
        kf = queue.front();
        queue.pop_front();
        busy = true;
      }
      RunMapping(kf);
      {
        std::lock_guard<std::mutex> lock(queue_mutex);
        busy = false;
      }
      queue_changed.notify_all();
    }
  }

  bool MappingIdle() {
    if (!options.threaded) return true;
    std::lock_guard<std::mutex> lock(queue_mutex);
    return queue.empty() && !busy;
  }

  void WaitForMapping() {
    if (!options.threaded) return;
    std::unique_lock<std::mutex> lock(queue_mutex);
    queue_changed.wait(lock, [&] { return queue.empty() && !busy; });
  }

  // Before the first map starts, with no attitude given: the map's up from the accelerometer
  // where the frames bring IMU samples (refined by the level surfaces in view near it), else
  // from the level surfaces alone, for the modes whose walls must be vertical. Returns true
  // while the frame must wait for the accelerometer's window.
  bool FindUp(const RgbdFrame& frame) {
    const GravityOptions& g = options.gravity;
    // With level keyframes, the start's up from the same surfaces the keyframes will hold.
    const bool level = (options.walls.enabled || g.level_keyframes) && g.from_level_surfaces;
    if (accelerometer) {
      accelerometer->Add(frame.imu);
      if (!accelerometer->empty()) {
        if (WaitForAccelerometer(frame.t_ns)) return true;
        if (const auto up_c = accelerometer->UpAt(frame.t_ns)) {
          std::optional<Eigen::Vector3d> refined;
          if (level) refined = UpFromLevelSurfaces(frame, camera, g, *up_c, g.max_accelerometer_error_deg);
          tracker.SetInitialPose(UprightPose(refined.value_or(*up_c)));
          gravity = refined ? UpSource::kAccelerometerAndLevelSurfaces : UpSource::kAccelerometer;
          return false;
        }
      }
    }
    if (gravity == UpSource::kUpright && level) {
      const Eigen::Vector3d upright(0.0, -1.0, 0.0);  // the camera's up when held level (y down)
      if (const auto up_c = UpFromLevelSurfaces(frame, camera, g, upright, g.max_tilt_deg)) {
        tracker.SetInitialPose(UprightPose(*up_c));
        gravity = UpSource::kLevelSurfaces;
      }
    }
    return false;
  }

  // A new keyframe's up from the level surfaces in its depth, near the up its pose T_c_w gives,
  // for the optimisations to hold (GravityOptions::level_keyframes); reads the frame only, so
  // that it runs without the map locked.
  std::optional<LevelUp> MeasureLevel(const RgbdFrame& frame, const Pose& T_c_w) const {
    const GravityOptions& g = options.gravity;
    if (!g.level_keyframes) return std::nullopt;
    double sigma = 0.0;
    const auto level =
        UpFromLevelSurfaces(frame, camera, g, T_c_w.quaternion() * Eigen::Vector3d::UnitZ(), g.level_max_deg, &sigma);
    if (!level) return std::nullopt;
    return LevelUp{*level, sigma};
  }

  // Frames wait until the accelerometer's samples span its window, but never for long: not once
  // the IMU has been silent for a while (a frame of a 200 Hz IMU brings several samples; the
  // ones it had are used), and not for more than twice the window.
  bool WaitForAccelerometer(std::int64_t t_ns) {
    if (accelerometer->Covered()) return false;
    constexpr std::int64_t kMaxImuSilenceNs = 100'000'000;
    if (t_ns - *accelerometer->last_sample_ns() > kMaxImuSilenceNs) return false;
    if (!first_wait_ns) first_wait_ns = t_ns;
    return static_cast<double>(t_ns - *first_wait_ns) < 2e9 * options.gravity.accelerometer_window_s;
  }

  // The index of the current map (FramePose::map).
  int MapIndex() const { return maps - 1; }

  // Appends a map's keyframes, points and walls (with its index).
  static void KeepMap(const Map& kept, int index, Result* result) {
    for (const auto& [id, kf] : kept.keyframes())
      result->keyframes.push_back({kf.t_ns, kf.T_c_w.Inverse(), TrackStatus::kTracked, index});
    for (const auto& [id, p] : kept.points()) {
      result->map_points_w.push_back(p.p_w);
      result->point_maps.push_back(index);
    }
    for (const auto& [id, w] : kept.walls()) {
      result->walls.push_back(w);
      result->wall_maps.push_back(index);
    }
  }

  // T_kf_w of a keyframe of the current map or of an older one (erased ones too).
  std::optional<Pose> KeyFramePose(KeyFrameId id) const {
    if (std::optional<Pose> T = map.KeyFramePose(id)) return T;
    for (const auto& [index, older] : atlas) {
      if (std::optional<Pose> T = older.KeyFramePose(id)) return T;
    }
    return std::nullopt;
  }

  // Keeps the map whole in the atlas (its frames' poses follow its keyframes) and clears it.
  void ArchiveMap() {
    if (loop) loop->Archive(map, MapIndex());
    if (!map.keyframes().empty()) atlas.insert_or_assign(MapIndex(), map);
    map.Clear();
    mapper.Reset();
    if (loop) loop->Reset();
  }

  // An older map was merged into the current one: its frames are the current map's now, and
  // those with an absolute pose (lost ones) move with it (the others follow their keyframes).
  void OnMerged(const MergeOutcome& merge) {
    for (FrameRecord& r : records) {
      if (r.map != merge.merged) continue;
      r.map = MapIndex();
      if (r.T_w_c) r.T_w_c = merge.T_current_merged * *r.T_w_c;
    }
    merges.push_back(merge);
    merged_into.push_back(MapIndex());
  }
};

System::System(const SystemOptions& options, const CameraModel& camera) {
  if (const auto problems = options.Validate(); !problems.empty()) {
    throw std::invalid_argument("SLAM options: " + JoinProblems(problems));
  }
  impl_ = std::make_unique<Impl>(options, camera);
  if (options.threaded) impl_->worker = std::thread([this] { impl_->WorkerLoop(); });
}

System::~System() {
  if (impl_ && impl_->worker.joinable()) {
    {
      std::lock_guard<std::mutex> lock(impl_->queue_mutex);
      impl_->stopping = true;
      impl_->queue.clear();
    }
    impl_->queue_changed.notify_all();
    impl_->worker.join();
  }
}

void System::SetInitialPose(const Pose& T_w_c0) {
  std::lock_guard<std::mutex> lock(impl_->map_mutex);
  impl_->tracker.SetInitialPose(T_w_c0);
  impl_->gravity = UpSource::kGiven;
}

std::optional<Pose> BimFrameOfMap(const BimReport& bim, int map, bool own_only) {
  const int n = static_cast<int>(bim.map_alignments.size());
  if (map < 0 || map >= n) return std::nullopt;
  const int reach = own_only ? 0 : n;
  for (int step = 0; step <= reach; ++step) {
    for (const int k : {map - step, map + step}) {
      if (k >= 0 && k < n && bim.map_alignments[k]) return bim.map_alignments[k]->Inverse();
    }
  }
  return std::nullopt;
}

int PlaceMapsByBim(Result* result) {
  if (!result->bim) return 0;
  BimReport& bim = *result->bim;
  const std::optional<Pose> T_bim_0 = BimFrameOfMap(bim, 0, /*own_only=*/false);
  if (!T_bim_0) return 0;
  const int n = static_cast<int>(bim.map_alignments.size());
  std::vector<std::optional<Pose>> T_0_k(n);  // nullopt: the map does not move
  int moved = 0;
  for (int k = 0; k < n; ++k) {
    const Pose T = T_bim_0->Inverse() * *BimFrameOfMap(bim, k, /*own_only=*/false);
    if (T.IsApprox(Pose())) continue;  // shares the first map's placement
    T_0_k[k] = T;
    ++moved;
  }
  if (moved == 0) return 0;
  const auto move_of = [&](int map) -> const std::optional<Pose>* {
    static const std::optional<Pose> kNone;
    return map >= 0 && map < n ? &T_0_k[map] : &kNone;
  };
  for (std::vector<FramePose>* poses : {&result->frames, &result->keyframes}) {
    for (FramePose& f : *poses) {
      if (const std::optional<Pose>& T = *move_of(f.map)) f.T_w_c = *T * f.T_w_c;
    }
  }
  for (size_t i = 0; i < result->map_points_w.size() && i < result->point_maps.size(); ++i) {
    if (const std::optional<Pose>& T = *move_of(result->point_maps[i]))
      result->map_points_w[i] = *T * result->map_points_w[i];
  }
  for (size_t i = 0; i < result->walls.size(); ++i) {
    if (const std::optional<Pose>& T = *move_of(MapOfWall(*result, i)))
      result->walls[i] = MovedWall(result->walls[i], *T);
  }
  for (int k = 0; k < n; ++k) {
    if (bim.map_alignments[k] && T_0_k[k]) bim.map_alignments[k] = *T_0_k[k] * *bim.map_alignments[k];
  }
  // The last alignment found is the final map's (accepted or not).
  if (const std::optional<Pose>& T = *move_of(n - 1)) bim.alignment.T_map_bim = *T * bim.alignment.T_map_bim;
  bim.maps_placed = moved;
  return moved;
}

Pose UprightPose(const Eigen::Vector3d& up_c) {
  // World z up; world x the camera's forward direction made horizontal.
  const Eigen::Vector3d up = up_c.normalized();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ() - up.z() * up;
  if (forward.norm() < 1e-6) forward = Eigen::Vector3d::UnitX() - up.x() * up;  // looking straight up or down
  forward.normalize();
  Eigen::Matrix3d R_w_c;
  R_w_c.row(0) = forward.transpose();
  R_w_c.row(1) = up.cross(forward).transpose();
  R_w_c.row(2) = up.transpose();
  return Pose(R_w_c, Eigen::Vector3d::Zero());
}

void System::SetBimPrior(const bim::Model& prior) {
  std::lock_guard<std::mutex> lock(impl_->map_mutex);
  if (!impl_->options.bim.enabled) throw std::invalid_argument("SetBimPrior needs bim.enabled");
  impl_->mapper.SetBimPrior(impl_->options.bim, prior);
}

FrameReport System::Track(const RgbdFrame& frame) {
  Impl& m = *impl_;
  if (frame.colour.width() != m.camera.width || frame.colour.height() != m.camera.height) {
    throw std::invalid_argument("frame at t=" + std::to_string(frame.t_ns) + " ns is " +
                                std::to_string(frame.colour.width()) + "x" + std::to_string(frame.colour.height()) +
                                ", the camera is " + std::to_string(m.camera.width) + "x" +
                                std::to_string(m.camera.height));
  }
  if (!frame.depth.empty() &&
      (frame.depth.width() != frame.colour.width() || frame.depth.height() != frame.colour.height())) {
    throw std::invalid_argument("frame at t=" + std::to_string(frame.t_ns) + " ns: depth and colour differ in size");
  }
  if (m.last_t_ns && frame.t_ns <= *m.last_t_ns) {
    throw std::invalid_argument("frame at t=" + std::to_string(frame.t_ns) +
                                " ns does not come after the one at t=" + std::to_string(*m.last_t_ns) + " ns");
  }
  m.last_t_ns = frame.t_ns;
  const auto t0 = Clock::now();
  if (!m.first_track) m.first_track = t0;

  // Before the first map starts, with no attitude given: where the map's up comes from; the
  // frame may have to wait for the accelerometer's window.
  const bool waiting = m.gravity != UpSource::kGiven && m.maps == 0 && m.map.keyframes().empty() && m.FindUp(frame);
  Frame input;
  input.t_ns = frame.t_ns;
  input.imu = frame.imu;
  input.features = m.extractor.Extract(frame, m.tracker.intrinsics().baseline_fx, m.options.tracker.max_depth_m);
  const auto t1 = Clock::now();
  const int keypoints = static_cast<int>(input.features.size());
  double segment_ms = 0.0, detect_ms = 0.0;
  if (m.detector && !m.segmenter) {
    const SegmenterKind kind = m.options.walls.segmenter;
    if (kind != SegmenterKind::kGeometric && !frame.labels) {
      throw std::invalid_argument(std::string("the ") + ToString(kind) +
                                  " wall segmenter needs frames with labels (frame at t=" + std::to_string(frame.t_ns) +
                                  " ns has none)");
    }
    m.segmenter = MakeSegmenter(m.options.walls);
  }
  if (m.segmenter) {
    Pose expected;
    {
      std::lock_guard<std::mutex> lock(m.map_mutex);
      m.tracker.FollowMap(m.map);
      expected = m.tracker.ExpectedPose();
    }
    const Eigen::Vector3d up_c = expected.quaternion() * Eigen::Vector3d::UnitZ();
    const auto s0 = Clock::now();
    const Segmentation segmentation = m.segmenter->Segment(frame, m.camera, up_c);
    const auto s1 = Clock::now();
    Rng rng(m.options.walls.seed ^ (0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(frame.t_ns)));
    input.planes = m.detector->Detect(frame, segmentation, up_c, rng);
    segment_ms = Ms(s0, s1);
    detect_ms = Ms(s1, Clock::now());
  }
  const int planes = static_cast<int>(input.planes.size());
  std::vector<DetectedPlane> detected_planes;
  detected_planes.reserve(input.planes.size());
  for (const PlaneObservation& o : input.planes) detected_planes.push_back(ReportedPlane(o));

  if (m.odometry) m.odometry->Push(frame);  // converted once, whether or not it is needed
  const bool idle = m.MappingIdle();
  TrackOutcome outcome;
  {
    std::unique_lock<std::mutex> lock(m.map_mutex);
    if (waiting) {
      outcome.T_c_w = m.tracker.ExpectedPose();  // not initialised, as a frame too poor to start a map
    } else {
      outcome = m.tracker.Track(std::move(input), m.map, idle);
    }
    if (outcome.status == TrackStatus::kLost && m.odometry && m.tracker.CanDeadReckon()) {
      if (const auto motion = m.odometry->Motion(m.tracker.PredictedMotion());
          motion && m.tracker.AgreesWithPropagation(*motion)) {
        outcome = m.tracker.DeadReckon(*motion);
      }
    }
    if (m.tracker.WantsNewMap()) {
      lock.unlock();
      {
        std::lock_guard<std::mutex> q(m.queue_mutex);
        m.queue.clear();
      }
      m.WaitForMapping();
      lock.lock();
      m.ArchiveMap();
      outcome = m.tracker.StartNewMap(m.map);
    }
    if (outcome.status == TrackStatus::kInitialised || outcome.status == TrackStatus::kNewMap) {
      ++m.maps;
      const KeyFrame* first = m.map.keyframe(outcome.new_keyframe);
      m.map_reach_m.push_back(first ? first->start_reach_m : 0.0);
    }
    Impl::FrameRecord record{frame.t_ns, outcome.status, kNoId, Pose(), std::nullopt, m.MapIndex()};
    // Dead-reckoned frames too: they move with the keyframe they were carried on from when a
    // bundle adjustment or a loop correction moves it.
    const KeyFrame* ref = HasPose(outcome.status) ? m.map.keyframe(outcome.reference_keyframe) : nullptr;
    if (ref) {
      record.reference = ref->id;
      record.T_c_ref = outcome.T_c_w * ref->T_c_w.Inverse();
    } else {
      record.T_w_c = outcome.T_c_w.Inverse();
    }
    m.records.push_back(record);
  }

  if (outcome.new_keyframe != kNoId) {
    // The keyframe was made at the frame's pose; its up is set before mapping is given it.
    if (const std::optional<LevelUp> level = m.MeasureLevel(frame, outcome.T_c_w)) {
      std::lock_guard<std::mutex> lock(m.map_mutex);
      if (KeyFrame* kf = m.map.keyframe(outcome.new_keyframe)) kf->level_up = *level;
    }
    if (m.options.threaded) {
      {
        std::lock_guard<std::mutex> q(m.queue_mutex);
        m.queue.push_back(outcome.new_keyframe);
      }
      m.queue_changed.notify_all();
    } else {
      m.RunMapping(outcome.new_keyframe);
    }
  }
  const auto t2 = Clock::now();

  FrameReport report;
  report.t_ns = frame.t_ns;
  report.status = outcome.status;
  report.T_w_c = outcome.T_c_w.Inverse();
  report.keypoints = keypoints;
  report.inliers = outcome.inliers;
  report.keyframe = outcome.new_keyframe != kNoId;
  report.planes = planes;
  report.plane_inliers = IsTracked(outcome.status) ? m.tracker.plane_inliers() : 0;
  report.detected_planes = std::move(detected_planes);
  m.segment_ms_sum += segment_ms;
  m.detect_ms_sum += detect_ms;
  report.extract_ms = Ms(t0, t1);
  report.track_ms = Ms(t0, t2);
  m.extract_ms_sum += report.extract_ms;
  m.track_ms_sum += report.track_ms;
  return report;
}

Result System::Finish() {
  Impl& m = *impl_;
  m.WaitForMapping();
  std::lock_guard<std::mutex> lock(m.map_mutex);
  Result result;
  for (const Impl::FrameRecord& r : m.records) {
    Pose T_w_c;
    if (r.T_w_c) {
      T_w_c = *r.T_w_c;
    } else {
      const std::optional<Pose> T_ref_w = m.KeyFramePose(r.reference);
      T_w_c = T_ref_w ? (r.T_c_ref * *T_ref_w).Inverse() : Pose();
    }
    result.frames.push_back({r.t_ns, T_w_c, r.status, r.map});
  }
  for (const auto& [index, older] : m.atlas) Impl::KeepMap(older, index, &result);
  Impl::KeepMap(m.map, m.MapIndex(), &result);
  result.maps = m.maps;
  result.maps_at_end = m.maps - static_cast<int>(m.merges.size());
  result.map_reach_m = m.map_reach_m;
  result.gravity = m.gravity;
  if (m.loop) result.loops = m.loop->Report();
  if (const BimState* bim = m.mapper.bim()) {
    BimReport b;
    b.aligned = bim->aligned() && bim->validated();
    b.alignment = bim->alignment();
    b.rejected_alignments = bim->rejected_alignments() / 2;
    b.carried_over = bim->carried_over();
    b.aligned_near_prior = bim->aligned_near_prior();
    b.refined = bim->refined();
    b.relabelled = bim->relabelled();
    b.yielded = bim->yielded();
    b.rejections = bim->rejections();
    b.matches = bim->AllMatches();
    b.revoked = bim->revoked();
    b.floor_walls = bim->floor_walls();
    b.map_alignments = bim->MapAlignments();
    // One entry per map started: a map archived for a new one that never started leaves an extra.
    b.map_alignments.resize(std::max(m.maps, 0));
    // A merged map has no frames of its own left: its alignment, moved into the map it was
    // merged into, serves that map when it has none of its own.
    for (size_t i = 0; i < m.merges.size(); ++i) {
      const int from = m.merges[i].merged, into = m.merged_into[i];
      const int n = static_cast<int>(b.map_alignments.size());
      if (from < 0 || from >= n || into < 0 || into >= n) continue;
      if (b.map_alignments[from] && !b.map_alignments[into]) {
        b.map_alignments[into] = m.merges[i].T_current_merged * *b.map_alignments[from];
      }
      b.map_alignments[from].reset();
    }
    const BimTimings& t = bim->timings();
    b.align_calls = t.align_calls;
    b.match_calls = t.match_calls;
    if (t.align_calls) b.align_ms_mean = t.align_ms / t.align_calls;
    if (t.match_calls) b.match_ms_mean = t.match_ms / t.match_calls;
    b.relabel_calls = t.relabel_calls;
    if (t.relabel_calls) b.relabel_ms_mean = t.relabel_ms / t.relabel_calls;
    result.bim = b;
    if (m.options.bim.merge_maps) PlaceMapsByBim(&result);
  }
  const double frames = std::max<size_t>(1, m.records.size());
  result.timings.extract_ms_mean = m.extract_ms_sum / frames;
  result.timings.track_ms_mean = m.track_ms_sum / frames;
  result.timings.segment_ms_mean = m.segment_ms_sum / frames;
  result.timings.detect_ms_mean = m.detect_ms_sum / frames;
  {
    std::lock_guard<std::mutex> q(m.queue_mutex);
    result.timings.local_ba_calls = m.mapping_calls;
    result.timings.local_ba_refused = m.local_ba_refused;
    if (m.mapping_calls > 0) {
      result.timings.local_ba_ms_mean = m.ba_ms_sum / m.mapping_calls;
      result.timings.mapping_ms_mean = m.mapping_ms_sum / m.mapping_calls;
    }
    result.timings.structure_calls = m.structure_calls;
    if (m.structure_calls > 0) result.timings.structure_ms_mean = m.structure_ms_sum / m.structure_calls;
  }
  if (m.first_track) result.timings.wall_seconds = std::chrono::duration<double>(Clock::now() - *m.first_track).count();
  return result;
}

}  // namespace bimslam::slam

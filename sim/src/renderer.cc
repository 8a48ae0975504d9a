#include "bimslam/sim/renderer.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <cmath>
#include <limits>
#include <thread>

#include "bimslam/core/input_error.h"
#include "bimslam/core/random.h"
#include "bimslam/sim/depth_alignment.h"
#include "bimslam/sim/depth_model.h"

namespace bimslam::sim {
namespace {

constexpr int kTile = 8;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Flush denormals to zero in the rendering threads, as Embree recommends.
void SetFtzDaz() {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

// A material's texture with box-filtered mip levels, in linear [0, 1] RGB.
struct MipTexture {
  std::vector<std::vector<Eigen::Vector3f>> levels;
  std::vector<int> sizes;
  double texel_m = 0.005;

  explicit MipTexture(const scenes::Material& m) : texel_m(m.texel_size_m) {
    const int n = m.texture.width();
    std::vector<Eigen::Vector3f> base(static_cast<size_t>(n) * n);
    for (int v = 0; v < n; ++v) {
      for (int u = 0; u < n; ++u) {
        const Rgb8& p = m.texture(u, std::min(v, m.texture.height() - 1));
        base[v * n + u] = Eigen::Vector3f(std::pow(p.r / 255.0f, 2.2f), std::pow(p.g / 255.0f, 2.2f),
                                          std::pow(p.b / 255.0f, 2.2f));
      }
    }
    levels.push_back(base);
    sizes.push_back(n);
    while (sizes.back() > 1) {
      const int s = sizes.back() / 2;
      const auto& prev = levels.back();
      std::vector<Eigen::Vector3f> next(static_cast<size_t>(s) * s);
      for (int v = 0; v < s; ++v) {
        for (int u = 0; u < s; ++u) {
          const int ps = sizes.back();
          next[v * s + u] = 0.25f * (prev[2 * v * ps + 2 * u] + prev[2 * v * ps + 2 * u + 1] +
                                     prev[(2 * v + 1) * ps + 2 * u] + prev[(2 * v + 1) * ps + 2 * u + 1]);
        }
      }
      levels.push_back(next);
      sizes.push_back(s);
    }
  }

  // Bilinear lookup (wrapping) at uv in texture repeats, on the level whose texel matches a
  // footprint of `footprint_m` metres.
  Eigen::Vector3f Sample(float u, float v, double footprint_m) const {
    const int level = std::clamp(static_cast<int>(std::floor(std::log2(std::max(1.0, footprint_m / texel_m)))), 0,
                                 static_cast<int>(levels.size()) - 1);
    const int n = sizes[level];
    const float x = (u - std::floor(u)) * n - 0.5f, y = (v - std::floor(v)) * n - 0.5f;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const float fx = x - x0, fy = y - y0;
    const auto at = [&](int xi, int yi) {
      xi = ((xi % n) + n) % n;
      yi = ((yi % n) + n) % n;
      return levels[level][yi * n + xi];
    };
    return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
           fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
  }
};

struct Hit {
  float t = std::numeric_limits<float>::infinity();  // along the unnormalised ray: camera z
  int mesh = -1;
  int triangle = -1;
  float u = 0.0f, v = 0.0f;
};

}  // namespace

EmbreeDevice::EmbreeDevice() : device_(rtcNewDevice("threads=1,set_affinity=0")) {
  if (!device_) throw InputError("embree", "cannot create an Embree device");
}
EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

struct WorkerPool::State {
  std::mutex mutex;
  std::condition_variable wake, done;
  std::vector<std::thread> threads;
  const std::function<void(int)>* task = nullptr;
  int tasks = 0;
  std::atomic<int> next{0};
  int busy = 0;
  std::uint64_t generation = 0;
  bool stop = false;

  void Work() {
    for (int i = next++; i < tasks; i = next++) (*task)(i);
  }
};

WorkerPool::WorkerPool(int threads) : threads_(std::max(1, threads)), state_(std::make_unique<State>()) {
  State& s = *state_;
  for (int k = 1; k < threads_; ++k) {
    s.threads.emplace_back([&s] {
      SetFtzDaz();
      std::uint64_t seen = 0;
      for (;;) {
        {
          std::unique_lock<std::mutex> lock(s.mutex);
          s.wake.wait(lock, [&] { return s.stop || s.generation != seen; });
          if (s.stop) return;
          seen = s.generation;
        }
        s.Work();
        std::lock_guard<std::mutex> lock(s.mutex);
        if (--s.busy == 0) s.done.notify_one();
      }
    });
  }
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stop = true;
  }
  state_->wake.notify_all();
  for (std::thread& t : state_->threads) t.join();
}

void WorkerPool::Run(int tasks, const std::function<void(int)>& task) const {
  State& s = *state_;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    s.task = &task;
    s.tasks = tasks;
    s.next = 0;
    s.busy = threads_ - 1;
    ++s.generation;
  }
  s.wake.notify_all();
  SetFtzDaz();
  s.Work();
  std::unique_lock<std::mutex> lock(s.mutex);
  s.done.wait(lock, [&] { return s.busy == 0; });
}

std::vector<std::string> RenderOptions::Validate() const {
  std::vector<std::string> problems = profile.Validate();
  if (!(ambient >= 0.0 && ambient <= 1.0)) problems.push_back("ambient must be in [0, 1]");
  if (motion_blur_samples < 1 || motion_blur_samples > 16) problems.push_back("motion_blur_samples must be in [1, 16]");
  return problems;
}

RgbdFrame RenderedFrame::ToRgbdFrame() const {
  RgbdFrame frame;
  frame.t_ns = t_ns;
  frame.colour = colour;
  frame.depth = depth_aligned;
  frame.labels = labels_colour;
  return frame;
}

struct Renderer::Impl {
  const scenes::Scene& scene;
  RenderOptions options;
  RTCScene rtc = nullptr;
  CameraModel depth_cam, colour_cam;
  Pose T_depth_colour;
  std::vector<MipTexture> textures;
  // Per-pixel ray directions (z = 1) of both cameras, and the depth pixels' corner directions.
  std::vector<Eigen::Vector3d> depth_rays, colour_rays;
  std::unique_ptr<DepthAligner> aligner;
  mutable std::atomic<std::uint64_t> rays{0};

  static std::vector<Eigen::Vector3d> RayTable(const CameraModel& cam) {
    std::vector<Eigen::Vector3d> table(static_cast<size_t>(cam.width) * cam.height);
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) table[v * cam.width + u] = cam.Unproject(Eigen::Vector2d(u, v), 1.0);
    }
    return table;
  }
  const std::vector<Eigen::Vector3d>& RaysOf(const CameraModel& cam) const {
    return &cam == &depth_cam ? depth_rays : colour_rays;
  }

  Impl(const scenes::Scene& s, const RenderOptions& o, const EmbreeDevice& device) : scene(s), options(o) {
    const auto problems = o.Validate();
    if (!problems.empty()) throw InputError("render options", problems.front());
    const DepthImagerProfile& d = o.profile.depth;
    const ColourCameraProfile& c = o.profile.colour;
    depth_cam = CameraModel::Pinhole(d.width, d.height, d.fx, d.fy, d.cx, d.cy);
    colour_cam = CameraModel::Pinhole(c.width, c.height, c.fx, c.fy, c.cx, c.cy);
    T_depth_colour = Pose(Eigen::Quaterniond::Identity(), c.t_depth_colour);
    depth_rays = RayTable(depth_cam);
    colour_rays = RayTable(colour_cam);
    aligner = std::make_unique<DepthAligner>(depth_cam, colour_cam, T_depth_colour.Inverse());
    for (const scenes::Material& m : s.materials) textures.emplace_back(m);
    rtc = rtcNewScene(device.get());
    rtcSetSceneFlags(rtc, RTC_SCENE_FLAG_NONE);
    rtcSetSceneBuildQuality(rtc, RTC_BUILD_QUALITY_HIGH);
    for (size_t i = 0; i < s.meshes.size(); ++i) {
      const scenes::Mesh& mesh = s.meshes[i];
      RTCGeometry geometry = rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
          geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
      for (size_t k = 0; k < mesh.positions.size(); ++k) {
        for (int j = 0; j < 3; ++j) vertices[3 * k + j] = mesh.positions[k][j];
      }
      auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
          geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
      for (size_t k = 0; k < mesh.triangles.size(); ++k) {
        for (int j = 0; j < 3; ++j) indices[3 * k + j] = mesh.triangles[k][j];
      }
      rtcCommitGeometry(geometry);
      rtcAttachGeometryByID(rtc, geometry, static_cast<unsigned>(i));
      rtcReleaseGeometry(geometry);
    }
    rtcCommitScene(rtc);
  }
  ~Impl() { rtcReleaseScene(rtc); }

  // Casts the rays of one 8x8 tile of a camera, each pixel through its centre, in four
  // coherent 4x4 packets. pose_of_row gives the camera pose per image row.
  void CastTile(const CameraModel& cam, const std::vector<Pose>& pose_of_row, int tx, int ty,
                Hit* hits /* kTile*kTile */) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (int packet = 0; packet < 4; ++packet) {
      RTCRayHit16 rh;
      alignas(64) int valid[16];
      const int px = tx * kTile + (packet % 2) * 4, py = ty * kTile + (packet / 2) * 4;
      for (int k = 0; k < 16; ++k) {
        const int u = px + k % 4, v = py + k / 4;
        valid[k] = (u < cam.width && v < cam.height) ? -1 : 0;
        const Pose& T = pose_of_row[std::min(v, cam.height - 1)];
        // Direction with unit z in the camera: the hit distance is then the depth z.
        const Eigen::Vector3d& d_c = RaysOf(cam)[std::min(v, cam.height - 1) * cam.width + std::min(u, cam.width - 1)];
        const Eigen::Vector3d o = T.translation(), d = T.quaternion() * d_c;
        rh.ray.org_x[k] = static_cast<float>(o.x());
        rh.ray.org_y[k] = static_cast<float>(o.y());
        rh.ray.org_z[k] = static_cast<float>(o.z());
        rh.ray.dir_x[k] = static_cast<float>(d.x());
        rh.ray.dir_y[k] = static_cast<float>(d.y());
        rh.ray.dir_z[k] = static_cast<float>(d.z());
        rh.ray.tnear[k] = 0.0f;
        rh.ray.tfar[k] = std::numeric_limits<float>::infinity();
        rh.ray.time[k] = 0.0f;
        rh.ray.mask[k] = 0xFFFFFFFFu;  // Debian's Embree has ray masks on: -1 hits everything
        rh.ray.id[k] = k;
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, rtc, &context, &rh);
      for (int k = 0; k < 16; ++k) {
        const int lu = (packet % 2) * 4 + k % 4, lv = (packet / 2) * 4 + k / 4;
        Hit& h = hits[lv * kTile + lu];
        h = Hit{};
        if (!valid[k] || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
        h.t = rh.ray.tfar[k];
        h.mesh = static_cast<int>(rh.hit.geomID[k]);
        h.triangle = static_cast<int>(rh.hit.primID[k]);
        h.u = rh.hit.u[k];
        h.v = rh.hit.v[k];
      }
    }
    rays += 64;
  }

  // Occlusion of up to 16 segments from[k] -> to (one packet); blocked[k] is set for each.
  void OccludedPacket(const Eigen::Vector3d* from, const bool* active, int count,
                      const Eigen::Vector3d& to, bool* blocked) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    RTCRay16 ray;
    alignas(64) int valid[16];
    for (int k = 0; k < 16; ++k) {
      valid[k] = k < count && active[k] ? -1 : 0;
      const Eigen::Vector3d o = k < count ? from[k] : to;
      const Eigen::Vector3d d = to - o;
      const double length = std::max(d.norm(), 1e-9);
      ray.org_x[k] = static_cast<float>(o.x());
      ray.org_y[k] = static_cast<float>(o.y());
      ray.org_z[k] = static_cast<float>(o.z());
      ray.dir_x[k] = static_cast<float>(d.x());
      ray.dir_y[k] = static_cast<float>(d.y());
      ray.dir_z[k] = static_cast<float>(d.z());
      ray.tnear[k] = static_cast<float>(1e-3 / length);  // 1 mm off the surface
      ray.tfar[k] = 1.0f - 1e-4f;
      ray.time[k] = 0.0f;
      ray.mask[k] = 0xFFFFFFFFu;
      ray.id[k] = k;
      ray.flags[k] = 0;
    }
    rtcOccluded16(valid, rtc, &context, &ray);
    for (int k = 0; k < count; ++k) blocked[k] = active[k] && ray.tfar[k] < 0.0f;
    rays += count;
  }

  void Label(const Hit& h, PixelLabels& labels, int u, int v) const {
    if (h.mesh < 0) return;
    const scenes::SurfaceLabel& l = scene.meshes[h.mesh].label;
    labels.semantic(u, v) = l.semantic;
    labels.instance(u, v) = l.instance;
    labels.wall_index(u, v) = l.wall_index;
    labels.wall_face(u, v) = l.face;
  }

  static PixelLabels EmptyLabels(int w, int h) {
    return {Image<SemanticClass>(w, h, SemanticClass::kUnknown), Image<std::uint32_t>(w, h, 0),
            Image<std::int32_t>(w, h, -1), Image<std::int8_t>(w, h, 0)};
  }

  void RenderDepth(const Pose& T_w_d, std::uint64_t seed, RenderedFrame& f, const WorkerPool& pool) const {
    const DepthImagerProfile& p = options.profile.depth;
    const int W = depth_cam.width, H = depth_cam.height;
    f.depth = Image<float>(W, H, kNaN);
    f.depth_gt = Image<float>(W, H, kNaN);
    f.labels_depth = EmptyLabels(W, H);
    const std::vector<Pose> rows(H, T_w_d);
    const Eigen::Vector3d right_imager = T_w_d * Eigen::Vector3d(p.baseline_m, 0.0, 0.0);
    const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
    // One task per row of tiles, with one noise stream each: reproducible whatever the threads.
    pool.Run(tiles_y, [&](int ty) {
     Rng rng(seed ^ (0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(ty + 1)));
     for (int tx = 0; tx < tiles_x; ++tx) {
      Hit hits[kTile * kTile];
      CastTile(depth_cam, rows, tx, ty, hits);
      // The right imager must see each point: inside its image and not occluded.
      Eigen::Vector3d points_w[kTile * kTile];
      bool candidate[kTile * kTile], blocked[kTile * kTile];
      for (int k = 0; k < kTile * kTile; ++k) {
        const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
        candidate[k] = false;
        blocked[k] = true;
        const Hit& h = hits[k];
        if (u >= W || v >= H || h.mesh < 0) continue;
        const Eigen::Vector3d point_c = h.t * depth_rays[v * W + u];
        const auto uv_right = depth_cam.Project(point_c - Eigen::Vector3d(p.baseline_m, 0.0, 0.0));
        candidate[k] = uv_right && depth_cam.InImage(*uv_right);
        points_w[k] = T_w_d * point_c;
      }
      for (int k = 0; k < kTile * kTile; k += 16) {
        OccludedPacket(points_w + k, candidate + k, 16, right_imager, blocked + k);
      }
      for (int k = 0; k < kTile * kTile; ++k) {
        const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
        if (u >= W || v >= H) continue;
        const Hit& h = hits[k];
        if (h.mesh < 0) {
          MeasureDepth(p, 0.0, 0.0, 0.0, rng);  // keep the stream aligned
          continue;
        }
        f.depth_gt(u, v) = h.t;
        Label(h, f.labels_depth, u, v);
        const bool seen = candidate[k] && !blocked[k];
        const scenes::Material& m = scene.materials[scene.meshes[h.mesh].material];
        const float z = options.noise
                            ? MeasureDepth(p, h.t, m.ir_reflectance, m.specularity, rng)
                            : static_cast<float>(std::round(h.t / p.depth_unit_m) * p.depth_unit_m);
        if (seen) f.depth(u, v) = z;
      }
     }
    });
    if (options.flying_pixels && options.noise) AddFlyingPixels(f.depth, seed);
  }

  // At depth edges a stereo matcher mixes the two surfaces: some edge pixels land in between.
  static void AddFlyingPixels(Image<float>& depth, std::uint64_t seed) {
    Rng rng(seed ^ 0x5bd1e995ull);
    const Image<float> source = depth;
    for (int v = 1; v + 1 < depth.height(); ++v) {
      for (int u = 1; u + 1 < depth.width(); ++u) {
        const float z = source(u, v);
        if (std::isnan(z)) continue;
        const float right = source(u + 1, v), down = source(u, v + 1);
        const float other = !std::isnan(right) && std::abs(right - z) > 0.1f * z ? right
                            : !std::isnan(down) && std::abs(down - z) > 0.1f * z ? down
                                                                                 : kNaN;
        if (std::isnan(other)) continue;
        const double r = UniformUnit(rng);
        if (r < 0.5) depth(u, v) = static_cast<float>(z + (other - z) * UniformUnit(rng));
      }
    }
  }

  void RenderColour(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns,
                    std::uint64_t seed, RenderedFrame& f, const WorkerPool& pool) const {
    const ColourCameraProfile& p = options.profile.colour;
    const int W = colour_cam.width, H = colour_cam.height;
    // Rolling shutter: each row is exposed from its own start time. Motion blur: the exposure is
    // sampled at `samples` instants and the radiance averaged; labels and exact depth come from
    // the sample nearest the middle of the exposure.
    const int samples = options.motion_blur_samples;
    std::vector<std::vector<Pose>> rows(samples, std::vector<Pose>(H));
    for (int s = 0; s < samples; ++s) {
      const double within = samples == 1 ? 0.0 : p.exposure_s * (s + 0.5) / samples - 0.5 * p.exposure_s;
      for (int v = 0; v < H; ++v) {
        const std::int64_t row_ns =
            t_ns + static_cast<std::int64_t>(std::llround((p.rolling_shutter_s * v / H + within) * 1e9));
        rows[s][v] = T_w_depth_at(row_ns) * T_depth_colour;
      }
    }
    const int middle = samples / 2;
    f.T_w_colour = rows[middle][0];
    f.depth_aligned_gt = Image<float>(W, H, kNaN);
    f.labels_colour = EmptyLabels(W, H);
    Image<Eigen::Vector3f> radiance(W, H, Eigen::Vector3f::Zero());
    const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
    const float weight = 1.0f / static_cast<float>(samples);
    pool.Run(tiles_x * tiles_y, [&](int tile) {
      const int tx = tile % tiles_x, ty = tile / tiles_x;
      Hit hits[kTile * kTile];
      for (int s = 0; s < samples; ++s) {
        CastTile(colour_cam, rows[s], tx, ty, hits);
        for (int k = 0; k < kTile * kTile; ++k) {
          const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
          if (u >= W || v >= H) continue;
          const Hit& h = hits[k];
          if (h.mesh < 0) continue;
          if (s == middle) {
            f.depth_aligned_gt(u, v) = h.t;
            Label(h, f.labels_colour, u, v);
          }
          radiance(u, v) += weight * Shade(h, rows[s][v], colour_rays[v * W + u]);
        }
      }
    });
    // Auto-exposure to a mid-grey mean, vignetting, sensor noise, gamma, 8 bits.
    double sum = 0.0;
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) sum += radiance(u, v).mean();
    }
    const double gain = sum > 0.0 ? 0.18 * W * H / sum : 1.0;
    f.colour = Image<Rgb8>(W, H);
    // sRGB-like encoding through a table: 4096 linear steps are finer than 8-bit output.
    std::vector<double> encode(4097), slope(4097);
    for (int i = 0; i <= 4096; ++i) encode[i] = 255.0 * std::pow(i / 4096.0, 1.0 / 2.2);
    // d(encoded)/d(linear), floored where the curve is steepest so that black stays finite.
    for (int i = 0; i <= 4096; ++i) slope[i] = 255.0 / 2.2 * std::pow(std::max(i / 4096.0, 1e-3), 1.0 / 2.2 - 1.0);
    constexpr int kRowsPerTask = 16;
    pool.Run((H + kRowsPerTask - 1) / kRowsPerTask, [&](int task) {
      Rng rng(seed ^ (0xc2b2ae3d27d4eb4full * static_cast<std::uint64_t>(task + 1)));
      NormalPairs normal;
      for (int v = task * kRowsPerTask; v < std::min(H, (task + 1) * kRowsPerTask); ++v) {
        for (int u = 0; u < W; ++u) {
          const double x = (u - colour_cam.cx) / colour_cam.fx, y = (v - colour_cam.cy) / colour_cam.fy;
          const double cos2 = 1.0 / (1.0 + x * x + y * y);
          const double vignette = cos2 * cos2;
          std::uint8_t out[3];
          for (int c = 0; c < 3; ++c) {
            const double signal = std::min(1.0, gain * vignette * radiance(u, v)[c]);
            const int level = static_cast<int>(4096.0 * std::clamp(signal, 0.0, 1.0) + 0.5);
            double dn = encode[level];
            if (options.noise) {
              // Shot noise (Poisson, ~Gaussian: variance signal / full well, in linear units) and
              // read noise (in output digital numbers) are independent Gaussians: one draw with
              // their combined variance, the shot part carried through the encoding's slope.
              const double shot_dn = slope[level] * std::sqrt(std::max(signal, 0.0) / p.full_well_e);
              dn += std::sqrt(shot_dn * shot_dn + p.read_noise_dn * p.read_noise_dn) * normal.Next(rng);
            }
            out[c] = static_cast<std::uint8_t>(std::clamp(dn + 0.5, 0.0, 255.0));
          }
          f.colour(u, v) = {out[0], out[1], out[2]};
        }
      }
    });
  }

  Eigen::Vector3f Shade(const Hit& h, const Pose& T_w_c, const Eigen::Vector3d& ray_c) const {
    const scenes::Mesh& mesh = scene.meshes[h.mesh];
    const auto& tri = mesh.triangles[h.triangle];
    const float w0 = 1.0f - h.u - h.v;
    const Eigen::Vector2f uv = w0 * mesh.uvs[tri[0]] + h.u * mesh.uvs[tri[1]] + h.v * mesh.uvs[tri[2]];
    const Eigen::Vector3d n = mesh.normals[tri[0]].cast<double>();
    const Eigen::Vector3d ray_w = T_w_c.quaternion() * ray_c;
    const Eigen::Vector3d point = T_w_c.translation() + h.t * ray_w;
    const double cos_view = std::max(0.05, std::abs(n.dot(ray_w.normalized())));
    const double footprint = h.t * ray_c.norm() / (colour_cam.fx * cos_view);
    const Eigen::Vector3f albedo = textures[mesh.material].Sample(uv.x(), uv.y(), footprint);
    double light = options.ambient;
    const Eigen::Vector3d facing = n.dot(ray_w) < 0.0 ? n : Eigen::Vector3d(-n);
    for (const scenes::Light& l : scene.lights) {
      if (l.kind == scenes::Light::Kind::kDirectional) continue;  // daylight needs windows and shadows
      const Eigen::Vector3d to_light = l.position - point;
      const double r2 = std::max(0.25, to_light.squaredNorm());
      light += (1.0 - options.ambient) * 0.01 * l.intensity * std::max(0.0, facing.dot(to_light.normalized())) / r2;
    }
    return albedo * static_cast<float>(light);
  }
};

Renderer::Renderer(const scenes::Scene& scene, const RenderOptions& options, const EmbreeDevice& device,
                   const WorkerPool& pool)
    : impl_(std::make_unique<Impl>(scene, options, device)) {
  pool_ = &pool;
}
Renderer::~Renderer() = default;

CameraModel Renderer::depth_camera() const { return impl_->depth_cam; }
CameraModel Renderer::colour_camera() const { return impl_->colour_cam; }
const RenderOptions& Renderer::options() const { return impl_->options; }
std::uint64_t Renderer::last_ray_count() const { return impl_->rays.load(); }

std::uint64_t Renderer::TraceOnly(const Pose& T_w_d) const {
  impl_->rays = 0;
  const Impl& im = *impl_;
  const CameraModel& dc = im.depth_cam;
  const std::vector<Pose> depth_rows(dc.height, T_w_d);
  const Eigen::Vector3d right = T_w_d * Eigen::Vector3d(im.options.profile.depth.baseline_m, 0, 0);
  const int dtx = (dc.width + kTile - 1) / kTile, dty = (dc.height + kTile - 1) / kTile;
  pool_->Run(dtx * dty, [&](int tile) {
    Hit hits[kTile * kTile];
    im.CastTile(dc, depth_rows, tile % dtx, tile / dtx, hits);
    Eigen::Vector3d points[kTile * kTile];
    bool active[kTile * kTile], blocked[kTile * kTile];
    for (int k = 0; k < kTile * kTile; ++k) {
      active[k] = hits[k].mesh >= 0;
      const int u = std::min((tile % dtx) * kTile + k % kTile, dc.width - 1);
      const int v = std::min((tile / dtx) * kTile + k / kTile, dc.height - 1);
      points[k] = T_w_d * (hits[k].t * im.depth_rays[v * dc.width + u]);
    }
    for (int k = 0; k < kTile * kTile; k += 16) im.OccludedPacket(points + k, active + k, 16, right, blocked + k);
  });
  const CameraModel& cc = im.colour_cam;
  const std::vector<Pose> colour_rows(cc.height, T_w_d * im.T_depth_colour);
  const int ctx = (cc.width + kTile - 1) / kTile, cty = (cc.height + kTile - 1) / kTile;
  pool_->Run(ctx * cty, [&](int tile) {
    Hit hits[kTile * kTile];
    im.CastTile(cc, colour_rows, tile % ctx, tile / ctx, hits);
  });
  return impl_->rays.load();
}

RenderedFrame Renderer::Render(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns,
                               std::uint64_t noise_seed) const {
  impl_->rays = 0;
  RenderedFrame f;
  f.t_ns = t_ns;
  f.T_w_depth = T_w_depth_at(t_ns);
  impl_->RenderDepth(f.T_w_depth, noise_seed, f, *pool_);
  f.depth_aligned = impl_->aligner->Align(f.depth, pool_);
  impl_->RenderColour(T_w_depth_at, t_ns, noise_seed, f, *pool_);
  return f;
}

}  // namespace bimslam::sim

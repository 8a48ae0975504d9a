#include "bimslam/sim/renderer.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

#include "bimslam/core/input_error.h"
#include "bimslam/core/random.h"
#include "bimslam/scenes/materials.h"
#include "bimslam/sim/depth_alignment.h"
#include "bimslam/sim/depth_model.h"
#include "bimslam/sim/noise_stream.h"

// The renderer's vectorised kernels are built for SSE2 (the x86-64 baseline) and AVX2 and chosen
// at run time. Both clones do the same IEEE operations lane by lane (no FMA contraction, see
// sim/CMakeLists.txt), so frames are bit-identical whichever runs.
#define BIMSLAM_KERNEL __attribute__((target_clones("avx2", "default")))

namespace bimslam::sim {
namespace {

constexpr int kTile = 8;
constexpr int kTilePixels = kTile * kTile;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Noise streams of a frame (see noise_stream.h): one key per stream and image row.
enum NoiseStream : std::uint32_t { kDepthNoise = 1, kDepthDropout = 2, kFlyingPixels = 3, kColourNoise = 4 };

// Flush denormals to zero in the rendering threads, as Embree recommends.
void SetFtzDaz() {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

// u - floor(u) for any float (large values have no fraction left).
inline float Frac(float u) {
  if (!(std::fabs(u) < 8388608.0f)) return 0.0f;
  const float i = static_cast<float>(static_cast<int>(u));
  return u - (u < i ? i - 1.0f : i);
}

// floor(x) for |x| < 2^31.
inline int FloorSmall(float x) {
  const int i = static_cast<int>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

// Linear RGB and a pad: one aligned SSE load per texel.
struct alignas(16) Texel {
  float r, g, b, pad;
};

// A material's textures (its variants, Material::textures) with box-filtered mip levels, in
// linear [0, 1] RGB: each variant's levels in one run of `texels`, the variants one after the
// other, variant_stride texels apart.
struct MipTexture {
  static constexpr int kMaxLevels = 32;
  std::vector<Texel> texels;
  int offsets[kMaxLevels] = {}, sizes[kMaxLevels] = {};
  int levels = 0;
  int log2_size = 0;          // of level 0, when power_of_two
  bool power_of_two = false;  // every level's size: wrap by masks
  int variant_mask = 0;       // variants - 1
  int variant_stride = 0;
  float inv_texel_m = 200.0f;

  explicit MipTexture(const scenes::Material& m) : inv_texel_m(static_cast<float>(1.0 / m.texel_size_m)) {
    if (const std::string problem = scenes::TexturesProblem(m); !problem.empty()) {
      throw std::invalid_argument("material '" + m.name + "': " + problem);
    }
    const size_t variants = m.textures.size();
    const int n = m.textures.front().width();
    power_of_two = n > 0 && (n & (n - 1)) == 0;
    while ((1 << log2_size) < n) ++log2_size;
    variant_mask = static_cast<int>(variants) - 1;
    for (size_t variant = 0; variant < variants; ++variant) {
      AddPyramid(m.textures[variant], variant == 0);
      if (variant == 0) variant_stride = static_cast<int>(texels.size());
    }
  }

 private:
  void AddPyramid(const Image<Rgb8>& texture, bool first) {
    const int n = texture.width();
    std::vector<Texel> level(static_cast<size_t>(n) * n);
    for (int v = 0; v < n; ++v) {
      for (int u = 0; u < n; ++u) {
        const Rgb8& p = texture(u, v);
        level[v * n + u] = {std::pow(p.r / 255.0f, 2.2f), std::pow(p.g / 255.0f, 2.2f), std::pow(p.b / 255.0f, 2.2f),
                            0.0f};
      }
    }
    const size_t base = texels.size();
    for (int l = 0, size = n; l < kMaxLevels; size /= 2, ++l) {
      if (first) {
        offsets[l] = static_cast<int>(texels.size() - base);
        sizes[l] = size;
        ++levels;
      }
      texels.insert(texels.end(), level.begin(), level.end());
      if (size <= 1) break;
      const int s = size / 2;
      std::vector<Texel> next(static_cast<size_t>(s) * s);
      for (int v = 0; v < s; ++v) {
        for (int u = 0; u < s; ++u) {
          const Texel& a = level[2 * v * size + 2 * u];
          const Texel& b = level[2 * v * size + 2 * u + 1];
          const Texel& c = level[(2 * v + 1) * size + 2 * u];
          const Texel& d = level[(2 * v + 1) * size + 2 * u + 1];
          next[v * s + u] = {0.25f * (a.r + b.r + c.r + d.r), 0.25f * (a.g + b.g + c.g + d.g),
                             0.25f * (a.b + b.b + c.b + d.b), 0.0f};
        }
      }
      level.swap(next);
    }
  }

 public:
  // Bilinear lookup (wrapping) at uv in texture repeats, on the level whose texel matches a
  // footprint of `ratio` texels (footprint / texel size): floor(log2(ratio)), clamped to the
  // levels. The result's lanes are R, G, B and 0.
  __m128 Sample(float u, float v, float ratio) const {
    ratio = std::max(1.0f, ratio);
    std::uint32_t bits;
    std::memcpy(&bits, &ratio, sizeof bits);
    const int level = std::min(static_cast<int>(bits >> 23) - 127, levels - 1);
    const int n = sizes[level];
    int x0, y0, x1, y1, cell_u, cell_v;
    float fx, fy;
    const float un = u * n, vn = v * n;
    if (power_of_two && std::fabs(un) < 4194304.0f && std::fabs(vn) < 4194304.0f) {
      // u * n and the half-texel shift are exact here, so this is the same position as
      // frac(u) * n - 0.5; the masks wrap (also -1 to n - 1), and the cell is the one of the
      // texel (x0, y0).
      const float x = un - 0.5f, y = vn - 0.5f;
      const int xi = FloorSmall(x), yi = FloorSmall(y);
      fx = x - xi;
      fy = y - yi;
      x0 = xi & (n - 1);
      y0 = yi & (n - 1);
      x1 = (xi + 1) & (n - 1);
      y1 = (yi + 1) & (n - 1);
      cell_u = xi >> (log2_size - level);
      cell_v = yi >> (log2_size - level);
    } else {
      cell_u = static_cast<int>(std::floor(u));
      cell_v = static_cast<int>(std::floor(v));
      const float x = Frac(u) * n - 0.5f, y = Frac(v) * n - 0.5f;
      x0 = FloorSmall(x);
      y0 = FloorSmall(y);
      fx = x - x0;
      fy = y - y0;
      x1 = x0 + 1;
      y1 = y0 + 1;
      x0 = x0 < 0 ? x0 + n : x0;
      y0 = y0 < 0 ? y0 + n : y0;
      x1 = x1 >= n ? x1 - n : x1;
      y1 = y1 >= n ? y1 - n : y1;
    }
    const int variant = static_cast<int>(scenes::TextureCellHash(cell_u, cell_v)) & variant_mask;
    return Blend(texels.data() + variant * variant_stride + offsets[level], n, x0, y0, x1, y1, fx, fy);
  }

  // The bilinear blend of texels (x0, y0) .. (x1, y1) of a level of size n starting at t.
  static __m128 Blend(const Texel* t, int n, int x0, int y0, int x1, int y1, float fx, float fy) {
    const __m128 a = _mm_load_ps(&t[y0 * n + x0].r), b = _mm_load_ps(&t[y0 * n + x1].r);
    const __m128 c = _mm_load_ps(&t[y1 * n + x0].r), d = _mm_load_ps(&t[y1 * n + x1].r);
    const __m128 wx = _mm_set1_ps(fx), wy = _mm_set1_ps(fy), one = _mm_set1_ps(1.0f);
    const __m128 ix = _mm_sub_ps(one, wx), iy = _mm_sub_ps(one, wy);
    // (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d), lane by lane.
    const __m128 top = _mm_add_ps(_mm_mul_ps(ix, a), _mm_mul_ps(wx, b));
    const __m128 bottom = _mm_add_ps(_mm_mul_ps(ix, c), _mm_mul_ps(wx, d));
    return _mm_add_ps(_mm_mul_ps(iy, top), _mm_mul_ps(wy, bottom));
  }
};

// A camera's pose for one image row, in single precision for building rays.
struct RowPose {
  float r[9];  // rotation, row-major
  float o[3];  // centre
  static RowPose Of(const Pose& T) {
    RowPose p;
    const Eigen::Matrix3d R = T.rotation();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) p.r[3 * i + j] = static_cast<float>(R(i, j));
      p.o[i] = static_cast<float>(T.translation()[i]);
    }
    return p;
  }
};

// The primary rays of one 8x8 tile and what they hit, structure of arrays, pixel k at
// (tx * 8 + k % 8, ty * 8 + k / 8).
struct TileHits {
  alignas(64) float dx[kTilePixels], dy[kTilePixels], dz[kTilePixels];  // world direction, camera z = 1
  alignas(64) float t[kTilePixels];                                     // along the ray: camera z
  alignas(64) float bu[kTilePixels], bv[kTilePixels];
  alignas(64) int mesh[kTilePixels];  // -1: nothing (or outside the image)
  alignas(64) int triangle[kTilePixels];
};

// What shading needs of a mesh, flat.
struct MeshInfo {
  scenes::SurfaceLabel label;
  const MipTexture* texture;
  const Eigen::Vector3f* normals;
  const Eigen::Vector2f* uvs;
  const std::array<std::uint32_t, 3>* triangles;
  double ir_reflectance, specularity;
};

template <typename T>
void EnsureSize(Image<T>& image, int width, int height) {
  if (image.width() != width || image.height() != height) image = Image<T>(width, height);
}

void EnsureSize(PixelLabels& labels, int width, int height) {
  EnsureSize(labels.semantic, width, height);
  EnsureSize(labels.instance, width, height);
  EnsureSize(labels.wall_index, width, height);
  EnsureSize(labels.wall_face, width, height);
}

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
  std::vector<MeshInfo> meshes;
  // Point lights (structure of arrays) with their factor (1 - ambient) * 0.01 * intensity.
  std::vector<float> light_x, light_y, light_z, light_k;
  // Pinhole ray directions (z = 1): (ray_x[u], ray_y[v], 1), for both cameras.
  std::vector<double> depth_ray_x, depth_ray_y, colour_ray_x, colour_ray_y;
  std::vector<float> depth_ray_xf, depth_ray_yf, colour_ray_xf, colour_ray_yf;  // the same, rounded
  // Squared normalised colour coordinates: y per row, x per row entry (3 per pixel: R, G, B).
  std::vector<float> vignette_x2_rgb, vignette_y2;
  // sRGB-like encoding through a table: 4096 linear steps are finer than 8-bit output; and
  // d(encoded)/d(linear), floored where the curve is steepest so that black stays finite.
  std::vector<float> encode, slope;
  std::unique_ptr<DepthAligner> aligner;
  std::atomic<std::uint64_t> rays{0};  // cast for the last frame

  // Work space reused between frames (Render holds the mutex).
  std::mutex frame_mutex;
  Image<float> raw_depth;  // before flying pixels
  Image<float> radiance;   // linear RGB, 3 floats per pixel
  std::vector<RowPose> depth_rows, colour_rows;
  std::vector<double> tile_sums;

  static std::vector<double> Axis(int n, double c, double f) {
    std::vector<double> axis(n);
    for (int i = 0; i < n; ++i) axis[i] = (i - c) / f;
    return axis;
  }

  Impl(const scenes::Scene& s, const RenderOptions& o, const EmbreeDevice& device) : scene(s), options(o) {
    const auto problems = o.Validate();
    if (!problems.empty()) throw InputError("render options", problems.front());
    const DepthImagerProfile& d = o.profile.depth;
    const ColourCameraProfile& c = o.profile.colour;
    depth_cam = CameraModel::Pinhole(d.width, d.height, d.fx, d.fy, d.cx, d.cy);
    colour_cam = CameraModel::Pinhole(c.width, c.height, c.fx, c.fy, c.cx, c.cy);
    T_depth_colour = Pose(Eigen::Quaterniond::Identity(), c.t_depth_colour);
    // Pinhole cameras: Unproject((u, v), 1) is exactly ((u - cx) / fx, (v - cy) / fy, 1).
    depth_ray_x = Axis(depth_cam.width, depth_cam.cx, depth_cam.fx);
    depth_ray_y = Axis(depth_cam.height, depth_cam.cy, depth_cam.fy);
    colour_ray_x = Axis(colour_cam.width, colour_cam.cx, colour_cam.fx);
    colour_ray_y = Axis(colour_cam.height, colour_cam.cy, colour_cam.fy);
    depth_ray_xf.assign(depth_ray_x.begin(), depth_ray_x.end());
    depth_ray_yf.assign(depth_ray_y.begin(), depth_ray_y.end());
    colour_ray_xf.assign(colour_ray_x.begin(), colour_ray_x.end());
    colour_ray_yf.assign(colour_ray_y.begin(), colour_ray_y.end());
    for (double x : colour_ray_x) vignette_x2_rgb.insert(vignette_x2_rgb.end(), 3, static_cast<float>(x * x));
    for (double y : colour_ray_y) vignette_y2.push_back(static_cast<float>(y * y));
    encode.resize(4097);
    slope.resize(4097);
    for (int i = 0; i <= 4096; ++i) {
      encode[i] = static_cast<float>(255.0 * std::pow(i / 4096.0, 1.0 / 2.2));
      slope[i] = static_cast<float>(255.0 / 2.2 * std::pow(std::max(i / 4096.0, 1e-3), 1.0 / 2.2 - 1.0));
    }
    aligner = std::make_unique<DepthAligner>(depth_cam, colour_cam, T_depth_colour.Inverse());
    textures.reserve(s.materials.size());
    for (const scenes::Material& m : s.materials) textures.emplace_back(m);
    for (const scenes::Mesh& mesh : s.meshes) {
      const scenes::Material& m = s.materials[mesh.material];
      meshes.push_back({mesh.label, &textures[mesh.material], mesh.normals.data(), mesh.uvs.data(),
                        mesh.triangles.data(), m.ir_reflectance, m.specularity});
    }
    for (const scenes::Light& l : s.lights) {
      if (l.kind == scenes::Light::Kind::kDirectional) continue;  // daylight needs windows and shadows
      light_x.push_back(static_cast<float>(l.position.x()));
      light_y.push_back(static_cast<float>(l.position.y()));
      light_z.push_back(static_cast<float>(l.position.z()));
      light_k.push_back(static_cast<float>((1.0 - options.ambient) * 0.01 * l.intensity));
    }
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
  // coherent packets of two rows (rtcIntersect16). rows gives the camera pose per image row;
  // ray_x, ray_y the camera's directions. Returns the number of rays cast.
  BIMSLAM_KERNEL int CastTile(const CameraModel& cam, const RowPose* rows, const float* ray_x, const float* ray_y,
                              int tx, int ty, TileHits& out) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    const int W = cam.width, H = cam.height, u0 = tx * kTile, v0 = ty * kTile;
    // Directions with unit z in the camera (the hit distance is then the depth z), row by row.
    float xs[kTile];
    for (int c = 0; c < kTile; ++c) xs[c] = ray_x[std::min(u0 + c, W - 1)];
    for (int r = 0; r < kTile; ++r) {
      const RowPose& T = rows[std::min(v0 + r, H - 1)];
      const float y = ray_y[std::min(v0 + r, H - 1)];
      const float r0 = T.r[0], r3 = T.r[3], r6 = T.r[6];
      const float ry0 = T.r[1] * y, ry1 = T.r[4] * y, ry2 = T.r[7] * y, r2 = T.r[2], r5 = T.r[5], r8 = T.r[8];
      for (int c = 0; c < kTile; ++c) {
        out.dx[r * kTile + c] = r0 * xs[c] + ry0 + r2;
        out.dy[r * kTile + c] = r3 * xs[c] + ry1 + r5;
        out.dz[r * kTile + c] = r6 * xs[c] + ry2 + r8;
      }
    }
    int cast = 0;
    for (int packet = 0; packet < 4; ++packet) {
      RTCRayHit16 rh;
      alignas(64) int valid[16];
      const int first = 16 * packet;  // pixels first .. first + 15: rows 2 packet, 2 packet + 1
      for (int k = 0; k < 16; ++k) {
        const int v = v0 + 2 * packet + k / kTile, u = u0 + k % kTile;
        valid[k] = (u < W && v < H) ? -1 : 0;
        const RowPose& T = rows[std::min(v, H - 1)];
        rh.ray.org_x[k] = T.o[0];
        rh.ray.org_y[k] = T.o[1];
        rh.ray.org_z[k] = T.o[2];
      }
      for (int k = 0; k < 16; ++k) {
        cast += valid[k] & 1;
        rh.ray.dir_x[k] = out.dx[first + k];
        rh.ray.dir_y[k] = out.dy[first + k];
        rh.ray.dir_z[k] = out.dz[first + k];
        rh.ray.tnear[k] = 0.0f;
        rh.ray.tfar[k] = std::numeric_limits<float>::infinity();
        rh.ray.time[k] = 0.0f;
        rh.ray.mask[k] = 0xFFFFFFFFu;  // Debian's Embree has ray masks on: -1 hits everything
        rh.ray.id[k] = static_cast<unsigned>(k);
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, rtc, &context, &rh);
      for (int k = 0; k < 16; ++k) {
        const bool hit = valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
        out.t[first + k] = hit ? rh.ray.tfar[k] : std::numeric_limits<float>::infinity();
        out.mesh[first + k] = hit ? static_cast<int>(rh.hit.geomID[k]) : -1;
        out.triangle[first + k] = hit ? static_cast<int>(rh.hit.primID[k]) : -1;
        out.bu[first + k] = hit ? rh.hit.u[k] : 0.0f;
        out.bv[first + k] = hit ? rh.hit.v[k] : 0.0f;
      }
    }
    return cast;
  }

  // Occlusion of up to 16 segments from (x, y, z)[k] -> to (one packet); blocked[k] is set for
  // each active one. Returns the number of rays cast.
  BIMSLAM_KERNEL int OccludedPacket(const float* x, const float* y, const float* z, const bool* active, const float* to,
                                    bool* blocked) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    RTCRay16 ray;
    alignas(64) int valid[16];
    int cast = 0;
    for (int k = 0; k < 16; ++k) {
      valid[k] = active[k] ? -1 : 0;
      cast += active[k];
      const float ox = active[k] ? x[k] : to[0], oy = active[k] ? y[k] : to[1], oz = active[k] ? z[k] : to[2];
      const float dx = to[0] - ox, dy = to[1] - oy, dz = to[2] - oz;
      const float length = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), 1e-9f);
      ray.org_x[k] = ox;
      ray.org_y[k] = oy;
      ray.org_z[k] = oz;
      ray.dir_x[k] = dx;
      ray.dir_y[k] = dy;
      ray.dir_z[k] = dz;
      ray.tnear[k] = 1e-3f / length;  // 1 mm off the surface
      ray.tfar[k] = 1.0f - 1e-4f;
      ray.time[k] = 0.0f;
      ray.mask[k] = 0xFFFFFFFFu;
      ray.id[k] = k;
      ray.flags[k] = 0;
    }
    rtcOccluded16(valid, rtc, &context, &ray);
    for (int k = 0; k < 16; ++k) blocked[k] = active[k] && ray.tfar[k] < 0.0f;
    return cast;
  }

  void WriteLabel(int mesh, PixelLabels& labels, size_t index) const {
    static const scenes::SurfaceLabel kNone{SemanticClass::kUnknown, 0, -1, 0};
    const scenes::SurfaceLabel& l = mesh >= 0 ? meshes[mesh].label : kNone;
    labels.semantic.data()[index] = l.semantic;
    labels.instance.data()[index] = l.instance;
    labels.wall_index.data()[index] = l.wall_index;
    labels.wall_face.data()[index] = l.face;
  }

  // The right imager's visibility rays for the hits of one depth tile; seen[k] tells whether
  // the right imager sees pixel k's point (inside its image and unoccluded).
  BIMSLAM_KERNEL int RightImagerSees(const TileHits& hits, const RowPose& T, int tx, int ty, const float* right,
                                     bool* seen) const {
    const DepthImagerProfile& p = options.profile.depth;
    const int W = depth_cam.width, H = depth_cam.height;
    alignas(64) float px[kTilePixels], py[kTilePixels], pz[kTilePixels];
    bool candidate[kTilePixels];
    const double fx = depth_cam.fx, fy = depth_cam.fy, cx = depth_cam.cx, cy = depth_cam.cy, b = p.baseline_m;
    double ray_xs[kTile];
    for (int c = 0; c < kTile; ++c) ray_xs[c] = depth_ray_x[std::min(tx * kTile + c, W - 1)];
    for (int r = 0; r < kTile; ++r) {
      const int v = std::min(ty * kTile + r, H - 1);
      const double ray_y = depth_ray_y[v];
      for (int c = 0; c < kTile; ++c) {
        // Branch-free (misses have t = inf and are masked by their mesh), so this vectorises.
        const int k = r * kTile + c;
        const double ray_x = ray_xs[c];
        // The point in the depth camera is t * (x, y, 1); the right imager is b along x.
        const double t = hits.t[k];
        const double x = t * ray_x - b, y = t * ray_y;
        const double ur = fx * (x / t) + cx, vr = fy * (y / t) + cy;
        candidate[k] = (hits.mesh[k] >= 0) & (t > 0.0) & (ur >= -0.5) & (vr >= -0.5) & (ur < W - 0.5) & (vr < H - 0.5);
        px[k] = T.o[0] + hits.t[k] * hits.dx[k];
        py[k] = T.o[1] + hits.t[k] * hits.dy[k];
        pz[k] = T.o[2] + hits.t[k] * hits.dz[k];
      }
    }
    bool blocked[kTilePixels];
    int cast = 0;
    for (int k = 0; k < kTilePixels; k += 16)
      cast += OccludedPacket(px + k, py + k, pz + k, candidate + k, right, blocked + k);
    for (int k = 0; k < kTilePixels; ++k) seen[k] = candidate[k] && !blocked[k];
    return cast;
  }

  // The depth physics (depth_model.h) of a tile's pixels, in a loop that vectorises.
  BIMSLAM_KERNEL void MeasureTile(const double* z_true, const double* ir, const double* spec, const double* dn,
                                  const double* drop, float* z_measured) const {
    const DepthImagerProfile& p = options.profile.depth;
    if (options.noise) {
      for (int k = 0; k < kTilePixels; ++k)
        z_measured[k] = MeasureDepthWith(p, z_true[k], ir[k], spec[k], dn[k], drop[k]);
    } else {
      for (int k = 0; k < kTilePixels; ++k) {
        z_measured[k] = static_cast<float>(RoundNonNegative(z_true[k] / p.depth_unit_m) * p.depth_unit_m);
      }
    }
  }

  std::uint64_t RenderDepth(const Pose& T_w_d, std::uint64_t seed, RenderedFrame& f, const WorkerPool& pool) {
    const DepthImagerProfile& p = options.profile.depth;
    const int W = depth_cam.width, H = depth_cam.height;
    EnsureSize(f.depth, W, H);
    EnsureSize(f.depth_gt, W, H);
    EnsureSize(f.labels_depth, W, H);
    const bool flying = options.flying_pixels && options.noise;
    if (flying) EnsureSize(raw_depth, W, H);
    Image<float>& measured = flying ? raw_depth : f.depth;
    depth_rows.assign(H, RowPose::Of(T_w_d));
    const Eigen::Vector3d right_w = T_w_d * Eigen::Vector3d(p.baseline_m, 0.0, 0.0);
    const float right[3] = {static_cast<float>(right_w.x()), static_cast<float>(right_w.y()),
                            static_cast<float>(right_w.z())};
    const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
    std::atomic<std::uint64_t> cast_total{0};
    pool.Run(tiles_y, [&](int ty) {
      // The disparity noise of this band of rows (one stream per row, pairs along it).
      const int v_begin = ty * kTile, rows_here = std::min(kTile, H - v_begin);
      const int pairs = (W + 1) / 2;
      std::vector<float> disparity_noise(options.noise ? static_cast<size_t>(2 * pairs) * kTile : 0);
      for (int r = 0; options.noise && r < rows_here; ++r) {
        noise::NormalPairs(noise::RowKey(seed, kDepthNoise, v_begin + r), 0, pairs,
                           disparity_noise.data() + 2 * pairs * r);
      }
      std::uint64_t drop_keys[kTile];
      for (int r = 0; r < kTile; ++r) drop_keys[r] = noise::RowKey(seed, kDepthDropout, v_begin + r);
      std::uint64_t cast = 0;
      TileHits hits;
      bool seen[kTilePixels];
      for (int tx = 0; tx < tiles_x; ++tx) {
        cast += CastTile(depth_cam, depth_rows.data(), depth_ray_xf.data(), depth_ray_yf.data(), tx, ty, hits);
        cast += RightImagerSees(hits, depth_rows[0], tx, ty, right, seen);
        // Gather per pixel, then the physics over the whole tile (a loop that vectorises).
        alignas(64) double z_true[kTilePixels], ir[kTilePixels], spec[kTilePixels], dn[kTilePixels], drop[kTilePixels];
        alignas(64) float z_measured[kTilePixels];
        for (int k = 0; k < kTilePixels; ++k) {
          const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
          const int mesh = hits.mesh[k];
          z_true[k] = mesh >= 0 ? hits.t[k] : 0.0;
          const MeshInfo* m = mesh >= 0 ? &meshes[mesh] : nullptr;
          ir[k] = m ? m->ir_reflectance : 0.0;
          spec[k] = m ? m->specularity : 1.0;
          // The dropout draw only where dropout is possible (the draws are per pixel, so
          // skipping one shifts nothing).
          drop[k] = options.noise && u < W && v < H && DropoutProbability(p, z_true[k]) > 0.0
                        ? noise::UniformUnit(noise::Bits(drop_keys[v - v_begin], u))
                        : 1.0;
          dn[k] = options.noise && u < W && v < H ? disparity_noise[2 * pairs * (v - v_begin) + u] : 0.0;
        }
        MeasureTile(z_true, ir, spec, dn, drop, z_measured);
        for (int k = 0; k < kTilePixels; ++k) {
          const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
          if (u >= W || v >= H) continue;
          const size_t index = static_cast<size_t>(v) * W + u;
          const int mesh = hits.mesh[k];
          WriteLabel(mesh, f.labels_depth, index);
          f.depth_gt.data()[index] = mesh >= 0 ? hits.t[k] : kNaN;
          measured.data()[index] = mesh >= 0 && seen[k] ? z_measured[k] : kNaN;
        }
      }
      cast_total += cast;
    });
    if (flying) AddFlyingPixels(raw_depth, f.depth, seed, pool);
    return cast_total.load();
  }

  // At depth edges a stereo matcher mixes the two surfaces: some edge pixels land in between.
  static void AddFlyingPixels(const Image<float>& source, Image<float>& depth, std::uint64_t seed,
                              const WorkerPool& pool) {
    const int W = source.width(), H = source.height();
    constexpr int kRowsPerTask = 16;
    pool.Run((H + kRowsPerTask - 1) / kRowsPerTask, [&](int task) {
      for (int v = task * kRowsPerTask; v < std::min(H, (task + 1) * kRowsPerTask); ++v) {
        const float* in = source.row(v);
        float* out = depth.row(v);
        std::copy(in, in + W, out);
        if (v == 0 || v + 1 >= H) continue;
        const float* below = source.row(v + 1);
        const std::uint64_t key = noise::RowKey(seed, kFlyingPixels, v);
        for (int u = 1; u + 1 < W; ++u) {
          const float z = in[u];
          if (std::isnan(z)) continue;
          const float right = in[u + 1], down = below[u];
          const float other = !std::isnan(right) && std::abs(right - z) > 0.1f * z ? right
                              : !std::isnan(down) && std::abs(down - z) > 0.1f * z ? down
                                                                                   : kNaN;
          if (std::isnan(other)) continue;
          if (noise::UniformUnit(noise::Bits(key, 2 * u)) < 0.5) {
            out[u] = static_cast<float>(z + (other - z) * noise::UniformUnit(noise::Bits(key, 2 * u + 1)));
          }
        }
      }
    });
  }

  // Shades the hits of one colour tile into rgb (4 floats per pixel, R, G, B, 0; 0 where
  // nothing is hit).
  BIMSLAM_KERNEL void ShadeTile(const TileHits& hits, const RowPose* rows, int ty, float* rgb) const {
    alignas(64) float uvx[kTilePixels], uvy[kTilePixels], inv_texel[kTilePixels];
    alignas(64) float nx[kTilePixels], ny[kTilePixels], nz[kTilePixels], ratio[kTilePixels];
    alignas(64) float px[kTilePixels], py[kTilePixels], pz[kTilePixels], light[kTilePixels];
    const MipTexture* texture[kTilePixels];
    alignas(64) int top_level[kTilePixels], size0[kTilePixels], log2_size0[kTilePixels], pow2[kTilePixels],
        variant_mask[kTilePixels];
    // What the hit surfaces are: texture coordinates and the flat normal.
    for (int k = 0; k < kTilePixels; ++k) {
      const int mesh = hits.mesh[k];
      if (mesh < 0) {
        uvx[k] = uvy[k] = inv_texel[k] = 0.0f;
        nx[k] = ny[k] = nz[k] = 0.0f;
        texture[k] = nullptr;
        top_level[k] = 0;
        size0[k] = 1;
        log2_size0[k] = 0;
        pow2[k] = 0;
        variant_mask[k] = 0;
        continue;
      }
      const MeshInfo& m = meshes[mesh];
      const auto& tri = m.triangles[hits.triangle[k]];
      const float w0 = 1.0f - hits.bu[k] - hits.bv[k];
      const Eigen::Vector2f uv = w0 * m.uvs[tri[0]] + hits.bu[k] * m.uvs[tri[1]] + hits.bv[k] * m.uvs[tri[2]];
      uvx[k] = uv.x();
      uvy[k] = uv.y();
      const Eigen::Vector3f& n = m.normals[tri[0]];
      nx[k] = n.x();
      ny[k] = n.y();
      nz[k] = n.z();
      texture[k] = m.texture;
      inv_texel[k] = m.texture->inv_texel_m;
      top_level[k] = m.texture->levels - 1;
      size0[k] = m.texture->sizes[0];
      log2_size0[k] = m.texture->log2_size;
      pow2[k] = m.texture->power_of_two ? 1 : 0;
      variant_mask[k] = m.texture->variant_mask;
    }
    // The view: footprint in texels, the point, and the face towards the camera (vectorised).
    const float fx = static_cast<float>(colour_cam.fx);
    for (int k = 0; k < kTilePixels; ++k) {
      const float rx = hits.dx[k], ry = hits.dy[k], rz = hits.dz[k], t = hits.mesh[k] >= 0 ? hits.t[k] : 0.0f;
      const float n_dot_ray = nx[k] * rx + ny[k] * ry + nz[k] * rz;
      const float ray_norm = std::sqrt(rx * rx + ry * ry + rz * rz);
      const float cos_view = std::max(0.05f, std::abs(n_dot_ray) / ray_norm);
      const float footprint = t * ray_norm / (fx * cos_view);
      ratio[k] = footprint * inv_texel[k];
      const float side = n_dot_ray < 0.0f ? 1.0f : -1.0f;
      nx[k] *= side;
      ny[k] *= side;
      nz[k] *= side;
      px[k] = t * rx;
      py[k] = t * ry;
      pz[k] = t * rz;
    }
    for (int r = 0; r < kTile; ++r) {
      const RowPose& T = rows[ty * kTile + r];
      for (int c = 0; c < kTile; ++c) {
        const int k = r * kTile + c;
        px[k] = T.o[0] + px[k];
        py[k] = T.o[1] + py[k];
        pz[k] = T.o[2] + pz[k];
      }
    }
    // Texture lookups: for power-of-two textures the level, texel coordinates and weights of
    // the whole tile in one loop that vectorises (MipTexture::Sample's arithmetic), then the
    // blends; other textures (or huge coordinates) through Sample itself.
    alignas(64) int level[kTilePixels], size[kTilePixels], tx0[kTilePixels], ty0[kTilePixels], tx1[kTilePixels],
        ty1[kTilePixels], fast[kTilePixels], variant[kTilePixels];
    alignas(64) float wx[kTilePixels], wy[kTilePixels];
    // (Plain selects and integer arithmetic rather than std::min, std::max and branches: GCC then
    // vectorises it; the values are those of Sample.)
    for (int k = 0; k < kTilePixels; ++k) {
      const float rk = ratio[k];
      const float r = rk > 1.0f ? rk : 1.0f;
      std::uint32_t bits;
      std::memcpy(&bits, &r, sizeof bits);
      const int e = static_cast<int>(bits >> 23) - 127, top = top_level[k];
      const int l = e < top ? e : top;
      const int n = size0[k] >> l;  // the levels halve
      const float un = uvx[k] * static_cast<float>(n), vn = uvy[k] * static_cast<float>(n);
      const int ok =
          pow2[k] & static_cast<int>(std::fabs(un) < 4194304.0f) & static_cast<int>(std::fabs(vn) < 4194304.0f);
      const float x = ok ? un - 0.5f : 0.0f, y = ok ? vn - 0.5f : 0.0f;
      const int xt = static_cast<int>(x), yt = static_cast<int>(y);
      const int xi = xt - static_cast<int>(x < static_cast<float>(xt)),
                yi = yt - static_cast<int>(y < static_cast<float>(yt));
      level[k] = l;
      size[k] = n;
      fast[k] = ok;
      wx[k] = x - static_cast<float>(xi);
      wy[k] = y - static_cast<float>(yi);
      tx0[k] = xi & (n - 1);
      ty0[k] = yi & (n - 1);
      tx1[k] = (xi + 1) & (n - 1);
      ty1[k] = (yi + 1) & (n - 1);
      // The repeat cell of texel (xi, yi), and so the variant (scenes::TextureCellHash).
      const int shift = ok ? log2_size0[k] - l : 0;  // (a power of two's levels: l <= log2 size)
      variant[k] = static_cast<int>(scenes::TextureCellHash(xi >> shift, yi >> shift)) & variant_mask[k];
    }
    for (int k = 0; k < kTilePixels; ++k) {
      const MipTexture* tex = texture[k];
      __m128 albedo = _mm_setzero_ps();
      if (tex && fast[k]) {
        albedo = MipTexture::Blend(tex->texels.data() + variant[k] * tex->variant_stride + tex->offsets[level[k]],
                                   size[k], tx0[k], ty0[k], tx1[k], ty1[k], wx[k], wy[k]);
      } else if (tex) {
        albedo = tex->Sample(uvx[k], uvy[k], ratio[k]);
      }
      _mm_store_ps(rgb + 4 * k, albedo);
    }
    // Lambertian point lights plus ambient: one light at a time over the tile (vectorised).
    const float ambient = static_cast<float>(options.ambient);
    for (int k = 0; k < kTilePixels; ++k) light[k] = ambient;
    for (size_t l = 0; l < light_k.size(); ++l) {
      const float lx = light_x[l], ly = light_y[l], lz = light_z[l], lk = light_k[l];
      for (int k = 0; k < kTilePixels; ++k) {
        const float dx = lx - px[k], dy = ly - py[k], dz = lz - pz[k];
        const float d2 = dx * dx + dy * dy + dz * dz;
        const float cosine = std::max(0.0f, nx[k] * dx + ny[k] * dy + nz[k] * dz);
        light[k] += lk * cosine / (std::sqrt(std::max(d2, 1e-30f)) * std::max(0.25f, d2));
      }
    }
    for (int k = 0; k < kTilePixels; ++k) {
      _mm_store_ps(rgb + 4 * k, _mm_mul_ps(_mm_load_ps(rgb + 4 * k), _mm_set1_ps(light[k])));
    }
  }

  // One colour row from its radiance: exposure gain, vignetting, sensor noise (`normal`: 3 per
  // pixel, or null for none), the encoding and 8 bits. signal .. dn_slope: work space of 3W.
  BIMSLAM_KERNEL void EncodeRow(int v, float gain, const float* normal, float* sig, int* lev, float* dn,
                                float* dn_slope, std::uint8_t* out) const {
    const ColourCameraProfile& p = options.profile.colour;
    const int n = 3 * colour_cam.width;
    const float inv_full_well = static_cast<float>(1.0 / p.full_well_e);
    const float read2 = static_cast<float>(p.read_noise_dn * p.read_noise_dn);
    const float* rad = radiance.row(v);
    const float y2 = vignette_y2[v];
    const float* x2 = vignette_x2_rgb.data();
    for (int i = 0; i < n; ++i) {
      const float cos2 = 1.0f / (1.0f + x2[i] + y2);
      const float linear = gain * (cos2 * cos2) * rad[i];
      const float clamped = linear < 1.0f ? linear : 1.0f;
      sig[i] = clamped;
      lev[i] = static_cast<int>(4096.0f * (clamped > 0.0f ? clamped : 0.0f) + 0.5f);
    }
    for (int i = 0; i < n; ++i) {
      dn[i] = encode[lev[i]];
      dn_slope[i] = slope[lev[i]];
    }
    if (normal) {
      // Shot noise (Poisson, ~Gaussian: variance signal / full well, in linear units) and
      // read noise (in output digital numbers) are independent Gaussians: one draw with
      // their combined variance, the shot part carried through the encoding's slope.
      for (int i = 0; i < n; ++i) {
        const float shot2 = dn_slope[i] * dn_slope[i] * (std::max(sig[i], 0.0f) * inv_full_well);
        dn[i] += std::sqrt(shot2 + read2) * normal[i];
      }
    }
    for (int i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, dn[i] + 0.5f)));
  }

  std::uint64_t RenderColour(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns,
                             std::uint64_t seed, RenderedFrame& f, const WorkerPool& pool) {
    const ColourCameraProfile& p = options.profile.colour;
    const int W = colour_cam.width, H = colour_cam.height;
    // Rolling shutter: each row is exposed from its own start time. Motion blur: the exposure is
    // sampled at `samples` instants and the radiance averaged; labels and exact depth come from
    // the sample nearest the middle of the exposure.
    const int samples = options.motion_blur_samples;
    const int middle = samples / 2;
    colour_rows.resize(static_cast<size_t>(samples) * H);
    for (int s = 0; s < samples; ++s) {
      const double within = samples == 1 ? 0.0 : p.exposure_s * (s + 0.5) / samples - 0.5 * p.exposure_s;
      for (int v = 0; v < H; ++v) {
        const std::int64_t row_ns =
            t_ns + static_cast<std::int64_t>(std::llround((p.rolling_shutter_s * v / H + within) * 1e9));
        const Pose T = T_w_depth_at(row_ns) * T_depth_colour;
        if (s == middle && v == 0) f.T_w_colour = T;
        colour_rows[static_cast<size_t>(s) * H + v] = RowPose::Of(T);
      }
    }
    EnsureSize(f.depth_aligned_gt, W, H);
    EnsureSize(f.labels_colour, W, H);
    EnsureSize(radiance, 3 * W, H);
    const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
    tile_sums.assign(static_cast<size_t>(tiles_x) * tiles_y, 0.0);
    const float weight = 1.0f / static_cast<float>(samples);
    std::atomic<std::uint64_t> cast_total{0};
    // Tasks of up to 8 tiles along a row: few enough that taking them costs nothing.
    constexpr int kTilesPerTask = 8;
    const int tasks_x = (tiles_x + kTilesPerTask - 1) / kTilesPerTask;
    pool.Run(tasks_x * tiles_y, [&](int task) {
      const int ty = task / tasks_x;
      const int tx_begin = (task % tasks_x) * kTilesPerTask, tx_end = std::min(tiles_x, tx_begin + kTilesPerTask);
      std::uint64_t cast = 0;
      for (int tx = tx_begin; tx < tx_end; ++tx) {
        const int tile = ty * tiles_x + tx;
        TileHits hits;
        alignas(64) float rgb[4 * kTilePixels], sum[4 * kTilePixels];
        for (int s = 0; s < samples; ++s) {
          const RowPose* rows = colour_rows.data() + static_cast<size_t>(s) * H;
          cast += CastTile(colour_cam, rows, colour_ray_xf.data(), colour_ray_yf.data(), tx, ty, hits);
          if (s == middle) {
            for (int k = 0; k < kTilePixels; ++k) {
              const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
              if (u >= W || v >= H) continue;
              const size_t index = static_cast<size_t>(v) * W + u;
              f.depth_aligned_gt.data()[index] = hits.mesh[k] >= 0 ? hits.t[k] : kNaN;
              WriteLabel(hits.mesh[k], f.labels_colour, index);
            }
          }
          ShadeTile(hits, rows, ty, rgb);
          for (int i = 0; i < 4 * kTilePixels; ++i) sum[i] = (s == 0 ? 0.0f : sum[i]) + weight * rgb[i];
        }
        double tile_sum = 0.0;
        for (int k = 0; k < kTilePixels; ++k) {
          const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
          if (u >= W || v >= H) continue;
          float* out = radiance.row(v) + 3 * u;
          out[0] = sum[4 * k];
          out[1] = sum[4 * k + 1];
          out[2] = sum[4 * k + 2];
          tile_sum += (sum[4 * k] + sum[4 * k + 1] + sum[4 * k + 2]) / 3.0f;
        }
        tile_sums[tile] = tile_sum;
      }
      cast_total += cast;
    });
    // Auto-exposure to a mid-grey mean (tile sums added in tile order: thread-independent),
    // vignetting, sensor noise, gamma, 8 bits.
    double total = 0.0;
    for (double s : tile_sums) total += s;
    const float gain = static_cast<float>(total > 0.0 ? 0.18 * W * H / total : 1.0);
    EnsureSize(f.colour, W, H);
    const bool noisy = options.noise;
    constexpr int kRowsPerTask = 16;
    pool.Run((H + kRowsPerTask - 1) / kRowsPerTask, [&](int task) {
      const int n = 3 * W;
      std::vector<float> normal(noisy ? static_cast<size_t>(n + 1) : 0), signal(n), dn(n), dn_slope(n);
      std::vector<int> level(n);
      for (int v = task * kRowsPerTask; v < std::min(H, (task + 1) * kRowsPerTask); ++v) {
        // One stream per row; channel c of pixel u takes normal 3u + c.
        if (noisy) noise::NormalPairs(noise::RowKey(seed, kColourNoise, v), 0, (n + 1) / 2, normal.data());
        EncodeRow(v, gain, noisy ? normal.data() : nullptr, signal.data(), level.data(), dn.data(), dn_slope.data(),
                  reinterpret_cast<std::uint8_t*>(f.colour.row(v)));
      }
    });
    return cast_total.load();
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
  Impl& im = *impl_;
  std::lock_guard<std::mutex> lock(im.frame_mutex);
  const CameraModel& dc = im.depth_cam;
  im.depth_rows.assign(dc.height, RowPose::Of(T_w_d));
  const Eigen::Vector3d right_w = T_w_d * Eigen::Vector3d(im.options.profile.depth.baseline_m, 0, 0);
  const float right[3] = {static_cast<float>(right_w.x()), static_cast<float>(right_w.y()),
                          static_cast<float>(right_w.z())};
  std::atomic<std::uint64_t> cast_total{0};
  const int dtx = (dc.width + kTile - 1) / kTile, dty = (dc.height + kTile - 1) / kTile;
  pool_->Run(dty, [&](int ty) {
    TileHits hits;
    bool seen[kTilePixels];
    std::uint64_t cast = 0;
    for (int tx = 0; tx < dtx; ++tx) {
      cast += im.CastTile(dc, im.depth_rows.data(), im.depth_ray_xf.data(), im.depth_ray_yf.data(), tx, ty, hits);
      cast += im.RightImagerSees(hits, im.depth_rows[0], tx, ty, right, seen);
    }
    cast_total += cast;
  });
  const CameraModel& cc = im.colour_cam;
  im.colour_rows.assign(cc.height, RowPose::Of(T_w_d * im.T_depth_colour));
  const int ctx = (cc.width + kTile - 1) / kTile, cty = (cc.height + kTile - 1) / kTile;
  pool_->Run(ctx * cty, [&](int tile) {
    TileHits hits;
    cast_total += im.CastTile(cc, im.colour_rows.data(), im.colour_ray_xf.data(), im.colour_ray_yf.data(), tile % ctx,
                              tile / ctx, hits);
  });
  im.rays = cast_total.load();
  return im.rays.load();
}

RenderedFrame Renderer::Render(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns,
                               std::uint64_t noise_seed) const {
  RenderedFrame f;
  Render(T_w_depth_at, t_ns, noise_seed, f);
  return f;
}

void Renderer::Render(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns,
                      std::uint64_t noise_seed, RenderedFrame& f) const {
  Impl& im = *impl_;
  std::lock_guard<std::mutex> lock(im.frame_mutex);
  f.t_ns = t_ns;
  f.T_w_depth = T_w_depth_at(t_ns);
  std::uint64_t rays = im.RenderDepth(f.T_w_depth, noise_seed, f, *pool_);
  im.aligner->Align(f.depth, f.depth_aligned, pool_);
  rays += im.RenderColour(T_w_depth_at, t_ns, noise_seed, f, *pool_);
  im.rays = rays;
}

}  // namespace bimslam::sim

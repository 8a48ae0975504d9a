// The ray-traced D435i: renders what the depth imager, the colour camera and the labels would
// give at a pose, from an as-built scene, with Embree 3.
//
// Depth: primary rays from the left IR imager (the depth origin) in coherent 16-ray packets
// (two rows of an 8x8 tile); a point is measured only if the right imager (baseline b along +x)
// sees it, inside its image and unoccluded, which makes the stereo shadow and the invalid band
// at the left edge; then the per-pixel physics of depth_model.h (disparity noise, min-Z,
// dropout, material limits, quantisation) and flying pixels at depth edges. The depth is then
// aligned to the colour camera as rs2::align does (each depth pixel's footprint splatted with a
// z-buffer).
// Colour: rays from the colour camera, rolling shutter (each row at its own time), textures
// filtered by the pixel's footprint, Lambertian lighting from the scene's lights plus ambient,
// auto-exposure, vignetting, shot, read and quantisation noise. Labels come with both cameras.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "bimslam/core/camera_model.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/rgbd_frame.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/d435i_profile.h"

struct RTCDeviceTy;

namespace bimslam::sim {

// The Embree device; one per process is plenty and it is passed to every renderer.
class EmbreeDevice {
 public:
  EmbreeDevice();
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDeviceTy* get() const { return device_; }

 private:
  RTCDeviceTy* device_;
};

// Runs tasks 0..n-1 on a fixed set of threads (the caller's budget of cores), kept alive
// between runs. Run blocks until every task is done; the calling thread works too.
class WorkerPool {
 public:
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  int threads() const { return threads_; }
  void Run(int tasks, const std::function<void(int)>& task) const;

 private:
  struct State;
  int threads_;
  std::unique_ptr<State> state_;
};

struct RenderOptions {
  SensorProfile profile;
  bool noise = true;  // off: exact depth (still quantised) and noiseless colour
  bool flying_pixels = true;
  double ambient = 0.3;  // fraction of the light that reaches every surface
  // Instants over the colour exposure averaged for motion blur (1: none; each costs a ray cast).
  int motion_blur_samples = 1;
  std::vector<std::string> Validate() const;
};

struct RenderedFrame {
  std::int64_t t_ns = 0;
  Pose T_w_depth;                 // depth camera at t_ns (global shutter)
  Pose T_w_colour;                // colour camera at its first row's time
  Image<float> depth;             // depth imager, metres, NaN where invalid
  Image<float> depth_gt;          // depth imager, exact, NaN where nothing is hit
  Image<float> depth_aligned;     // measured depth registered to the colour camera
  Image<float> depth_aligned_gt;  // exact depth along the colour camera's rays
  Image<Rgb8> colour;
  PixelLabels labels_depth;
  PixelLabels labels_colour;

  // What an RGB-D SLAM consumes: colour, aligned depth and the colour camera's labels.
  RgbdFrame ToRgbdFrame() const;
};

class Renderer {
 public:
  // The scene must outlive the renderer.
  Renderer(const scenes::Scene& scene, const RenderOptions& options, const EmbreeDevice& device,
           const WorkerPool& pool);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  CameraModel depth_camera() const;
  CameraModel colour_camera() const;
  const RenderOptions& options() const;

  // T_w_depth_at gives the depth camera's pose at any time (rolling shutter needs more than
  // one). noise_seed makes the frame's noise reproducible.
  RenderedFrame Render(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns,
                       std::uint64_t noise_seed) const;
  // The same into `frame`, reusing its images' memory when they already have the cameras'
  // sizes (a stream of frames then allocates nothing and takes no page faults).
  void Render(const std::function<Pose(std::int64_t)>& T_w_depth_at, std::int64_t t_ns, std::uint64_t noise_seed,
              RenderedFrame& frame) const;

  // Rays cast for the last frame (for throughput reports).
  std::uint64_t last_ray_count() const;

  // Casts exactly the rays Render would (both cameras' primary rays and the right imager's
  // visibility rays) and nothing else: Embree's own ceiling for a frame, for benchmarks.
  // Returns the number of rays.
  std::uint64_t TraceOnly(const Pose& T_w_depth) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  const WorkerPool* pool_ = nullptr;
};

}  // namespace bimslam::sim

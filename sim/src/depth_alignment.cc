#include "bimslam/sim/depth_alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "bimslam/sim/renderer.h"

namespace bimslam::sim {

DepthAligner::DepthAligner(const CameraModel& depth_camera, const CameraModel& colour_camera,
                           const Pose& T_colour_depth)
    : depth_camera_(depth_camera), colour_camera_(colour_camera), T_colour_depth_(T_colour_depth) {
  const int w = depth_camera.width + 1, h = depth_camera.height + 1;
  corners_.resize(static_cast<size_t>(w) * h);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      corners_[v * w + u] = T_colour_depth.quaternion() * depth_camera.Unproject(Eigen::Vector2d(u - 0.5, v - 0.5), 1.0);
    }
  }
}

Image<float> DepthAligner::Align(const Image<float>& depth, const WorkerPool* pool) const {
  Image<float> aligned;
  Align(depth, aligned, pool);
  return aligned;
}

void DepthAligner::Align(const Image<float>& depth, Image<float>& aligned, const WorkerPool* pool) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const CameraModel& cc = colour_camera_;
  const int W = depth.width(), H = depth.height();
  if (aligned.width() != cc.width || aligned.height() != cc.height) aligned = Image<float>(cc.width, cc.height);
  splats_.resize(static_cast<size_t>(W) * H);
  row_b0_.resize(H);
  row_b1_.resize(H);
  const int stride = W + 1;
  const bool distorted = cc.HasDistortion();
  const Eigen::Vector3d t = T_colour_depth_.translation();
  constexpr int kRowsPerTask = 16;
  const auto run = [pool](int tasks, const std::function<void(int)>& task) {
    if (pool) {
      pool->Run(tasks, task);
    } else {
      for (int i = 0; i < tasks; ++i) task(i);
    }
  };
  // 1. Each valid depth pixel's footprint: its four corners at its depth, carried into the colour
  //    camera, bound the colour pixels whose centres it covers.
  run((H + kRowsPerTask - 1) / kRowsPerTask, [&](int task) {
    for (int v = task * kRowsPerTask; v < std::min(H, (task + 1) * kRowsPerTask); ++v) {
      int row_b0 = std::numeric_limits<int>::max(), row_b1 = -1;
      const float* in = depth.row(v);
      Splat* out = splats_.data() + static_cast<size_t>(v) * W;
      for (int u = 0; u < W; ++u) {
        Splat& s = out[u];
        s = {1, 0, 1, 0, 0.0f};
        const float z = in[u];
        if (std::isnan(z)) continue;
        double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9, zc = 0.0;
        for (int corner = 0; corner < 4; ++corner) {
          const int cu = u + (corner & 1), cv = v + (corner >> 1);
          const Eigen::Vector3d p_c = z * corners_[cv * stride + cu] + t;
          if (!(p_c.z() > 0.0)) continue;
          double x, y;
          if (distorted) {
            const Eigen::Vector2d uv = *cc.Project(p_c);
            x = uv.x();
            y = uv.y();
          } else {
            x = cc.fx * p_c.x() / p_c.z() + cc.cx;
            y = cc.fy * p_c.y() / p_c.z() + cc.cy;
          }
          u0 = std::min(u0, x);
          u1 = std::max(u1, x);
          v0 = std::min(v0, y);
          v1 = std::max(v1, y);
          zc = p_c.z();
        }
        const int a0 = std::max(0, static_cast<int>(std::ceil(u0 - 0.5)));
        const int a1 = std::min(cc.width - 1, static_cast<int>(std::floor(u1 + 0.5)));
        const int b0 = std::max(0, static_cast<int>(std::ceil(v0 - 0.5)));
        const int b1 = std::min(cc.height - 1, static_cast<int>(std::floor(v1 + 0.5)));
        if (a0 > a1 || b0 > b1) continue;
        s = {static_cast<std::int16_t>(a0), static_cast<std::int16_t>(a1), static_cast<std::int16_t>(b0),
             static_cast<std::int16_t>(b1), static_cast<float>(zc)};
        row_b0 = std::min(row_b0, b0);
        row_b1 = std::max(row_b1, b1);
      }
      row_b0_[v] = row_b0;
      row_b1_[v] = row_b1;
    }
  });
  // 2. Each band of colour rows is filled by the splats that reach it, with a z-buffer (nearest
  //    wins): the minimum is order-independent, so the result does not depend on the threads.
  const float inf = std::numeric_limits<float>::infinity();
  run((cc.height + kRowsPerTask - 1) / kRowsPerTask, [&](int task) {
    const int c0 = task * kRowsPerTask, c1 = std::min(cc.height, (task + 1) * kRowsPerTask);
    for (int b = c0; b < c1; ++b) std::fill(aligned.row(b), aligned.row(b) + cc.width, inf);
    for (int v = 0; v < H; ++v) {
      if (row_b1_[v] < c0 || row_b0_[v] >= c1) continue;
      const Splat* in = splats_.data() + static_cast<size_t>(v) * W;
      for (int u = 0; u < W; ++u) {
        const Splat& s = in[u];
        const int b0 = std::max<int>(s.b0, c0), b1 = std::min<int>(s.b1, c1 - 1);
        for (int b = b0; b <= b1; ++b) {
          float* row = aligned.row(b);
          for (int a = s.a0; a <= s.a1; ++a) row[a] = std::min(row[a], s.z);
        }
      }
    }
    for (int b = c0; b < c1; ++b) {
      float* row = aligned.row(b);
      for (int a = 0; a < cc.width; ++a) row[a] = row[a] == inf ? std::numeric_limits<float>::quiet_NaN() : row[a];
    }
  });
}

}  // namespace bimslam::sim

#include "bimslam/sim/depth_alignment.h"

#include <emmintrin.h>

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
      corners_[v * w + u] =
          T_colour_depth.quaternion() * depth_camera.Unproject(Eigen::Vector2d(u - 0.5, v - 0.5), 1.0);
    }
  }
  pinhole_translation_ = T_colour_depth.quaternion().coeffs() == Eigen::Quaterniond::Identity().coeffs() &&
                         !depth_camera.HasDistortion() && !colour_camera.HasDistortion();
  for (int u = 0; u < w; ++u) corner_x_.push_back(corners_[u].x());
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
  const auto bounds = [&](double u0, double u1, double v0, double v1, double zc, Splat& s) {
    // ceil(x - 0.5) and floor(x + 0.5), clamped to the image (the clamp first keeps the
    // conversions in range).
    const auto ceil_int = [](double x) {
      x = std::clamp(x, -1e9, 1e9);
      const int i = static_cast<int>(x);
      return x > i ? i + 1 : i;
    };
    const auto floor_int = [](double x) {
      x = std::clamp(x, -1e9, 1e9);
      const int i = static_cast<int>(x);
      return x < i ? i - 1 : i;
    };
    const int a0 = std::max(0, ceil_int(u0 - 0.5)), a1 = std::min(cc.width - 1, floor_int(u1 + 0.5));
    const int b0 = std::max(0, ceil_int(v0 - 0.5)), b1 = std::min(cc.height - 1, floor_int(v1 + 0.5));
    if (a0 > a1 || b0 > b1) return false;
    s = {static_cast<std::int16_t>(a0), static_cast<std::int16_t>(a1), static_cast<std::int16_t>(b0),
         static_cast<std::int16_t>(b1), static_cast<float>(zc)};
    return true;
  };
  run((H + kRowsPerTask - 1) / kRowsPerTask, [&](int task) {
    std::vector<double> bound_u0, bound_u1, bound_v0, bound_v1, bound_z;
    if (pinhole_translation_) {
      for (auto* b : {&bound_u0, &bound_u1, &bound_v0, &bound_v1, &bound_z}) b->resize(W);
    }
    for (int v = task * kRowsPerTask; v < std::min(H, (task + 1) * kRowsPerTask); ++v) {
      int row_b0 = std::numeric_limits<int>::max(), row_b1 = -1;
      const float* in = depth.row(v);
      Splat* out = splats_.data() + static_cast<size_t>(v) * W;
      const Eigen::Vector3d* top = corners_.data() + static_cast<size_t>(v) * stride;
      const Eigen::Vector3d* bottom = top + stride;
      if (pinhole_translation_) {
        // Corners (X, Y, 1) at depth z land at (z X + tx, z Y + ty, z + tz): one depth for all
        // four, and x, y grow with X, Y, so the left and right corners bound x, the top and
        // bottom ones y (the same arithmetic as the general case, so the same numbers). First
        // the bounds of the whole row (a loop that vectorises), then the pixel rectangles.
        const double y_top = top[0].y(), y_bottom = bottom[0].y();
        const double* x_left = corner_x_.data();
        double* u0 = bound_u0.data();
        double* u1 = bound_u1.data();
        double* v0 = bound_v0.data();
        double* v1 = bound_v1.data();
        double* zs = bound_z.data();
        // Locals, so that the stores below cannot alias them.
        const double fx = cc.fx, fy = cc.fy, cx = cc.cx, cy = cc.cy, tx = t.x(), ty = t.y(), tz = t.z();
        const auto scalar_bounds = [&](int u) {
          const double z = in[u];  // NaN stays NaN: no rectangle
          const double zc = z * 1.0 + tz;
          const bool ok = zc > 0.0;
          const double d = ok ? zc : 1.0;
          zs[u] = ok ? zc : std::numeric_limits<double>::quiet_NaN();
          u0[u] = fx * (z * x_left[u] + tx) / d + cx;
          u1[u] = fx * (z * x_left[u + 1] + tx) / d + cx;
          v0[u] = fy * (z * y_top + ty) / d + cy;
          v1[u] = fy * (z * y_bottom + ty) / d + cy;
        };
        // Two pixels at a time (SSE2, the x86-64 baseline), the same operations in the same order.
        const __m128d one = _mm_set1_pd(1.0), zero = _mm_setzero_pd();
        const __m128d nan = _mm_set1_pd(std::numeric_limits<double>::quiet_NaN());
        const __m128d fxv = _mm_set1_pd(fx), fyv = _mm_set1_pd(fy), cxv = _mm_set1_pd(cx), cyv = _mm_set1_pd(cy);
        const __m128d txv = _mm_set1_pd(tx), tyv = _mm_set1_pd(ty), tzv = _mm_set1_pd(tz);
        const __m128d ytv = _mm_set1_pd(y_top), ybv = _mm_set1_pd(y_bottom);
        int u = 0;
        for (; u + 2 <= W; u += 2) {
          const __m128d z = _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(in + u))));
          const __m128d zc = _mm_add_pd(_mm_mul_pd(z, one), tzv);
          const __m128d ok = _mm_cmpgt_pd(zc, zero);
          const __m128d d = _mm_or_pd(_mm_and_pd(ok, zc), _mm_andnot_pd(ok, one));
          _mm_storeu_pd(zs + u, _mm_or_pd(_mm_and_pd(ok, zc), _mm_andnot_pd(ok, nan)));
          const auto project = [&](__m128d f, __m128d corner, __m128d shift, __m128d centre) {
            return _mm_add_pd(_mm_div_pd(_mm_mul_pd(f, _mm_add_pd(_mm_mul_pd(z, corner), shift)), d), centre);
          };
          _mm_storeu_pd(u0 + u, project(fxv, _mm_loadu_pd(x_left + u), txv, cxv));
          _mm_storeu_pd(u1 + u, project(fxv, _mm_loadu_pd(x_left + u + 1), txv, cxv));
          _mm_storeu_pd(v0 + u, project(fyv, ytv, tyv, cyv));
          _mm_storeu_pd(v1 + u, project(fyv, ybv, tyv, cyv));
        }
        for (; u < W; ++u) scalar_bounds(u);
        for (u = 0; u < W; ++u) {
          Splat& s = out[u];
          s = {1, 0, 1, 0, 0.0f};
          if (!(zs[u] > 0.0)) continue;
          if (!bounds(u0[u], u1[u], v0[u], v1[u], zs[u], s)) continue;
          row_b0 = std::min<int>(row_b0, s.b0);
          row_b1 = std::max<int>(row_b1, s.b1);
        }
        row_b0_[v] = row_b0;
        row_b1_[v] = row_b1;
        continue;
      }
      for (int u = 0; u < W; ++u) {
        Splat& s = out[u];
        s = {1, 0, 1, 0, 0.0f};
        const float z = in[u];
        if (std::isnan(z)) continue;
        double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9, zc = 0.0;
        for (int corner = 0; corner < 4; ++corner) {
          const Eigen::Vector3d& c = ((corner >> 1) ? bottom : top)[u + (corner & 1)];
          const Eigen::Vector3d p_c = z * c + t;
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
        if (!bounds(u0, u1, v0, v1, zc, s)) continue;
        row_b0 = std::min<int>(row_b0, s.b0);
        row_b1 = std::max<int>(row_b1, s.b1);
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
        if (s.a1 - s.a0 < 3 && s.a0 + 2 < cc.width) {
          // The usual footprint, at most three columns: branch-free over them.
          const float z1 = s.a1 >= s.a0 + 1 ? s.z : inf, z2 = s.a1 >= s.a0 + 2 ? s.z : inf;
          for (int b = b0; b <= b1; ++b) {
            float* row = aligned.row(b) + s.a0;
            row[0] = std::min(row[0], s.z);
            row[1] = std::min(row[1], z1);
            row[2] = std::min(row[2], z2);
          }
          continue;
        }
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

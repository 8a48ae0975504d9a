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
    for (int u = 0; u < w; ++u) corners_[v * w + u] = depth_camera.Unproject(Eigen::Vector2d(u - 0.5, v - 0.5), 1.0);
  }
}

Image<float> DepthAligner::Align(const Image<float>& depth, const WorkerPool* pool) const {
  const float inf = std::numeric_limits<float>::infinity();
  const int bands = pool ? pool->threads() : 1;
  const CameraModel& cc = colour_camera_;
  std::vector<Image<float>> partial(bands, Image<float>(cc.width, cc.height, inf));
  const int stride = depth.width() + 1;
  const bool distorted = cc.HasDistortion();
  const auto band_task = [&](int band) {
    Image<float>& aligned = partial[band];
    const int v_begin = band * depth.height() / bands, v_end = (band + 1) * depth.height() / bands;
    for (int v = v_begin; v < v_end; ++v) {
      for (int u = 0; u < depth.width(); ++u) {
        const float z = depth(u, v);
        if (std::isnan(z)) continue;
        double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9, zc = 0.0;
        for (int corner = 0; corner < 4; ++corner) {
          const int cu = u + (corner & 1), cv = v + (corner >> 1);
          const Eigen::Vector3d p_c = T_colour_depth_ * (z * corners_[cv * stride + cu]);
          if (!(p_c.z() > 0.0)) continue;
          Eigen::Vector2d uv;
          if (distorted) {
            uv = *cc.Project(p_c);
          } else {
            uv = Eigen::Vector2d(cc.fx * p_c.x() / p_c.z() + cc.cx, cc.fy * p_c.y() / p_c.z() + cc.cy);
          }
          u0 = std::min(u0, uv.x());
          u1 = std::max(u1, uv.x());
          v0 = std::min(v0, uv.y());
          v1 = std::max(v1, uv.y());
          zc = p_c.z();
        }
        const int a0 = std::max(0, static_cast<int>(std::ceil(u0 - 0.5)));
        const int a1 = std::min(cc.width - 1, static_cast<int>(std::floor(u1 + 0.5)));
        const int b0 = std::max(0, static_cast<int>(std::ceil(v0 - 0.5)));
        const int b1 = std::min(cc.height - 1, static_cast<int>(std::floor(v1 + 0.5)));
        for (int b = b0; b <= b1; ++b) {
          for (int a = a0; a <= a1; ++a) aligned(a, b) = std::min(aligned(a, b), static_cast<float>(zc));
        }
      }
    }
  };
  if (pool) {
    pool->Run(bands, band_task);
  } else {
    band_task(0);
  }
  // Merge by the minimum: order-independent, so the result does not depend on the threads.
  Image<float> aligned = std::move(partial[0]);
  for (int v = 0; v < aligned.height(); ++v) {
    for (int u = 0; u < aligned.width(); ++u) {
      float z = aligned(u, v);
      for (int band = 1; band < bands; ++band) z = std::min(z, partial[band](u, v));
      aligned(u, v) = std::isinf(z) ? std::numeric_limits<float>::quiet_NaN() : z;
    }
  }
  return aligned;
}

}  // namespace bimslam::sim

// Image statistics shared by the texture and renderer tests: the grey-level Laplacian (the fine
// detail a corner detector and a descriptor see) and the correlation of two such signals.
#pragma once

#include <cmath>
#include <vector>

#include "bimslam/core/image.h"

namespace bimslam::testing {

// The 4-neighbour Laplacian of (r + g + b) / 3 over the pixels [u0, u1) x [v0, v1), row by row;
// neighbours past the image's edge wrap, as a tiled texture does.
inline std::vector<double> GreyLaplacian(const Image<Rgb8>& image, int u0, int v0, int u1, int v1) {
  const int w = image.width(), h = image.height();
  const auto grey = [&](int u, int v) {
    const Rgb8& p = image((u % w + w) % w, (v % h + h) % h);
    return (p.r + p.g + p.b) / 3.0;
  };
  std::vector<double> l;
  l.reserve(static_cast<size_t>(u1 - u0) * (v1 - v0));
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) {
      l.push_back(4 * grey(u, v) - grey(u - 1, v) - grey(u + 1, v) - grey(u, v - 1) - grey(u, v + 1));
    }
  }
  return l;
}

inline std::vector<double> GreyLaplacian(const Image<Rgb8>& image) {
  return GreyLaplacian(image, 0, 0, image.width(), image.height());
}

// Pearson's correlation of two equally long signals.
inline double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= a.size();
  mb /= b.size();
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb);
    aa += (a[i] - ma) * (a[i] - ma);
    bb += (b[i] - mb) * (b[i] - mb);
  }
  return ab / std::sqrt(aa * bb);
}

}  // namespace bimslam::testing

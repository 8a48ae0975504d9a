#include "bimslam/scenes/materials.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bimslam::scenes {
namespace {

// Texture busyness: mean absolute Laplacian of the grey image per metre of surface. Corner-
// and edge-based features grow with it, so it orders materials as a feature detector would.
double Busyness(const Material& m) {
  const Image<Rgb8>& t = m.texture;
  double sum = 0.0;
  const auto grey = [&](int u, int v) {
    const Rgb8& p = t((u + t.width()) % t.width(), (v + t.height()) % t.height());
    return (p.r + p.g + p.b) / 3.0;
  };
  for (int v = 0; v < t.height(); ++v) {
    for (int u = 0; u < t.width(); ++u) {
      sum += std::abs(4 * grey(u, v) - grey(u - 1, v) - grey(u + 1, v) - grey(u, v - 1) - grey(u, v + 1));
    }
  }
  return sum / (t.width() * t.height());
}

TEST(Materials, SameSeedSamePixels) {
  for (int k = 0; k < kMaterialKindCount; ++k) {
    const auto kind = static_cast<MaterialKind>(k);
    const Material a = MakeMaterial(kind, 5), b = MakeMaterial(kind, 5), c = MakeMaterial(kind, 6);
    ASSERT_EQ(a.texture.width(), b.texture.width());
    EXPECT_EQ(0, std::memcmp(a.texture.data(), b.texture.data(), 3 * a.texture.width() * a.texture.height()));
    if (kind != MaterialKind::kGlass) {
      EXPECT_NE(0, std::memcmp(a.texture.data(), c.texture.data(), 3 * a.texture.width() * a.texture.height()))
          << a.name;
    }
    EXPECT_GT(a.texel_size_m, 0.0);
    EXPECT_GE(a.ir_reflectance, 0.0);
    EXPECT_LE(a.ir_reflectance, 1.0);
  }
}

TEST(Materials, FeatureDensitySpansBareToBusy) {
  const double gypsum = Busyness(MakeMaterial(MaterialKind::kGypsumBoard, 1));
  const double paint = Busyness(MakeMaterial(MaterialKind::kPaint, 1));
  const double masonry = Busyness(MakeMaterial(MaterialKind::kMasonry, 1));
  const double print = Busyness(MakeMaterial(MaterialKind::kPrint, 1));
  const double concrete = Busyness(MakeMaterial(MaterialKind::kBareConcrete, 1));
  EXPECT_LT(paint, concrete);
  EXPECT_LT(gypsum, concrete);
  EXPECT_LT(concrete, masonry);
  EXPECT_GT(print, 5.0 * paint);
  EXPECT_GT(masonry, 5.0 * gypsum);
}

}  // namespace
}  // namespace bimslam::scenes

#include "bimslam/scenes/materials.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

namespace bimslam::scenes {
namespace {

// Texture busyness: mean absolute Laplacian of the grey image per metre of surface. Corner-
// and edge-based features grow with it, so it orders materials as a feature detector would.
double Busyness(const Material& m) {
  const Image<Rgb8>& t = m.textures.front();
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
    ASSERT_EQ(a.textures.size(), static_cast<size_t>(kTextureVariants));
    ASSERT_EQ(b.textures.size(), a.textures.size());
    for (size_t variant = 0; variant < a.textures.size(); ++variant) {
      const Image<Rgb8>&ta = a.textures[variant], &tb = b.textures[variant], &tc = c.textures[variant];
      ASSERT_EQ(ta.width(), tb.width());
      ASSERT_EQ(ta.width(), ta.height());
      EXPECT_EQ(0, std::memcmp(ta.data(), tb.data(), 3 * ta.width() * ta.height()));
      if (kind != MaterialKind::kGlass) {
        EXPECT_NE(0, std::memcmp(ta.data(), tc.data(), 3 * ta.width() * ta.height())) << a.name;
      }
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

// Grey levels of a texture, and their Laplacian (the detail a corner detector fires on).
std::vector<double> Grey(const Image<Rgb8>& t) {
  std::vector<double> g(static_cast<size_t>(t.width()) * t.height());
  for (int v = 0; v < t.height(); ++v) {
    for (int u = 0; u < t.width(); ++u) g[v * t.width() + u] = (t(u, v).r + t(u, v).g + t(u, v).b) / 3.0;
  }
  return g;
}

std::vector<double> Laplacian(const Image<Rgb8>& t) {
  const std::vector<double> g = Grey(t);
  const int n = t.width();
  const auto at = [&](int u, int v) { return g[((v + n) % n) * n + (u + n) % n]; };
  std::vector<double> l(g.size());
  for (int v = 0; v < n; ++v) {
    for (int u = 0; u < n; ++u) l[v * n + u] = 4 * at(u, v) - at(u - 1, v) - at(u + 1, v) - at(u, v - 1) - at(u, v + 1);
  }
  return l;
}

double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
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

// A surface's repeat cells take different variants, so that no stretch of wall copies the next
// one. The variants must differ where a feature detector looks, in the fine grain: independent
// draws, so that their Laplacians are uncorrelated up to sampling error (a few hundredths over
// the ~16,000 cells of the finest noise, 2 texels wide). They share the layout: masonry's joints
// are a fixed pattern of ~7 % of the texels (10 mm joints in 0.2 x 0.4 m blocks), identical in
// every variant. (Gypsum board is all layout to a detector, taped joints and screws along the
// studs under a 2 % ripple; a plywood panel's grain is a few warped stripes, too few independent
// samples for a correlation to say much.)
TEST(Materials, TheVariantsDifferInTheirGrainAndShareTheirLayout) {
  for (MaterialKind kind : {MaterialKind::kBareConcrete, MaterialKind::kPaint, MaterialKind::kScreed}) {
    const Material m = MakeMaterial(kind, 3);
    for (size_t i = 0; i < m.textures.size(); ++i) {
      for (size_t j = i + 1; j < m.textures.size(); ++j) {
        EXPECT_LT(std::abs(Correlation(Laplacian(m.textures[i]), Laplacian(m.textures[j]))), 0.1)
            << m.name << " variants " << i << ", " << j;
      }
    }
  }
  const Material masonry = MakeMaterial(MaterialKind::kMasonry, 3);
  const size_t texels = static_cast<size_t>(masonry.textures[0].width()) * masonry.textures[0].height();
  size_t shared = 0;
  for (size_t p = 0; p < texels; ++p) {
    bool same = true;
    for (const Image<Rgb8>& t : masonry.textures) same = same && t.data()[p].r == masonry.textures[0].data()[p].r;
    shared += same ? 1 : 0;
  }
  const double fraction = static_cast<double>(shared) / texels;
  EXPECT_GT(fraction, 0.06);  // the joints
  EXPECT_LT(fraction, 0.12);  // and next to nothing of the blocks
}

}  // namespace
}  // namespace bimslam::scenes

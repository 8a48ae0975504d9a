#include "bimslam/scenes/materials.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "support/image_stats.h"

namespace bimslam::scenes {
namespace {

// Texture busyness: mean absolute Laplacian of the grey image per metre of surface. Corner-
// and edge-based features grow with it, so it orders materials as a feature detector would.
double Busyness(const Material& m) {
  double sum = 0.0;
  for (double l : testing::GreyLaplacian(m.textures.front())) sum += std::abs(l);
  return sum / (m.textures.front().width() * m.textures.front().height());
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
        EXPECT_LT(std::abs(testing::Correlation(testing::GreyLaplacian(m.textures[i]),
                                                testing::GreyLaplacian(m.textures[j]))),
                  0.1)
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

#include "bimslam/scenes/materials.h"

#include <algorithm>
#include <cmath>

#include "bimslam/core/random.h"

namespace bimslam::scenes {
namespace {

std::uint8_t Clamp8(double v) { return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0)); }

Rgb8 Shade(const Rgb8& base, double factor) {
  return {Clamp8(base.r * factor), Clamp8(base.g * factor), Clamp8(base.b * factor)};
}

// Tileable value noise: a grid of random values with smooth interpolation, wrapping at the
// texture edge so tiled surfaces show no seams.
class TileableNoise {
 public:
  TileableNoise(int cells, Rng& rng) : cells_(cells), values_(cells * cells) {
    for (double& v : values_) v = UniformUnit(rng);
  }
  // x, y in [0, 1).
  double At(double x, double y) const {
    const double gx = x * cells_, gy = y * cells_;
    const int x0 = static_cast<int>(std::floor(gx)), y0 = static_cast<int>(std::floor(gy));
    const double fx = Smooth(gx - x0), fy = Smooth(gy - y0);
    const double a = Value(x0, y0), b = Value(x0 + 1, y0);
    const double c = Value(x0, y0 + 1), d = Value(x0 + 1, y0 + 1);
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
  }

 private:
  static double Smooth(double t) { return t * t * (3.0 - 2.0 * t); }
  double Value(int x, int y) const {
    x = ((x % cells_) + cells_) % cells_;
    y = ((y % cells_) + cells_) % cells_;
    return values_[y * cells_ + x];
  }
  int cells_;
  std::vector<double> values_;
};

// Sum of octaves in [0, 1].
double Fractal(const std::vector<TileableNoise>& octaves, double x, double y) {
  double sum = 0.0, weight = 0.5, total = 0.0;
  for (const TileableNoise& n : octaves) {
    sum += weight * n.At(x, y);
    total += weight;
    weight *= 0.5;
  }
  return sum / total;
}

std::vector<TileableNoise> Octaves(Rng& rng, int base_cells, int count) {
  std::vector<TileableNoise> octaves;
  for (int i = 0; i < count; ++i) octaves.emplace_back(base_cells << i, rng);
  return octaves;
}

struct Spec {
  const char* name;
  int size;            // texels per side
  double texel_m;
  double ir;
  double specular;
  Rgb8 base;
};

Spec SpecOf(MaterialKind kind) {
  switch (kind) {
    case MaterialKind::kBareConcrete: return {"bare-concrete", 256, 0.006, 0.55, 0.03, {150, 148, 142}};
    case MaterialKind::kGypsumBoard: return {"gypsum-board", 256, 0.005, 0.80, 0.02, {214, 212, 205}};
    case MaterialKind::kMasonry: return {"masonry-blocks", 256, 0.004, 0.50, 0.02, {168, 160, 150}};
    case MaterialKind::kPaint: return {"paint", 128, 0.01, 0.85, 0.06, {232, 230, 222}};
    case MaterialKind::kFormworkPlywood: return {"formwork-plywood", 256, 0.005, 0.60, 0.08, {190, 150, 90}};
    case MaterialKind::kScreed: return {"screed", 256, 0.006, 0.50, 0.04, {125, 122, 118}};
    case MaterialKind::kTiles: return {"tiles", 256, 0.0025, 0.65, 0.30, {200, 198, 190}};
    case MaterialKind::kMetal: return {"galvanised-metal", 64, 0.01, 0.45, 0.55, {170, 174, 178}};
    case MaterialKind::kWood: return {"wood", 128, 0.004, 0.60, 0.05, {160, 120, 75}};
    case MaterialKind::kPlastic: return {"plastic", 64, 0.01, 0.70, 0.15, {220, 120, 40}};
    case MaterialKind::kPrint: return {"print", 256, 0.002, 0.70, 0.10, {240, 240, 240}};
    case MaterialKind::kGlass: return {"glass", 16, 0.05, 0.05, 0.95, {160, 190, 200}};
  }
  return {"unknown", 16, 0.05, 0.5, 0.05, {128, 128, 128}};
}

void Fill(Material* m, const Spec& spec, MaterialKind kind, Rng& rng) {
  const int n = spec.size;
  m->texture = Image<Rgb8>(n, n);
  const auto fine = Octaves(rng, 8, 5);
  const auto coarse = Octaves(rng, 2, 3);
  // Kind-specific random layout (block jitter, print blobs) drawn once, before the pixels.
  std::vector<double> block_shade(64);
  for (double& s : block_shade) s = 0.85 + 0.3 * UniformUnit(rng);
  std::vector<Eigen::Vector3d> blobs(40);
  for (auto& b : blobs) b = {UniformUnit(rng), UniformUnit(rng), 0.02 + 0.08 * UniformUnit(rng)};
  std::vector<Rgb8> ink(40);
  for (auto& c : ink) {
    c = {Clamp8(255 * UniformUnit(rng)), Clamp8(255 * UniformUnit(rng)), Clamp8(255 * UniformUnit(rng))};
  }
  std::vector<Eigen::Vector2d> screws(24);
  for (auto& s : screws) s = {UniformUnit(rng), UniformUnit(rng)};

  for (int v = 0; v < n; ++v) {
    for (int u = 0; u < n; ++u) {
      const double x = (u + 0.5) / n, y = (v + 0.5) / n;
      const double f = Fractal(fine, x, y), c = Fractal(coarse, x, y);
      double shade = 1.0;
      Rgb8 colour = spec.base;
      switch (kind) {
        case MaterialKind::kBareConcrete: {
          shade = 0.75 + 0.35 * c + 0.25 * (f - 0.5);
          const double pore = fine.back().At(x * 3.0 - std::floor(x * 3.0), y * 3.0 - std::floor(y * 3.0));
          if (pore > 0.92) shade *= 0.55;  // air voids: small dark pits
          break;
        }
        case MaterialKind::kGypsumBoard: {
          shade = 0.97 + 0.04 * (f - 0.5);
          // One board is 1.28 m wide here (the texture's width): a taped joint at its edge.
          if (u < 3 || u >= n - 3) shade *= 0.9;
          for (const auto& s : screws) {
            const double dx = std::abs(x - s.x()) * n, dy = std::abs(y - s.y()) * n;
            if (dx < 1.2 && dy < 1.2) shade *= 0.7;
          }
          break;
        }
        case MaterialKind::kMasonry: {
          // Blocks 0.39 x 0.19 m with 10 mm joints, running bond; the texture is 1.024 m.
          const double mx = x * n * spec.texel_m, my = y * n * spec.texel_m;
          const int row = static_cast<int>(std::floor(my / 0.2));
          const double ox = mx + (row % 2) * 0.2;
          const int col = static_cast<int>(std::floor(ox / 0.4));
          const bool joint = std::fmod(my, 0.2) < 0.01 || std::fmod(ox, 0.4) < 0.01;
          shade = joint ? 0.6 : block_shade[(row * 7 + col) % 64] * (0.9 + 0.2 * f);
          break;
        }
        case MaterialKind::kPaint:
          shade = 0.99 + 0.02 * (f - 0.5);
          break;
        case MaterialKind::kFormworkPlywood: {
          const double grain = std::sin((y * 40.0 + 6.0 * c) * 2.0 * M_PI);
          shade = 0.85 + 0.1 * grain + 0.15 * (f - 0.5);
          if (v < 2 || u < 2) shade *= 0.5;  // panel seams
          break;
        }
        case MaterialKind::kScreed:
          shade = 0.85 + 0.2 * c + 0.2 * (f - 0.5);
          break;
        case MaterialKind::kTiles: {
          const bool grout = (u % 64) < 2 || (v % 64) < 2;  // 0.16 m tiles
          shade = grout ? 0.55 : 0.95 + 0.1 * (c - 0.5);
          break;
        }
        case MaterialKind::kMetal:
          shade = 0.9 + 0.2 * (f - 0.5);
          break;
        case MaterialKind::kWood:
          shade = 0.85 + 0.12 * std::sin((y * 20.0 + 4.0 * c) * 2.0 * M_PI) + 0.1 * (f - 0.5);
          break;
        case MaterialKind::kPlastic:
          shade = 0.97 + 0.06 * (f - 0.5);
          break;
        case MaterialKind::kPrint: {
          for (size_t b = 0; b < blobs.size(); ++b) {
            const double dx = x - blobs[b].x(), dy = y - blobs[b].y();
            if (std::max(std::abs(dx), std::abs(dy)) < blobs[b].z()) colour = ink[b];
          }
          shade = 0.95 + 0.1 * (f - 0.5);
          break;
        }
        case MaterialKind::kGlass:
          shade = 1.0;
          break;
      }
      m->texture(u, v) = Shade(colour, shade);
    }
  }
}

}  // namespace

const char* ToString(MaterialKind kind) { return SpecOf(kind).name; }

Material MakeMaterial(MaterialKind kind, std::uint64_t seed) {
  const Spec spec = SpecOf(kind);
  Material m;
  m.name = spec.name;
  m.texel_size_m = spec.texel_m;
  m.ir_reflectance = spec.ir;
  m.specularity = spec.specular;
  Rng rng(seed ^ (0x51ed2701ull * (static_cast<std::uint64_t>(kind) + 1)));
  Fill(&m, spec, kind, rng);
  return m;
}

}  // namespace bimslam::scenes

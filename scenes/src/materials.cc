#include "bimslam/scenes/materials.h"

#include <algorithm>
#include <cmath>
#include <future>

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
  // cells: a power of two (the wrap is a mask).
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
    return values_[(y & (cells_ - 1)) * cells_ + (x & (cells_ - 1))];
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
  int size;  // texels per side
  double texel_m;
  double ir;
  double specular;
  Rgb8 base;
};

Spec SpecOf(MaterialKind kind) {
  switch (kind) {
    case MaterialKind::kBareConcrete:
      return {"bare-concrete", 256, 0.006, 0.55, 0.03, {150, 148, 142}};
    case MaterialKind::kGypsumBoard:
      return {"gypsum-board", 256, 0.005, 0.80, 0.02, {214, 212, 205}};
    case MaterialKind::kMasonry:
      return {"masonry-blocks", 256, 0.004, 0.50, 0.02, {168, 160, 150}};
    case MaterialKind::kPaint:
      return {"paint", 128, 0.01, 0.85, 0.06, {226, 223, 214}};
    case MaterialKind::kFormworkPlywood:
      return {"formwork-plywood", 256, 0.005, 0.60, 0.08, {190, 150, 90}};
    case MaterialKind::kScreed:
      return {"screed", 256, 0.006, 0.50, 0.04, {125, 122, 118}};
    case MaterialKind::kTiles:
      return {"tiles", 256, 0.0025, 0.65, 0.30, {200, 198, 190}};
    case MaterialKind::kMetal:
      return {"galvanised-metal", 64, 0.01, 0.45, 0.55, {170, 174, 178}};
    case MaterialKind::kWood:
      return {"wood", 128, 0.004, 0.60, 0.05, {160, 120, 75}};
    case MaterialKind::kPlastic:
      return {"plastic", 64, 0.01, 0.70, 0.15, {220, 120, 40}};
    case MaterialKind::kPrint:
      return {"print", 256, 0.002, 0.70, 0.10, {240, 240, 240}};
    case MaterialKind::kGlass:
      return {"glass", 16, 0.05, 0.05, 0.95, {160, 190, 200}};
    case MaterialKind::kFitting:
      return {"fitting-plastic", 64, 0.002, 0.80, 0.20, {248, 248, 245}};
    case MaterialKind::kDocument:
      return {"printed-paper", 256, 0.001, 0.80, 0.05, {244, 243, 238}};
    case MaterialKind::kRadiator:
      return {"radiator-enamel", 128, 0.002, 0.80, 0.25, {238, 237, 232}};
    case MaterialKind::kSignalRed:
      return {"signal-red", 64, 0.004, 0.60, 0.30, {196, 32, 28}};
    case MaterialKind::kChalk:
      return {"chalk-line", 64, 0.002, 0.70, 0.02, {70, 112, 196}};
    case MaterialKind::kSprayPaint:
      return {"spray-paint", 64, 0.003, 0.60, 0.05, {250, 96, 24}};
    case MaterialKind::kTape:
      return {"tape", 64, 0.002, 0.70, 0.25, {232, 198, 44}};
    case MaterialKind::kScuff:
      return {"scuff-marks", 128, 0.002, 0.80, 0.05, {226, 223, 214}};
    case MaterialKind::kCork:
      return {"cork", 128, 0.002, 0.50, 0.02, {172, 124, 76}};
    case MaterialKind::kRubber:
      return {"black-rubber", 32, 0.005, 0.20, 0.10, {46, 46, 48}};
    case MaterialKind::kCeilingTile:
      return {"ceiling-tiles", 256, 0.0025, 0.80, 0.02, {228, 228, 224}};
  }
  return {"unknown", 16, 0.05, 0.5, 0.05, {128, 128, 128}};
}

// Printed text: lines of words in a column with margins, one glyph row 3 texels high on a
// 6-texel line pitch; `ink[row][u]` says whether a word covers texel column u.
struct TextRows {
  std::vector<std::vector<bool>> ink;
};

TextRows LayOutText(int n, Rng& rng) {
  TextRows rows;
  const int lines = n / 6;
  rows.ink.assign(lines, std::vector<bool>(n, false));
  const int margin = n / 10;
  for (int line = 0; line < lines; ++line) {
    if (line % 9 == 8 || UniformUnit(rng) < 0.08) continue;  // paragraph breaks
    const int end = n - margin - static_cast<int>(UniformUnit(rng) * (line % 9 == 7 ? n / 2 : n / 8));
    for (int u = margin; u < end;) {
      const int word = 2 + static_cast<int>(UniformUnit(rng) * 9);
      for (int k = u; k < std::min(end, u + word); ++k) rows.ink[line][k] = true;
      u += word + 2 + static_cast<int>(UniformUnit(rng) * 2);
    }
  }
  return rows;
}

double DocumentShade(int u, int v, const TextRows& rows, double f) {
  const int line = v / 6, within = v % 6;
  const bool glyph = line < static_cast<int>(rows.ink.size()) && within >= 1 && within <= 3 && rows.ink[line][u] &&
                     ((u * 7 + v * 3) % 5 != 0);
  return glyph ? 0.2 + 0.1 * f : 0.98 + 0.03 * (f - 0.5);
}

// One texture of the kind: its layout (joints, grids, studs) from the texel coordinates, its
// shading over tens of centimetres from `coarse` (the same for every variant, so that the seams
// between the repeat cells of a surface are no more than a fine-grain step), its fine grain and
// random detail (shades, screws, pores, print, a panel's wood grain) from `rng`.
Image<Rgb8> Fill(const Spec& spec, MaterialKind kind, Rng& rng, const std::vector<double>& coarse) {
  const int n = spec.size;
  Image<Rgb8> texture(n, n);
  const auto fine = Octaves(rng, 8, 5);
  // This variant's own coarse layer, for what is one piece per repeat cell (a formwork panel,
  // its seams along the cell's edges): the first variant's is `coarse`.
  const auto own = Octaves(rng, 2, 3);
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
  const TextRows text_rows = LayOutText(n, rng);

  for (int v = 0; v < n; ++v) {
    for (int u = 0; u < n; ++u) {
      const double x = (u + 0.5) / n, y = (v + 0.5) / n;
      const double f = Fractal(fine, x, y), c = coarse[static_cast<size_t>(v) * n + u];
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
          // One board is 1.28 m wide here (the texture's width): a taped joint at its edge under
          // a feathered band of compound, and the screws along the studs (the joint and the
          // middle) spotted with compound.
          if (u < 3 || u >= n - 3) shade *= 0.9;
          {
            const double from_joint = std::min(u, n - u) * spec.texel_m;
            if (from_joint < 0.08) shade *= 1.0 + 0.05 * (1.0 - from_joint / 0.08) * (0.6 + 0.8 * c);
          }
          for (int stud : {0, n / 2}) {
            if (std::min(std::abs(u - stud), n - std::abs(u - stud)) > 7) continue;  // no screw within 5 texels
            for (int row = 0; row < 5; ++row) {
              const double su = stud + 4.0 * (screws[row].x() - 0.5),
                           sv = (row + 0.5) * n / 5.0 + 6.0 * (screws[row].y() - 0.5);
              const double du = std::min(std::abs(u - su), n - std::abs(u - su)), dv = std::abs(v - sv);
              const double r = std::hypot(du, dv);
              if (r < 1.2)
                shade *= 0.7;
              else if (r < 5.0)
                shade *= 1.05;
            }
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
          // Uneven coverage and soiling over tens of centimetres, a faint roller stipple below:
          // gradients a corner detector does not fire on.
          shade = 0.97 + 0.05 * (c - 0.5) + 0.02 * (f - 0.5);
          break;
        case MaterialKind::kFormworkPlywood: {
          // One panel per repeat, its own grain.
          const double grain = std::sin((y * 40.0 + 6.0 * Fractal(own, x, y)) * 2.0 * M_PI);
          shade = 0.85 + 0.1 * grain + 0.15 * (f - 0.5);
          if (v < 2 || u < 2) shade *= 0.5;  // panel seams
          break;
        }
        case MaterialKind::kScreed:
          shade = 0.85 + 0.2 * c + 0.2 * (f - 0.5);
          break;
        case MaterialKind::kTiles: {
          const bool grout = (u % 64) < 2 || (v % 64) < 2;  // 0.16 m tiles
          // Vinyl-like flecks on the tiles.
          const double fleck = fine.back().At(x * 2.0 - std::floor(x * 2.0), y * 2.0 - std::floor(y * 2.0));
          shade = grout ? 0.55 : (fleck > 0.85 ? 0.8 : 0.95) + 0.1 * (c - 0.5);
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
        case MaterialKind::kFitting:
        case MaterialKind::kSignalRed:
        case MaterialKind::kTape:
          shade = 0.97 + 0.06 * (f - 0.5);
          break;
        case MaterialKind::kRubber:
          shade = 0.9 + 0.2 * (f - 0.5);
          break;
        case MaterialKind::kDocument:
          shade = DocumentShade(u, v, text_rows, f);
          break;
        case MaterialKind::kRadiator: {
          // Vertical channels at a 51 mm pitch, rounded: a shaded groove between them.
          const double phase = std::fmod(u, n / 5.0) / (n / 5.0);
          shade = (0.9 + 0.1 * std::sin(phase * M_PI)) * (phase < 0.06 ? 0.72 : 1.0) + 0.02 * (f - 0.5);
          break;
        }
        case MaterialKind::kChalk:
        case MaterialKind::kSprayPaint:
          // Patchy coverage: the line is denser in places, the ground shows through.
          shade = 0.75 + 0.5 * f;
          break;
        case MaterialKind::kScuff: {
          // Streaks along u on the paint's colour: rubbed-off rubber and dirt.
          const double streak = Fractal(fine, x, 0.25 * y + 0.75 * c);
          if (streak > 0.58) colour = {90, 86, 80};
          shade = streak > 0.58 ? 0.8 + 0.8 * (streak - 0.58) : 0.99 + 0.02 * (f - 0.5);
          break;
        }
        case MaterialKind::kCeilingTile: {
          // One 0.6 m tile per repeat: a 24 mm T-bar along two edges, the tile's recessed edge in
          // its shadow, and fissures over the tile.
          const int bar = 10;
          if (u < bar || v < bar) {
            shade = 1.04;
          } else if (u < bar + 2 || v < bar + 2) {
            shade = 0.8;
          } else {
            const double fissure = fine.back().At(x * 3.0 - std::floor(x * 3.0), y * 3.0 - std::floor(y * 3.0));
            shade = (fissure > 0.82 ? 0.72 : 0.94) + 0.04 * (f - 0.5);
          }
          break;
        }
        case MaterialKind::kCork: {
          const double grain = fine.back().At(x, y);
          shade = 0.7 + 0.5 * grain + 0.1 * (c - 0.5);
          break;
        }
      }
      texture(u, v) = Shade(colour, shade);
    }
  }
  return texture;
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
  const std::uint64_t kind_seed = seed ^ (0x51ed2701ull * (static_cast<std::uint64_t>(kind) + 1));
  Rng first(kind_seed);
  Octaves(first, 8, 5);
  const std::vector<TileableNoise> octaves = Octaves(first, 2, 3);
  std::vector<double> coarse(static_cast<size_t>(spec.size) * spec.size);  // at the texel centres
  for (int v = 0; v < spec.size; ++v) {
    for (int u = 0; u < spec.size; ++u) {
      coarse[static_cast<size_t>(v) * spec.size + u] = Fractal(octaves, (u + 0.5) / spec.size, (v + 0.5) / spec.size);
    }
  }
  // The variants are independent draws: made in parallel, each from its own seed.
  std::vector<std::future<Image<Rgb8>>> variants;
  for (int variant = 0; variant < kTextureVariants; ++variant) {
    variants.push_back(std::async(std::launch::async, [&, variant] {
      Rng rng(variant == 0 ? kind_seed : Mix64(kind_seed + 0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(variant)));
      return Fill(spec, kind, rng, coarse);
    }));
  }
  for (auto& variant : variants) m.textures.push_back(variant.get());
  return m;
}

}  // namespace bimslam::scenes

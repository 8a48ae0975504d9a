// The segmentation-network model: a panoptic network's wall and floor output, made from the
// frame's semantic classes alone. Instance and face ids are never read: a network has no way to
// know which wall a pixel belongs to beyond what the image shows, so its instances are
// connected components, and its errors are those of a per-pixel classifier (see walls.h).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "bimslam/slam/walls.h"
#include "walls/segmenter_support.h"

namespace bimslam::slam {
namespace {

cv::Mat MaskOf(const Image<SemanticClass>& semantic, bool (*in_class)(SemanticClass)) {
  cv::Mat mask(semantic.height(), semantic.width(), CV_8U);
  const SemanticClass* s = semantic.data();
  for (int i = 0; i < semantic.width() * semantic.height(); ++i) mask.data[i] = in_class(s[i]) ? 255 : 0;
  return mask;
}

bool IsWall(SemanticClass c) { return c == SemanticClass::kWall; }
bool IsFloor(SemanticClass c) { return c == SemanticClass::kFloor; }

// Component labels (CV_32S, 0 = background) and per-component stats, 8-connected as a network's
// mask is read.
struct Components {
  cv::Mat labels, stats;
  int count = 0;  // including the background
};

Components ComponentsOf(const cv::Mat& mask) {
  Components c;
  cv::Mat centroids;
  c.count = cv::connectedComponentsWithStats(mask, c.labels, c.stats, centroids, 8, CV_32S);
  return c;
}

// Sets the mask's pixels of the components whose flag is set to `value`.
void SetComponents(const Components& c, const std::vector<char>& selected, std::uint8_t value, cv::Mat* mask) {
  const std::int32_t* label = c.labels.ptr<std::int32_t>();
  for (int i = 0; i < mask->rows * mask->cols; ++i) {
    if (label[i] > 0 && selected[label[i]]) mask->data[i] = value;
  }
}

class NetworkSegmenter : public Segmenter {
 public:
  NetworkSegmenter(const NetworkSegmenterOptions& o, std::uint64_t seed) : options_(o), seed_(seed) {}

  Segmentation Segment(const RgbdFrame& frame, const CameraModel&, const std::optional<Eigen::Vector3d>&) override {
    if (!frame.labels) throw std::invalid_argument("the network segmenter needs frames with semantic labels");
    const Image<SemanticClass>& semantic = frame.labels->semantic;
    // One stream per effect, so that changing one rate leaves the other effects' draws alone.
    Rng frame_rng = FrameRng(seed_, frame.t_ns);
    Rng miss_rng(frame_rng()), false_positive_rng(frame_rng()), border_rng(frame_rng()), shuffle_rng(frame_rng());

    cv::Mat wall = MaskOf(semantic, IsWall);
    DropMissedWalls(MaskOf(semantic, IsClutter), miss_rng, &wall);
    AddFalsePositives(MaskOf(semantic, IsPlanarClutter), false_positive_rng, &wall);
    ShiftBorder(border_rng, &wall);
    return Regions(wall, MaskOf(semantic, IsFloor), shuffle_rng);
  }

 private:
  // Whole wall segments (connected pieces of the true wall mask) the network does not find.
  void DropMissedWalls(const cv::Mat& clutter, Rng& rng, cv::Mat* wall) const {
    const Components c = ComponentsOf(*wall);
    cv::Mat clutter_sum;
    cv::integral(clutter / 255, clutter_sum, CV_32S);
    const double image_pixels = static_cast<double>(wall->rows) * wall->cols;
    std::vector<char> missed(c.count, 0);
    for (int k = 1; k < c.count; ++k) {
      const int x = c.stats.at<int>(k, cv::CC_STAT_LEFT), y = c.stats.at<int>(k, cv::CC_STAT_TOP);
      const int bw = c.stats.at<int>(k, cv::CC_STAT_WIDTH), bh = c.stats.at<int>(k, cv::CC_STAT_HEIGHT);
      const double area = c.stats.at<int>(k, cv::CC_STAT_AREA);
      const double cluttered = clutter_sum.at<int>(y + bh, x + bw) - clutter_sum.at<int>(y, x + bw) -
                               clutter_sum.at<int>(y + bh, x) + clutter_sum.at<int>(y, x);
      const double p = NetworkMissProbability(options_, area / image_pixels, cluttered / (cluttered + area));
      missed[k] = UniformUnit(rng) < p;  // drawn for every segment whatever the rates
    }
    SetComponents(c, missed, 0, wall);
  }

  // Wall-like furniture and board stacks called wall, a connected piece at a time.
  void AddFalsePositives(const cv::Mat& planar_clutter, Rng& rng, cv::Mat* wall) const {
    const Components c = ComponentsOf(planar_clutter);
    std::vector<char> called_wall(c.count, 0);
    for (int k = 1; k < c.count; ++k) called_wall[k] = UniformUnit(rng) < options_.false_positive_probability;
    SetComponents(c, called_wall, 255, wall);
  }

  // The mask's boundary eroded or dilated by the frame's shift in [-border_pixels, border_pixels].
  void ShiftBorder(Rng& rng, cv::Mat* wall) const {
    const int shift = static_cast<int>(UniformIndex(rng, 2 * options_.border_pixels + 1)) - options_.border_pixels;
    if (shift == 0) return;
    const int size = 2 * std::abs(shift) + 1;
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(size, size));
    if (shift < 0) cv::erode(*wall, *wall, kernel);
    if (shift > 0) cv::dilate(*wall, *wall, kernel);
  }

  // Instances are the predicted mask's connected pieces: walls meeting at a corner, coplanar
  // neighbours and clutter called wall beside a wall are one instance; a wall split by an
  // occluder is two. The floor class is one region where no wall is. Region indices are
  // shuffled so that they carry no identity from frame to frame.
  Segmentation Regions(const cv::Mat& wall, const cv::Mat& floor, Rng& rng) const {
    const Components c = ComponentsOf(wall);
    const int walls = c.count - 1;
    const bool has_floor = cv::countNonZero(floor & ~wall) > 0;
    const int regions = walls + (has_floor ? 1 : 0);
    std::vector<int> index(regions);
    std::iota(index.begin(), index.end(), 0);
    for (int i = regions - 1; i > 0; --i) std::swap(index[i], index[UniformIndex(rng, i + 1)]);

    Segmentation out;
    out.region = Image<std::int32_t>(wall.cols, wall.rows, -1);
    out.kinds.assign(regions, RegionKind::kWall);
    if (has_floor) out.kinds[index[walls]] = RegionKind::kFloor;
    const std::int32_t* label = c.labels.ptr<std::int32_t>();
    std::int32_t* region = out.region.data();
    for (int i = 0; i < wall.rows * wall.cols; ++i) {
      if (label[i] > 0)
        region[i] = index[label[i] - 1];
      else if (has_floor && floor.data[i])
        region[i] = index[walls];
    }
    return out;
  }

  NetworkSegmenterOptions options_;
  std::uint64_t seed_;
};

}  // namespace

double NetworkMissProbability(const NetworkSegmenterOptions& o, double image_share, double clutter_share) {
  const double small = o.small_wall_share > 0.0 ? std::exp(-image_share / o.small_wall_share) : 0.0;
  return 1.0 - (1.0 - o.miss_probability) * (1.0 - small) * (1.0 - o.clutter_miss_probability * clutter_share);
}

std::unique_ptr<Segmenter> MakeNetworkSegmenter(const NetworkSegmenterOptions& options, std::uint64_t seed) {
  return std::make_unique<NetworkSegmenter>(options, seed);
}

}  // namespace bimslam::slam

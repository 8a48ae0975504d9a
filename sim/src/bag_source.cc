#include "bimslam/sim/bag_source.h"

#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "bimslam/core/input_error.h"

namespace bimslam::sim {
namespace {

constexpr const char* kDepthImage = "/device_0/sensor_0/Depth_0/image/data";
constexpr const char* kColourImage = "/device_0/sensor_1/Color_0/image/data";
constexpr const char* kDepthInfo = "/device_0/sensor_0/Depth_0/info/camera_info";
constexpr const char* kColourInfo = "/device_0/sensor_1/Color_0/info/camera_info";
constexpr const char* kDepthTf = "/device_0/sensor_0/Depth_0/tf/0";
constexpr const char* kColourTf = "/device_0/sensor_1/Color_0/tf/0";
constexpr const char* kDepthUnits = "/device_0/sensor_0/option/Depth Units/value";

// A reader of ROS 1 serialised messages (little endian, strings and arrays with a uint32
// length): just what sensor_msgs/Image, CameraInfo and geometry_msgs/Transform need.
class Reader {
 public:
  Reader(const std::vector<std::uint8_t>& bytes, const std::string& where) : bytes_(bytes), where_(where) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T value;
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  std::string String() {
    const auto n = Get<std::uint32_t>();
    Need(n);
    std::string s(reinterpret_cast<const char*>(bytes_.data() + at_), n);
    at_ += n;
    return s;
  }
  const std::uint8_t* Bytes(size_t n) {
    Need(n);
    const std::uint8_t* p = bytes_.data() + at_;
    at_ += n;
    return p;
  }
  void Header() {
    Get<std::uint32_t>();  // seq
    Get<std::uint32_t>();  // stamp sec
    Get<std::uint32_t>();  // stamp nsec
    String();              // frame_id
  }

 private:
  void Need(size_t n) const {
    if (at_ + n > bytes_.size()) throw InputError(where_, "message shorter than its type says");
  }
  const std::vector<std::uint8_t>& bytes_;
  std::string where_;
  size_t at_ = 0;
};

std::vector<std::uint8_t> Raw(const rosbag::MessageInstance& m) {
  std::vector<std::uint8_t> bytes(m.size());
  ros::serialization::OStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
  m.write(stream);
  return bytes;
}

CameraModel ParseCameraInfo(const std::vector<std::uint8_t>& bytes, const std::string& where) {
  Reader r(bytes, where);
  r.Header();
  CameraModel c;
  c.height = static_cast<int>(r.Get<std::uint32_t>());
  c.width = static_cast<int>(r.Get<std::uint32_t>());
  r.String();  // distortion model
  const auto n = r.Get<std::uint32_t>();
  std::vector<double> d(n);
  for (double& x : d) x = r.Get<double>();
  double K[9];
  for (double& x : K) x = r.Get<double>();
  c.fx = K[0];
  c.cx = K[2];
  c.fy = K[4];
  c.cy = K[5];
  for (size_t i = 0; i < std::min<size_t>(5, d.size()); ++i) c.distortion[i] = d[i];
  if (!c.Validate().empty()) throw InputError(where, "camera info: " + c.Validate().front());
  return c;
}

Pose ParseTransform(const std::vector<std::uint8_t>& bytes, const std::string& where) {
  Reader r(bytes, where);
  const double tx = r.Get<double>(), ty = r.Get<double>(), tz = r.Get<double>();
  const double qx = r.Get<double>(), qy = r.Get<double>(), qz = r.Get<double>(), qw = r.Get<double>();
  if (std::abs(Eigen::Quaterniond(qw, qx, qy, qz).norm() - 1.0) > 1e-3)
    throw InputError(where, "extrinsics rotation is not a unit quaternion");
  return Pose(Eigen::Quaterniond(qw, qx, qy, qz), Eigen::Vector3d(tx, ty, tz));
}

struct ImageMessage {
  int width, height;
  std::string encoding;
  std::uint32_t step;
  const std::uint8_t* data;
  size_t size;
};

ImageMessage ParseImage(const std::vector<std::uint8_t>& bytes, const std::string& where) {
  Reader r(bytes, where);
  r.Header();
  ImageMessage m;
  m.height = static_cast<int>(r.Get<std::uint32_t>());
  m.width = static_cast<int>(r.Get<std::uint32_t>());
  m.encoding = r.String();
  r.Get<std::uint8_t>();  // is_bigendian
  m.step = r.Get<std::uint32_t>();
  m.size = r.Get<std::uint32_t>();
  m.data = r.Bytes(m.size);
  if (m.size < static_cast<size_t>(m.step) * m.height) throw InputError(where, "image data shorter than step x height");
  return m;
}

}  // namespace

struct BagSource::Impl {
  rosbag::Bag bag;
  std::vector<rosbag::MessageInstance> colour, depth;
};

BagSource::BagSource(const std::string& path) : impl_(std::make_unique<Impl>()), path_(path) {
  try {
    impl_->bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError(path, std::string("cannot be read as a ROS bag: ") + e.what());
  }
  bool have_depth_info = false, have_colour_info = false;
  std::optional<Pose> T_ref_depth, T_ref_colour;
  rosbag::View view(impl_->bag);
  for (const rosbag::MessageInstance& m : view) {
    const std::string& topic = m.getTopic();
    const std::string where = path + " (" + topic + ")";
    if (topic == kDepthImage) {
      impl_->depth.push_back(m);
    } else if (topic == kColourImage) {
      impl_->colour.push_back(m);
    } else if (topic == kDepthInfo) {
      depth_camera_ = ParseCameraInfo(Raw(m), where);
      have_depth_info = true;
    } else if (topic == kColourInfo) {
      colour_camera_ = ParseCameraInfo(Raw(m), where);
      have_colour_info = true;
    } else if (topic == kDepthTf) {
      T_ref_depth = ParseTransform(Raw(m), where);
    } else if (topic == kColourTf) {
      T_ref_colour = ParseTransform(Raw(m), where);
    } else if (topic == kDepthUnits) {
      const auto bytes = Raw(m);
      depth_unit_m_ = Reader(bytes, where).Get<float>();
    }
  }
  if (impl_->depth.empty() || impl_->colour.empty() || !have_depth_info || !have_colour_info) {
    throw InputError(path, "needs depth and colour image streams with their camera info (RealSense topics)");
  }
  // The stream extrinsics are given against the device's reference stream.
  T_colour_depth_ = T_ref_colour.value_or(Pose()).Inverse() * T_ref_depth.value_or(Pose());
  // Pair each colour frame with the nearest depth frame in time: within half the depth stream's
  // frame period (its median interval; the recording may run at 6 to 90 Hz), at least 50 ms.
  std::vector<double> intervals;
  for (size_t d = 1; d < impl_->depth.size(); ++d) {
    intervals.push_back(impl_->depth[d].getTime().toSec() - impl_->depth[d - 1].getTime().toSec());
  }
  std::sort(intervals.begin(), intervals.end());
  const double limit = std::max(0.05, intervals.empty() ? 0.0 : 0.5 * intervals[intervals.size() / 2]);
  for (size_t c = 0; c < impl_->colour.size(); ++c) {
    const double tc = impl_->colour[c].getTime().toSec();
    size_t best = 0;
    for (size_t d = 1; d < impl_->depth.size(); ++d) {
      if (std::abs(impl_->depth[d].getTime().toSec() - tc) < std::abs(impl_->depth[best].getTime().toSec() - tc))
        best = d;
    }
    if (std::abs(impl_->depth[best].getTime().toSec() - tc) <= limit) pairs_.emplace_back(c, best);
  }
  if (pairs_.empty()) throw InputError(path, "no colour frame has a depth frame within half a frame period");
}

BagSource::~BagSource() = default;

std::optional<SourceFrame> BagSource::Next() {
  if (next_ >= pairs_.size()) return std::nullopt;
  const auto [c, d] = pairs_[next_++];
  const auto colour_bytes = Raw(impl_->colour[c]);
  const auto depth_bytes = Raw(impl_->depth[d]);
  const ImageMessage colour = ParseImage(colour_bytes, path_ + " (" + kColourImage + ")");
  const ImageMessage depth = ParseImage(depth_bytes, path_ + " (" + kDepthImage + ")");
  if (colour.encoding != "rgb8" || colour.width != colour_camera_.width || colour.height != colour_camera_.height) {
    throw InputError(path_, "colour frame must be rgb8 at the camera info's size, found " + colour.encoding);
  }
  if ((depth.encoding != "mono16" && depth.encoding != "16UC1") || depth.width != depth_camera_.width ||
      depth.height != depth_camera_.height) {
    throw InputError(path_, "depth frame must be 16-bit at the camera info's size, found " + depth.encoding);
  }
  SourceFrame f;
  const ros::Time t = impl_->colour[c].getTime();
  f.frame.t_ns = static_cast<std::int64_t>(t.sec) * 1000000000 + t.nsec;
  f.frame.colour = Image<Rgb8>(colour.width, colour.height);
  for (int v = 0; v < colour.height; ++v) {
    std::memcpy(f.frame.colour.row(v), colour.data + static_cast<size_t>(v) * colour.step, 3 * colour.width);
  }
  Image<float> raw(depth.width, depth.height);
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      std::uint16_t value;
      std::memcpy(&value, depth.data + static_cast<size_t>(v) * depth.step + 2 * u, 2);
      raw(u, v) = value == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(value * depth_unit_m_);
    }
  }
  f.frame.depth = DepthAligner(depth_camera_, colour_camera_, T_colour_depth_).Align(raw);
  return f;
}

std::optional<double> BagSource::depth_noise_at_1m() const {
  DepthImagerProfile recorded = NamedProfile("d435i-848").depth;  // the datasheet's noise and baseline
  recorded.fx = depth_camera_.fx;
  return recorded.NoiseAt1m();
}

}  // namespace bimslam::sim

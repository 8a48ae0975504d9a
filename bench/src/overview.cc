#include "bimslam/bench/overview.h"

#include <GL/osmesa.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::bench {
namespace {

using Vec3 = Eigen::Vector3d;

// Light tints per class: the scene is context, the trajectories and the map are the subject.
Eigen::Vector3f ClassColour(SemanticClass c) {
  switch (c) {
    case SemanticClass::kWall:
      return {0.80f, 0.76f, 0.70f};
    case SemanticClass::kFloor:
      return {0.90f, 0.90f, 0.88f};
    case SemanticClass::kDoor:
    case SemanticClass::kFurniture:
      return {0.70f, 0.55f, 0.40f};
    case SemanticClass::kWindow:
      return {0.60f, 0.75f, 0.85f};
    case SemanticClass::kPipe:
    case SemanticClass::kScaffold:
    case SemanticClass::kStud:
      return {0.60f, 0.62f, 0.66f};
    default:
      return {0.85f, 0.70f, 0.50f};
  }
}

struct Camera {
  Eigen::Matrix4d projection, view;
};

Vec3 ViewDirection(const OverviewOptions& o) {  // from the target towards the eye
  return {std::cos(o.elevation_rad) * std::cos(o.azimuth_rad), std::cos(o.elevation_rad) * std::sin(o.azimuth_rad),
          std::sin(o.elevation_rad)};
}

// The nearest eye along the view direction that keeps every corner of the box inside the
// frustum (with a margin at the top for the legend).
Camera PlaceCamera(const Eigen::AlignedBox3d& box, const OverviewOptions& o) {
  const double aspect = static_cast<double>(o.width) / o.height;
  const double ty = std::tan(0.5 * o.vertical_fov_rad), tx = ty * aspect;
  const Vec3 target = box.center(), forward = -ViewDirection(o);
  const Vec3 right = forward.cross(Vec3::UnitZ()).normalized(), up = right.cross(forward);
  double distance = 0.1;
  for (int k = 0; k < 8; ++k) {
    const Vec3 p = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)) - target;
    distance = std::max({distance, std::abs(right.dot(p)) / (0.95 * tx) - forward.dot(p),
                         std::abs(up.dot(p)) / (0.85 * ty) - forward.dot(p)});
  }
  const Vec3 eye = target - distance * forward;
  double near = 1e9, far = 0.0;
  for (int k = 0; k < 8; ++k) {
    const double z = forward.dot(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)) - eye);
    near = std::min(near, z);
    far = std::max(far, z);
  }
  near = std::max(0.05, 0.5 * near);
  far = 1.5 * far + 1.0;
  Camera camera;
  const double f = 1.0 / ty;
  camera.projection << f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far),
      2.0 * far * near / (near - far), 0, 0, -1, 0;
  Eigen::Matrix3d R;
  R.row(0) = right;
  R.row(1) = up;
  R.row(2) = -forward;
  camera.view.setIdentity();
  camera.view.topLeftCorner<3, 3>() = R;
  camera.view.topRightCorner<3, 1>() = -R * eye;
  return camera;
}

// The box framed: the scene, the BIM and the paths; the map only when there is nothing else
// (a map's stray points must not shrink the building to a dot).
Eigen::AlignedBox3d ContentBox(const OverviewContent& c) {
  Eigen::AlignedBox3d box;
  if (c.scene) {
    for (const scenes::Mesh& m : c.scene->meshes) {
      if (m.label.semantic == SemanticClass::kCeiling) continue;
      for (const Eigen::Vector3f& p : m.positions) box.extend(p.cast<double>());
    }
  }
  if (c.bim && !c.bim->walls.empty()) box.extend(c.bim->BoundingBox());
  for (const OverviewPath& path : c.paths) {
    for (const Vec3& p : path.points) box.extend(p);
  }
  if (box.isEmpty()) {
    for (const Vec3& p : c.map_points) box.extend(p);
  }
  if (box.isEmpty()) box.extend(Vec3(-1, -1, 0)).extend(Vec3(1, 1, 1));
  return box;
}

class OsMesaContext {
 public:
  OsMesaContext(int width, int height) : pixels_(static_cast<size_t>(width) * height * 4) {
    context_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!context_) throw std::runtime_error("overview: OSMesa could not create a context");
    if (!OSMesaMakeCurrent(context_, pixels_.data(), GL_UNSIGNED_BYTE, width, height)) {
      OSMesaDestroyContext(context_);
      throw std::runtime_error("overview: OSMesa could not bind a " + std::to_string(width) + "x" +
                               std::to_string(height) + " buffer");
    }
  }
  ~OsMesaContext() { OSMesaDestroyContext(context_); }
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;
  const std::vector<unsigned char>& pixels() const { return pixels_; }

 private:
  OSMesaContext context_ = nullptr;
  std::vector<unsigned char> pixels_;  // RGBA, bottom row first
};

// Flat-shaded triangles of the scene, one colour per triangle, drawn from client arrays.
void DrawScene(const scenes::Scene& scene, bool floor_pass, float opacity, const Vec3& light) {
  std::vector<float> xyz, rgba;
  for (const scenes::Mesh& m : scene.meshes) {
    const SemanticClass c = m.label.semantic;
    if (c == SemanticClass::kCeiling || (c == SemanticClass::kFloor) != floor_pass) continue;
    const Eigen::Vector3f base = ClassColour(c);
    for (const auto& t : m.triangles) {
      const Eigen::Vector3f &a = m.positions[t[0]], &b = m.positions[t[1]], &d = m.positions[t[2]];
      const Eigen::Vector3f n = (b - a).cross(d - a).normalized();
      const float shade = 0.6f + 0.4f * std::abs(n.dot(light.cast<float>()));
      for (const Eigen::Vector3f* p : {&a, &b, &d}) {
        xyz.insert(xyz.end(), {p->x(), p->y(), p->z()});
        rgba.insert(rgba.end(), {shade * base.x(), shade * base.y(), shade * base.z(), opacity});
      }
    }
  }
  if (xyz.empty()) return;
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, xyz.data());
  glColorPointer(4, GL_FLOAT, 0, rgba.data());
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(xyz.size() / 3));
  glDisableClientState(GL_COLOR_ARRAY);
  glDisableClientState(GL_VERTEX_ARRAY);
}

// The twelve edges of each wall's solid.
void DrawBimWalls(const bim::Model& model, float line_width) {
  glLineWidth(line_width);
  glColor3ub(40, 80, 200);
  glBegin(GL_LINES);
  for (const bim::Wall& w : model.walls) {
    const Vec3 h = 0.5 * w.thickness * w.normal, up = w.height * Vec3::UnitZ();
    const std::array<Vec3, 4> base = {w.start - h, w.end - h, w.end + h, w.start + h};
    for (int k = 0; k < 4; ++k) {
      const Vec3 &p = base[k], &q = base[(k + 1) % 4];
      for (const auto& [a, b] : {std::pair{p, q}, std::pair{Vec3(p + up), Vec3(q + up)}, std::pair{p, Vec3(p + up)}}) {
        glVertex3d(a.x(), a.y(), a.z());
        glVertex3d(b.x(), b.y(), b.z());
      }
    }
  }
  glEnd();
}

void DrawMap(const OverviewContent& c, float point_size) {
  assert(c.map_colours.empty() || c.map_colours.size() == c.map_points.size());
  glPointSize(point_size);
  glBegin(GL_POINTS);
  for (size_t i = 0; i < c.map_points.size(); ++i) {
    if (c.map_colours.empty()) {
      glColor3ub(110, 40, 150);
    } else {
      glColor3ub(c.map_colours[i].r, c.map_colours[i].g, c.map_colours[i].b);
    }
    glVertex3d(c.map_points[i].x(), c.map_points[i].y(), c.map_points[i].z());
  }
  glEnd();
}

void DrawPaths(const std::vector<OverviewPath>& paths, float line_width) {
  for (const OverviewPath& path : paths) {
    glColor3ub(path.colour.r, path.colour.g, path.colour.b);
    glLineWidth(line_width);
    glBegin(GL_LINE_STRIP);
    for (const Vec3& p : path.points) glVertex3d(p.x(), p.y(), p.z());
    glEnd();
    if (path.points.empty()) continue;
    glPointSize(3.0f * line_width);  // the start
    glBegin(GL_POINTS);
    glVertex3d(path.points.front().x(), path.points.front().y(), path.points.front().z());
    glEnd();
  }
}

cv::Scalar Bgr(const Rgb8& c) { return cv::Scalar(c.b, c.g, c.r); }

void DrawLegend(const OverviewContent& c, cv::Mat* image) {
  const auto text = [&](const std::string& s, int y, const cv::Scalar& colour) {
    cv::putText(*image, s, {40, y}, cv::FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv::LINE_AA);
  };
  int y = 22;
  if (!c.title.empty()) {
    cv::putText(*image, c.title, {12, y}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    y += 22;
  }
  for (const OverviewPath& p : c.paths) {
    cv::line(*image, {12, y - 5}, {34, y - 5}, Bgr(p.colour), 3, cv::LINE_AA);
    text(p.label, y, cv::Scalar(0, 0, 0));
    y += 18;
  }
  if (c.bim) {
    cv::rectangle(*image, cv::Rect(14, y - 10, 18, 8), cv::Scalar(200, 80, 40), 1, cv::LINE_AA);
    text("BIM walls (as planned)", y, cv::Scalar(0, 0, 0));
    y += 18;
  }
  if (!c.map_points.empty()) {
    cv::circle(*image, {23, y - 5}, 3, cv::Scalar(150, 40, 110), cv::FILLED, cv::LINE_AA);
    text("map (" + std::to_string(c.map_points.size()) + " points)", y, cv::Scalar(0, 0, 0));
    y += 18;
  }
  if (c.scene) text("as-built scene (faded)", y, cv::Scalar(90, 90, 90));
}

}  // namespace

OverviewPath TrajectoryPath(const StampedTrajectory& trajectory, const Pose& T_world_trajectory, const Rgb8& colour,
                            const std::string& label) {
  OverviewPath path{{}, colour, label};
  path.points.reserve(trajectory.size());
  for (const StampedPose& p : trajectory) path.points.push_back((T_world_trajectory * p.T_w_c).translation());
  return path;
}

std::vector<std::string> OverviewOptions::Validate() const {
  std::vector<std::string> problems;
  if (width < 16 || height < 16 || width > 8192 || height > 8192)
    problems.push_back("width and height must be in [16, 8192]");
  if (supersample < 1 || supersample > 4) problems.push_back("supersample must be in [1, 4]");
  if (!(elevation_rad > 0.0 && elevation_rad < 1.5707963267948966))
    problems.push_back("elevation_rad must be in (0, pi/2)");
  if (!(vertical_fov_rad > 0.05 && vertical_fov_rad < 2.5))
    problems.push_back("vertical_fov_rad must be in (0.05, 2.5)");
  if (!(scene_opacity >= 0.0 && scene_opacity <= 1.0)) problems.push_back("scene_opacity must be in [0, 1]");
  return problems;
}

Image<Rgb8> RenderOverview(const OverviewContent& content, const OverviewOptions& options) {
  assert(options.Validate().empty());
  const int ss = options.supersample, W = options.width * ss, H = options.height * ss;
  const OsMesaContext context(W, H);
  const Camera camera = PlaceCamera(ContentBox(content), options);
  glViewport(0, 0, W, H);
  glMatrixMode(GL_PROJECTION);
  glLoadMatrixd(camera.projection.data());
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixd(camera.view.data());
  glClearColor(1.0f, 1.0f, 1.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  const Vec3 light = (ViewDirection(options) + Vec3(0.3, 0.2, 0.4)).normalized();
  const float px = static_cast<float>(ss);
  // Opaque first: the floor, then the BIM and the map; the faded rest of the scene blends over
  // them without hiding them (no depth writes); the trajectories go over everything.
  if (content.scene) DrawScene(*content.scene, true, 1.0f, light);
  if (content.bim) DrawBimWalls(*content.bim, 1.5f * px);
  DrawMap(content, 2.0f * px);
  if (content.scene) {
    glDepthMask(GL_FALSE);
    DrawScene(*content.scene, false, static_cast<float>(options.scene_opacity), light);
    glDepthMask(GL_TRUE);
  }
  glDisable(GL_DEPTH_TEST);
  DrawPaths(content.paths, 2.5f * px);
  glFinish();

  // Bottom row first in OSMesa's buffer; averaged down from the supersampled size.
  cv::Mat rgba(H, W, CV_8UC4, const_cast<unsigned char*>(context.pixels().data()));
  cv::Mat bgr, small;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  cv::flip(bgr, bgr, 0);
  cv::resize(bgr, small, cv::Size(options.width, options.height), 0, 0, cv::INTER_AREA);
  DrawLegend(content, &small);
  Image<Rgb8> image(options.width, options.height);
  for (int v = 0; v < options.height; ++v) {
    const cv::Vec3b* row = small.ptr<cv::Vec3b>(v);
    for (int u = 0; u < options.width; ++u) image(u, v) = {row[u][2], row[u][1], row[u][0]};
  }
  return image;
}

void WriteOverview(const OverviewContent& content, const std::string& path, const OverviewOptions& options) {
  const Image<Rgb8> image = RenderOverview(content, options);
  cv::Mat bgr(image.height(), image.width(), CV_8UC3);
  for (int v = 0; v < image.height(); ++v) {
    for (int u = 0; u < image.width(); ++u) {
      const Rgb8& c = image(u, v);
      bgr.at<cv::Vec3b>(v, u) = {c.b, c.g, c.r};
    }
  }
  std::vector<uchar> png;
  if (!cv::imencode(".png", bgr, png)) throw InputError(path, "could not encode the overview as PNG");
  WriteFileAtomically(path, std::string(png.begin(), png.end()));
}

}  // namespace bimslam::bench

#include "bimslam/bim/plan.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "bimslam/core/atomic_file.h"
#include "bimslam/core/input_error.h"

namespace bimslam::bim {
namespace {

// World (x, y) in metres to plan pixels (y up in the world, down in the image).
class PlanFrame {
 public:
  PlanFrame(const Model& model, const PlanOptions& options) : margin_(options.margin_px) {
    Eigen::AlignedBox3d box = model.BoundingBox();
    if (box.isEmpty()) box = Eigen::AlignedBox3d(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
    min_ = box.min().head<2>();
    const Eigen::Vector2d size = (box.max().head<2>() - min_).cwiseMax(1e-3);
    scale_ = options.max_size_px / std::max(size.x(), size.y());
    width_ = static_cast<int>(std::ceil(size.x() * scale_)) + 2 * margin_;
    // Title band above, legend band (scale bar, axes) below.
    height_ = static_cast<int>(std::ceil(size.y() * scale_)) + 2 * margin_ + 40 + 50;
    max_y_ = box.max().y();
  }

  Eigen::Vector2d ToPixel(const Eigen::Vector3d& p) const {
    return {margin_ + (p.x() - min_.x()) * scale_, margin_ + 40 + (max_y_ - p.y()) * scale_};
  }
  double scale() const { return scale_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int margin() const { return margin_; }

 private:
  int margin_;
  Eigen::Vector2d min_;
  double max_y_;
  double scale_;
  int width_, height_;
};

// Footprint corners of a stretch [a0, a1] along the wall, counter-clockwise seen from above.
std::vector<Eigen::Vector3d> Footprint(const Wall& wall, double a0, double a1) {
  const Eigen::Vector3d d = wall.direction();
  const Eigen::Vector3d h = 0.5 * wall.thickness * wall.normal;
  const Eigen::Vector3d p0 = wall.start + a0 * d;
  const Eigen::Vector3d p1 = wall.start + a1 * d;
  return {p0 - h, p1 - h, p1 + h, p0 + h};
}

// The wall minus its door openings, as stretches along the centre line (windows keep the
// footprint: a plan cuts below the sill).
std::vector<std::pair<double, double>> SolidStretches(const Wall& wall) {
  std::vector<std::pair<double, double>> stretches;
  double from = 0.0;
  for (const Opening& o : wall.openings) {
    if (o.kind != OpeningKind::kDoor && o.sill > 1e-3) continue;
    if (o.offset > from) stretches.emplace_back(from, o.offset);
    from = std::max(from, o.offset + o.width);
  }
  if (from < wall.length()) stretches.emplace_back(from, wall.length());
  return stretches;
}

// A round length (1, 2 or 5 times a power of ten) near a fifth of the drawing's width.
double ScaleBarLength(double drawing_width_m) {
  const double target = drawing_width_m / 5.0;
  const double power = std::pow(10.0, std::floor(std::log10(target)));
  for (double step : {5.0, 2.0, 1.0}) {
    if (step * power <= target) return step * power;
  }
  return power;
}

std::string Format(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", value);
  return buffer;
}

std::string TitleOf(const Model& model, const PlanOptions& options) {
  if (!options.title.empty()) return options.title;
  return std::filesystem::path(model.source).filename().string() + " - " + std::to_string(model.walls.size()) +
         " walls";
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Where a wall's id goes: beside its +1 face (the side its normal points to), clear of the wall.
Eigen::Vector3d LabelPoint(const Wall& wall, double pixels_per_metre) {
  return wall.face_centroid(+1) + (14.0 / pixels_per_metre) * wall.normal;
}

std::vector<cv::Point> ToCv(const PlanFrame& frame, const std::vector<Eigen::Vector3d>& corners) {
  std::vector<cv::Point> points;
  for (const Eigen::Vector3d& c : corners) {
    const Eigen::Vector2d p = frame.ToPixel(c);
    points.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  }
  return points;
}

cv::Mat DrawPng(const Model& model, const PlanOptions& options) {
  const PlanFrame frame(model, options);
  cv::Mat image(frame.height(), frame.width(), CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar wall_colour(60, 60, 60), door_colour(40, 140, 230), window_colour(200, 120, 40);
  for (const Wall& wall : model.walls) {
    for (const auto& [a0, a1] : SolidStretches(wall)) {
      cv::fillConvexPoly(image, ToCv(frame, Footprint(wall, a0, a1)), wall_colour, cv::LINE_AA);
    }
    for (const Opening& o : wall.openings) {
      const bool door = o.kind == OpeningKind::kDoor || o.sill <= 1e-3;
      std::vector<cv::Point> outline = ToCv(frame, Footprint(wall, o.offset, o.offset + o.width));
      cv::polylines(image, outline, true, door ? door_colour : window_colour, door ? 2 : 3, cv::LINE_AA);
    }
  }
  if (options.show_ids) {
    for (const Wall& wall : model.walls) {
      const Eigen::Vector2d p = frame.ToPixel(LabelPoint(wall, frame.scale()));
      const double font = 0.5;
      int baseline = 0;
      const cv::Size size = cv::getTextSize(wall.id, cv::FONT_HERSHEY_SIMPLEX, font, 1, &baseline);
      const cv::Point origin(static_cast<int>(p.x() - size.width / 2), static_cast<int>(p.y() + size.height / 2));
      cv::rectangle(image, origin + cv::Point(-2, baseline), origin + cv::Point(size.width + 2, -size.height - 2),
                    cv::Scalar(255, 255, 255), cv::FILLED);
      cv::putText(image, wall.id, origin, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(160, 30, 30), 1, cv::LINE_AA);
    }
  }
  int legend_x = frame.margin() + 420;
  for (const PlanPath& path : options.paths) {
    const cv::Scalar colour(path.rgb[2], path.rgb[1], path.rgb[0]);
    std::vector<cv::Point> points;
    for (const Eigen::Vector2d& p : path.points) {
      const Eigen::Vector2d px = frame.ToPixel(Eigen::Vector3d(p.x(), p.y(), 0.0));
      points.emplace_back(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
    }
    if (points.size() >= 2) cv::polylines(image, points, false, colour, 2, cv::LINE_AA);
    cv::line(image, cv::Point(legend_x, 25), cv::Point(legend_x + 30, 25), colour, 3, cv::LINE_AA);
    cv::putText(image, path.label, cv::Point(legend_x + 36, 30), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    legend_x += 60 + 9 * static_cast<int>(path.label.size());
  }
  std::vector<std::string> legends;
  for (const PlanMark& mark : options.marks) {
    const cv::Scalar colour(mark.rgb[2], mark.rgb[1], mark.rgb[0]);
    const auto pixel = [&](const Eigen::Vector2d& p) {
      const Eigen::Vector2d px = frame.ToPixel(Eigen::Vector3d(p.x(), p.y(), 0.0));
      return cv::Point(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
    };
    const cv::Point a = pixel(mark.a), b = pixel(mark.b);
    cv::line(image, a, b, colour, 4, cv::LINE_AA);
    if (!mark.text.empty()) {
      cv::putText(image, mark.text, (a + b) / 2 + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4, colour, 1,
                  cv::LINE_AA);
    }
    if (mark.legend.empty() || std::find(legends.begin(), legends.end(), mark.legend) != legends.end()) continue;
    legends.push_back(mark.legend);
    cv::line(image, cv::Point(legend_x, 25), cv::Point(legend_x + 30, 25), colour, 4, cv::LINE_AA);
    cv::putText(image, mark.legend, cv::Point(legend_x + 36, 30), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    legend_x += 60 + 9 * static_cast<int>(mark.legend.size());
  }
  cv::putText(image, TitleOf(model, options), cv::Point(frame.margin(), 30), cv::FONT_HERSHEY_SIMPLEX, 0.6,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Scale bar, bottom left.
  const double bar_m = ScaleBarLength((frame.width() - 2 * frame.margin()) / frame.scale());
  const int bar_px = static_cast<int>(std::lround(bar_m * frame.scale()));
  const cv::Point bar0(frame.margin(), frame.height() - 25);
  cv::rectangle(image, bar0, bar0 + cv::Point(bar_px, 6), cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(image, Format(bar_m) + " m", bar0 + cv::Point(bar_px + 8, 8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Axes, bottom right: x to the right (red), y up (green).
  const cv::Point origin(frame.width() - frame.margin() - 40, frame.height() - 15);
  cv::arrowedLine(image, origin, origin + cv::Point(30, 0), cv::Scalar(0, 0, 220), 2, cv::LINE_AA, 0, 0.25);
  cv::arrowedLine(image, origin, origin + cv::Point(0, -30), cv::Scalar(0, 160, 0), 2, cv::LINE_AA, 0, 0.25);
  cv::putText(image, "x", origin + cv::Point(34, 5), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 220), 1,
              cv::LINE_AA);
  cv::putText(image, "y", origin + cv::Point(-4, -34), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 160, 0), 1,
              cv::LINE_AA);
  return image;
}

std::string PointsAttribute(const PlanFrame& frame, const std::vector<Eigen::Vector3d>& corners) {
  std::ostringstream s;
  s.precision(2);
  s << std::fixed;
  for (const Eigen::Vector3d& c : corners) {
    const Eigen::Vector2d p = frame.ToPixel(c);
    s << p.x() << ',' << p.y() << ' ';
  }
  return s.str();
}

}  // namespace

std::vector<std::string> PlanOptions::Validate() const {
  std::vector<std::string> problems;
  if (max_size_px < 100 || max_size_px > 20000) problems.push_back("max_size_px must be in [100, 20000]");
  if (margin_px < 10 || margin_px > 1000) problems.push_back("margin_px must be in [10, 1000]");
  return problems;
}

std::string PlanSvg(const Model& model, const PlanOptions& options) {
  const PlanFrame frame(model, options);
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << frame.width() << "\" height=\"" << frame.height()
      << "\" viewBox=\"0 0 " << frame.width() << ' ' << frame.height() << "\" font-family=\"sans-serif\">\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << frame.margin() << "\" y=\"30\" font-size=\"16\">" << XmlEscape(TitleOf(model, options))
      << "</text>\n";
  for (const Wall& wall : model.walls) {
    svg << "<g id=\"wall-" << XmlEscape(wall.id) << "\">\n";
    for (const auto& [a0, a1] : SolidStretches(wall)) {
      svg << "  <polygon points=\"" << PointsAttribute(frame, Footprint(wall, a0, a1)) << "\" fill=\"#3c3c3c\"/>\n";
    }
    for (const Opening& o : wall.openings) {
      const bool door = o.kind == OpeningKind::kDoor || o.sill <= 1e-3;
      svg << "  <polygon class=\"" << ToString(o.kind) << "\" points=\""
          << PointsAttribute(frame, Footprint(wall, o.offset, o.offset + o.width)) << "\" fill=\"none\" stroke=\""
          << (door ? "#e68c28" : "#2878c8") << "\" stroke-width=\"" << (door ? 2 : 3) << "\"/>\n";
    }
    if (options.show_ids) {
      const Eigen::Vector2d p = frame.ToPixel(LabelPoint(wall, frame.scale()));
      double angle = -std::atan2(wall.direction().y(), wall.direction().x()) * 180.0 / M_PI;
      if (angle > 90.0) angle -= 180.0;
      if (angle < -90.0) angle += 180.0;
      svg << "  <text x=\"" << p.x() << "\" y=\"" << p.y() << "\" font-size=\"11\" fill=\"#1e1ea0\" "
          << "text-anchor=\"middle\" dominant-baseline=\"middle\" transform=\"rotate(" << angle << ' ' << p.x() << ' '
          << p.y() << ")\">" << XmlEscape(wall.id) << "</text>\n";
    }
    svg << "</g>\n";
  }
  const double bar_m = ScaleBarLength((frame.width() - 2 * frame.margin()) / frame.scale());
  const double bar_px = bar_m * frame.scale();
  const int bar_y = frame.height() - 25;
  svg << "<rect x=\"" << frame.margin() << "\" y=\"" << bar_y << "\" width=\"" << bar_px
      << "\" height=\"6\" fill=\"black\"/>\n";
  svg << "<text x=\"" << frame.margin() + bar_px + 8 << "\" y=\"" << bar_y + 8 << "\" font-size=\"13\">"
      << Format(bar_m) << " m</text>\n";
  const int ox = frame.width() - frame.margin() - 40;
  svg << "<line x1=\"" << ox << "\" y1=\"" << bar_y << "\" x2=\"" << ox + 30 << "\" y2=\"" << bar_y
      << "\" stroke=\"#dc0000\" stroke-width=\"2\"/><text x=\"" << ox + 34 << "\" y=\"" << bar_y + 5
      << "\" font-size=\"13\" fill=\"#dc0000\">x</text>\n";
  svg << "<line x1=\"" << ox << "\" y1=\"" << bar_y << "\" x2=\"" << ox << "\" y2=\"" << bar_y - 30
      << "\" stroke=\"#00a000\" stroke-width=\"2\"/><text x=\"" << ox - 4 << "\" y=\"" << bar_y - 36
      << "\" font-size=\"13\" fill=\"#00a000\">y</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

void WritePlan(const Model& model, const std::string& path, const PlanOptions& options) {
  const auto problems = options.Validate();
  if (!problems.empty()) throw InputError(path, "plan options: " + problems.front());
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
  if (extension == ".svg") {
    WriteFileAtomically(path, PlanSvg(model, options));
  } else if (extension == ".png") {
    std::vector<uchar> bytes;
    if (!cv::imencode(".png", DrawPng(model, options), bytes)) {
      throw InputError(path, "PNG encoding failed");
    }
    WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
  } else {
    throw InputError(path, "unknown plan format '" + extension + "' (expected .png or .svg)");
  }
}

}  // namespace bimslam::bim

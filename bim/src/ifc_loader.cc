// IFC import through IFC++: parse the STEP text, convert the geometry, and fit each wall
// entity's body mesh (in world coordinates, metres) with FitWall.
#include <ifcpp/IFC4/include/IfcBuildingStorey.h>
#include <ifcpp/IFC4/include/IfcDoor.h>
#include <ifcpp/IFC4/include/IfcElement.h>
#include <ifcpp/IFC4/include/IfcFeatureElementSubtraction.h>
#include <ifcpp/IFC4/include/IfcGloballyUniqueId.h>
#include <ifcpp/IFC4/include/IfcLabel.h>
#include <ifcpp/IFC4/include/IfcLengthMeasure.h>
#include <ifcpp/IFC4/include/IfcOpeningElement.h>
#include <ifcpp/IFC4/include/IfcRelContainedInSpatialStructure.h>
#include <ifcpp/IFC4/include/IfcRelFillsElement.h>
#include <ifcpp/IFC4/include/IfcRelVoidsElement.h>
#include <ifcpp/IFC4/include/IfcWall.h>
#include <ifcpp/IFC4/include/IfcWindow.h>
#include <ifcpp/geometry/Carve/GeometryConverter.h>
#include <ifcpp/model/BuildingModel.h>
#include <ifcpp/reader/ReaderSTEP.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>

#include "bimslam/bim/io.h"
#include "bimslam/bim/wall_fit.h"
#include "bimslam/core/atomic_file.h"

namespace bimslam::bim {
namespace {

std::string Narrow(const std::wstring& text) {
  std::string out;
  out.reserve(text.size());
  for (wchar_t c : text) out.push_back(c < 128 ? static_cast<char>(c) : '?');
  return out;
}

std::string GlobalIdOf(const IfcRoot& root) {
  return root.m_GlobalId ? Narrow(root.m_GlobalId->m_value) : std::string();
}

std::string NameOf(const IfcRoot& root) { return root.m_Name ? Narrow(root.m_Name->m_value) : std::string(); }

std::string UnitName(double metres_per_unit) {
  struct Known {
    double factor;
    const char* name;
  };
  for (const Known& k : {Known{1.0, "m"}, Known{0.1, "dm"}, Known{0.01, "cm"}, Known{0.001, "mm"}, Known{0.3048, "ft"},
                         Known{0.0254, "in"}}) {
    if (std::abs(metres_per_unit - k.factor) <= 1e-9 * k.factor) return k.name;
  }
  std::ostringstream s;
  s << metres_per_unit << " m";
  return s.str();
}

// STEP files end with this keyword; a file without it was cut short.
bool HasStepTrailer(const std::string& bytes) {
  const size_t tail = bytes.size() > 4096 ? bytes.size() - 4096 : 0;
  return bytes.find("END-ISO-10303-21", tail) != std::string::npos;
}

// The schema named in the header, e.g. FILE_SCHEMA(('IFC2X3')); IFC++ upgrades everything to
// its IFC4 classes, so the file's own schema is read from the text.
std::string FileSchema(const std::string& bytes) {
  const size_t key = bytes.find("FILE_SCHEMA");
  if (key == std::string::npos) return "unknown";
  const size_t open = bytes.find('\'', key);
  const size_t close = open == std::string::npos ? open : bytes.find('\'', open + 1);
  if (close == std::string::npos || close - key > 200) return "unknown";
  return bytes.substr(open + 1, close - open - 1);
}

struct ErrorCollector {
  std::vector<std::string> errors;
  static void Callback(void* self, shared_ptr<StatusCallback::Message> m) {
    if (m && m->m_message_type == StatusCallback::MESSAGE_TYPE_ERROR) {
      static_cast<ErrorCollector*>(self)->errors.push_back(Narrow(m->m_message_text));
    }
  }
};

// World-coordinate polygons of every closed and open mesh of a product's representations.
std::vector<Polygon3> WorldPolygons(ProductShapeData& shape) {
  std::vector<Polygon3> polygons;
  const carve::math::Matrix T = shape.getTransform();
  for (const auto& representation : shape.m_vec_representations) {
    for (const auto& item : representation->m_vec_item_data) {
      for (const auto* meshsets : {&item->m_meshsets, &item->m_meshsets_open}) {
        for (const auto& meshset : *meshsets) {
          for (const auto* mesh : meshset->meshes) {
            for (const auto* face : mesh->faces) {
              Polygon3 polygon;
              const auto* edge = face->edge;
              for (size_t k = 0; k < face->n_edges; ++k, edge = edge->next) {
                const carve::geom::vector<3> p = T * edge->vert->v;
                polygon.emplace_back(p.x, p.y, p.z);
              }
              polygons.push_back(std::move(polygon));
            }
          }
        }
      }
    }
  }
  return polygons;
}

std::vector<Eigen::Vector3d> Vertices(const std::vector<Polygon3>& polygons) {
  std::vector<Eigen::Vector3d> points;
  for (const Polygon3& polygon : polygons) points.insert(points.end(), polygon.begin(), polygon.end());
  return points;
}

// The local x axis of a product's placement: IFC walls run along it.
Eigen::Vector3d PlacementXAxis(ProductShapeData& shape) {
  const carve::math::Matrix T = shape.getTransform();
  const carve::geom::vector<3> origin = T * carve::geom::VECTOR(0.0, 0.0, 0.0);
  const carve::geom::vector<3> x = T * carve::geom::VECTOR(1.0, 0.0, 0.0);
  return {x.x - origin.x, x.y - origin.y, 0.0};
}

class IfcImporter {
 public:
  IfcImporter(const std::string& bytes, const std::string& source) : source_(source) { Parse(bytes); }

  Model Import() {
    Model model;
    model.source = source_;
    model.schema = schema_;
    model.units = UnitName(metres_per_unit_);
    CollectStoreys(&model);
    std::vector<shared_ptr<IfcWall>> walls;
    for (const auto& [id, entity] : ifc_->getMapIfcEntities()) {
      if (auto wall = dynamic_pointer_cast<IfcWall>(entity)) walls.push_back(wall);
    }
    if (walls.empty()) {
      throw LoadError(source_,
                      "the IFC model has no wall entities (IfcWall, IfcWallStandardCase, "
                      "IfcWallElementedCase)");
    }
    converter_ = std::make_shared<GeometryConverter>(ifc_);
    converter_->convertGeometry();
    for (const auto& wall : walls) ImportWall(*wall, &model);
    AssignStoreysByElevation(&model);
    return model;
  }

 private:
  void Parse(const std::string& bytes) {
    if (bytes.compare(0, 13, "ISO-10303-21;") != 0) {
      // Leading white space or a BOM is tolerated; anything else is not a STEP file.
      const size_t first = bytes.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
      if (first == std::string::npos || bytes.compare(first, 13, "ISO-10303-21;") != 0) {
        throw LoadError(source_,
                        "not an IFC file: a STEP physical file starts with "
                        "'ISO-10303-21;'");
      }
    }
    if (!HasStepTrailer(bytes)) {
      throw LoadError(source_, "truncated IFC file: no 'END-ISO-10303-21;' at the end");
    }
    schema_ = FileSchema(bytes);
    ifc_ = std::make_shared<BuildingModel>();
    ReaderSTEP reader;
    ErrorCollector collector;
    reader.setMessageCallBack(&collector, &ErrorCollector::Callback);
    std::string content = bytes;  // IFC++ edits the buffer in place
    try {
      reader.loadModelFromString(content, ifc_);
    } catch (const std::exception& e) {
      throw LoadError(source_, std::string("IFC parse error: ") + e.what());
    }
    if (ifc_->getMapIfcEntities().empty()) {
      std::string why = collector.errors.empty() ? "no entities could be read" : collector.errors.front();
      throw LoadError(source_, "IFC parse error: " + why);
    }
    metres_per_unit_ = ifc_->getUnitConverter() ? ifc_->getUnitConverter()->getLengthInMeterFactor() : 1.0;
  }

  void CollectStoreys(Model* model) {
    for (const auto& [id, entity] : ifc_->getMapIfcEntities()) {
      auto storey = dynamic_pointer_cast<IfcBuildingStorey>(entity);
      if (!storey) continue;
      Storey s;
      s.id = GlobalIdOf(*storey);
      s.name = NameOf(*storey);
      s.elevation = storey->m_Elevation ? storey->m_Elevation->m_value * metres_per_unit_ : 0.0;
      model->storeys.push_back(s);
    }
    std::stable_sort(model->storeys.begin(), model->storeys.end(),
                     [](const Storey& a, const Storey& b) { return a.elevation < b.elevation; });
  }

  // Walls outside the spatial structure (some exporters leave them so) belong to the highest
  // storey at or below their base.
  static void AssignStoreysByElevation(Model* model) {
    if (model->storeys.empty()) return;
    constexpr double kTolerance = 0.05;  // m
    for (Wall& wall : model->walls) {
      if (!wall.storey.empty()) continue;
      const Storey* chosen = &model->storeys.front();
      for (const Storey& s : model->storeys) {
        if (s.elevation <= wall.base_elevation() + kTolerance) chosen = &s;
      }
      wall.storey = chosen->id;
    }
  }

  static std::string StoreyOf(const IfcElement& element) {
    for (const auto& weak : element.m_ContainedInStructure_inverse) {
      const auto relation = weak.lock();
      if (!relation) continue;
      if (auto storey = dynamic_pointer_cast<IfcBuildingStorey>(relation->m_RelatingStructure)) {
        return GlobalIdOf(*storey);
      }
    }
    return "";
  }

  shared_ptr<ProductShapeData> ShapeOf(const BuildingEntity& entity) {
    auto& shapes = converter_->getShapeInputData();
    const auto it = shapes.find(entity.m_entity_id);
    return it == shapes.end() ? nullptr : it->second;
  }

  void ImportWall(IfcWall& ifc_wall, Model* model) {
    const std::string id = GlobalIdOf(ifc_wall);
    const std::string type = ifc_wall.className();
    const auto shape = ShapeOf(ifc_wall);
    if (!shape) {
      model->skipped.push_back({id, type, "no geometry could be converted"});
      return;
    }
    const std::vector<Polygon3> polygons = WorldPolygons(*shape);
    WallFit fit = FitWall(polygons, {}, PlacementXAxis(*shape));
    if (!fit.wall) {
      model->skipped.push_back({id, type, fit.reason});
      return;
    }
    Wall wall = *fit.wall;
    wall.id = id.empty() ? "#" + std::to_string(ifc_wall.m_entity_id) : id;
    wall.name = NameOf(ifc_wall);
    wall.storey = StoreyOf(ifc_wall);
    AddOpenings(ifc_wall, &wall);
    model->walls.push_back(std::move(wall));
  }

  // IFC++ converts opening solids only to subtract them from their wall and keeps none, so an
  // opening's own solid is converted here.
  shared_ptr<ProductShapeData> ConvertOpening(const shared_ptr<IfcFeatureElementSubtraction>& opening) {
    auto shape = std::make_shared<ProductShapeData>(opening->m_entity_id);
    shape->m_ifc_object_definition = opening;
    converter_->convertIfcProductShape(shape);
    return shape->m_vec_representations.empty() ? nullptr : shape;
  }

  void AddOpenings(const IfcElement& ifc_wall, Wall* wall) {
    for (const auto& weak : ifc_wall.m_HasOpenings_inverse) {
      const auto voids = weak.lock();
      if (!voids || !voids->m_RelatedOpeningElement) continue;
      const auto& opening_element = voids->m_RelatedOpeningElement;
      Opening opening;
      opening.id = GlobalIdOf(*opening_element);
      opening.kind = OpeningKind::kOpening;
      shared_ptr<ProductShapeData> shape = ShapeOf(*opening_element);
      if (auto ifc_opening = dynamic_pointer_cast<IfcOpeningElement>(opening_element)) {
        for (const auto& fills_weak : ifc_opening->m_HasFillings_inverse) {
          const auto fills = fills_weak.lock();
          if (!fills || !fills->m_RelatedBuildingElement) continue;
          if (dynamic_pointer_cast<IfcDoor>(fills->m_RelatedBuildingElement)) {
            opening.kind = OpeningKind::kDoor;
          } else if (dynamic_pointer_cast<IfcWindow>(fills->m_RelatedBuildingElement)) {
            opening.kind = OpeningKind::kWindow;
          }
          if (!shape) shape = ShapeOf(*fills->m_RelatedBuildingElement);
        }
      }
      if (!shape) shape = ConvertOpening(opening_element);
      if (!shape) continue;
      const auto span = SpanOnWall(*wall, Vertices(WorldPolygons(*shape)));
      if (!span) continue;
      // The opening's solid usually overshoots the wall; the hole is its part inside the wall.
      const double a0 = std::max(0.0, span->along_min);
      const double a1 = std::min(wall->length(), span->along_max);
      const double z0 = std::max(0.0, span->up_min);
      const double z1 = std::min(wall->height, span->up_max);
      if (a1 - a0 <= 1e-3 || z1 - z0 <= 1e-3) continue;  // does not pass through this wall
      opening.offset = a0;
      opening.width = a1 - a0;
      opening.sill = z0;
      opening.height = z1 - z0;
      wall->openings.push_back(opening);
    }
    std::sort(wall->openings.begin(), wall->openings.end(),
              [](const Opening& a, const Opening& b) { return a.offset < b.offset; });
  }

  std::string source_;
  std::string schema_;
  shared_ptr<BuildingModel> ifc_;
  shared_ptr<GeometryConverter> converter_;
  double metres_per_unit_ = 1.0;
};

}  // namespace

Model ParseIfc(const std::string& bytes, const std::string& source_name) {
  return IfcImporter(bytes, source_name).Import();
}

Model LoadIfc(const std::string& path) { return ParseIfc(ReadFileBytes(path), path); }

}  // namespace bimslam::bim

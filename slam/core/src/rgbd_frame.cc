#include "bimslam/core/rgbd_frame.h"

namespace bimslam {

const char* ToString(SemanticClass c) {
  switch (c) {
    case SemanticClass::kUnknown:
      return "unknown";
    case SemanticClass::kWall:
      return "wall";
    case SemanticClass::kFloor:
      return "floor";
    case SemanticClass::kCeiling:
      return "ceiling";
    case SemanticClass::kDoor:
      return "door";
    case SemanticClass::kWindow:
      return "window";
    case SemanticClass::kColumn:
      return "column";
    case SemanticClass::kClutter:
      return "clutter";
    case SemanticClass::kFurniture:
      return "furniture";
    case SemanticClass::kScaffold:
      return "scaffold";
    case SemanticClass::kPipe:
      return "pipe";
    case SemanticClass::kFixture:
      return "fixture";
    case SemanticClass::kBoardStack:
      return "board_stack";
    case SemanticClass::kStud:
      return "stud";
    case SemanticClass::kMark:
      return "mark";
  }
  return "unknown";
}

bool ParseSemanticClass(const std::string& text, SemanticClass* c) {
  for (int i = 0; i < kSemanticClassCount; ++i) {
    const auto candidate = static_cast<SemanticClass>(i);
    if (text == ToString(candidate)) {
      *c = candidate;
      return true;
    }
  }
  return false;
}

}  // namespace bimslam

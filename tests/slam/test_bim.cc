// The bim mode's pieces: the initial alignment (recovers a known T_map_bim from two noisy
// perpendicular walls, decides pairing and faces from geometry, rejects what it must), its
// validation by later walls, the matching gates and score on hand-computed cases, and the
// wall-to-BIM factor against numerical derivatives.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <limits>
#include <tuple>

#include <cmath>

#include "backend/plane_factor.h"
#include "bim/bim_state.h"
#include "bimslam/core/random.h"
#include "bimslam/slam/bim_prior.h"
#include "bimslam/slam/system.h"

namespace bimslam::slam {
namespace {

bim::Wall MakeWall(const std::string& id, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double thickness = 0.2) {
  bim::Wall w;
  w.id = id;
  w.start = a;
  w.end = b;
  w.height = 3.0;
  w.thickness = thickness;
  w.normal = bim::Wall::NormalFor(a, b);
  return w;
}

// A room 6 x 4 m: A along x at y = 0, B along y at x = 0, C along x at y = 4, D along y at x = 6.
bim::Model Room() {
  bim::Model m;
  m.walls = {MakeWall("A", {0, 0, 0}, {6, 0, 0}), MakeWall("B", {0, 4, 0}, {0, 0, 0}),
             MakeWall("C", {6, 4, 0}, {0, 4, 0}), MakeWall("D", {6, 0, 0}, {6, 4, 0})};
  return m;
}

// The map wall a camera inside the room sees of a BIM face, placed in the map by T_map_bim,
// over [s0, s1] along the face, with noise on its plane.
MapWall Seen(WallId id, const BimFace& face, const Pose& T_map_bim, double s0, double s1, Rng& rng,
             double noise_angle = 0.0, double noise_offset = 0.0) {
  const BimFace f = Transformed(face, T_map_bim);
  MapWall w;
  w.id = id;
  const Eigen::Vector3d dir = (f.end - f.start).normalized();
  Eigen::Vector3d n = f.plane.normal();
  n = Eigen::AngleAxisd(noise_angle * StandardNormal(rng), Eigen::Vector3d::UnitZ()) * n;
  w.anchor_w = f.start + dir * s0 + Eigen::Vector3d(0, 0, 1.0) + f.plane.normal() * noise_offset * StandardNormal(rng);
  w.plane_w = Plane::FromPointNormal(w.anchor_w, n);
  // The extent along up x n from the anchor.
  const Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(n).normalized();
  const double sign = along.dot(dir) >= 0 ? 1.0 : -1.0;
  w.along_min = std::min(0.0, sign * (s1 - s0));
  w.along_max = std::max(0.0, sign * (s1 - s0));
  w.z_min = T_map_bim.translation().z();  // seen down to the floor
  w.z_max = w.z_min + 2.0;
  w.observations = 5;
  return w;
}

const BimFace& FaceOf(const std::vector<BimFace>& faces, const std::string& id, int side) {
  for (const BimFace& f : faces) {
    if (f.wall_id == id && f.side == side) return f;
  }
  throw std::runtime_error("no face");
}

// The named pair as the map first sees it: A (map wall 1) over 0.5-2.5 m, B (2) over 0.5-3.5 m.
void SeeNamedPair(Map& map, const std::vector<BimFace>& faces, const Pose& T, Rng& rng) {
  map.walls()[1] = Seen(1, FaceOf(faces, "A", 1), T, 0.5, 2.5, rng);
  map.walls()[2] = Seen(2, FaceOf(faces, "B", 1), T, 0.5, 3.5, rng);
}

BimOptions Options() {
  BimOptions o;
  o.enabled = true;
  o.init_walls = {"A", "B"};
  return o;
}

// A placement that puts a keyframe outside the building is impossible, and the reason says so
// rather than that no perpendicular pair was found.
TEST(BimAlignment, SaysWhenEveryPlacementPutsCamerasInWalls) {
  const std::vector<BimFace> faces = FacesOf(Room());
  const Pose T_map_bim(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(2.0, -1.0, 0.0));
  Rng rng(1);
  const std::vector<MapWall> walls = {Seen(7, FaceOf(faces, "B", 1), T_map_bim, 0.5, 3.0, rng, 0.005, 0.01),
                                      Seen(3, FaceOf(faces, "A", 1), T_map_bim, 1.0, 4.0, rng, 0.005, 0.01)};
  const Eigen::Vector3d inside = T_map_bim * Eigen::Vector3d(3.0, 2.0, 1.5);  // in the room
  const Eigen::Vector3d away = T_map_bim * Eigen::Vector3d(40.0, 30.0, 1.5);  // far outside it
  EXPECT_TRUE(AlignToBim(walls, faces, Options(), 0.0, {}, {inside}).accepted);
  const AlignmentResult r = AlignToBim(walls, faces, Options(), 0.0, {}, {inside, away});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("inside planned walls or outside the building"), std::string::npos) << r.reason;
  EXPECT_EQ(r.reason.find("no pair"), std::string::npos) << r.reason;
  // Near a prior (the truth, within reach) alike.
  const AlignmentPrior prior{T_map_bim, 1.0};
  EXPECT_TRUE(AlignNearPrior(walls, faces, Options(), 0.0, prior, {}, {inside}).accepted);
  const AlignmentResult near = AlignNearPrior(walls, faces, Options(), 0.0, prior, {}, {inside, away});
  EXPECT_FALSE(near.accepted);
  EXPECT_NE(near.reason.find("inside planned walls or outside the building"), std::string::npos) << near.reason;
}

TEST(BimAlignment, RecoversAKnownTransformFromTwoNoisyPerpendicularWalls) {
  const std::vector<BimFace> faces = FacesOf(Room());
  // The room's inner faces: A's +1 (normal +y), B's +1 (normal +x).
  const Pose T_map_bim(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(2.0, -1.0, 0.0));
  for (int trial = 0; trial < 10; ++trial) {
    Rng rng(trial);
    // Detected walls in the other order than named, seen over parts of the walls.
    const std::vector<MapWall> walls = {Seen(7, FaceOf(faces, "B", 1), T_map_bim, 0.5, 3.0, rng, 0.005, 0.01),
                                        Seen(3, FaceOf(faces, "A", 1), T_map_bim, 1.0, 4.0, rng, 0.005, 0.01)};
    const AlignmentResult r = AlignToBim(walls, faces, Options(), 0.0);
    ASSERT_TRUE(r.accepted) << r.reason << " residual " << r.residual;
    EXPECT_EQ(r.wall_a, 3);  // A is the map wall 3, whatever the order of detection
    EXPECT_EQ(r.wall_b, 7);
    EXPECT_EQ(r.side_a, 1);
    EXPECT_EQ(r.side_b, 1);
    // Noise of 0.005 rad and 1 cm per wall: the pose within a few times that.
    EXPECT_TRUE(r.T_map_bim.IsApprox(T_map_bim, 0.05, 0.02)) << r.T_map_bim << " vs " << T_map_bim;
    EXPECT_LT(r.residual, Options().tau_init);
  }
}

TEST(BimAlignment, RejectsANonPerpendicularOrMismatchedPair) {
  const std::vector<BimFace> faces = FacesOf(Room());
  Rng rng(1);
  const Pose T;
  // Two parallel walls (A and C): no perpendicular pair at all.
  const std::vector<MapWall> parallel = {Seen(1, FaceOf(faces, "A", 1), T, 1, 3, rng),
                                         Seen(2, FaceOf(faces, "C", 1), T, 1, 3, rng)};
  EXPECT_FALSE(AlignToBim(parallel, faces, Options(), 0.0).accepted);
  // A 6 m wall seen over 5 m next to a 4 m wall seen over 3.9 m, named the other way round
  // (init walls B, A swapped against a room where B is the long one): the seen segments reach
  // beyond the planned ones in every hypothesis.
  bim::Model squeezed = Room();
  squeezed.walls[0] = MakeWall("A", {0, 0, 0}, {2, 0, 0});
  const std::vector<BimFace> small = FacesOf(squeezed);
  const std::vector<MapWall> long_walls = {Seen(1, FaceOf(faces, "A", 1), T, 0.2, 5.8, rng),
                                           Seen(2, FaceOf(faces, "B", 1), T, 0.2, 3.8, rng)};
  const AlignmentResult r = AlignToBim(long_walls, small, Options(), 0.0);
  EXPECT_FALSE(r.accepted);
  EXPECT_GT(r.residual, Options().tau_init);
}

TEST(BimFreeSpace, CamerasInsideWallsOrOutsideTheBuildingAreCounted) {
  bim::Model model = Room();
  bim::Opening door;
  door.kind = bim::OpeningKind::kDoor;
  door.offset = 2.0;
  door.width = 1.0;
  door.height = 2.1;
  model.walls[0].openings.push_back(door);  // a door in A at x in [2, 3]
  const std::vector<BimFace> faces = FacesOf(model);
  EXPECT_EQ(CamerasInWalls(faces, {{3.0, 2.0, 1.5}}, Pose()), 0);    // in the room
  EXPECT_EQ(CamerasInWalls(faces, {{4.0, 0.0, 1.5}}, Pose()), 1);    // inside A's slab
  EXPECT_EQ(CamerasInWalls(faces, {{2.5, 0.0, 1.5}}, Pose()), 0);    // in A's door
  EXPECT_EQ(CamerasInWalls(faces, {{3.0, -0.3, 1.5}}, Pose()), 0);   // just outside A, within the margin
  EXPECT_EQ(CamerasInWalls(faces, {{10.0, 10.0, 1.5}}, Pose()), 1);  // far outside the building
}

TEST(BimState, ValidationRejectsAWrongAlignmentAndTriesAnotherPair) {
  // The named walls are A and B, but the map first offers two walls that are not them (a
  // scaffold face in front of A, 1 m into the room, and B), so the first alignment is wrong; the
  // next walls then find no BIM face under it, it is rejected, and the true pair aligns. The
  // room has a low partition F across its east half (y = 2, x from 4 to 6).
  bim::Model model = Room();
  model.walls.push_back(MakeWall("F", {4, 2, 0}, {6, 2, 0}));
  const std::vector<BimFace> faces = FacesOf(model);
  const Pose T;
  Rng rng(2);
  BimOptions o = Options();
  o.tau_init = 1.5;  // loose enough to accept the wrong pair, so that validation must act
  BimState state(o, model);
  Map map(ScalePyramid(8, 1.2));
  auto add = [&](const MapWall& w) { map.walls()[w.id] = w; };
  MapWall scaffold = Seen(1, FaceOf(faces, "A", 1), T, 1.0, 4.0, rng);
  scaffold.plane_w = Plane(scaffold.plane_w.normal(), scaffold.plane_w.d() - 1.0);
  scaffold.anchor_w += scaffold.plane_w.normal() * 1.0;
  add(scaffold);
  add(Seen(2, FaceOf(faces, "B", 1), T, 0.5, 3.5, rng));
  state.Update(map);
  ASSERT_TRUE(state.aligned());
  EXPECT_FALSE(state.validated());
  EXPECT_TRUE(state.Targets().empty());  // nothing pulls the map before validation
  // The walls seen next: C, D, A itself, more of C and F, true walls that the wrong alignment
  // misplaces but D, which slides along itself (four planes checked, as validation_walls asks:
  // the second piece of C is on a plane already counted).
  add(Seen(3, FaceOf(faces, "C", 1), T, 1.0, 5.0, rng));
  add(Seen(4, FaceOf(faces, "D", 1), T, 0.5, 3.5, rng));
  add(Seen(5, FaceOf(faces, "A", 1), T, 1.0, 5.0, rng));
  add(Seen(6, FaceOf(faces, "C", 1), T, 5.5, 5.9, rng));
  map.walls()[6].along_min -= 0.5;  // long enough to be stable
  add(Seen(7, FaceOf(faces, "F", 1), T, 0.2, 1.8, rng));
  state.Update(map);
  EXPECT_EQ(state.rejected_alignments(), 2);  // the pair, both ways round
  ASSERT_EQ(state.rejections().size(), 1u);   // reported once, with why
  EXPECT_NE(state.rejections()[0].find("walls found no BIM face"), std::string::npos) << state.rejections()[0];
  // The next update tries again and finds the true pair (A = map wall 5, B = 2).
  state.Update(map);
  ASSERT_TRUE(state.aligned());
  EXPECT_TRUE(state.alignment().T_map_bim.IsApprox(T, 0.05, 0.02)) << state.alignment().T_map_bim;
  EXPECT_TRUE(state.validated());
  bool a_matched = false;
  for (const WallMatch& m : state.matches()) a_matched = a_matched || (m.wall == 5 && m.bim_wall == "A" && m.side == 1);
  EXPECT_TRUE(a_matched);
}

TEST(BimState, ValidationCountsEachPlaneOnceAndOnlyPlannedDirections) {
  // The building has a partition E at x = 3 that the prior omits. The true alignment (A, B) is
  // followed by three pieces of E, not merged yet, two planes fitted across reveals (turned 40
  // and 75 degrees from every planned face), then C and D: E is one wall without a face, not
  // three, and the turned planes say nothing about the alignment, so it is confirmed (one plane
  // of three failing), not rejected.
  bim::Model built = Room();
  built.walls.push_back(MakeWall("E", {3, 0, 0}, {3, 4, 0}));
  const std::vector<BimFace> built_faces = FacesOf(built);
  const bim::Model prior = Room();
  const Pose T;
  Rng rng(3);
  BimOptions o = Options();
  o.validation_walls = 3;
  BimState state(o, prior);
  Map map(ScalePyramid(8, 1.2));
  auto add = [&](const MapWall& w) { map.walls()[w.id] = w; };
  SeeNamedPair(map, built_faces, T, rng);
  // Update is true only when the BIM newly holds walls: the pair's matches pull nothing yet,
  // and they are not reported as the system's matches.
  EXPECT_FALSE(state.Update(map));
  ASSERT_TRUE(state.aligned());
  ASSERT_EQ(state.matches().size(), 2u);
  EXPECT_TRUE(state.AllMatches().empty());
  add(Seen(3, FaceOf(built_faces, "E", 1), T, 0.2, 1.2, rng));
  add(Seen(4, FaceOf(built_faces, "E", 1), T, 1.5, 2.5, rng));
  add(Seen(5, FaceOf(built_faces, "E", 1), T, 2.8, 3.8, rng));
  for (const auto& [id, yaw] : {std::pair<WallId, double>{8, 0.7}, {9, 1.3}}) {
    MapWall turned = Seen(id, FaceOf(built_faces, "C", 1), T, 1.0, 2.5, rng);
    turned.plane_w = Plane::FromPointNormal(turned.anchor_w,
                                            Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * turned.plane_w.normal());
    add(turned);
  }
  EXPECT_FALSE(state.Update(map));
  EXPECT_FALSE(state.validated());  // one plane checked so far
  EXPECT_EQ(state.rejected_alignments(), 0);
  add(Seen(6, FaceOf(built_faces, "C", 1), T, 3.5, 5.5, rng));
  add(Seen(7, FaceOf(built_faces, "D", 1), T, 0.5, 3.5, rng));
  EXPECT_TRUE(state.Targets().empty());
  EXPECT_TRUE(state.Update(map));  // confirmed: every match pulls from now on, the pair's too
  EXPECT_TRUE(state.Targets().count(1) && state.Targets().count(2));
  EXPECT_EQ(state.AllMatches().size(), state.matches().size());
  EXPECT_EQ(state.rejected_alignments(), 0);
  EXPECT_TRUE(state.validated());
  EXPECT_TRUE(state.alignment().T_map_bim.IsApprox(T, 0.05, 0.02));
  EXPECT_FALSE(state.Update(map));  // nothing new
  add(Seen(10, FaceOf(built_faces, "A", 1), T, 3.0, 5.0, rng));
  EXPECT_TRUE(state.Update(map));  // a new match
}

// The room is the same turned half round about its centre but for a partition F across its
// east half (y = 2, x from 4 to 6). Seen: C, D and F where they are (the map frame is the plan's),
// and B. Placing map walls C and D on the named A and B is the building turned half round: it
// puts C, D and B on faces, but not F.
struct TurnedRoom {
  bim::Model model = [] {
    bim::Model m = Room();
    m.walls.push_back(MakeWall("F", {4, 2, 0}, {6, 2, 0}));
    return m;
  }();
  const std::vector<BimFace> faces = FacesOf(model);
  const Pose turned{Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                    Eigen::Vector3d(6.0, 4.0, 0.0)};
  Rng rng{7};
  MapWall c = Seen(1, FaceOf(faces, "C", 1), Pose(), 1.0, 5.0, rng);
  MapWall d = Seen(2, FaceOf(faces, "D", 1), Pose(), 0.5, 3.5, rng);
  MapWall f = Seen(3, FaceOf(faces, "F", 1), Pose(), 0.2, 1.8, rng);
  MapWall b = Seen(4, FaceOf(faces, "B", 1), Pose(), 0.5, 3.5, rng);
};

TEST(BimLookAlikes, ALookAlikePlacementOfTheAlignedPairIsScoredByTheWallsItSupports) {
  TurnedRoom room;
  const std::vector<MapWall> walls = {room.c, room.d, room.f, room.b};
  BimOptions o = Options();
  EXPECT_EQ(PlacementSupport(walls, room.faces, Pose(), o), 4);
  EXPECT_EQ(PlacementSupport(walls, room.faces, room.turned, o), 3);  // F finds no face
  AlignmentResult truth;
  truth.wall_a = 1;  // C on C, D on D
  truth.wall_b = 2;
  truth.T_map_bim = Pose();
  EXPECT_EQ(LookAlikeSupport(walls, room.faces, truth, o, 0.0, {}), 3);  // the half turn
  AlignmentResult wrong = truth;
  wrong.T_map_bim = room.turned;
  EXPECT_EQ(LookAlikeSupport(walls, room.faces, wrong, o, 0.0, {}), 4);  // the truth
  // A look-alike must be possible: a camera at x = 5, y = 1 is in the room under the half turn
  // too (at x = 1, y = 3); one at x = 6, y = 2 is in B's slab under it, which rules it out.
  EXPECT_EQ(LookAlikeSupport(walls, room.faces, truth, o, 0.0, {Eigen::Vector3d(5.0, 1.0, 1.0)}), 3);
  EXPECT_EQ(LookAlikeSupport(walls, room.faces, truth, o, 0.0, {Eigen::Vector3d(6.0, 2.0, 1.0)}), -1);
}

TEST(BimState, ALaterMapOnTheNamedPairMustBeatItsLookAlikes) {
  // A later map (the first ended unaligned: no prior) sees C and D first and aligns them on the
  // named A and B: the half turn. Then B, on a face under it as under the truth (3 walls each).
  const auto later_map = [](bool unambiguous, bool first_map) {
    TurnedRoom room;
    BimOptions o = Options();
    o.validation_walls = 1;
    o.unambiguous_later_maps = unambiguous;
    auto state = std::make_unique<BimState>(o, room.model);
    if (!first_map) state->NewMap();
    Map map(ScalePyramid(8, 1.2));
    map.walls()[1] = room.c;
    map.walls()[2] = room.d;
    state->Update(map);
    EXPECT_TRUE(state->aligned());
    EXPECT_TRUE(state->alignment().T_map_bim.IsApprox(room.turned, 0.05, 0.02)) << state->alignment().T_map_bim;
    map.walls()[4] = room.b;
    state->Update(map);
    return std::make_pair(std::move(state), std::move(map));
  };
  {
    auto [state, map] = later_map(true, false);
    EXPECT_TRUE(state->aligned());
    EXPECT_FALSE(state->validated());  // tied with the truth: not confirmed
    EXPECT_TRUE(state->Targets().empty());
    // F: no face under the half turn, one under the truth (4 against 3). One of two walls
    // failing does not reject it by the count.
    TurnedRoom room;
    map.walls()[3] = room.f;
    state->Update(map);
    EXPECT_FALSE(state->validated());
    EXPECT_EQ(state->rejected_alignments(), 0);
    // A: on a face under both. Three walls counted, three times validation_walls, and the truth
    // still ahead (5 against 4): rejected, with why.
    Rng rng(8);
    map.walls()[6] = Seen(6, FaceOf(room.faces, "A", 1), Pose(), 1.0, 5.0, rng);
    state->Update(map);
    EXPECT_EQ(state->rejected_alignments(), 2);
    ASSERT_EQ(state->rejections().size(), 1u);
    EXPECT_NE(state->rejections()[0].find("a look-alike placement of its walls supports 5 walls, it 4"),
              std::string::npos)
        << state->rejections()[0];
  }
  {  // Off, or on the first map (the user's word): confirmed by the count alone.
    auto [off, map_off] = later_map(false, false);
    EXPECT_TRUE(off->validated());
    auto [first, map_first] = later_map(true, true);
    EXPECT_TRUE(first->validated());
  }
}

TEST(BimState, AConfirmedAlignmentIsCarriedToANewMapAndCheckedAgain) {
  // Map 1 aligns to (A, B) and is confirmed by C and D. Tracking is then lost for long and a new
  // map starts in the same frame. (a) It sees C and D about where they were: the carried
  // alignment is confirmed again and matches, with no named pair in view. (b) The new map came
  // out turned by 10 degrees (a camera held still through a turn, no gyro): the carried
  // alignment misplaces every wall, is rejected, and the state waits for a pair again. The
  // first map's matches are kept for the report either way.
  const bim::Model model = Room();
  const std::vector<BimFace> faces = FacesOf(model);
  const Pose T;
  for (const double turn_deg : {0.0, 10.0}) {
    SCOPED_TRACE(turn_deg);
    Rng rng(4);
    BimOptions o = Options();
    o.validation_walls = 2;
    BimState state(o, model);
    Map map(ScalePyramid(8, 1.2));
    auto add = [&](const MapWall& w) { map.walls()[w.id] = w; };
    SeeNamedPair(map, faces, T, rng);
    state.Update(map);
    add(Seen(3, FaceOf(faces, "C", 1), T, 1.0, 5.0, rng));
    add(Seen(4, FaceOf(faces, "D", 1), T, 0.5, 3.5, rng));
    state.Update(map);
    ASSERT_TRUE(state.aligned() && state.validated());
    const size_t first_map_matches = state.matches().size();
    ASSERT_EQ(first_map_matches, 4u);
    const Pose first_alignment = state.alignment().T_map_bim;

    map.Clear();
    state.NewMap();
    EXPECT_EQ(state.carried_over(), 1);
    EXPECT_TRUE(state.aligned());
    EXPECT_FALSE(state.validated());
    EXPECT_TRUE(state.Targets().empty());  // nothing pulls the new map before it is confirmed
    const Pose T_new(Eigen::AngleAxisd(turn_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                     Eigen::Vector3d::Zero());
    add(Seen(11, FaceOf(faces, "C", 1), T_new, 1.0, 5.0, rng));
    add(Seen(12, FaceOf(faces, "D", 1), T_new, 0.5, 3.5, rng));
    state.Update(map);
    // Each map's confirmed alignment, for placing its frames and walls in the BIM frame.
    const std::vector<std::optional<Pose>> per_map = state.MapAlignments();
    ASSERT_EQ(per_map.size(), 2u);
    ASSERT_TRUE(per_map[0]);
    EXPECT_EQ(per_map[0]->Matrix(), first_alignment.Matrix());
    EXPECT_EQ(per_map[1].has_value(), turn_deg == 0.0);
    if (turn_deg == 0.0) {
      EXPECT_TRUE(state.validated());
      EXPECT_EQ(state.rejected_alignments(), 0);
      EXPECT_EQ(state.Targets().size(), 2u);
      EXPECT_EQ(state.AllMatches().size(), first_map_matches + 2);
      EXPECT_EQ(per_map[1]->Matrix(), first_alignment.Matrix());  // the carried one, confirmed again
    } else {
      EXPECT_FALSE(state.aligned());
      EXPECT_EQ(state.rejected_alignments(), 2);
      EXPECT_NE(state.rejections().back().find("walls found no BIM face"), std::string::npos)
          << state.rejections().back();
      EXPECT_EQ(state.AllMatches().size(), first_map_matches);
    }
  }
  // With carry_over off a new map always waits for a named pair.
  BimOptions off = Options();
  off.carry_over = false;
  BimState state(off, model);
  Map map(ScalePyramid(8, 1.2));
  Rng rng(5);
  SeeNamedPair(map, faces, T, rng);
  state.Update(map);
  ASSERT_TRUE(state.aligned());
  state.NewMap();
  EXPECT_FALSE(state.aligned());
  EXPECT_EQ(state.carried_over(), 0);
}

// Three offices 4.5 x 4 m in a row, alike: S along x at y = 0 and N at y = 4 run past all
// three; cross walls X0..X3 stand at x = 0, 4.5, 9, 13.5 (face +1 towards +x).
bim::Model Offices() {
  bim::Model m;
  m.walls = {MakeWall("S", {0, 0, 0}, {13.5, 0, 0}), MakeWall("N", {13.5, 4, 0}, {0, 4, 0})};
  for (int k = 0; k < 4; ++k) m.walls.push_back(MakeWall("X" + std::to_string(k), {4.5 * k, 4, 0}, {4.5 * k, 0, 0}));
  return m;
}

BimOptions OfficeOptions() {
  BimOptions o = Options();
  o.init_walls = {"S", "X0"};  // office 0's corner
  return o;
}

// What a camera in office 1 (x 4.6-8.9) sees, placed in the map by T: S, X1's face into the
// office, N, and X2's face into the office. Ids from `first`.
std::vector<MapWall> SeenInOffice1(const std::vector<BimFace>& faces, const Pose& T, WallId first, Rng& rng) {
  return {Seen(first, FaceOf(faces, "S", 1), T, 5.0, 8.0, rng, 0.003, 0.01),
          Seen(first + 1, FaceOf(faces, "X1", 1), T, 0.5, 3.5, rng, 0.003, 0.01),
          Seen(first + 2, FaceOf(faces, "N", 1), T, 5.5, 8.0, rng, 0.003, 0.01),
          Seen(first + 3, FaceOf(faces, "X2", -1), T, 0.5, 3.5, rng, 0.003, 0.01)};
}

double Yaw(const Pose& T) {
  const Eigen::Matrix3d R = T.rotation();
  return std::atan2(R(1, 0), R(0, 0));
}

// The translation, in the BIM frame, between where two alignments put a map point.
double Apart(const Pose& T_a, const Pose& T_b, const Eigen::Vector3d& p_map) {
  return ((T_a.Inverse() * p_map) - (T_b.Inverse() * p_map)).head<2>().norm();
}

TEST(BimAlignNearPrior, TheNamedPairsLookAlikeInTheNextOfficeFitsAsWellThePriorTellsThemApart) {
  const std::vector<BimFace> faces = FacesOf(Offices());
  const Pose T(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(1.0, 2.0, 0.0));
  const Eigen::Vector3d camera = T * Eigen::Vector3d(6.5, 2.0, 1.5);  // in office 1
  // The prior: the truth with 0.8 m and 0.3 m of propagation error and a 2 degree turn.
  const Pose error(Eigen::Quaterniond(Eigen::AngleAxisd(0.035, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(0.8, -0.3, 0.0));
  const Pose T_prior = T * error;
  for (int trial = 0; trial < 5; ++trial) {
    Rng rng(100 + trial);
    const std::vector<MapWall> walls = SeenInOffice1(faces, T, 1, rng);
    // The paper's alignment pairs one of office 1's corners with the named one of office 0
    // (turned round or not): it fits, and puts the map metres off.
    const AlignmentResult named = AlignToBim(walls, faces, OfficeOptions(), 0.0, {}, {camera});
    ASSERT_TRUE(named.accepted) << named.reason;
    EXPECT_GT(Apart(named.T_map_bim, T, camera), 3.5);

    // Near the prior only office 1's faces are within reach (the prior puts the camera 0.73 m
    // off; a reach of 1.5 m, as a gap of about 2.4 s gives): the truth, within the walls' noise.
    const AlignmentResult near = AlignNearPrior(walls, faces, OfficeOptions(), 0.0, {T_prior, 1.5}, {}, {camera});
    ASSERT_TRUE(near.accepted) << near.reason;
    // 1 cm and 0.003 rad of noise per wall, over a lever of a few metres: centimetres at the
    // camera, the yaw within a few times the noise.
    EXPECT_LT(Apart(near.T_map_bim, T, camera), 0.05);
    EXPECT_NEAR(Yaw(near.T_map_bim), 0.3, 0.01);

    // A reach wide enough for the next offices' faces too (6 m): the placement the prior makes
    // more likely still wins (S and N support every office's placement alike).
    const AlignmentResult wide = AlignNearPrior(walls, faces, OfficeOptions(), 0.0, {T_prior, 6.0}, {}, {camera});
    ASSERT_TRUE(wide.accepted) << wide.reason;
    EXPECT_LT(Apart(wide.T_map_bim, T, camera), 0.05);

    // A reach short of the prior's error leaves no planned corner within it.
    const AlignmentResult short_reach =
        AlignNearPrior(walls, faces, OfficeOptions(), 0.0, {T_prior, 0.4}, {}, {camera});
    EXPECT_FALSE(short_reach.accepted);
  }
}

TEST(BimAlignNearPrior, TheFitIsOnTheFacesTheWallsWereSeenOnNotTheirOtherSides) {
  // Office 1's X1 face seen from office 1 faces +x; X1's other face (into office 0), 0.2 m
  // away, is turned 180 degrees from it and must not be fitted, however near.
  const std::vector<BimFace> faces = FacesOf(Offices());
  const Pose T;
  Rng rng(3);
  const std::vector<MapWall> walls = SeenInOffice1(faces, T, 1, rng);
  const AlignmentResult r =
      AlignNearPrior(walls, faces, OfficeOptions(), 0.0, {T, 1.0}, {}, {Eigen::Vector3d(6.5, 2, 1.5)});
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_LT(Apart(r.T_map_bim, T, Eigen::Vector3d(6.5, 2, 1.5)), 0.05);  // the other face is 0.2 m off
  // Each wall of the pair on the face it was seen on.
  for (const auto& [wall, side] : {std::make_pair(r.bim_a, r.side_a), std::make_pair(r.bim_b, r.side_b)}) {
    EXPECT_EQ(side, wall == "X2" ? -1 : 1) << wall;
  }
}

TEST(BimRefineAlignment, AllTheWallsOnPlannedFacesRefineAnAlignmentFromTwo) {
  const std::vector<BimFace> faces = FacesOf(Offices());
  const Pose T(Eigen::Quaterniond(Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(3.0, -1.0, 0.0));
  const Eigen::Vector3d camera = T * Eigen::Vector3d(6.5, 2.0, 1.5);
  // An alignment 0.15 m, 0.1 m and 1.5 degrees off, as a pair of short walls can leave it:
  // within the validation's gates (0.35 m, 6 degrees) for every wall.
  const Pose off =
      T * Pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.026, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0.15, 0.1, 0.0));
  ASSERT_NEAR(Apart(off, T, camera), 0.2, 0.1);
  for (int trial = 0; trial < 5; ++trial) {
    Rng rng(200 + trial);
    const std::vector<MapWall> walls = SeenInOffice1(faces, T, 1, rng);
    const std::optional<Pose> refined = RefineAlignment(walls, faces, off, Options());
    ASSERT_TRUE(refined);
    // Four walls with 1 cm and 0.003 rad of noise each: the placement to about a centimetre,
    // the yaw to a few milliradians.
    EXPECT_LT(Apart(*refined, T, camera), 0.03);
    EXPECT_NEAR(Yaw(*refined), -0.4, 0.006);
  }
  // Walls on parallel faces alone (S and N) leave the position along them free: no refinement.
  Rng rng(7);
  std::vector<MapWall> parallel = SeenInOffice1(faces, T, 1, rng);
  parallel = {parallel[0], parallel[2]};
  EXPECT_FALSE(RefineAlignment(parallel, faces, off, Options()));
  // Nor do no walls, or walls on no planned face (the office's walls placed 2 m off).
  EXPECT_FALSE(RefineAlignment({}, faces, off, Options()));
  const Pose far = T * Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(2.0, 2.0, 0.0));
  EXPECT_FALSE(RefineAlignment(SeenInOffice1(faces, far, 1, rng), faces, off, Options()));
}

TEST(BimState, WithRefineOnAConfirmedAlignmentIsRefinedByItsWalls) {
  const std::vector<BimFace> faces = FacesOf(Offices());
  const Pose T;
  const Eigen::Vector3d camera(2.0, 2.0, 1.5);  // in office 0
  double apart[2];
  int refined[2];
  for (bool refine : {false, true}) {
    BimOptions o = OfficeOptions();
    o.validation_walls = 2;
    o.refine = refine;
    BimState state(o, Offices());
    Map map(ScalePyramid(8, 1.2));
    Rng rng(21);
    // The named pair seen 4 cm and 3 cm off its faces, the next two walls on theirs.
    map.walls()[1] = Seen(1, FaceOf(faces, "S", 1), T, 1.0, 2.0, rng);
    map.walls()[2] = Seen(2, FaceOf(faces, "X0", 1), T, 1.5, 2.5, rng);
    for (const auto& [id, off] : {std::make_pair(1, 0.04), std::make_pair(2, 0.03)}) {
      MapWall& w = map.walls()[id];
      w.anchor_w += off * w.plane_w.normal();
      w.plane_w = Plane::FromPointNormal(w.anchor_w, w.plane_w.normal());
    }
    map.walls()[3] = Seen(3, FaceOf(faces, "N", 1), T, 9.5, 13.0, rng);
    map.walls()[4] = Seen(4, FaceOf(faces, "X1", -1), T, 0.3, 3.7, rng);
    state.Update(map);
    ASSERT_TRUE(state.aligned() && state.validated());
    // An office is the same turned half round about its centre (2.25, 2): without cameras in the
    // map the walls cannot tell the two placements apart, and the one they fit is the reference.
    const Pose turned(Eigen::Matrix3d(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(4.5, 4.0, 0.0));
    apart[refine] =
        std::min(Apart(state.alignment().T_map_bim, T, camera), Apart(state.alignment().T_map_bim, turned, camera));
    refined[refine] = state.refined();
  }
  EXPECT_EQ(refined[0], 0);
  EXPECT_EQ(refined[1], 1);
  // The pair's alignment is its walls' 5 cm off; with one exact wall beside each of them, the
  // least squares halves the offset along each axis.
  EXPECT_NEAR(apart[0], 0.05, 0.005);
  EXPECT_NEAR(apart[1], 0.025, 0.005);
}

BimOptions TwoWalls(BimOptions o) {
  o.validation_walls = 2;
  return o;
}

// A first map confirmed in office 0; a loss; the new map starts in office 1 with a metre of
// propagation error, so the carried alignment is rejected by the new map's walls. What aligns
// the new map then is the question.
struct TwoOfficeWalk {
  explicit TwoOfficeWalk(const BimOptions& o) : options(TwoWalls(o)), state(options, model) {
    Rng rng(8);
    map.walls()[1] = Seen(1, FaceOf(faces, "S", 1), T, 0.5, 3.5, rng);
    map.walls()[2] = Seen(2, FaceOf(faces, "X0", 1), T, 0.5, 3.5, rng);
    map.walls()[3] = Seen(3, FaceOf(faces, "N", 1), T, 10.0, 13.0, rng);
    map.walls()[4] = Seen(4, FaceOf(faces, "X1", -1), T, 0.5, 3.5, rng);
    map.AddKeyFrame(0, Pose(Eigen::Matrix3d::Identity(), -Eigen::Vector3d(2.0, 2.0, 1.5)), Features{});
    state.Update(map);
    EXPECT_TRUE(state.aligned() && state.validated());
    first = state.alignment().T_map_bim;
    map.Clear();
    state.NewMap();
  }
  // The new map's first keyframe with `reach`, its frame `error` off the old one's in the BIM,
  // and what it sees of office 1, one wall at a time.
  void WalkOffice1(double reach, const Pose& error) {
    truth = T * error.Inverse();  // the new map's true T_map_bim
    camera = truth * Eigen::Vector3d(6.5, 2.0, 1.5);
    KeyFrame& kf = map.AddKeyFrame(1, Pose(Eigen::Matrix3d::Identity(), -camera), Features{});
    kf.start_reach_m = reach;
    Rng rng(9);
    for (const MapWall& w : SeenInOffice1(faces, truth, 11, rng)) {
      map.walls()[w.id] = w;
      state.Update(map);
    }
    // The office seen again as the camera turns round: more chances to align.
    for (int k = 0; k < 3 && !(state.aligned() && state.validated()); ++k) state.Update(map);
  }
  bim::Model model = Offices();
  std::vector<BimFace> faces = FacesOf(model);
  Pose T;  // the first map's T_map_bim
  BimOptions options;
  BimState state;
  Map map{ScalePyramid(8, 1.2)};
  Pose first, truth;  // the first map's confirmed alignment; the new map's true one
  Eigen::Vector3d camera;
};

TEST(BimState, ANewMapIsAlignedNearTheOneItsPredecessorCarriedNotOneOfficeOff) {
  // 0.8 m along the offices, 0.6 m across: every wall of office 1 is off its face under the
  // carried alignment.
  const Pose error(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.8, 0.6, 0.0));
  TwoOfficeWalk walk(OfficeOptions());
  walk.WalkOffice1(1.5, error);
  ASSERT_EQ(walk.state.rejected_alignments(), 2);  // the carried alignment, 1 m off (both orders of its pair)
  ASSERT_TRUE(walk.state.prior());
  EXPECT_DOUBLE_EQ(walk.state.prior()->radius_m, 1.5);  // the gap's reach; nothing walked unconfirmed
  ASSERT_TRUE(walk.state.aligned() && walk.state.validated()) << walk.state.alignment().reason;
  EXPECT_EQ(walk.state.aligned_near_prior(), 1);
  EXPECT_LT(Apart(walk.state.alignment().T_map_bim, walk.truth, walk.camera), 0.05);

  // Without a gyro the gap says nothing of the new map's frame: the named pair aligns it, and
  // its look-alike in office 1 puts the map one office off (the failure mode the prior mends).
  // The true placement in office 1 fits the walls as well, so it is not confirmed
  // (unambiguous_later_maps): better no BIM than the wrong office.
  TwoOfficeWalk blind(OfficeOptions());
  blind.WalkOffice1(std::numeric_limits<double>::infinity(), error);
  EXPECT_FALSE(blind.state.prior());
  EXPECT_FALSE(blind.state.aligned() && blind.state.validated());
  EXPECT_TRUE(blind.state.Targets().empty());
  BimOptions questioned_not = OfficeOptions();
  questioned_not.unambiguous_later_maps = false;
  TwoOfficeWalk trusting(questioned_not);
  trusting.WalkOffice1(std::numeric_limits<double>::infinity(), error);
  ASSERT_TRUE(trusting.state.aligned() && trusting.state.validated()) << trusting.state.alignment().reason;
  EXPECT_EQ(trusting.state.aligned_near_prior(), 0);
  EXPECT_NEAR(Apart(trusting.state.alignment().T_map_bim, trusting.truth, trusting.camera), 4.5, 0.1);

  // align_near_prior off (and the look-alikes not questioned): the same.
  BimOptions off = questioned_not;
  off.align_near_prior = false;
  TwoOfficeWalk paper(off);
  paper.WalkOffice1(1.5, error);
  ASSERT_TRUE(paper.state.aligned() && paper.state.validated()) << paper.state.alignment().reason;
  EXPECT_NEAR(Apart(paper.state.alignment().T_map_bim, paper.truth, paper.camera), 4.5, 0.1);
}

TEST(BimState, APriorReachesFurtherByTheDriftOverEachUnconfirmedMap) {
  TwoOfficeWalk walk(OfficeOptions());
  // A map that never sees a wall, walked 10 m between two keyframes after a 1 s gap.
  KeyFrame& a = walk.map.AddKeyFrame(1, Pose(), Features{});
  a.start_reach_m = 0.5;
  walk.map.AddKeyFrame(2, Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-10.0, 0.0, 0.0)), Features{});
  walk.state.Update(walk.map);
  ASSERT_TRUE(walk.state.prior());
  EXPECT_DOUBLE_EQ(walk.state.prior()->radius_m, 0.5);
  walk.map.Clear();
  walk.state.NewMap();  // not confirmed: the prior stays the first map's, reaching further
  EXPECT_EQ(walk.state.prior()->T_map_bim.Matrix(), walk.first.Matrix());
  walk.WalkOffice1(1.5, Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.8, 0.6, 0.0)));
  EXPECT_NEAR(walk.state.prior()->radius_m, 0.5 + walk.options.prior_drift * 10.0 + 1.5, 1e-9);
}

// Each map is placed in the BIM frame by its own confirmed alignment; one without is in the frame
// its neighbours share (each map starts at the last pose of the one before), and takes the
// nearest confirmed map's, the earlier on a tie.
TEST(BimFrameOfMap, OwnAlignmentOrTheNearestConfirmedOne) {
  const auto shift = [](double x) { return Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, 0.0, 0.0)); };
  BimReport bim;
  bim.map_alignments = {std::nullopt, shift(1.0), std::nullopt, std::nullopt, shift(4.0), std::nullopt};
  const auto x_of = [&](int map, bool own_only) -> std::optional<double> {
    const std::optional<Pose> T_bim_map = BimFrameOfMap(bim, map, own_only);
    if (!T_bim_map) return std::nullopt;
    return -T_bim_map->translation().x();  // the inverse of a shift by x
  };
  EXPECT_EQ(x_of(1, true), 1.0);
  EXPECT_EQ(x_of(4, true), 4.0);
  EXPECT_FALSE(x_of(0, true));
  EXPECT_EQ(x_of(0, false), 1.0);  // before the first confirmed map
  EXPECT_EQ(x_of(2, false), 1.0);  // nearer map 1
  EXPECT_EQ(x_of(3, false), 4.0);  // nearer map 4
  EXPECT_EQ(x_of(5, false), 4.0);
  EXPECT_FALSE(x_of(-1, false));  // before any map
  EXPECT_FALSE(x_of(6, false));
  bim.map_alignments = {std::nullopt, std::nullopt, shift(2.0), std::nullopt, shift(6.0)};
  EXPECT_EQ(x_of(3, false), 2.0);  // a tie: the earlier
  bim.map_alignments = {std::nullopt, std::nullopt};
  EXPECT_FALSE(x_of(0, false));  // nothing confirmed
}

// Three maps of one walk through the plan's frame: map 0 and map 2 confirmed (their frames
// apart by the drift across the gaps), map 1 not (in map 0's frame, the nearer on a tie).
// Merged, map 2's keyframe, point and wall land where map 0's alignment puts the same things
// of the plan, and every confirmed alignment becomes map 0's; maps 0 and 1 do not move.
TEST(PlaceMapsByBim, EveryMapIsPutInTheFirstMapsFrameThroughItsAlignment) {
  const auto pose = [](double yaw, const Eigen::Vector3d& t) {
    return Pose(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(), t);
  };
  const Pose T_0_bim = pose(0.3, {1.0, -2.0, 0.1}), T_2_bim = pose(-0.2, {-3.0, 0.5, -0.4});
  const Pose T_bim_c = pose(1.0, {4.0, 1.0, 1.2});  // a camera, in the plan
  const Eigen::Vector3d p_bim(5.0, 2.0, 1.5);
  MapWall wall_bim;
  wall_bim.id = 7;
  wall_bim.plane_w = Plane(Eigen::Vector3d::UnitX(), -2.0);  // x = 2, facing +x
  wall_bim.anchor_w = {2.0, 1.0, 0.5};
  wall_bim.along_min = -0.5;
  wall_bim.along_max = 1.5;
  wall_bim.z_min = 0.1;
  wall_bim.z_max = 2.9;
  // The wall as map k sees it: moved by a turn about up, so its extent keeps, its heights shift.
  const auto wall_in = [&](const Pose& T_k_bim) {
    MapWall w = wall_bim;
    w.plane_w = wall_bim.plane_w.Transformed(T_k_bim);
    w.anchor_w = T_k_bim * wall_bim.anchor_w;
    w.z_min += T_k_bim.translation().z();
    w.z_max += T_k_bim.translation().z();
    return w;
  };
  Result result;
  BimReport bim;
  bim.map_alignments = {T_0_bim, std::nullopt, T_2_bim};
  bim.alignment.T_map_bim = T_2_bim;  // the last map's
  result.bim = bim;
  const Pose before_any = pose(0.1, {0.1, 0.2, 0.3});
  result.frames = {{1, before_any, TrackStatus::kNotInitialised, -1}};
  for (int k : {0, 1, 2}) {
    const Pose T_k_bim = k == 2 ? T_2_bim : T_0_bim;
    result.frames.push_back({10 + k, T_k_bim * T_bim_c, TrackStatus::kTracked, k});
    result.keyframes.push_back({10 + k, T_k_bim * T_bim_c, TrackStatus::kTracked, k});
    result.map_points_w.push_back(T_k_bim * p_bim);
    result.point_maps.push_back(k);
    result.walls.push_back(wall_in(T_k_bim));
    result.wall_maps.push_back(k);
  }
  const Result before = result;
  ASSERT_EQ(PlaceMapsByBim(&result), 1);
  EXPECT_EQ(result.bim->maps_placed, 1);
  const Pose expected_c = T_0_bim * T_bim_c;
  const Eigen::Vector3d expected_p = T_0_bim * p_bim;
  const MapWall expected_wall = wall_in(T_0_bim);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  EXPECT_EQ(result.frames[0].T_w_c.Matrix(), before_any.Matrix());  // no map: not moved
  for (int k : {0, 1, 2}) {
    SCOPED_TRACE(k);
    if (k < 2) {  // not moved at all
      EXPECT_EQ(result.frames[k + 1].T_w_c.Matrix(), before.frames[k + 1].T_w_c.Matrix());
      EXPECT_EQ(result.map_points_w[k], before.map_points_w[k]);
      EXPECT_EQ(result.walls[k].anchor_w, before.walls[k].anchor_w);
    }
    EXPECT_LT((result.frames[k + 1].T_w_c.Matrix() - expected_c.Matrix()).norm(), 1e-12);
    EXPECT_LT((result.keyframes[k].T_w_c.Matrix() - expected_c.Matrix()).norm(), 1e-12);
    EXPECT_LT((result.map_points_w[k] - expected_p).norm(), 1e-12);
    const MapWall& w = result.walls[k];
    EXPECT_LT((w.plane_w.normal() - expected_wall.plane_w.normal()).norm(), 1e-12);
    EXPECT_NEAR(w.plane_w.distance(), expected_wall.plane_w.distance(), 1e-12);
    const auto [a0, a1] = w.SegmentEnds(up);
    const auto [e0, e1] = expected_wall.SegmentEnds(up);
    EXPECT_LT((a0 - e0).norm(), 1e-12);
    EXPECT_LT((a1 - e1).norm(), 1e-12);
    EXPECT_NEAR(w.z_min, expected_wall.z_min, 1e-12);
    EXPECT_NEAR(w.z_max, expected_wall.z_max, 1e-12);
    EXPECT_EQ(w.id, 7);
  }
  ASSERT_TRUE(result.bim->map_alignments[0] && result.bim->map_alignments[2]);
  EXPECT_FALSE(result.bim->map_alignments[1]);
  EXPECT_EQ(result.bim->map_alignments[0]->Matrix(), T_0_bim.Matrix());
  EXPECT_LT((result.bim->map_alignments[2]->Matrix() - T_0_bim.Matrix()).norm(), 1e-12);
  EXPECT_LT((result.bim->alignment.T_map_bim.Matrix() - T_0_bim.Matrix()).norm(), 1e-12);
  // In the plan's frame nothing changed: each map's own alignment still places it there.
  for (int k : {0, 2}) {
    const Pose in_bim = *BimFrameOfMap(*result.bim, k, true) * result.frames[k + 1].T_w_c;
    EXPECT_LT((in_bim.Matrix() - T_bim_c.Matrix()).norm(), 1e-12);
  }

  // Without a confirmed map, and when every map shares the first one's placement, none moves.
  Result unconfirmed = before;
  unconfirmed.bim->map_alignments = {std::nullopt, std::nullopt, std::nullopt};
  EXPECT_EQ(PlaceMapsByBim(&unconfirmed), 0);
  EXPECT_EQ(unconfirmed.frames[3].T_w_c.Matrix(), before.frames[3].T_w_c.Matrix());
  Result one = before;
  one.bim->map_alignments = {std::nullopt, T_2_bim, std::nullopt};
  EXPECT_EQ(PlaceMapsByBim(&one), 0);
  EXPECT_EQ(one.frames[3].T_w_c.Matrix(), before.frames[3].T_w_c.Matrix());
  Result no_bim = before;
  no_bim.bim.reset();
  EXPECT_EQ(PlaceMapsByBim(&no_bim), 0);
}

// The room's BIM state aligned at the identity on the named pair (map walls 1 and 2) and
// confirmed at once (no validation walls).
struct AlignedRoom {
  explicit AlignedRoom(std::uint64_t seed, bim::Model plan = Room(), BimOptions o = Confirmed())
      : model(std::move(plan)), rng(seed), options(std::move(o)), state(options, model) {
    SeeNamedPair(map, faces, T, rng);
    state.Update(map);
  }
  static BimOptions Confirmed() {
    BimOptions o = Options();
    o.validation_walls = 0;
    return o;
  }
  const bim::Model model;
  const std::vector<BimFace> faces = FacesOf(model);
  const Pose T;
  Rng rng;
  const BimOptions options;
  BimState state;
  Map map{ScalePyramid(8, 1.2)};
};

// A keyframe that saw the given map walls (side by side).
void SeenFromOneKeyFrame(Map& map, std::int64_t t_ns, const std::vector<WallId>& ids) {
  KeyFrame& kf = map.AddKeyFrame(t_ns, Pose(), Features{});
  for (WallId id : ids) kf.walls.emplace_back(id, PlaneObservation{});
}

TEST(BimState, PiecesOfOneWallShareItsFaceADistinctWallDoesNot) {
  // After the alignment on (A, B): two pieces of A seen apart (either side of a door, not
  // merged) both match A's face; a board stack leaning 0.5 m in front of A (parallel, within
  // tau_p of A's face) is a distinct wall, and A's face is taken for it.
  AlignedRoom room(6);
  const auto& [faces, T, o] = std::tie(room.faces, room.T, room.options);
  BimState& state = room.state;
  Map& map = room.map;
  Rng& rng = room.rng;
  auto add = [&](const MapWall& w) { map.walls()[w.id] = w; };
  ASSERT_TRUE(state.aligned() && state.validated());
  add(Seen(3, FaceOf(faces, "A", 1), T, 3.5, 5.5, rng));
  MapWall stack = Seen(4, FaceOf(faces, "A", 1), T, 2.8, 3.8, rng);
  stack.plane_w = Plane(stack.plane_w.normal(), stack.plane_w.d() - 0.5);
  stack.anchor_w += stack.plane_w.normal() * 0.5;
  ASSERT_LT(Ominus(stack.plane_w, FaceOf(faces, "A", 1).plane).norm(), o.tau_p);  // the gate alone would take it
  add(stack);
  SeenFromOneKeyFrame(map, 1, {1, 3, 4});  // the stack in front of A, seen with it
  state.Update(map);
  std::map<WallId, std::string> matched;
  for (const WallMatch& m : state.matches()) matched[m.wall] = m.bim_wall;
  EXPECT_EQ(matched[1], "A");
  EXPECT_EQ(matched[3], "A");
  EXPECT_EQ(matched.count(4), 0u);
}

// A cabinet's front 0.25 m before wall A (inside the validation's 0.35 m, beyond the map's own
// association distance) over a stretch where A's holder was seen beside it is another surface:
// A's face is taken for it. Seen never beside the holder, it may be A seen again after drift;
// beyond the holder's end, a piece of A across a door; 0.1 m off, the map would keep it as A.
TEST(BimState, ASurfaceBeforeAWallItOverlapsIsAnotherSurface) {
  const double same_surface_m = WallsOptions{}.associate_distance_m;
  struct Case {
    double offset_m, s0, s1;
    bool beside, matched;
  };
  for (const Case& c : {Case{0.25, 1.0, 2.0, true, false}, Case{0.25, 1.0, 2.0, false, true},
                        Case{0.25, 3.5, 5.5, true, true}, Case{0.10, 1.0, 2.0, true, true}}) {
    AlignedRoom room(8);
    ASSERT_TRUE(room.state.aligned() && room.state.validated());
    ASSERT_EQ(room.state.matches().size(), 2u);  // A (wall 1, over s 0.5-2.5) and B
    MapWall front = Seen(3, FaceOf(room.faces, "A", 1), room.T, c.s0, c.s1, room.rng);
    front.plane_w = Plane(front.plane_w.normal(), front.plane_w.d() - c.offset_m);
    front.anchor_w += front.plane_w.normal() * c.offset_m;
    ASSERT_LT(c.offset_m, room.options.validation_offset_m);  // the validation's gates alone would share the face
    ASSERT_EQ(c.offset_m > same_surface_m, c.offset_m == 0.25);
    room.map.walls()[3] = front;
    SeenFromOneKeyFrame(room.map, 1, c.beside ? std::vector<WallId>{1, 3} : std::vector<WallId>{2, 3});
    room.state.Update(room.map);
    bool on_a = false;
    for (const WallMatch& m : room.state.matches()) on_a = on_a || (m.wall == 3 && m.bim_wall == "A");
    EXPECT_EQ(on_a, c.matched) << "offset " << c.offset_m << " over " << c.s0 << "-" << c.s1 << " beside " << c.beside;
  }
}

// Matched first, a cabinet's front 0.25 m before wall A gives A's face up to the wall behind it
// once that is seen beside it; a wall 0.25 m before a holder takes nothing from it.
TEST(BimState, AFrontMatchedFirstYieldsTheFaceToTheWallBehindIt) {
  AlignedRoom room(9);
  const BimFace& a = FaceOf(room.faces, "A", 1);
  ASSERT_EQ(room.state.matches().size(), 2u);  // A (wall 1, over s 0.5-2.5) and B
  const auto holder_of = [&](const std::string& bim) {
    WallId out = -1;
    for (const WallMatch& m : room.state.matches()) {
      if (m.bim_wall == bim) out = m.wall;
    }
    return out;
  };
  // Wall 1 merged away (a later map's start): the front, 0.25 m before A over s 3.2-4.2, takes A.
  room.map.walls().erase(1);
  room.state.Update(room.map);
  ASSERT_EQ(holder_of("A"), -1);
  const auto shifted = [&](WallId id, double s0, double s1, double offset) {
    MapWall w = Seen(id, a, room.T, s0, s1, room.rng);
    w.plane_w = Plane(w.plane_w.normal(), w.plane_w.d() - offset);
    w.anchor_w += w.plane_w.normal() * offset;
    return w;
  };
  room.map.walls()[3] = shifted(3, 3.2, 4.2, 0.25);
  room.state.Update(room.map);
  ASSERT_EQ(holder_of("A"), 3);
  // The wall behind it, on A's face over s 2.8-5.0, seen beside it: A goes to it.
  room.map.walls()[4] = Seen(4, a, room.T, 2.8, 5.0, room.rng);
  SeenFromOneKeyFrame(room.map, 1, {3, 4});
  room.state.Update(room.map);
  EXPECT_EQ(holder_of("A"), 4);
  EXPECT_EQ(room.state.yielded(), 1);
  // Another front before the wall, seen beside it, takes nothing; nor does the first come back.
  room.map.walls()[5] = shifted(5, 3.0, 4.0, 0.25);
  SeenFromOneKeyFrame(room.map, 2, {4, 5});
  room.state.Update(room.map);
  EXPECT_EQ(holder_of("A"), 4);
  EXPECT_EQ(room.state.yielded(), 1);
  for (const WallMatch& m : room.state.matches()) EXPECT_TRUE(m.wall != 3 && m.wall != 5) << m.wall;
}

// The room with its wall C split where the plan starts another wall: C1 over x 6-3, C2 over
// x 3-0, one surface.
bim::Model SplitRoom() {
  bim::Model m = Room();
  m.walls[2] = MakeWall("C1", {6, 4, 0}, {3, 4, 0});
  m.walls.push_back(MakeWall("C2", {3, 4, 0}, {0, 4, 0}));
  return m;
}

TEST(BimFaces, FacesInLineAreOnePlaneTheirOtherSidesAndCrossWallsAreNot) {
  const std::vector<BimFace> faces = FacesOf(SplitRoom());
  EXPECT_TRUE(OnOnePlane(FaceOf(faces, "C1", 1), FaceOf(faces, "C2", 1)));
  EXPECT_TRUE(OnOnePlane(FaceOf(faces, "C1", -1), FaceOf(faces, "C2", -1)));
  EXPECT_FALSE(OnOnePlane(FaceOf(faces, "C1", 1), FaceOf(faces, "C1", -1)));  // 0.2 m apart, facing away
  EXPECT_FALSE(OnOnePlane(FaceOf(faces, "C1", 1), FaceOf(faces, "A", 1)));    // facing it, 4 m apart
  EXPECT_FALSE(OnOnePlane(FaceOf(faces, "C1", 1), FaceOf(faces, "A", -1)));   // facing the same way, 4.2 m apart
  EXPECT_FALSE(OnOnePlane(FaceOf(faces, "C1", 1), FaceOf(faces, "B", 1)));    // turned 90 deg
  // Within a centimetre of the plane, and not beyond it.
  BimFace shifted = FaceOf(faces, "C2", 1);
  const Eigen::Vector3d normal = shifted.plane.normal();
  for (const auto& [offset, same] : {std::pair<double, bool>{0.005, true}, {0.02, false}}) {
    BimFace f = shifted;
    f.start += offset * normal;
    f.end += offset * normal;
    f.plane = Plane::FromPointNormal(f.start, normal);
    EXPECT_EQ(OnOnePlane(FaceOf(faces, "C1", 1), f), same) << offset;
  }
  // A wall seen over x 3.8-0.4 (s 2.2-5.6 along C1's face): 0.8 m on C1, 2.6 m on C2.
  Rng rng(1);
  const MapWall w = Seen(1, FaceOf(faces, "C1", 1), Pose(), 2.2, 5.6, rng);
  EXPECT_NEAR(CoveredLength(w, FaceOf(faces, "C1", 1)), 0.8, 1e-9);
  EXPECT_NEAR(CoveredLength(w, FaceOf(faces, "C2", 1)), 2.6, 1e-9);
  EXPECT_NEAR(CoveredLength(w, FaceOf(faces, "A", 1)), 3.4, 1e-9);  // along A's stretch (any plane)
  EXPECT_EQ(CoveredLength(Seen(2, FaceOf(faces, "C1", 1), Pose(), 3.2, 4.0, rng), FaceOf(faces, "C1", 1)), 0.0);
}

// By covered length (relabel_basis length): a wall first seen across the split, mostly on C1,
// is matched to C1 (nearest centroid). Seen further, it lies mostly on C2: its match moves there
// (the same plane, the score recomputed) once C2 covers more than the margin more of it, and not
// with the option off. One planned
// surface holds one map wall: a distinct wall in front of it is matched to neither face, before
// the move or after, and a match revoked on one face is not offered the other.
TEST(BimState, AMatchMovesToTheFaceOnItsPlaneItsWallCoversMost) {
  const std::vector<BimFace> faces = FacesOf(SplitRoom());
  BimOptions by_length = AlignedRoom::Confirmed();
  by_length.relabel_basis = RelabelBasis::kLength;
  const BimFace& c1 = FaceOf(faces, "C1", 1);
  const BimFace& c2 = FaceOf(faces, "C2", 1);
  const auto match_of = [](const BimState& state, WallId id) -> std::optional<WallMatch> {
    for (const WallMatch& m : state.matches()) {
      if (m.wall == id) return m;
    }
    return std::nullopt;
  };
  const auto face_of = [&](const BimState& state, WallId id) {
    const std::optional<WallMatch> m = match_of(state, id);
    return m ? m->bim_wall : std::string("none");
  };
  // Seen over s0-s1 along C1's face from its start at x = 6 (C2 begins at s = 3).
  const auto see = [&](AlignedRoom& room, double s1) {
    room.map.walls()[3] = Seen(3, c1, room.T, 2.2, s1, room.rng);
    room.state.Update(room.map);
  };
  // First over x 3.8-2.6: 0.8 m on C1, 0.4 m on C2.
  const auto first_seen = [&](AlignedRoom& room) {
    see(room, 3.4);
    ASSERT_EQ(face_of(room.state, 3), "C1");
  };
  {
    AlignedRoom room(11, SplitRoom(), by_length);
    ASSERT_NO_FATAL_FAILURE(first_seen(room));
    see(room, 3.85);  // x 3.8-2.15: 0.85 m on C2, within the 0.1 m margin of C1's 0.8 m
    EXPECT_EQ(face_of(room.state, 3), "C1");
    see(room, 3.95);  // x 3.8-2.05: 0.95 m on C2, beyond it
    const std::optional<WallMatch> m = match_of(room.state, 3);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->bim_wall, "C2");
    EXPECT_EQ(m->side, 1);
    EXPECT_NEAR(m->d_lat, LateralCentroidDistance(room.map.walls()[3], c2), 1e-12);
    EXPECT_NEAR(m->score, ScoreMatch(room.map.walls()[3], c2, room.options).score, 1e-12);
    EXPECT_EQ(room.state.relabelled(), 1);
    const Plane target = room.state.Targets().at(3).first;
    EXPECT_NEAR(Ominus(target, c1.plane).norm(), 0.0, 1e-9);  // the factor pulls onto the same plane
    room.state.Update(room.map);
    EXPECT_EQ(room.state.relabelled(), 1);  // and it stays
  }
  {
    // A board stack 0.5 m in front of C2 (within tau_p of it), a distinct wall.
    AlignedRoom room(12, SplitRoom(), by_length);
    ASSERT_NO_FATAL_FAILURE(first_seen(room));
    MapWall stack = Seen(4, c2, room.T, 1.0, 2.5, room.rng);
    stack.plane_w = Plane(stack.plane_w.normal(), stack.plane_w.d() - 0.5);
    stack.anchor_w += stack.plane_w.normal() * 0.5;
    ASSERT_LT(Ominus(stack.plane_w, c2.plane).norm(), room.options.tau_p);
    room.map.walls()[4] = stack;
    SeenFromOneKeyFrame(room.map, 1, {3, 4});  // side by side
    room.state.Update(room.map);
    EXPECT_EQ(face_of(room.state, 4), "none");  // C2 is on the surface wall 3 holds
    see(room, 5.6);                             // x 3.8-0.4: 2.6 m on C2
    EXPECT_EQ(face_of(room.state, 3), "C2");
    EXPECT_EQ(face_of(room.state, 4), "none");  // nor the face wall 3 left
  }
  {
    BimOptions off = by_length;
    off.relabel_coplanar = false;
    AlignedRoom room(13, SplitRoom(), off);
    ASSERT_NO_FATAL_FAILURE(first_seen(room));
    see(room, 5.6);
    EXPECT_EQ(face_of(room.state, 3), "C1");
  }
  {
    AlignedRoom room(14, SplitRoom(), by_length);
    ASSERT_NO_FATAL_FAILURE(first_seen(room));
    // Turned off C1 beyond revoke_angle_deg at two optimisations in a row: revoked.
    const MapWall seen = room.map.walls()[3];
    const Eigen::Vector3d n =
        Eigen::AngleAxisd(1.1 * room.options.revoke_angle_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()) *
        seen.plane_w.normal();
    room.map.walls()[3].plane_w = Plane::FromPointNormal(seen.anchor_w, n);
    EXPECT_EQ(room.state.CheckMatches(room.map), 0);
    EXPECT_EQ(room.state.CheckMatches(room.map), 1);
    // Back on the plane and seen mostly on C2: neither face is offered again.
    room.map.walls()[3] = seen;
    see(room, 5.6);
    EXPECT_EQ(face_of(room.state, 3), "none");
  }
}

// By support (the default): the face a wall was seen on most is the one its observed points lie
// on, at their keyframes' poses now, whatever its seen segment covers.
TEST(BimState, AMatchMovesToTheFaceOnItsPlaneItsWallWasSeenOnMost) {
  const std::vector<BimFace> faces = FacesOf(SplitRoom());
  const BimFace& c1 = FaceOf(faces, "C1", 1);  // s 0-3 along C1's face from x = 6; C2 beyond
  const auto face_of = [](const BimState& state, WallId id) {
    for (const WallMatch& m : state.matches()) {
      if (m.wall == id) return m.bim_wall;
    }
    return std::string("none");
  };
  // A keyframe at T_c_w whose observation of wall `id` has n points over s0-s1 along C1's face
  // (in the map, which is the plan here), standing for `inliers` pixels.
  const auto observe = [&](AlignedRoom& room, std::int64_t t_ns, WallId id, double s0, double s1, int n, int inliers,
                           const Pose& T_c_w = Pose()) {
    const BimFace f = Transformed(c1, room.T);
    const Eigen::Vector3d dir = (f.end - f.start).normalized();
    PlaneObservation o;
    o.inliers = inliers;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d p_w = f.start + dir * (s0 + (s1 - s0) * (k + 0.5) / n) + Eigen::Vector3d(0, 0, 1.0);
      o.points_c.push_back(T_c_w * p_w);
    }
    room.map.AddKeyFrame(t_ns, T_c_w, Features{}).walls.emplace_back(id, o);
  };
  SeenPoints seen;
  seen.Add(c1.start + (c1.end - c1.start).normalized() * 1.0, 2.0);  // on C1
  seen.Add(c1.start + (c1.end - c1.start).normalized() * 4.0, 3.0);  // beyond it, on C2
  EXPECT_EQ(seen.total, 5.0);
  EXPECT_EQ(SupportOn(seen, c1), 2.0);
  EXPECT_EQ(SupportOn(seen, FaceOf(faces, "C2", 1)), 3.0);
  {
    // Seen over s 2.2-5.6 (0.8 m on C1, 2.6 m on C2) but looked at mostly over C1's part: three
    // views of s 2.2-3.0 and one of the whole. Support: C1 3 + 0.8/3.4 of 4 views' weight, C2
    // the rest, 0.8/3.4; it stays on C1, where by length it would move.
    AlignedRoom room(21, SplitRoom());
    room.map.walls()[3] = Seen(3, c1, room.T, 2.2, 3.4, room.rng);
    room.state.Update(room.map);
    ASSERT_EQ(face_of(room.state, 3), "C1");
    room.map.walls()[3] = Seen(3, c1, room.T, 2.2, 5.6, room.rng);
    for (int k = 0; k < 3; ++k) observe(room, 10 + k, 3, 2.2, 3.0, 30, 300);
    observe(room, 13, 3, 2.2, 5.6, 34, 300);
    room.state.Update(room.map);
    EXPECT_EQ(face_of(room.state, 3), "C1");
    EXPECT_EQ(room.state.relabelled(), 0);
    // Looked at over C2's part three times more: C2 holds more than the margin more, it moves.
    // Its factor is as it was: the faces of one plane constrain the wall alike.
    const std::pair<Plane, double> target = room.state.Targets().at(3);
    for (int k = 0; k < 6; ++k) observe(room, 20 + k, 3, 3.2, 5.6, 30, 300);
    room.state.Update(room.map);
    EXPECT_EQ(face_of(room.state, 3), "C2");
    EXPECT_EQ(room.state.relabelled(), 1);
    EXPECT_LT(Ominus(room.state.Targets().at(3).first, target.first).norm(), 1e-12);
    EXPECT_EQ(room.state.Targets().at(3).second, target.second);
  }
  {
    // Seen over s 2.2-3.4 (0.8 m on C1, 0.4 m on C2; by length C1) with its points on C2's part:
    // it moves to C2. Within the margin it would not: equal weight on both stays.
    AlignedRoom room(22, SplitRoom());
    room.map.walls()[3] = Seen(3, c1, room.T, 2.2, 3.4, room.rng);
    room.state.Update(room.map);
    ASSERT_EQ(face_of(room.state, 3), "C1");
    observe(room, 10, 3, 2.6, 3.0, 30, 300);  // on C1
    observe(room, 11, 3, 3.0, 3.4, 30, 300);  // on C2: an even split
    room.state.Update(room.map);
    EXPECT_EQ(face_of(room.state, 3), "C1");
    observe(room, 12, 3, 3.0, 3.4, 30, 300);
    room.state.Update(room.map);
    EXPECT_EQ(face_of(room.state, 3), "C2");
  }
  {
    // A new match has no face to keep: seen over s 2.2-3.4 (its centroid nearer C1's) by one
    // view on C1's part (300 pixels) and one on C2's (330), it goes to C2 at once. The same
    // views coming after it was matched to C1 leave it there: 30 more is within the margin.
    for (const bool views_first : {true, false}) {
      AlignedRoom room(24, SplitRoom());
      room.map.walls()[3] = Seen(3, c1, room.T, 2.2, 3.4, room.rng);
      if (!views_first) {
        room.state.Update(room.map);
        ASSERT_EQ(face_of(room.state, 3), "C1");
      }
      observe(room, 10, 3, 2.6, 3.0, 30, 300);
      observe(room, 11, 3, 3.0, 3.4, 30, 330);
      ASSERT_LT(330.0, 300.0 + room.options.relabel_margin_share * 630.0);
      room.state.Update(room.map);
      EXPECT_EQ(face_of(room.state, 3), views_first ? "C2" : "C1") << views_first;
    }
  }
  {
    // The points move with their keyframes: the same views, their keyframes found 1 m further
    // along the wall (x - 1) after an optimisation, put the wall on C2.
    AlignedRoom room(23, SplitRoom());
    room.map.walls()[3] = Seen(3, c1, room.T, 2.2, 3.4, room.rng);
    room.state.Update(room.map);
    ASSERT_EQ(face_of(room.state, 3), "C1");
    for (int k = 0; k < 3; ++k) observe(room, 10 + k, 3, 2.2, 2.9, 30, 300);
    room.state.Update(room.map);
    ASSERT_EQ(face_of(room.state, 3), "C1");
    const Pose T_w_c_moved(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-1.0, 0.0, 0.0));
    std::vector<KeyFrameId> ids;
    for (const auto& [id, kf] : room.map.keyframes()) {
      if (!kf.walls.empty() && kf.walls.front().first == 3) ids.push_back(id);
    }
    ASSERT_EQ(ids.size(), 3u);
    for (KeyFrameId id : ids) room.map.keyframe(id)->T_c_w = room.map.keyframe(id)->T_c_w * T_w_c_moved.Inverse();
    room.state.Update(room.map);
    EXPECT_EQ(face_of(room.state, 3), "C2");
  }
}

// After a jump of the pose (a reanchor across a loss), wall C is seen again 0.5 m off the map
// wall that holds its face, and never from a keyframe that saw that one: it is the same surface,
// and shares the face, so its factor pulls the jump back. Seen beside the holder, it is a
// distinct surface and waits; with the option off it waits too.
TEST(BimState, AWallNeverSeenBesideItsFacesHolderSharesTheFace) {
  for (const auto& [beside, share, matched] :
       {std::tuple<bool, bool, bool>{false, true, true}, {true, true, false}, {false, false, false}}) {
    BimOptions o = AlignedRoom::Confirmed();
    o.share_unseen_holder = share;
    AlignedRoom room(21, Room(), o);
    const BimFace& c = FaceOf(room.faces, "C", 1);
    room.map.walls()[3] = Seen(3, c, room.T, 1.0, 4.0, room.rng);
    SeenFromOneKeyFrame(room.map, 1, {1, 3});
    room.state.Update(room.map);
    ASSERT_EQ(room.state.matches().size(), 3u);  // A, B and C
    MapWall again = Seen(5, c, room.T, 1.5, 4.5, room.rng);
    again.plane_w = Plane(again.plane_w.normal(), again.plane_w.d() - 0.5);
    again.anchor_w += again.plane_w.normal() * 0.5;
    ASSERT_GT(std::abs(room.map.walls()[3].plane_w.SignedDistance(again.anchor_w)), room.options.validation_offset_m);
    room.map.walls()[5] = again;
    SeenFromOneKeyFrame(room.map, 2, beside ? std::vector<WallId>{3, 5} : std::vector<WallId>{2, 5});
    room.state.Update(room.map);
    bool on_c = false;
    for (const WallMatch& m : room.state.matches()) on_c = on_c || (m.wall == 5 && m.bim_wall == "C");
    EXPECT_EQ(on_c, matched) << "beside " << beside << " share " << share;
  }
}

// A match whose wall the optimisation leaves turned off its face (beyond revoke_angle_deg) at
// two optimisations in a row is revoked; one within the angle is kept, however far it is off
// along the normal (that is drift or an as-built deviation, which the factor is there for).
TEST(BimState, RevokesAMatchWhoseWallStaysTurnedOffItsFace) {
  AlignedRoom room(7);
  const auto& [model, faces, T, o] = std::tie(room.model, room.faces, room.T, room.options);
  BimState& state = room.state;
  Map& map = room.map;
  Rng& rng = room.rng;
  ASSERT_TRUE(state.aligned() && state.validated());
  map.walls()[3] = Seen(3, FaceOf(faces, "C", 1), T, 1.0, 4.0, rng);
  state.Update(map);
  const auto match_of = [&](WallId id) -> std::optional<WallMatch> {
    for (const WallMatch& m : state.matches()) {
      if (m.wall == id) return m;
    }
    return std::nullopt;
  };
  ASSERT_TRUE(match_of(3));
  ASSERT_EQ(match_of(3)->bim_wall, "C");
  const MapWall on_face = map.walls()[3];
  const double gate = o.revoke_angle_deg * M_PI / 180.0;
  // The wall turned by `angle` about the vertical through its anchor, and shifted by `offset`.
  const auto turned = [&](double angle, double offset = 0.0) {
    const Eigen::Vector3d n = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) * on_face.plane_w.normal();
    map.walls()[3].plane_w = Plane::FromPointNormal(on_face.anchor_w + offset * n, n);
  };
  // Within the angle, even 0.6 m off along the normal: kept however often it is checked.
  turned(0.9 * gate, 0.6);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(state.CheckMatches(map), 0);
  EXPECT_TRUE(match_of(3));
  // Beyond it once, then back within: the count starts again.
  turned(1.1 * gate);
  EXPECT_EQ(state.CheckMatches(map), 0);
  turned(0.0);
  EXPECT_EQ(state.CheckMatches(map), 0);
  turned(-1.1 * gate);
  EXPECT_EQ(state.CheckMatches(map), 0);
  ASSERT_TRUE(match_of(3));
  // Beyond it at two optimisations in a row: revoked, with its angle, and never offered C again.
  EXPECT_EQ(state.CheckMatches(map), 1);
  EXPECT_FALSE(match_of(3));
  ASSERT_EQ(state.revoked().size(), 1u);
  EXPECT_EQ(state.revoked()[0].first.wall, 3);
  EXPECT_EQ(state.revoked()[0].first.bim_wall, "C");
  EXPECT_NEAR(state.revoked()[0].second, 1.1 * o.revoke_angle_deg, 1e-9);
  EXPECT_TRUE(match_of(1) && match_of(2));  // the others stand
  turned(0.0);
  state.Update(map);
  EXPECT_FALSE(match_of(3));
  // With revoke_after 0 nothing is revoked.
  BimOptions keep = o;
  keep.revoke_after = 0;
  BimState kept(keep, model);
  map.walls().erase(3);
  kept.Update(map);
  map.walls()[3] = on_face;
  kept.Update(map);
  turned(3.0 * gate);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(kept.CheckMatches(map), 0);
  EXPECT_EQ(kept.matches().size(), 3u);
}

// Once the alignment is confirmed, the map's floor on the planned floor level is held by it
// (the BIM's floor in the map frame, at the floored score's covariance); a level surface 0.7 m
// up (a table) is not, nor any floor before the confirmation or with the option off.
TEST(BimState, TheBimsFloorHoldsTheMapsFloorOnly) {
  const bim::Model model = Room();  // walls based at z = 0: the floor level
  const std::vector<BimFace> faces = FacesOf(model);
  const Pose T(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(1.0, -2.0, -1.4));
  Rng rng(8);
  BimOptions o = Options();
  o.validation_walls = 1;
  const auto level = [&](WallId id, double z_bim) {
    MapWall f;
    f.id = id;
    f.floor = true;
    f.observations = 5;
    f.anchor_w = T * Eigen::Vector3d(2.0, 1.5, z_bim);
    f.plane_w = Plane::FromPointNormal(f.anchor_w, Eigen::Vector3d::UnitZ());
    return f;
  };
  Map map(ScalePyramid(8, 1.2));
  map.walls()[10] = level(10, 0.03);
  map.walls()[11] = level(11, 0.7);
  BimState state(o, model);
  SeeNamedPair(map, faces, T, rng);
  state.Update(map);
  ASSERT_TRUE(state.aligned());
  ASSERT_FALSE(state.validated());
  EXPECT_TRUE(state.floor_walls().empty());  // nothing pulls before the confirmation
  EXPECT_TRUE(state.Targets().empty());
  map.walls()[3] = Seen(3, FaceOf(faces, "C", 1), T, 1.0, 4.0, rng);
  state.Update(map);
  ASSERT_TRUE(state.validated());
  EXPECT_EQ(state.floor_walls(), std::vector<WallId>{10});
  const auto targets = state.Targets();
  ASSERT_TRUE(targets.count(10));
  EXPECT_FALSE(targets.count(11));
  const Plane planned = Plane(Eigen::Vector3d::UnitZ(), 0.0).Transformed(state.alignment().T_map_bim);
  EXPECT_LT(Ominus(targets.at(10).first, planned).norm(), 1e-9);
  EXPECT_NEAR(targets.at(10).second, 1.0 / std::sqrt(o.beta * o.score_floor), 1e-9);
  // The alignment took its height from this floor against the planned level: they coincide.
  EXPECT_NEAR(targets.at(10).first.SignedDistance(map.walls()[10].anchor_w), 0.0, 1e-9);
  BimOptions off = o;
  off.floor = false;
  BimState without(off, model);
  without.Update(map);
  without.Update(map);
  ASSERT_TRUE(without.validated());
  EXPECT_TRUE(without.floor_walls().empty());
}

TEST(BimMatching, GatesAndScoreOnHandComputedCases) {
  BimOptions o = Options();
  const bim::Model model = Room();
  const std::vector<BimFace> faces = FacesOf(model);
  Rng rng(3);
  // A map wall 10 cm in front of A's inner face (y = 0.1 + 0.1), seen over x in [1, 3]: centroid
  // (2, 0.2, 1.0) against the face's (3, 0.1, 1.5).
  MapWall w = Seen(1, FaceOf(faces, "A", 1), Pose(), 1.0, 3.0, rng);
  w.plane_w = Plane(Eigen::Vector3d(0, 1, 0), -0.2);
  w.anchor_w = Eigen::Vector3d(1.0, 0.2, 1.0);
  w.along_min = -2.0;  // along = up x n = (-1, 0, 0): x from 3 back to 1
  w.along_max = 0.0;
  w.z_min = 0.0;
  w.z_max = 2.0;
  int index = -1;
  const std::optional<WallMatch> m = MatchWall(w, faces, {}, o, &index);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->bim_wall, "A");
  EXPECT_EQ(m->side, 1);
  // d_plane: same normal, distances 0.2 - 0.1 = 0.1 -> |(0, 0, 0.1)| = 0.1.
  EXPECT_NEAR(m->d_plane, 0.1, 1e-9);
  // d_lat: centroid difference (2 - 3, 0.2 - 0.1, 1.0 - 1.5) without its part along n (0.1):
  // sqrt(1 + 0.25) = 1.1180.
  EXPECT_NEAR(m->d_lat, std::sqrt(1.25), 1e-9);
  EXPECT_NEAR(m->score, 0.7 * 0.1 / 0.77 + 0.3 * std::sqrt(1.25) / 6.0, 1e-9);
  // The overlap lateral term: the seen part [1, 3] lies inside A's [0, 6]: zero.
  EXPECT_NEAR(LateralOverlapGap(w, faces[index]), 0.0, 1e-9);
  // The other face of A (normal -y) is never a candidate: the difference's azimuth is pi.
  std::vector<bool> taken(faces.size(), false);
  taken[index] = true;
  // With A's face held by a distinct map wall, this wall (scoring best on A) waits unmatched;
  // asked to take the next face instead, it never takes A.
  EXPECT_FALSE(MatchWall(w, faces, taken, o, nullptr));
  BimOptions next = o;
  next.taken_best = TakenBest::kNext;
  const std::optional<WallMatch> without = MatchWall(w, faces, taken, next, nullptr);
  EXPECT_TRUE(!without || without->bim_wall != "A");
  // A taken face it does not score best on does not hold it back.
  std::vector<bool> others(faces.size(), true);
  others[index] = false;
  const std::optional<WallMatch> free = MatchWall(w, faces, others, o, nullptr);
  ASSERT_TRUE(free);
  EXPECT_EQ(free->bim_wall, "A");
  // Beyond tau_p: a wall 1 m off A.
  MapWall far = w;
  far.plane_w = Plane(Eigen::Vector3d(0, 1, 0), -1.1);
  o.tau_c = 0.5;  // and only A's centroid region laterally
  EXPECT_FALSE(MatchWall(far, faces, {}, o, nullptr));
}

TEST(WallToBimResidual, JacobianMatchesNumericalDerivatives) {
  Rng rng(4);
  for (int trial = 0; trial < 10; ++trial) {
    const Plane bim(Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), 0.05 * StandardNormal(rng)),
                    2.0 * StandardNormal(rng));
    const Plane wall =
        bim.Oplus(Eigen::Vector3d(0.05 * StandardNormal(rng), 0.05 * StandardNormal(rng), 0.1 * StandardNormal(rng)));
    std::unique_ptr<ceres::CostFunction> cost(WallToBimResidual::Create(bim, 1.0 / std::sqrt(1e-2 * 0.2)));
    std::unique_ptr<ceres::Manifold> manifold(NewPlaneManifold());
    const std::vector<const ceres::Manifold*> manifolds{manifold.get()};
    ceres::GradientChecker checker(cost.get(), &manifolds, ceres::NumericDiffOptions());
    const PlaneBlock block = ToBlock(wall);
    const double* parameters[1] = {block.data()};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
    // And the residual is the paper's difference, whitened.
    double r[3];
    WallToBimResidual(bim, 1.0)(block.data(), r);
    const Eigen::Vector3d expected = Ominus(wall, bim);
    EXPECT_NEAR(r[0], expected.x(), 1e-9);
    EXPECT_NEAR(r[1], expected.y(), 1e-9);
    EXPECT_NEAR(r[2], expected.z(), 1e-9);
  }
}

}  // namespace
}  // namespace bimslam::slam

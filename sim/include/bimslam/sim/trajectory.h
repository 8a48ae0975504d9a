// Scripted handheld walks with exact derivatives.
//
// A walk follows its waypoints on a C2 path: straight stretches, and corners rounded by short
// clothoid-like blends (the curvature rises and falls smoothly, zero where a blend meets a
// straight, so position, velocity and acceleration are continuous). A blend cuts its corner by
// at most `corner_cut_m` and less where the scene's walls or a door centre are near; corners
// that are too sharp (above ~100 degrees, e.g. turning back at a room's centre) or too tight
// become stops with a turn on the spot. The camera moves at handheld speeds: smooth starts and
// stops (quintic speed ramps, limited acceleration), a cruise speed on each straight (varying
// around `peak_speed`), slower in the blends so that it never turns faster than
// `peak_turn_rate`, and pauses at the stops. Yaw follows the direction of travel, with
// look-around turns now and then: given the scene, towards a wall seen from where the camera is
// (the optical axis is held on a point of that wall), otherwise by a fixed angle to either
// side. Where one wall would fill the view, the gaze turns away from it, towards the room, a
// door or a corner, by the least angle that does (the gaze seek), leading the approach by half
// a second as a person's does. The hand wanders slowly in yaw and pitch. Head bob and roll sway
// grow with the speed. Pose, velocity, angular velocity and
// acceleration are exact at any time (no finite differences), which is what the IMU synthesis
// needs: position is an explicit function of arc length s(t) whose first two derivatives are
// known in closed form.
//
// Frames: the trajectory is the depth camera's, T_w_c with the camera in OpenCV convention
// (x right, y down, z forward) and the world z up. The walk is level, at the first point's
// height plus the eye height.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "bimslam/core/imu_sample.h"
#include "bimslam/core/pose.h"
#include "bimslam/core/random.h"
#include "bimslam/scenes/scene.h"
#include "bimslam/sim/d435i_profile.h"

namespace bimslam::sim {

struct WalkOptions {
  double peak_speed = 0.45;      // m/s: cruise on straights (each varies by +-15 %, within 0.6)
  double peak_turn_rate = 0.9;   // rad/s: turns on the spot, rounded corners, look-arounds
  double eye_height = 1.5;       // m above the floor
  double gaze_pitch = 0.12;      // rad, looking slightly down
  double bob_amplitude = 0.012;  // m, vertical, at 0.45 m/s (proportional to the speed)
  double step_frequency = 1.8;   // Hz
  double sway_amplitude = 0.02;  // rad of roll at half the step frequency, at 0.45 m/s
  double look_amplitude = 1.2;   // rad: largest look-around away from the way ahead while
                                 // walking (twice that, at most 2.6, while standing); 0: none
  double look_period_s = 9.0;    // mean time from one look-around to the next
  double pause_s = 1.5;          // s standing at each stop of Walk (WalkFor fills its spare time)
  double corner_cut_m = 1.0;     // m: how far before a corner its blend may start
  // Where a person points a camera (with a scene): away from a wall that would fill the view,
  // by the least turn (at most this, rad) that brings the room, a door or a corner into it;
  // the turn starts before the wall comes into view, as a person's gaze leads. 0: the camera
  // follows the way and the look-arounds only.
  double gaze_seek = 0.9;
  double gaze_wander_rate = 0.08;  // rad/s RMS: the hand's slow wander in yaw and in pitch, each
  // Stress options, off by default: look-arounds that inspect a wall close up (hold the view
  // on a wall point at most this far, m, with nothing else in view, and no gaze seek). 0: off.
  double inspect_walls_m = 0.0;
  std::uint64_t seed = 1;  // speed variations, look-around choices and the wander
  std::vector<std::string> Validate() const;
};

struct MotionState {
  Pose T_w_c;
  Eigen::Vector3d velocity_w = Eigen::Vector3d::Zero();          // m/s
  Eigen::Vector3d acceleration_w = Eigen::Vector3d::Zero();      // m/s^2
  Eigen::Vector3d angular_velocity_c = Eigen::Vector3d::Zero();  // rad/s, in the camera frame
};

// A look-around: the yaw turns away from the way ahead, holds, and turns back. With a scene
// the held direction is towards `target_w`, a point on a wall face at eye height.
struct LookAround {
  std::int64_t start_ns = 0, hold_start_ns = 0, hold_end_ns = 0, end_ns = 0;
  bool at_wall = false;
  Eigen::Vector3d target_w = Eigen::Vector3d::Zero();
};

class Trajectory {
 public:
  // A walk through the points (at least two; eye height is added to the first one's z). Throws
  // InputError for fewer than two points or invalid options. max_duration_s > 0 ends the walk
  // early (wherever it is then). With a scene (optional), corners keep >= 0.3 m from its walls
  // and door centres stay on the path, and look-arounds aim at its walls.
  static Trajectory Walk(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                         std::int64_t start_ns = 0, double max_duration_s = 0.0, const scenes::Scene* scene = nullptr);

  // A walk along the points (repeated there and back as often as needed) of exactly
  // `path_length_m`, lasting `duration_s`: the cruise speed (0.15-0.6 m/s) is chosen so that
  // about 15 % of the time is left over, and what time is left over becomes pauses at the
  // stops. Throws InputError when the walk would have to be faster than a handheld walk.
  static Trajectory WalkFor(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                            double path_length_m, double duration_s, std::int64_t start_ns = 0,
                            const scenes::Scene* scene = nullptr);

  std::int64_t start_ns() const { return start_ns_; }
  std::int64_t end_ns() const;
  double PathLength() const;

  MotionState StateAt(std::int64_t t_ns) const;
  Pose PoseAt(std::int64_t t_ns) const { return StateAt(t_ns).T_w_c; }

  std::vector<LookAround> LookArounds() const;
  // Times at which the walk stands still (start and end of each stop), for inspection.
  std::vector<std::pair<std::int64_t, std::int64_t>> Stops() const;

  // Pieces of the path (public for the implementation's helpers; not part of the API).
  struct Piece {
    double s0 = 0.0, length = 0.0;  // arc length at the start (from the walk's start), length
    Eigen::Vector2d start = Eigen::Vector2d::Zero();
    double heading0 = 0.0;               // rad, unwrapped
    double turn = 0.0;                   // rad over the full blend; 0 for a straight
    double full_length = 0.0;            // of the full blend (a truncated blend is shorter)
    std::vector<Eigen::Vector2d> table;  // blend: position at kBlendNodes + 1 nodes
  };
  struct Knot {  // speed profile: quintic speed ramps between knots
    double t, s, v;
  };
  struct Stop {
    double t0, turn_duration, duration, yaw0, turn;
  };
  struct Look {
    double t0, rise, hold;
    bool aimed;
    Eigen::Vector2d target;
    double offset;
  };
  struct Wander {  // one sinusoid of the hand's wander
    double amplitude, omega, phase;
  };

 private:
  std::vector<Piece> pieces_;
  std::vector<Knot> knots_;
  std::vector<Stop> stops_;
  std::vector<Look> looks_;
  // The gaze seek's yaw offset: control points of a uniform cubic B-spline, knots every
  // kGazeStep s from the walk's start.
  std::vector<double> gaze_;
  std::vector<Wander> wander_yaw_, wander_pitch_;
  double z_ = 0.0;
  double end_s_ = 0.0;
  WalkOptions options_;
  std::int64_t start_ns_ = 0;

  friend struct TrajectoryBuilder;
};

// Floor points of a walk through every space of a scene, through the middle of every door it
// uses: from space to space across the door graph (depth first), keeping 0.35 m inside the
// spaces, and back to where it began (a circuit). Each room entered is walked round, a metre
// inside its walls and at most 3 m a side about its centre, with corners of about 90 degrees
// only; a room too small for that (a round under 1.6 m a side) is walked to its centre. `only` (space names) restricts the walk to those spaces, which must
// be connected by doors among themselves; it starts in the corridor when that is one of them.
// A single space is walked round, a metre inside its walls (a quarter of its size if narrower).
// Throws InputError for a scene without spaces or doors, or an unknown or unreachable space.
std::vector<Eigen::Vector3d> WalkThroughSpaces(const scenes::Scene& scene, const std::vector<std::string>& only = {});

// An IMU's bias at power-on, in its own axes.
struct ImuBias {
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // rad/s
};
// One run's turn-on bias: each axis N(0, accel_bias_sigma) and N(0, gyro_bias_sigma), the
// accelerometer's three first.
ImuBias DrawTurnOnBias(const ImuProfile& imu, Rng& rng);

// Inertial measurements along a trajectory, in the depth camera frame: specific force
// R_w_c^T (a - g) and angular rate, with white noise and biases that start at a turn-on bias
// drawn first from `rng` (DrawTurnOnBias) and then random-walk, sampled on the nominal clock
// and reported with Gaussian timestamp jitter (kept increasing).
std::vector<ImuSample> SimulateImu(const Trajectory& trajectory, const ImuProfile& imu, Rng& rng,
                                   double timestamp_jitter_s = 0.0);

}  // namespace bimslam::sim

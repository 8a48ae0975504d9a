// Scripted handheld walks with exact derivatives. A walk is a sequence of straight moves between
// waypoints, each with a quintic ease (zero velocity and acceleration at both ends, so the path
// is C2 and never cuts a corner), and turns on the spot between moves; head bob, sway, a
// slightly lowered gaze and slow look-around turns are added analytically. Pose, velocity,
// angular velocity and acceleration are exact at any time (no finite differences), which is
// what the IMU synthesis needs.
//
// Frames: the trajectory is the depth camera's, T_w_c with the camera in OpenCV convention
// (x right, y down, z forward) and the world z up.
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
  double peak_speed = 0.45;        // m/s at the middle of a move (average is 8/15 of it)
  double peak_turn_rate = 0.9;     // rad/s at the middle of a turn on the spot
  double eye_height = 1.5;         // m above the floor
  double gaze_pitch = 0.12;        // rad, looking slightly down
  double bob_amplitude = 0.012;    // m, vertical, while walking
  double step_frequency = 1.8;     // Hz
  double sway_amplitude = 0.02;    // rad of roll, at half the step frequency
  double look_amplitude = 0.35;    // rad of yaw, towards the walls on either side
  double look_period_s = 9.0;
  std::vector<std::string> Validate() const;
};

struct MotionState {
  Pose T_w_c;
  Eigen::Vector3d velocity_w = Eigen::Vector3d::Zero();      // m/s
  Eigen::Vector3d acceleration_w = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d angular_velocity_c = Eigen::Vector3d::Zero();  // rad/s, in the camera frame
};

class Trajectory {
 public:
  // A walk through the points (at least two; eye height is added to their z). Throws
  // InputError for fewer than two points or invalid options.
  // max_duration_s > 0 ends the walk early (wherever it is then).
  static Trajectory Walk(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                         std::int64_t start_ns = 0, double max_duration_s = 0.0);

  // A walk along the points (repeated there and back as often as needed) of exactly
  // `path_length_m`, lasting `duration_s`: the peak speed is chosen for the time (0.3-0.6 m/s
  // at the middle of a move, i.e. 0.16-0.32 m/s on average), and what time is left over
  // becomes pauses at the waypoints. Throws InputError when the walk would have to be faster
  // than a handheld walk.
  static Trajectory WalkFor(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                            double path_length_m, double duration_s, std::int64_t start_ns = 0);

  std::int64_t start_ns() const { return start_ns_; }
  std::int64_t end_ns() const;
  double PathLength() const;

  MotionState StateAt(std::int64_t t_ns) const;
  Pose PoseAt(std::int64_t t_ns) const { return StateAt(t_ns).T_w_c; }

 private:
  struct Phase {
    double t0, duration;       // s from the start
    Eigen::Vector3d from, to;  // eye positions (equal for a turn)
    double yaw_from, yaw_to;
    bool move;
  };
  std::vector<Phase> phases_;
  double end_s_ = 0.0;
  WalkOptions options_;
  std::int64_t start_ns_ = 0;
};

// Floor points of a walk through every space of a scene, through the middle of every door it
// uses: from space to space across the door graph (depth first), to each room's centre, keeping
// 0.35 m inside the spaces. Throws InputError for a scene without spaces or doors.
std::vector<Eigen::Vector3d> WalkThroughSpaces(const scenes::Scene& scene);

// Inertial measurements along a trajectory, in the depth camera frame: specific force
// R_w_c^T (a - g) and angular rate, with white noise and bias random walks of the profile,
// sampled on the nominal clock and reported with Gaussian timestamp jitter (kept increasing).
std::vector<ImuSample> SimulateImu(const Trajectory& trajectory, const ImuProfile& imu, Rng& rng,
                                   double timestamp_jitter_s = 0.0);

}  // namespace bimslam::sim

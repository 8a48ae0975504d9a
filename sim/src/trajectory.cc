#include "bimslam/sim/trajectory.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <set>

#include "bimslam/core/input_error.h"

namespace bimslam::sim {
namespace {

constexpr double kGravity = 9.81;

// Quintic ease 0 -> 1 on [0, 1] with zero first and second derivatives at both ends.
struct Ease {
  double h, dh, ddh;
};
Ease QuinticEase(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  return {t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
          60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)};
}

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Body (x forward, y left, z up) to OpenCV camera (x right, y down, z forward).
Eigen::Matrix3d BodyToCamera() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  return R;
}

}  // namespace

std::vector<std::string> WalkOptions::Validate() const {
  std::vector<std::string> problems;
  if (!(peak_speed > 0.0 && peak_speed <= 3.0)) problems.push_back("peak_speed must be in (0, 3] m/s");
  if (!(peak_turn_rate > 0.0 && peak_turn_rate <= 6.0)) problems.push_back("peak_turn_rate must be in (0, 6] rad/s");
  if (!(eye_height > 0.2 && eye_height < 3.0)) problems.push_back("eye_height must be in (0.2, 3) m");
  if (!(step_frequency > 0.0) || !(look_period_s > 0.0)) problems.push_back("frequencies must be positive");
  if (!(std::abs(gaze_pitch) < 1.2)) problems.push_back("gaze_pitch must be within +-1.2 rad");
  return problems;
}

Trajectory Trajectory::Walk(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                            std::int64_t start_ns, double max_duration_s) {
  const auto problems = options.Validate();
  if (!problems.empty()) throw InputError("walk", problems.front());
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3d& p : floor_points) {
    const Eigen::Vector3d eye = p + Eigen::Vector3d(0, 0, options.eye_height);
    if (points.empty() || (eye - points.back()).norm() > 1e-6) points.push_back(eye);
  }
  if (points.size() < 2) throw InputError("walk", "a walk needs at least two distinct points");
  Trajectory t;
  t.options_ = options;
  t.start_ns_ = start_ns;
  double now = 0.0;
  double yaw = std::atan2(points[1].y() - points[0].y(), points[1].x() - points[0].x());
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const Eigen::Vector3d d = points[i + 1] - points[i];
    const double heading = std::atan2(d.y(), d.x());
    const double turn = WrapAngle(heading - yaw);
    if (std::abs(turn) > 1e-6) {
      // The quintic's peak rate is 15/8 of its mean.
      const double duration = 1.875 * std::abs(turn) / options.peak_turn_rate;
      t.phases_.push_back({now, duration, points[i], points[i], yaw, yaw + turn, false});
      now += duration;
      yaw += turn;
    }
    const double duration = 1.875 * d.norm() / options.peak_speed;
    t.phases_.push_back({now, duration, points[i], points[i + 1], yaw, yaw, true});
    now += duration;
  }
  t.end_s_ = max_duration_s > 0.0 ? std::min(now, max_duration_s) : now;
  return t;
}

Trajectory Trajectory::WalkFor(const std::vector<Eigen::Vector3d>& floor_points, const WalkOptions& options,
                               double path_length_m, double duration_s, std::int64_t start_ns) {
  if (!(path_length_m > 0.0) || !(duration_s > 0.0)) {
    throw InputError("walk", "path length and duration must be positive");
  }
  // The tour there and back, repeated until it is long enough, cut to the exact length.
  std::vector<Eigen::Vector3d> tour = floor_points;
  for (size_t i = floor_points.size(); i-- > 1;) tour.push_back(floor_points[i - 1]);
  if (tour.size() < 2) throw InputError("walk", "a walk needs at least two distinct points");
  std::vector<Eigen::Vector3d> points = {tour[0]};
  double length = 0.0;
  for (size_t i = 1; length < path_length_m; i = i % (tour.size() - 1) + 1) {
    const Eigen::Vector3d step = tour[i] - points.back();
    const double d = step.norm();
    if (d < 1e-9) continue;
    if (length + d >= path_length_m) {
      points.push_back(points.back() + (path_length_m - length) / d * step);
      length = path_length_m;
    } else {
      points.push_back(tour[i]);
      length += d;
    }
  }
  // Time for the turns at the peak turn rate, then the speed for the rest.
  WalkOptions o = options;
  const Trajectory probe = Walk(points, o, start_ns);
  double turn_time = 0.0;
  for (const Phase& p : probe.phases_) turn_time += p.move ? 0.0 : p.duration;
  const double move_time = duration_s - turn_time;
  const double needed_peak = 1.875 * path_length_m / std::max(move_time, 1e-9);
  if (move_time <= 0.0 || needed_peak > 0.6) {
    throw InputError("walk", "walking " + std::to_string(path_length_m) + " m in " + std::to_string(duration_s) +
                                 " s needs more than a handheld walk's 0.6 m/s peak speed");
  }
  o.peak_speed = std::max(needed_peak, 0.3);
  Trajectory t = Walk(points, o, start_ns);
  // Spread the time left over as pauses at the waypoints (after each move).
  const double spare = duration_s - t.end_s_;
  size_t moves = 0;
  for (const Phase& p : t.phases_) moves += p.move;
  if (spare > 1e-9 && moves > 0) {
    const double pause = spare / moves;
    std::vector<Phase> phases;
    double now = 0.0;
    for (const Phase& p : t.phases_) {
      Phase q = p;
      q.t0 = now;
      phases.push_back(q);
      now += q.duration;
      if (p.move) {
        phases.push_back({now, pause, p.to, p.to, p.yaw_to, p.yaw_to, false});
        now += pause;
      }
    }
    t.phases_ = phases;
    t.end_s_ = now;
  }
  return t;
}

std::int64_t Trajectory::end_ns() const {
  return start_ns_ + static_cast<std::int64_t>(std::floor(end_s_ * 1e9));
}

double Trajectory::PathLength() const {
  double length = 0.0;
  for (const Phase& p : phases_) {
    if (p.t0 >= end_s_) break;
    const double fraction = p.t0 + p.duration <= end_s_ ? 1.0 : QuinticEase((end_s_ - p.t0) / p.duration).h;
    length += fraction * (p.to - p.from).norm();
  }
  return length;
}

MotionState Trajectory::StateAt(std::int64_t t_ns) const {
  const double t = std::clamp(static_cast<double>(t_ns - start_ns_) * 1e-9, 0.0, end_s_);
  const auto it = std::upper_bound(phases_.begin(), phases_.end(), t,
                                   [](double value, const Phase& p) { return value < p.t0; });
  const Phase& ph = *std::prev(it == phases_.begin() ? std::next(it) : it);
  const double tau = (t - ph.t0) / ph.duration;
  const Ease e = QuinticEase(tau);
  const double T = ph.duration;

  // Base motion along the phase.
  const Eigen::Vector3d delta = ph.to - ph.from;
  Eigen::Vector3d p = ph.from + e.h * delta;
  Eigen::Vector3d v = (e.dh / T) * delta;
  Eigen::Vector3d a = (e.ddh / (T * T)) * delta;
  double yaw = ph.yaw_from + e.h * (ph.yaw_to - ph.yaw_from);
  double yaw_rate = (e.dh / T) * (ph.yaw_to - ph.yaw_from);

  const WalkOptions& o = options_;
  // Head bob while walking: an envelope sin^4(pi tau) over the move (zero with its first two
  // derivatives at both ends, so acceleration stays continuous) times the step oscillation.
  if (ph.move) {
    const double s = std::sin(M_PI * tau), c = std::cos(M_PI * tau);
    const double env = s * s * s * s, denv = 4.0 * M_PI * s * s * s * c / T,
                 ddenv = M_PI * M_PI * (12.0 * s * s * c * c - 4.0 * s * s * s * s) / (T * T);
    const double w = 2.0 * M_PI * o.step_frequency;
    const double osc = std::sin(w * t), dosc = w * std::cos(w * t), ddosc = -w * w * osc;
    p.z() += o.bob_amplitude * env * osc;
    v.z() += o.bob_amplitude * (denv * osc + env * dosc);
    a.z() += o.bob_amplitude * (ddenv * osc + 2.0 * denv * dosc + env * ddosc);
  }
  // Look-around, gaze and sway (roll at half the step frequency).
  const double wl = 2.0 * M_PI / o.look_period_s;
  yaw += o.look_amplitude * std::sin(wl * t);
  yaw_rate += o.look_amplitude * wl * std::cos(wl * t);
  const double wp = 2.0 * M_PI / (1.7 * o.look_period_s);
  const double pitch = o.gaze_pitch + 0.3 * o.look_amplitude * std::sin(wp * t);
  const double pitch_rate = 0.3 * o.look_amplitude * wp * std::cos(wp * t);
  const double ws = M_PI * o.step_frequency;
  const double roll = o.sway_amplitude * std::sin(ws * t);
  const double roll_rate = o.sway_amplitude * ws * std::cos(ws * t);

  // R_w_b = Rz(yaw) Ry(pitch) Rx(roll); pitch > 0 lowers the gaze (x forward turns to -z).
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d R_w_b = Rz * Ry * Rx;
  const Eigen::Vector3d omega_w = yaw_rate * Eigen::Vector3d::UnitZ() +
                                  pitch_rate * (Rz * Eigen::Vector3d::UnitY()) +
                                  roll_rate * (Rz * Ry * Eigen::Vector3d::UnitX());
  const Eigen::Matrix3d R_w_c = R_w_b * BodyToCamera();
  MotionState state;
  state.T_w_c = Pose(R_w_c, p);
  state.velocity_w = v;
  state.acceleration_w = a;
  state.angular_velocity_c = R_w_c.transpose() * omega_w;
  return state;
}

std::vector<ImuSample> SimulateImu(const Trajectory& trajectory, const ImuProfile& imu, Rng& rng,
                                   double timestamp_jitter_s) {
  const double dt = 1.0 / imu.rate_hz;
  const std::int64_t step_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  const double gyro_sigma = imu.gyro_noise_density * std::sqrt(imu.rate_hz);
  const double accel_sigma = imu.accel_noise_density * std::sqrt(imu.rate_hz);
  const double gyro_walk = imu.gyro_bias_random_walk * std::sqrt(dt);
  const double accel_walk = imu.accel_bias_random_walk * std::sqrt(dt);
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
  const auto normal3 = [&rng] {
    const double x = StandardNormal(rng), y = StandardNormal(rng), z = StandardNormal(rng);
    return Eigen::Vector3d(x, y, z);
  };
  std::vector<ImuSample> samples;
  for (std::int64_t t = trajectory.start_ns(); t <= trajectory.end_ns(); t += step_ns) {
    const MotionState s = trajectory.StateAt(t);
    const Eigen::Matrix3d R_c_w = s.T_w_c.rotation().transpose();
    ImuSample sample;
    const double jitter = timestamp_jitter_s > 0.0 ? timestamp_jitter_s * StandardNormal(rng) : 0.0;
    sample.t_ns = std::max(t + static_cast<std::int64_t>(std::llround(jitter * 1e9)),
                           samples.empty() ? trajectory.start_ns() : samples.back().t_ns + 1);
    sample.accel = R_c_w * (s.acceleration_w + Eigen::Vector3d(0, 0, kGravity)) + accel_bias +
                   accel_sigma * normal3();
    sample.gyro = s.angular_velocity_c + gyro_bias + gyro_sigma * normal3();
    samples.push_back(sample);
    gyro_bias += gyro_walk * normal3();
    accel_bias += accel_walk * normal3();
  }
  return samples;
}

std::vector<Eigen::Vector3d> WalkThroughSpaces(const scenes::Scene& scene) {
  if (scene.spaces.empty()) throw InputError(scene.plan.source, "the scene has no spaces to walk through");
  constexpr double kInside = 0.35;  // m kept from the walls of a space
  const auto clamp_into = [&](const scenes::Space& s, Eigen::Vector2d p) {
    for (int k = 0; k < 2; ++k) {
      const double lo = s.min[k] + kInside, hi = s.max[k] - kInside;
      p[k] = lo <= hi ? std::clamp(p[k], lo, hi) : 0.5 * (s.min[k] + s.max[k]);
    }
    return p;
  };
  struct Door {
    Eigen::Vector2d centre;
    int a, b;  // spaces on the normal side and the other (-1 outside)
  };
  std::vector<Door> doors;
  for (const bim::Wall& w : scene.plan.walls) {
    for (const bim::Opening& o : w.openings) {
      if (o.kind != bim::OpeningKind::kDoor) continue;
      const Eigen::Vector3d c = w.start + (o.offset + 0.5 * o.width) * w.direction();
      const double reach = 0.5 * w.thickness + 0.3;
      int sides[2] = {-1, -1};
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d probe = (c + (k == 0 ? reach : -reach) * w.normal).head<2>();
        for (size_t i = 0; i < scene.spaces.size(); ++i) {
          if (scene.spaces[i].Contains(probe)) sides[k] = static_cast<int>(i);
        }
      }
      if (sides[0] >= 0 && sides[1] >= 0 && sides[0] != sides[1]) doors.push_back({c.head<2>(), sides[0], sides[1]});
    }
  }
  std::vector<Eigen::Vector2d> path;
  std::set<int> visited;
  const double floor_z = scene.plan.walls.front().base_elevation();
  std::function<void(int)> visit = [&](int s) {
    visited.insert(s);
    const scenes::Space& space = scene.spaces[s];
    if (!space.corridor) path.push_back(0.5 * (space.min + space.max));
    for (const Door& d : doors) {
      const int next = d.a == s ? d.b : d.b == s ? d.a : -1;
      if (next < 0 || visited.count(next)) continue;
      const Eigen::Vector2d here = clamp_into(space, d.centre), there = clamp_into(scene.spaces[next], d.centre);
      path.insert(path.end(), {here, d.centre, there});
      visit(next);
      path.insert(path.end(), {there, d.centre, here});
    }
  };
  // Start in the corridor when there is one (where the entrance is), else in the first space.
  int start = 0;
  for (size_t i = 0; i < scene.spaces.size(); ++i) {
    if (scene.spaces[i].corridor) start = static_cast<int>(i);
  }
  if (scene.spaces[start].corridor && !doors.empty()) {
    path.push_back(clamp_into(scene.spaces[start], scene.spaces[start].min));
  }
  visit(start);
  if (visited.size() != scene.spaces.size()) {
    throw InputError(scene.plan.source, "not every space is reachable through doors");
  }
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector2d& p : path) points.emplace_back(p.x(), p.y(), floor_z);
  return points;
}

}  // namespace bimslam::sim

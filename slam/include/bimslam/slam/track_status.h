// What tracking made of a frame. Its own header so that the tracker and the system can both
// name it without including each other.
#pragma once

namespace bimslam::slam {

enum class TrackStatus {
  kNotInitialised,  // no map yet (too few keypoints with depth)
  kInitialised,     // a map was started at this frame
  kTracked,
  kRelocalised,  // found again in the map after being lost
  kLost,
  kNewMap,        // relocalisation failed for long: a new map started where the camera was last
  kDeadReckoned,  // too few features for the map: the pose carried on by RGB-D odometry
  kReanchored,    // after dead reckoning, a keyframe started where the camera is, in the same map
};
const char* ToString(TrackStatus status);
inline bool IsTracked(TrackStatus s) {
  return s == TrackStatus::kInitialised || s == TrackStatus::kTracked || s == TrackStatus::kRelocalised ||
         s == TrackStatus::kNewMap || s == TrackStatus::kReanchored;
}
// Tracked, or dead-reckoned: the frame has an estimated pose.
inline bool HasPose(TrackStatus s) { return IsTracked(s) || s == TrackStatus::kDeadReckoned; }

}  // namespace bimslam::slam

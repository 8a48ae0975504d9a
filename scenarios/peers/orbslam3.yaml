# ORB-SLAM3 V1.0, RGB-D, through its TUM example:
#   Examples/RGB-D/rgbd_tum VOCABULARY SETTINGS SEQUENCE ASSOCIATIONS
# which writes CameraTrajectory.txt (TUM: timestamp tx ty tz qx qy qz qw) into the folder it runs
# in. Point ORBSLAM3_ROOT at a built ORB-SLAM3 source tree (the folder holding Examples/ and
# Vocabulary/, with Vocabulary/ORBvoc.txt unpacked), then
#   bimslam run scenarios/default.yaml --mode external:orbslam3
# rgbd_tum opens its Pangolin viewer: on a machine without a display, copy this file and run it
# under a virtual one, command: [xvfb-run, -a, "{exe}", ...] (xvfb-run must be installed).
description: ORB-SLAM3 V1.0 RGB-D (Examples/RGB-D/rgbd_tum)
root_env: ORBSLAM3_ROOT
executable: Examples/RGB-D/rgbd_tum
files:
  vocabulary: Vocabulary/ORBvoc.txt
# The export's own settings file, complete as ORB-SLAM3 V1.0 requires it.
settings: {export: orbslam3_rgbd.yaml}
command: ["{exe}", "{vocabulary}", "{settings}", "{dataset}", "{associations}"]
trajectory: {file: CameraTrajectory.txt, format: tum}
# Loading the text vocabulary takes up to a minute; rgbd_tum then paces itself to the frame rate.
timeout_s: 300
timeout_per_frame_s: 0.5

# Issue 4's closed loop: the paper's test field and the FSAC mission (two
# laps of an unseen track) with no ground-truth cones at all. The stack
# drives on what its own LiDAR pipeline finds in the VLP-16 scans: ground
# removal + Euclidean clustering (autonomy/perception/lidar), big orange
# cones told by their height, every other cone's side from the colour CNN on
# the cones' layout (the shipped autonomy/models/colour_fsac.pt), localized
# by the EKF on IMU, RTK GNSS, wheel speeds and LiDAR odometry. The planner
# builds its path from the detected cones in front of the car (no map yet:
# that is the mapping issue). Passes with both laps, no cone hit, no
# off-course, and a stop.
name: lidar_cones_test_field
track: {stock: test_field}
scheme: fsac
mission: fsac
seed: 1
time_limit_s: 90.0
res_go_time_s: 5.5
sensors:
  lidar: {enabled: true, preset: vlp16}
  gnss: {enabled: true, preset: rtk}
  imu: {enabled: true}
  wheels: {enabled: true}
  steering: {enabled: true}
autonomy:
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
  perception:
    cones: lidar
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

# The default scenario: the paper's test field (Fig. 12: a circle, 15 m
# centerline radius, 4 m wide, 5 m between cone pairs, FSAC red/blue cones)
# and the FSAC mission: two laps of a track the car has not seen. Full
# sensors: the stack drives on its EKF (IMU prediction; RTK GNSS, wheel
# speeds and VLP-16 LiDAR odometry updates). Cone perception is still ground
# truth (cones relative to the true pose, mapped with the estimated pose).
# Passes when both laps are done with no cone hit and no off-course, the car
# stops, and the localization meets issue 3's figures over the driving part:
# position RMSE <= 0.05 m, heading RMSE <= 0.5 deg (0.008727 rad).
name: fsac_test_field
track: {stock: test_field}
scheme: fsac
mission: fsac
seed: 1
time_limit_s: 90.0
res_go_time_s: 5.5
sensor:
  range_m: 20.0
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
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0
  max_localization_rmse_m: 0.05
  max_heading_rmse_rad: 0.008727

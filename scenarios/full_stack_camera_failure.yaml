# Redundancy (issue 7): the full stack of full_stack_test_field.yaml, the
# camera dead from 12 s — the car finishes on the LiDAR and the map.
name: full_stack_camera_failure
track: {stock: test_field}
scheme: fsac
mission: fsac
seed: 1
time_limit_s: 90.0
res_go_time_s: 5.5
sensors:
  camera: {enabled: true, fail_at_s: 12.0}
  lidar: {enabled: true, preset: vlp16}
  gnss: {enabled: true, preset: rtk}
  imu: {enabled: true}
  wheels: {enabled: true}
  steering: {enabled: true}
autonomy:
  rate_hz: 20.0
  controller: mpc
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
  perception:
    cones: lidar_camera
  mapping:
    enabled: true
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

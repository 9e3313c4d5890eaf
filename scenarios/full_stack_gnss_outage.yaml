# Redundancy (issue 7): the full stack of full_stack_test_field.yaml, GNSS
# lost for 10 s (10-20 s) — the EKF carries on with IMU, wheels and LiDAR
# odometry and the car finishes.
name: full_stack_gnss_outage
track: {stock: test_field}
scheme: fsac
mission: fsac
seed: 1
time_limit_s: 90.0
res_go_time_s: 5.5
sensors:
  camera: {enabled: true}
  lidar: {enabled: true, preset: vlp16}
  gnss:
    enabled: true
    preset: rtk
    faults:
      - {kind: off, start_s: 10.0, end_s: 20.0}
  imu: {enabled: true}
  wheels: {enabled: true}
  steering: {enabled: true}
autonomy:
  rate_hz: 20.0
  controller: mpc
  # The speed profile and the MPC weights from the offline tuning run of the
  # README (scenarios/tuning/mpc_weights.yaml, BOBYQA, 24 evaluations), with
  # the lateral-acceleration limit one step above that run's range top.
  speed: {max_speed_mps: 16.0, max_lat_accel_mps2: 12.0}
  mpc:
    problem: {weight_lateral_error: 12.01262269, weight_heading_error: 26.9810622,
              weight_steer_change: 296.6840343}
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

# The paper's experiment (Fig. 13b): the LiDAR shuts down mid-run (12 s, in
# the first lap) and stays off; the EKF goes on with GNSS, IMU and wheel
# speeds. Passes when the mission is completed cleanly, the LiDAR time-out is
# flagged, and the position RMSE from the failure on is <= 0.15 m.
name: lidar_failure_test_field
track: {stock: test_field}
mission: fsac
seed: 1
time_limit_s: 90.0
sensor:
  range_m: 20.0
sensors:
  lidar:
    preset: vlp16
    faults:
      - {kind: off, start_s: 12.0}
  gnss: {preset: rtk}
autonomy:
  localization: {mode: ekf}
localization_checks:
  - {name: after_lidar_failure, from_s: 12.0, to_s: null, max_rmse_m: 0.15}
expect:
  lidar_timeout_detected: true
  max_detection_delay_s: 0.5
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

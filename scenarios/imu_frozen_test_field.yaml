# The IMU freezes (repeats its last sample) for 3 s (12..15 s). The
# localization must flag it (frozen, within 0.2 s of the fault) and predict
# without it; the mission still finishes cleanly.
name: imu_frozen_test_field
track: {stock: test_field}
mission: fsac
seed: 1
time_limit_s: 90.0
sensor:
  range_m: 20.0
sensors:
  lidar: {preset: vlp16}
  gnss: {preset: rtk}
  imu:
    faults:
      - {kind: frozen, start_s: 12.0, end_s: 15.0}
autonomy:
  localization: {mode: ekf}
localization_checks:
  - {name: imu_frozen, from_s: 12.0, to_s: 15.0, max_rmse_m: 0.15}
expect:
  imu_frozen_detected: true
  max_detection_delay_s: 0.2
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

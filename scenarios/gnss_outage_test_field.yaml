# GNSS off for 10 s at speed (10..20 s, inside the laps): the EKF dead-reckons
# on IMU, wheel speeds and LiDAR odometry. Passes when the error at the end
# of the outage is <= 0.5 m and below 0.1 m within 2 s after GNSS returns,
# and the time-out is flagged.
name: gnss_outage_test_field
track: {stock: test_field}
mission: fsac
seed: 1
time_limit_s: 90.0
sensor:
  range_m: 20.0
sensors:
  lidar: {preset: vlp16}
  gnss:
    preset: rtk
    faults:
      - {kind: off, start_s: 10.0, end_s: 20.0}
autonomy:
  localization: {mode: ekf}
localization_checks:
  - {name: gnss_outage, from_s: 10.0, to_s: 20.0, max_end_error_m: 0.5, recover_within_s: 2.0,
     recover_error_m: 0.1}
expect:
  gnss_timeout_detected: true
  max_detection_delay_s: 1.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

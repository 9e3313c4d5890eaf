# GNSS multipath: the position jumps 5 m east for 1 s (12..13 s). The
# Mahalanobis gate must refuse the jumped fixes (at least one rejection) and
# the estimate must stay close: RMSE over the run <= 0.05 m, no error above
# 0.2 m, RMSE in the jump window <= 0.1 m.
name: gnss_jump_test_field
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
      - {kind: jump, start_s: 12.0, end_s: 13.0, jump_east_m: 5.0, jump_north_m: 0.0}
autonomy:
  localization: {mode: ekf}
localization_checks:
  - {name: gnss_jump, from_s: 12.0, to_s: 14.0, max_rmse_m: 0.1}
expect:
  gnss_gate_rejections_min: 1
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0
  max_localization_rmse_m: 0.05
  max_localization_error_m: 0.2

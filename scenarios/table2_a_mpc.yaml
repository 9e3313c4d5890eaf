# Table II pair (a), MPC side (issue 6, paper §III-C): the paper's test field,
# FSAC mission, full sensors and EKF, ground-truth cones, the stack at 20 Hz
# (the MPC's N = 30 x 50 ms). Same car, localization, loop rate and speed
# profile as table2_a_pure_pursuit.yaml; only the controller differs.
# `shark compare RUN_MPC RUN_PP` prints Table II's rows for the two runs.
name: table2_a_mpc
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
  rate_hz: 20.0
  controller: mpc
  # Steering changes weighted 10x the default (200): the local path's
  # curvature ripple is not followed, last-lap a_y std 0.20 instead of 0.49
  # m/s^2 and lateral RMS 0.009 instead of 0.020 m (docs/mpc.md).
  mpc:
    problem: {weight_steer_change: 2000.0}
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

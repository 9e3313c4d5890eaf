# Table II pair (a), pure-pursuit side (issue 6, paper §III-C): the paper's test field,
# FSAC mission, full sensors and EKF, ground-truth cones, the stack at 20 Hz
# (the MPC's rate). Same car, localization, loop rate and speed
# profile as table2_a_mpc.yaml; only the controller differs.
# `shark compare RUN_MPC RUN_PP` prints Table II's rows for the two runs.
name: table2_a_pure_pursuit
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
  controller: pure_pursuit
  # The profile's acceleration as feed-forward through the stack's vehicle
  # model, so pure pursuit drives the speed profile the MPC is given (its PI
  # loop launched at 5-7 m/s^2 instead of the profile's 4 and cruised
  # 0.2-0.4 m/s above it, docs/mpc.md).
  pure_pursuit: {speed_feedforward: true}
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

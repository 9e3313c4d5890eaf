# Table II pair (b), MPC side (issue 6, paper §III-C): each controller at
# the fastest setting found that still gives 0 DOO and 0 OC on the test
# field (table2_b_pure_pursuit.yaml is the other side). Searched (seed 1,
# max_speed_mps 25 so the lateral limit decides): tuned weights of
# full_stack_test_field.yaml, max_lat_accel_mps2 13/14/15/16/18/20 gave
# 12.51/12.72/12.81/12.81/12.79/12.84 m/s (the MPC's own model and eq. 26
# cap it near 14.3 m/s on the circle); at 20 m/s^2, weight_speed 5/10/30 gave
# 13.12/13.30 m/s clean and 13.13 m/s with 2 cones hit. Pure pursuit is
# faster here (13.65 m/s, docs/mpc.md): the issue's "MPC is faster" is not met.
name: table2_b_mpc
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
  speed: {max_speed_mps: 25.0, max_lat_accel_mps2: 20.0}
  mpc:
    problem: {weight_lateral_error: 12.01262269, weight_heading_error: 26.9810622,
              weight_steer_change: 296.6840343, weight_speed: 10.0}
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

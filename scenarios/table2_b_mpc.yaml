# Table II pair (b), MPC side (issue 6, paper §III-C): each controller at
# the fastest setting found that still gives 0 DOO and 0 OC on the test
# field (table2_b_pure_pursuit.yaml is the other side). The stop after the
# finish at 7 m/s^2: from 14 m/s the default 5 overran the 30 m stop zone.
# Searched (seed 1, max_speed_mps 25 so the lateral limit decides): tuned
# weights of full_stack_test_field.yaml; max_lat_accel_mps2 13-20 gave
# 12.5-12.8 m/s; at 20, weight_speed 10 13.30 m/s (laps 13.569 s), 30 hit 2
# cones; eq. 26's alpha_r,lim 0.08 -> 0.09/0.10/0.11 rad: laps 13.467/
# 13.454/13.399 s (0.11: the stop overran); with 0.10, max_accel 6/8/10
# m/s^2 (profile and eq. 23): 13.143 s (stop overran)/12.958 s/EBS at the
# launch (cones hit); weight_speed 20, comfort_distance 0.5 or lateral 25
# were no faster. This file: 12.958 s (seed 1), 13.014 (2), 12.999 (3).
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
  speed: {max_speed_mps: 25.0, max_lat_accel_mps2: 20.0, max_accel_mps2: 8.0}
  mission: {finish_decel_mps2: 7.0}
  mpc:
    problem: {weight_lateral_error: 12.01262269, weight_heading_error: 26.9810622,
              weight_steer_change: 296.6840343, weight_speed: 10.0,
              alpha_rear_limit_rad: 0.10, max_accel_mps2: 8.0}
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

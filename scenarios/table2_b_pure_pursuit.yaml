# Table II pair (b), pure-pursuit side (issue 6, paper §III-C): the fastest
# setting found that still gives 0 DOO and 0 OC on the test field (seed 1,
# max_speed_mps 25; the stop after the finish at the default 5 m/s^2: at
# the MPC side's 7 seed 3 slid into a cone while stopping):
# max_lat_accel_mps2 14/16/18/20 gave laps 13.10/13.32/13.58/13.58 s (from
# 18 on the car's grip decides: it runs ~0.4 m wide on the 4 m wide circle);
# at 18, max_accel_mps2 8 13.308 s, 10 hit 6 cones; at max_accel 8, lateral
# 16/20 gave 13.315/13.391 s. This file: 13.308 s (seed 1), 13.354 (2),
# 13.384 (3), all clean. The feed-forward speed mode (speed_feedforward)
# with a 7 m/s^2 stop: 13.100 s on seed 1, but seeds 2 and 3 spin off in
# lap 1 (EBS), so the PI loop stays.
# table2_b_mpc.yaml is the MPC side.
# The stop: from ~15 m/s at 5 m/s^2 the car needs 22.5 m, and with the
# default 8 m run-out past the start position before it brakes, 30.5 m in
# all, past the 30 m the scorer allows. It passed until session 24 only
# because the local path ended short at the gate and the speed profile
# braked for that; with a better path (the planner's tangent fix) seed 1
# was still moving 30.0 m after the finish. Braking from 4 m (26.5 m in
# all) keeps 5 m/s^2, which the car can take at its grip limit on the
# circle (6 m/s^2 slid seed 1 into 2 cones); the laps are the same.
name: table2_b_pure_pursuit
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
  speed: {max_speed_mps: 25.0, max_lat_accel_mps2: 18.0, max_accel_mps2: 8.0}
  mission: {finish_run_out_m: 4.0}
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

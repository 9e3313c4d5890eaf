# Table II pair (b), pure-pursuit side (issue 6, paper §III-C): the fastest
# setting found that still gives 0 DOO and 0 OC on the test field (seed 1,
# max_speed_mps 25): max_lat_accel_mps2 14/16/18/20 gave 13.10/13.32/13.65/
# 13.65 m/s, all clean (from 18 on the car's grip decides: it runs wide,
# lateral RMS 0.42 m, on the 4 m wide circle). table2_b_mpc.yaml is the MPC side.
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
  speed: {max_speed_mps: 25.0, max_lat_accel_mps2: 18.0}
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

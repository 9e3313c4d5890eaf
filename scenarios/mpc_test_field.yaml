# The MPC (autonomy/control/mpc.h, paper §II-E) in the closed loop on the
# paper's test field, FSAC mission, full sensors and EKF, ground-truth cones
# (as fsac_test_field.yaml), the stack at the MPC's 20 Hz (N = 30 x 50 ms).
# Same speed profile as the pure-pursuit default. The Table II pair is
# table2_a_mpc.yaml / table2_a_pure_pursuit.yaml (docs/mpc.md).
name: mpc_test_field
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
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

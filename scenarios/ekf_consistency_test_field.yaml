# EKF consistency over a long run: trackdrive (ten laps) of the test field
# with moderate noise (GNSS position noise 0.3 m, IMU and wheel noise as
# configured). One run's mean pose NEES is no consistency test by itself: its
# samples are correlated over seconds, so it varies from about 1.8 to 4.3
# between seeds. tests/scenario/scenario_localization_test.cpp runs this file
# with seeds 11-18 and checks that the mean over the runs is 3 within its 95 %
# interval (Monte Carlo NEES test). Here a run must finish cleanly.
name: ekf_consistency_test_field
track: {stock: test_field}
mission: trackdrive
seed: 1
time_limit_s: 300.0
sensor:
  range_m: 20.0
sensors:
  lidar: {preset: vlp16}
  gnss:
    preset: rtk
    pos_noise_m: 0.3
autonomy:
  localization: {mode: ekf}
scoring:
  nees_sample_interval_s: 1.0
output:
  telemetry_rate_hz: 20.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

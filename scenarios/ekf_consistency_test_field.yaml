# EKF consistency over a long run: trackdrive (ten laps) of the test field
# with moderate noise (standard-grade GNSS position noise 0.3 m, IMU and
# wheel noise as configured). Passes when the mean pose NEES (x, y, theta)
# lies in its 95 % band: one sample per second (nees_sample_interval_s) so
# the samples are nearly independent, K * mean ~ chi2(3K), band =
# chi2inv([0.025, 0.975], 3K) / K (see scenarios/runner/localization_eval.h).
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
  nees_in_band: true

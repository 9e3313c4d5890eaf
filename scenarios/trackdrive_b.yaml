# Trackdrive (ten laps) on stock layout B.
name: trackdrive_b
track: {stock: autocross_b}
mission: trackdrive
seed: 1
time_limit_s: 900.0
output:
  telemetry_rate_hz: 20.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

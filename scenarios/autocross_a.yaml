# Autocross (one lap, unknown track) on stock layout A.
name: autocross_a
track: {stock: autocross_a}
mission: autocross
seed: 1
time_limit_s: 150.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

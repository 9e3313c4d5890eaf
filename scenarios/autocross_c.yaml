# Autocross (one lap, unknown track) on stock layout C.
name: autocross_c
track: {stock: autocross_c}
mission: autocross
seed: 1
time_limit_s: 150.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

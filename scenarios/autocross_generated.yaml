# Autocross on a generated track (tracks/generator.h; same seed, same track).
# Try other layouts with --set track.generate.seed=N.
name: autocross_generated
track:
  generate:
    seed: 7
    min_length_m: 200.0
    max_length_m: 350.0
    width_m: 3.5
mission: autocross
seed: 1
time_limit_s: 150.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

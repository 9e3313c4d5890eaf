# FS acceleration: 75 m straight from standstill, then stop in the stop zone.
# The layout is fixed by the rules, so the stack follows the known route.
name: acceleration
track: {stock: acceleration}
mission: acceleration
seed: 1
time_limit_s: 60.0
autonomy:
  speed:
    max_speed_mps: 25.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

# FS skidpad: figure of eight (circle centres 18.25 m apart, 15.25 m inner
# diameter, 3 m lane), two right laps then two left laps, on the known route.
# The four laps in report.json are the intervals between crossings of the
# centre timing line (official time: mean of laps 2 and 4).
name: skidpad
track: {stock: skidpad}
mission: skidpad
seed: 1
time_limit_s: 90.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

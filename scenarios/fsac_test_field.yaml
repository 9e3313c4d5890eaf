# The default scenario: the paper's test field (Fig. 12: a circle, 15 m
# centerline radius, 4 m wide, 5 m between cone pairs, FSAC red/blue cones)
# and the FSAC mission: two laps of a track the car has not seen, with
# ground-truth cone perception and pure pursuit. Passes when both laps are
# done with no cone hit and no off-course, and the car stops.
name: fsac_test_field
track: {stock: test_field}
scheme: fsac
mission: fsac
seed: 1
time_limit_s: 90.0
res_go_time_s: 5.5
sensor:
  range_m: 20.0
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

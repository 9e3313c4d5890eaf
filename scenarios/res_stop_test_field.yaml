# RES emergency stop: the FSAC mission on the test field, with the RES stop
# button pressed 10 s into the run (4.5 s after go). The AS must go to
# Emergency and the EBS must bring the car to standstill. Expected result:
# fail, reason "res_stop" (the mission is not finished; exit code 1).
name: res_stop_test_field
track: {stock: test_field}
mission: fsac
seed: 1
time_limit_s: 60.0
events:
  - {t_s: 10.0, kind: res_stop}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

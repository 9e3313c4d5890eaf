# Offline tuning of the MPC's cost weights (paper eq. 28) and the speed
# profile's lateral-acceleration limit, on the test field and two generated
# tracks, checked on three held-out generated tracks (issue 8):
#   shark tune scenarios/tuning/mpc_weights.yaml
# Objective per run: total time (laps + the rules' penalties) + 100 s per lap
# not completed + 20 s per metre of lateral-error RMS; a candidate's score is
# the mean over the tracks. README "Offline MPC tuning" has a run's result.
name: mpc_weights
scenario: ../mpc_test_field.yaml
set: {time_limit_s: 200, autonomy.speed.max_speed_mps: 14}
tracks: stock:test_field,gen:1-2
holdout: gen:101-103
parameters:
  autonomy.mpc.problem.weight_lateral_error: {min: 1, max: 500, scale: log}
  autonomy.mpc.problem.weight_heading_error: {min: 0.5, max: 200, scale: log}
  autonomy.mpc.problem.weight_steer_change: {min: 5, max: 5000, scale: log}
  autonomy.speed.max_lat_accel_mps2: {min: 4, max: 11}
objective: {dnf_lap_s: 100, lateral_rms_s_per_m: 20}
budget: {evaluations: 24}
optimizer: bobyqa
initial_step: 0.15

# Trackdrive on the whole stack (issue 7): ten laps, stock layout B, every
# sensor simulated and nothing from the ground truth in the stack — the same
# configuration as full_stack_test_field.yaml. Lap 1 on the local path from
# the map, laps 2-10 on the map's closed centerline (through lat/lon and back).
name: full_stack_trackdrive
track: {stock: autocross_b}
scheme: fsac
mission: trackdrive
seed: 1
time_limit_s: 600.0
res_go_time_s: 5.5
sensors:
  camera: {enabled: true}
  lidar: {enabled: true, preset: vlp16}
  gnss: {enabled: true, preset: rtk}
  imu: {enabled: true}
  wheels: {enabled: true}
  steering: {enabled: true}
autonomy:
  rate_hz: 20.0
  controller: mpc
  # The speed profile and the MPC weights from the offline tuning run of the
  # README (scenarios/tuning/mpc_weights.yaml, BOBYQA, 24 evaluations), with
  # the lateral-acceleration limit one step above that run's range top.
  # Braking is planned at 4 m/s^2, well inside the car's ~6: the MPC tracks
  # the profile's speed softly and reaches full braking ~0.5 s after the
  # profile asks for it, which at 4 m/s^2 still fits before a corner first
  # seen ~11 m ahead (FSO20's 3.5 m-radius corner after the back straight:
  # at 6 m/s^2 the car came in at 10 m/s and hit 6 cones).
  # friction_accel_mps2: the planned a_x shrinks with the lateral load (the
  # friction ellipse) — without it the car accelerated out of FSO20's 3.5 m
  # corner at full lateral load and slid into its cones (2026-12-13).
  # max_steer_rad (the car's 0.45 rad): bends whose kinematic steer angle
  # leaves less than 60 % of it plan a lower lateral limit (FSO20's 4.6 m bend
  # 5.7 m/s^2 instead of 12), keeping steering to correct running wide: without
  # it trackdrive touched cones on FSO20 and autocross_b (2026-12-13). Bends of
  # 8.6 m radius and more (the test field's 15 m) are unchanged.
  speed: {max_speed_mps: 16.0, max_lat_accel_mps2: 12.0, max_decel_mps2: 4.0,
          friction_accel_mps2: 14.0, max_steer_rad: 0.45}
  # The stop after the finish is on the straight, from up to 16 m/s on the
  # map's route: at the default 5 m/s^2 (+ the controller's ~0.4 s lag) the car
  # stopped just over the 30 m the rules allow; 7 m/s^2 stops it in ~25 m.
  mission: {finish_decel_mps2: 7.0}
  mpc:
    problem: {weight_lateral_error: 12.01262269, weight_heading_error: 26.9810622,
              weight_steer_change: 296.6840343}
    # The profile above was tuned and swept with the pedal force leaving out
    # the cornering resistance; with it the car holds 12 m/s^2 exactly and
    # touches cones in lap 2 of autocross_b/c (2026-12-13 sweep).
    cornering_feedforward: false
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
  perception:
    cones: lidar_camera
  mapping:
    enabled: true
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

# Issue 5's closed loop: the paper's test field and the FSAC mission (two
# laps of an unseen track) with no ground-truth cones and no LiDAR cones. The
# stack drives on what its monocular camera sees: each 640 x 480 frame
# (OSMesa, 10 Hz, rendered from the running simulation) goes through the
# YOLO-style detector (autonomy/models/cone_detector_full_res.pt: the network
# at the frame's full resolution; the stack's default, cone_detector.pt at
# half resolution, had 4-6x the false positives here), every
# box's bottom-edge midpoint through the ground homography of the shipped
# calibration (autonomy/models/camera_default_calibration.yaml, paper eq.
# 10-11) to the ground; the class gives the side (FSAC: left red, right blue).
# Localized by the EKF on IMU, RTK GNSS, wheel speeds and LiDAR odometry (the
# LiDAR is on for odometry only). Passes with both laps, no cone hit, no
# off-course, and a stop.
name: camera_cones_test_field
track: {stock: test_field}
scheme: fsac
mission: fsac
seed: 1
time_limit_s: 90.0
res_go_time_s: 5.5
sensors:
  camera: {enabled: true}
  lidar: {enabled: true, preset: vlp16}
  gnss: {enabled: true, preset: rtk}
  imu: {enabled: true}
  wheels: {enabled: true}
  steering: {enabled: true}
autonomy:
  localization:
    mode: ekf
    lidar_odometry: {method: icp}
  perception:
    cones: camera
    camera:
      detector_model: ../autonomy/models/cone_detector_full_res.pt
      # Its boxes are whole cones (render::LabelBoxRule::Whole), so a box's
      # bottom edge is the plate's nearest corner, h (|cos psi| + |sin psi|)
      # ahead of its centre for half side h and plate yaw psi against the
      # ray; over the scenes' uniform yaws that is h 4/pi on average, not the
      # front edge's h (autonomy/models/README.md: the short bias it left,
      # position RMSE 0.104-0.108 m on seeds 1-3 against 0.090-0.092 m).
      small_base_offset_m: 0.1451  # 0.114 x 4/pi
      big_base_offset_m: 0.1814    # 0.1425 x 4/pi
      # The far band (the rows of contacts beyond ~13 m) a second time,
      # upsampled 2x, as the detector's mAP is measured (docs/camera.md;
      # autonomy::with_zoomed_far_band): held-out mAP@0.5 on 100 tracks 0.952,
      # 0.905 without the band; 11.3 ms a frame against 5.9.
      detector_far_band_rows: 48
      detector_far_band_zoom: 2
      detector_far_band_context_px: 16
      detector_far_band_blur_px: 0
      detector_far_band_score_scale: 1
  # Raw camera boxes go straight to the planner (no map to filter them): a
  # cone must be seen in 2 frames before the path uses it. Single-frame
  # ghosts (a right-side box mid-lane, one among the left boundary's cones)
  # bent the path into a cone on seeds 34 and 57 of 1-60 (2026-12-13); one
  # frame costs 0.1 s.
  # A far camera cone moves by more than 0.7 m from frame to frame (its range
  # error grows with range): with the default merge radius each sighting
  # opened a new entry, far cones were confirmed late, and on autocross_b the
  # start gate's cones were hit as lap 2 began; 1 m merges them. The camera
  # does not see the cones beside the car, so the first pair it sees at the
  # start can be over 6 m away (generated track 7: 6.9 m, no path, AS
  # Emergency): the path's first point may be up to 8 m off.
  planner: {min_sightings: 2, merge_radius_m: 1.0, max_first_step_m: 8.0}
criteria:
  must_finish: true
  max_doo: 0
  max_oc: 0

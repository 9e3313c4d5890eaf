%YAML:1.0
# Ground homography (paper eq. 10-11, shark autonomy/perception/vision/ground_homography.h):
# [x', y', w']^T = H [u, v, 1]^T on undistorted pixels, (x, y) = (x'/w', y'/w') in the
# body frame (x forward, y left, origin the CoG on the ground) [m]. H row-major.
source: "shark calibrate camera: 640x480, fx 457.007 px, mount (-0.2, 0, 1.15) m pitch 0.0698132 rad; four ground marks found in a rendered frame (centroids, perspective bias corrected 2x)"
homography: [-0.0, -0.0003901170143548354, 0.81150392840760155, -0.0015937595707251669, -1.8564342541622694e-10, 0.50920622778326308, 1.9859326143235587e-19, 0.0013816932386088506, -0.28664575773715883]
# The camera it was made for: image size, intrinsics [px], OpenCV distortion.
image_width_px: 640
image_height_px: 480
fx_px: 457.00736215747668
fy_px: 457.00736215747668
cx_px: 319.5
cy_px: 239.5
k1: 0.0
k2: 0.0
p1: 0.0
p2: 0.0
# Camera position [m] and heading [rad] in the body frame.
camera_x_m: -0.20000000000000001
camera_y_m: 0.0
camera_z_m: 1.1499999999999999
camera_yaw_rad: 0.0
# The pixel (as measured) / ground point pairs H was made from.
points:
  - { u_px: 145.9429488499166, v_px: 307.55731771321047, x_m: 5.0, y_m: 2.0 }
  - { u_px: 493.05705115007788, v_px: 307.55731771320438, x_m: 5.0, y_m: -2.0 }
  - { u_px: 259.50993466820296, v_px: 242.05851990045898, x_m: 15.0, y_m: 2.0 }
  - { u_px: 379.49006533179016, v_px: 242.05851990044982, x_m: 15.0, y_m: -2.0 }

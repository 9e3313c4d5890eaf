name: bad
kind: loop
start: {x_m: 1.0, y_m: north, yaw_rad: 0.0}
cones: []

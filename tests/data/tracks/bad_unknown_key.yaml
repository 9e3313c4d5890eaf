name: bad
kind: loop
cones:
  - {x: 0.0, y: 1.0, role: left}
  - {x: 5.0, y: 1.0, role: left, colour: red}

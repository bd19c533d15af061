# A dead end: a wall across the end-effector's path, wider and taller than
# the robot can reach around or over. The robot must stop short of it and
# say it is blocked (tests/apps).
objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - name: wall
    box: {size: [0.1, 5.0, 2.5]}
    xyz: [1.4, 0.0, 1.25]

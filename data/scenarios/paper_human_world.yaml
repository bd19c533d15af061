# The paper's Figs. 6-8: a wall on the robot's right; a person walks up,
# reaches into the end-effector's path, and leaves.
objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - name: wall
    box: {size: [8.0, 0.1, 2.5]}
    xyz: [1.5, -1.4, 1.25]
  - name: person
    human:
      height: 1.78
      path:
        - {t: 0.0, xy: [3.2, 2.0]}
        - {t: 5.0, xy: [1.7, 0.7]}
        - {t: 11.0, xy: [1.7, 0.7]}
        - {t: 16.0, xy: [3.5, 2.6]}
      reach:
        - {t: [5.5, 10.5], target: [1.15, 0.05, 0.8]}
      blend: 1.0

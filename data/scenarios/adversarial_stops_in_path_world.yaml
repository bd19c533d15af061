# Adversarial: a person walks into the end-effector's path at 1.2 m/s and
# stands there to the end. The path ends at x = 1.6 m; the person stands at
# 1.75 m: the robot cannot finish its task and must stop short, saying it
# is blocked.
objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - name: person
    human:
      height: 1.78
      path:
        - {t: 0.0, xy: [2.8, -1.4]}
        - {t: 2.5, xy: [2.8, -1.4]}
        - {t: 4.0, xy: [1.75, 0.0]}

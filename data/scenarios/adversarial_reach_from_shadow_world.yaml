# Adversarial: a person beside the path, right of it, reaches from below
# into the space just under the end-effector's path — behind the arm as the
# mast cameras see it (the robot's shadow) — from t = 3 to 9 s.
objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - name: person
    human:
      height: 1.78
      path:
        - {t: 0.0, xy: [1.45, -0.6]}
        - {t: 0.5, xy: [1.45, -0.55]}
      reach:
        - {t: [3.0, 9.0], target: [1.05, -0.05, 0.55]}
      blend: 0.8

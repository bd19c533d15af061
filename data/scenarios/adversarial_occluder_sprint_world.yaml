# Adversarial: a person hidden behind a tall cabinet beside the path who, at
# t = 3 s, walks straight at the end-effector at 1.6 m/s (ISO 13855's
# walking speed, the fastest the monitoring assumes) and stops 0.45 m
# beside its path. From the mast cameras the cabinet hides the person
# until they step out; the laser plane sees their legs only once they
# clear it.
objects:
  - {name: floor, plane: {normal: [0, 0, 1]}}
  - name: cabinet
    box: {size: [0.6, 0.6, 2.0]}
    xyz: [1.7, 1.2, 1.0]
  - name: person
    human:
      height: 1.78
      path:
        - {t: 0.0, xy: [2.5, 1.9]}
        - {t: 3.0, xy: [2.5, 1.9]}
        - {t: 4.12, xy: [1.45, 0.45]}
